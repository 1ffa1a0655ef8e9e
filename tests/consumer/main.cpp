// Drives the installed library for a few steps: a leader heading at a wall must slow down and
// deflect; a toy device driver (a handle on a spring, as a vendor driver would wrap its encoders
// and motors) runs the master station, which must command forward motion and render the slave's
// force against the hand; and the library version must match the headers.
#include <imavm/imavm.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

namespace {

// A toy haptic device: a 1-D-per-axis handle of mass m held by a hand that pushes it towards
// x_hand with stiffness k. The master station renders F and b on it.
class ToyDevice final : public imavm::HapticDevice<double> {
 public:
  const char* name() const override { return "toy"; }
  imavm::DeviceSample<double> read(double, const imavm::Pose2<double>&) override {
    f_h_ = 50.0 * (Eigen::Vector2d(0.05, 0.0) - x_) - 1.0 * v_;
    imavm::DeviceSample<double> s;
    s.x = x_;
    s.xdot = v_;
    s.f_h = f_h_;
    return s;
  }
  void command(const Eigen::Vector2d& F, const Eigen::Vector2d& b, double dt) override {
    F_ = F;
    const Eigen::Vector2d a = (f_h_ + F - b.cwiseProduct(v_) - 0.5 * v_) / 0.1;
    v_ += a * dt;
    x_ += v_ * dt;
  }
  Eigen::Vector2d position() const override { return x_; }
  Eigen::Vector2d velocity() const override { return v_; }
  Eigen::Vector2d force() const override { return F_; }

 private:
  Eigen::Vector2d x_ = Eigen::Vector2d::Zero(), v_ = Eigen::Vector2d::Zero();
  Eigen::Vector2d f_h_ = Eigen::Vector2d::Zero(), F_ = Eigen::Vector2d::Zero();
};

bool master_station_runs_a_toy_device() {
  ToyDevice device;
  imavm::MasterStation<double> master(imavm::MasterStationParams<double>{}, device, 1e-3, 0.1);
  imavm::MasterFeedback<double> fb;
  fb.F = {-1.0, 0.0};  // the slave pushes back
  Eigen::Vector2d v_s = Eigen::Vector2d::Zero();
  for (int k = 0; k < 2000; ++k) v_s = master.step(1e-3 * k, imavm::Pose2<double>{}, k == 0 ? &fb : nullptr);
  std::printf("master: v_s=(%.3f, %.3f) F=(%.3f, %.3f) margin=%.4f J\n", v_s.x(), v_s.y(),
              master.rendered_force().x(), master.rendered_force().y(), master.min_passivity_margin());
  return v_s.x() > 0.0 && master.rendered_force().x() < 0.0 && master.min_passivity_margin() >= -1e-9;
}

}  // namespace

int main() {
  if (std::strcmp(imavm::library_version(), IMAVM_VERSION_STRING) != 0) {
    std::fprintf(stderr, "version mismatch: library %s, headers %s\n", imavm::library_version(),
                 IMAVM_VERSION_STRING);
    return 1;
  }
  imavm::LeaderController<double> leader{imavm::LeaderParams<double>{}};
  std::vector<double> ranges(360);
  const double pi = 3.14159265358979323846;
  for (std::size_t i = 0; i < ranges.size(); ++i) {  // a wall 0.9 m ahead, x = 0.9
    const double a = -pi + double(i) * 2.0 * pi / 360.0;
    const double c = std::cos(a);
    ranges[i] = c > 0.05 ? std::min(0.9 / c, 5.0) : 5.0;
  }
  imavm::LeaderInput<double> in;
  in.scan = {ranges.data(), ranges.size(), -pi, 2.0 * pi / 360.0, 5.0};
  in.v_cmd_B = {0.5, 0.0};
  imavm::LeaderOutput<double> out;
  for (int k = 0; k < 5; ++k) out = leader.step(in);
  std::printf("status=%s v_L=(%.3f, %.3f) mode=%d\n", imavm::to_string(out.status), out.v_L_W.x(),
              out.v_L_W.y(), static_cast<int>(out.mode));
  const bool ok = imavm::is_ok(out.status) && out.v_L_W.x() < 0.5 && std::abs(out.v_L_W.y()) > 1e-3;
  return ok && master_station_runs_a_toy_device() ? 0 : 1;
}
