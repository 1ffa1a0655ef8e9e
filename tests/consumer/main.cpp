// Drives the installed library as a user's program would: a leader heading at a wall must slow
// down and deflect; a toy device driver (a handle on a spring, as a vendor driver would wrap its
// encoders and motors) runs the master station, which must command forward motion and render the
// slave's force against the hand; toy robots (FormationRobots: sense and apply, no simulator)
// driven by that master through the library's tick loop pass an obstacle in formation; and the
// library version must match the headers.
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
  imavm::DeviceSample<double> read(double) override {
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
  for (int k = 0; k < 2000; ++k) v_s = master.step(1e-3 * k, k == 0 ? &fb : nullptr);
  std::printf("master: v_s=(%.3f, %.3f) F=(%.3f, %.3f) margin=%.4f J\n", v_s.x(), v_s.y(),
              master.rendered_force().x(), master.rendered_force().y(), master.min_passivity_margin());
  return v_s.x() > 0.0 && master.rendered_force().x() < 0.0 && master.min_passivity_margin() >= -1e-9;
}

// Your robots, as imavm sees them: three kinematic bases that move at the velocity last applied,
// each with a 360-beam LiDAR seeing one cylinder. A real robot's class reads its drivers instead.
class ToyRobots final : public imavm::FormationRobots<double> {
 public:
  ToyRobots() : ranges_(3, std::vector<double>(360)) {
    poses_[1].p_W = {-1.0, 0.8};
    poses_[2].p_W = {-1.0, -0.8};
  }
  std::size_t size() const override { return 3; }
  bool sense(double t, imavm::ScanView<double>* scans, imavm::Pose2<double>* poses,
             Eigen::Vector3d* velocities) override {
    const double pi = 3.14159265358979323846;
    for (std::size_t i = 0; i < 3; ++i) {
      poses_[i].p_W += v_[i] * (t - t_);       // moved at the velocity applied since the last call
      for (std::size_t b = 0; b < 360; ++b) {  // the ray against the cylinder |p - c| = r
        const double a = -pi + double(b) * 2.0 * pi / 360.0;
        const Eigen::Vector2d d(std::cos(a), std::sin(a)), m = poses_[i].p_W - kCenter;
        const double h = m.dot(d), disc = h * h - m.squaredNorm() + kRadius * kRadius;
        const double hit = disc >= 0.0 ? -h - std::sqrt(disc) : -1.0;
        ranges_[i][b] = hit > 0.0 ? std::min(hit, 5.0) : 5.0;
      }
      scans[i] = {ranges_[i].data(), 360, -pi, 2.0 * pi / 360.0, 5.0};
      poses[i] = poses_[i];
      velocities[i] << v_[i], 0.0;
      clearance = std::min(clearance, (poses_[i].p_W - kCenter).norm() - kRadius - 0.3);
    }
    t_ = t;
    return true;
  }
  void apply_velocity(std::size_t i, const Eigen::Vector2d& v_W) override { v_[i] = v_W; }
  imavm::Pose2<double> pose(std::size_t i) const { return poses_[i]; }
  double clearance = 1e9;  ///< smallest distance of a robot's 0.3 m circle to the cylinder [m]

 private:
  const Eigen::Vector2d kCenter{3.0, 0.1};
  const double kRadius = 0.4;
  std::vector<std::vector<double>> ranges_;
  imavm::Pose2<double> poses_[3];
  Eigen::Vector2d v_[3] = {Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero(), Eigen::Vector2d::Zero()};
  double t_ = 0.0;
};

// The master and the robots in one process, linked with no delay: run_teleop's transport.
struct DirectLink {
  imavm::SlaveCommand<double> cmd;
  imavm::MasterFeedback<double> fb;
  bool have_cmd = false, fresh = false;
  bool poll(long, double) { return true; }
  const imavm::MasterFeedback<double>* feedback(double) { return fresh ? (fresh = false, &fb) : nullptr; }
  void send_command(long, double, const imavm::SlaveCommand<double>& c) { cmd = c, have_cmd = true; }
  const imavm::SlaveCommand<double>* command(double) { return have_cmd ? &cmd : nullptr; }
  void send_feedback(long, double, const imavm::MasterFeedback<double>& f) { fb = f, fresh = true; }
  void idle(long, double) {}
};

// The operator pushes the toy handle forward; the leader and two followers pass the cylinder in
// their way without touching it and keep the formation, through the same loop as imavm_sim.
bool toy_robots_pass_an_obstacle() {
  ToyRobots robots;
  imavm::RobotStationParams<double> rp;
  rp.formation.offsets = {{-1.0, 0.8}, {-1.0, -0.8}};
  rp.duration = 14.0;
  rp.control_ratio = 50;  // a 1 ms tick: the master at 1 kHz, the formation at 20 Hz
  imavm::RobotStation<double> slave(rp, robots);
  ToyDevice device;
  imavm::MasterStation<double> master(imavm::MasterStationParams<double>{}, device, slave.dt(), 0.0);
  DirectLink link;
  imavm::SimulatedClock clock{slave.dt()};
  const imavm::TeleopRecord rec = imavm::run_teleop(
      imavm::TeleopStations<imavm::RobotStation<double>, imavm::MasterStation<double>>{&slave, &master}, link,
      clock, 100000);
  double slot_error = 0.0;
  for (std::size_t i = 1; i < 3; ++i) {
    const imavm::Pose2<double> l = robots.pose(0);
    const Eigen::Vector2d slot = l.p_W + imavm::rotation(l.theta) * rp.formation.offsets[i - 1];
    slot_error = std::max(slot_error, (robots.pose(i).p_W - slot).norm());
  }
  std::printf("robots: %ld ticks, leader x=%.2f m, clearance %.3f m, slot error %.3f m, status %s\n",
              rec.ticks, robots.pose(0).p_W.x(), robots.clearance, slot_error,
              imavm::to_string(slave.status()));
  return rec.ticks == 14000 && robots.pose(0).p_W.x() > 4.5 && robots.clearance > 0.0 && slot_error < 0.5 &&
         imavm::is_ok(slave.status());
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
  return ok && master_station_runs_a_toy_device() && toy_robots_pass_an_obstacle() ? 0 : 1;
}
