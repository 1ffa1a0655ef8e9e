#pragma once
/// @file master_device.hpp
/// Linearised master impedance model, Eq. (10): M_m xddot_m + B_m xdot_m = f_h + f_m,
/// integrated at the haptic rate (semi-implicit Euler).

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

template <typename S = double>
struct MasterDeviceParams {
  S m_x = S(0.1);               ///< Equivalent inertia along x [kg], > 0.
  S m_y = S(0.1);               ///< Equivalent inertia along y [kg], > 0.
  S b_x = S(0.5);               ///< Physical damping along x [N s/m], >= 0.
  S b_y = S(0.5);               ///< Physical damping along y [N s/m], >= 0.
  S max_displacement = S(0.1);  ///< Workspace half-width [m], > 0: the stylus stops at the edge.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("m_x", s.m_x, "kg", above(0), "equivalent inertia along x (Eq. (10))");
    v.number("m_y", s.m_y, "kg", above(0), "equivalent inertia along y (Eq. (10))");
    v.number("b_x", s.b_x, "N s/m", at_least(0), "physical damping along x (Eq. (10))");
    v.number("b_y", s.b_y, "N s/m", at_least(0), "physical damping along y (Eq. (10))");
    v.number("max_displacement", s.max_displacement, "m", above(0),
             "workspace half-width: the stylus stops at the edge");
  }
  void validate() const { validate_fields(*this, "MasterDeviceParams"); }
  Mat2<S> M() const { return Vec2<S>(m_x, m_y).asDiagonal(); }
  Mat2<S> B() const { return Vec2<S>(b_x, b_y).asDiagonal(); }
};

template <typename S = double>
class MasterDevice {
 public:
  explicit MasterDevice(const MasterDeviceParams<S>& p = {}) : p_(p) { p_.validate(); }

  void reset(const Vec2<S>& x = Vec2<S>::Zero(), const Vec2<S>& xdot = Vec2<S>::Zero()) {
    x_ = x;
    xdot_ = xdot;
  }

  /// One step of Eq. (10) over dt [s] with operator force f_h [N] and device force
  /// f_m = F_star - b_damp xdot (per axis, b_damp >= 0 [N s/m]). The damping is integrated
  /// implicitly and the position with the new velocity (semi-implicit Euler), so that
  ///   V[k+1] - V[k] <= dt xdot[k+1] . (f_h + F_star) - dt xdot[k+1]^T (B_m + b_damp) xdot[k+1],
  /// i.e. the discrete device never creates energy, and dt xdot[k+1] . f is the exact work of a
  /// force held over the step. Non-finite inputs are treated as zero and reported.
  Status step(const Vec2<S>& f_h, const Vec2<S>& F_star, const Vec2<S>& b_damp, S dt) {
    if (!std::isfinite(dt) || !(dt > S(0))) return Status::invalid_input;
    Status st = Status::ok;
    Vec2<S> f = f_h + F_star;
    Vec2<S> b = b_damp;
    if (!f.allFinite()) {
      f.setZero();
      st = Status::non_finite_input;
    }
    if (!b.allFinite() || (b.array() < S(0)).any()) {
      b.setZero();
      st = Status::non_finite_input;
    }
    xdot_ = next_velocity(xdot_, f, b, dt);
    f_m_ = F_star.allFinite() ? Vec2<S>(F_star - b.cwiseProduct(xdot_)) : Vec2<S>(-b.cwiseProduct(xdot_));
    x_ += dt * xdot_;
    for (int i = 0; i < 2; ++i) {  // hard workspace limit: the stylus stops (inelastic).
      if (std::abs(x_(i)) > p_.max_displacement) {
        x_(i) = sgn(x_(i)) * p_.max_displacement;
        xdot_(i) = S(0);
      }
    }
    return st;
  }
  /// Convenience: step with an explicit device force and no extra damping.
  Status step(const Vec2<S>& f_h, const Vec2<S>& f_m, S dt) { return step(f_h, f_m, Vec2<S>::Zero(), dt); }

  /// The velocity after one step from xdot under total force f and extra damping b (the model the
  /// damping injection's passivity controller predicts with).
  Vec2<S> next_velocity(const Vec2<S>& xdot, const Vec2<S>& f, const Vec2<S>& b, S dt) const {
    return Vec2<S>((p_.m_x * xdot.x() + dt * f.x()) / (p_.m_x + dt * (p_.b_x + b.x())),
                   (p_.m_y * xdot.y() + dt * f.y()) / (p_.m_y + dt * (p_.b_y + b.y())));
  }

  const Vec2<S>& x() const { return x_; }
  const Vec2<S>& xdot() const { return xdot_; }
  /// Stored kinetic energy V = 1/2 xdot^T M_m xdot (Eq. (63)).
  S energy() const { return S(0.5) * (p_.m_x * xdot_.x() * xdot_.x() + p_.m_y * xdot_.y() * xdot_.y()); }
  const MasterDeviceParams<S>& params() const { return p_; }
  /// The device force of the last step, F_star - b_damp xdot (Eq. (46)).
  const Vec2<S>& f_m() const { return f_m_; }

 private:
  MasterDeviceParams<S> p_;
  Vec2<S> f_m_ = Vec2<S>::Zero();
  Vec2<S> x_ = Vec2<S>::Zero();
  Vec2<S> xdot_ = Vec2<S>::Zero();
};

}  // namespace imavm
