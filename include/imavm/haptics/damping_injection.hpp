#pragma once
/// @file damping_injection.hpp
/// Delay-adaptive damping injection, Eqs. (46)-(47): f_m = F*_env - B_inj(T_RTT) xdot_m,
/// B_inj = b_base (1 + gamma_T T_RTT) I, and an energy-based passivity controller that makes
/// Theorem 1's hypothesis P_diss >= P_active hold instead of assuming it.
///
/// The passivity_layer stage (damping.passivity_control) chooses the layer that makes it hold; the
/// force_scaled_damping stage (force_scaled_damping.hpp) scales (47)'s delay term with the force.
///
/// The passivity layer is selectable (PassivityControl): the predictive energy tank
/// (energy_tank.hpp, the default, the one imavm_bench_haptic picks), the reactive observer/controller of Ryu
/// & Hannaford (time_domain_passivity.hpp, the baseline), or none, in which case (46)-(47) act alone and are
/// not passive (docs/equations.md, “Theorem 1 assumes P_diss ≥ P_active” and “The passivity layer is chosen
/// by measurement”).

#include <cmath>
#include <cstdint>

#include "imavm/haptics/energy_tank.hpp"
#include "imavm/haptics/force_scaled_damping.hpp"
#include "imavm/haptics/master_device.hpp"
#include "imavm/haptics/time_domain_passivity.hpp"
#include "imavm/param_schema.hpp"

namespace imavm {

/// Which layer makes Theorem 1's hypothesis P_diss >= P_active hold.
enum class PassivityControl : std::uint8_t {
  off = 0,          ///< (46)-(47) alone: no guarantee.
  energy_tank = 1,  ///< Predictive tank: raise b, then scale F, so every tank stays >= 0.
  tdpa = 2,         ///< Ryu & Hannaford's reactive passivity observer and controller.
};
/// PassivityControl's values as parameter files spell them.
inline constexpr const char* kPassivityControlNames[] = {"off", "energy_tank", "tdpa"};

template <typename S = double>
struct DampingInjectionParams {
  /// b_base of Eq. (47) [N s/m], >= 0 (the paper leaves it open). 1 N s/m; imavm_bench_haptic
  /// finds the transparency error flat around it (0.5, 1, 2 N s/m: 0.51, 0.49, 0.47 N mean RMS),
  /// and without it (0) clearly worse (0.68 N): the injected damping is what fills the energy tank
  /// while the operator holds the handle still against a force.
  S b_base = S(1.0);
  S gamma_T = S(5.0);  ///< gamma of Eq. (47) [1/s], >= 0 (B_inj doubles at a 200 ms RTT).
  PassivityControl passivity_control = PassivityControl::energy_tank;  ///< See PassivityControl.
  S b_max = S(20.0);  ///< Upper bound of the total injected damping [N s/m], > 0 (also the TDPA's alpha_max).
  /// The delay term of Eq. (47) in proportion to the force rendered: B_inj = b_base (1 + gamma_T
  /// T_RTT min(1, |F*| / force_scale)) [N], >= 0; 0: as printed (the full delay term always). With
  /// no force to render the delayed channel returns no energy, so the delay-scaled damping only
  /// brakes the hand in free space; b_base still fills the tank and the tank still makes the port
  /// passive whatever B_inj is (docs/equations.md, “The delay term of Eq. (47) in proportion to the force”
  /// and “The default's delay term”). 2 N, the saturation F_max of Eq. (44): the delay term in proportion to
  /// |F*| / F_max, which imavm_bench_haptic picks (passive in every run and at or below both TDPA baselines
  /// at every round trip, then the lowest error).
  S force_scale = S(2.0);
  /// The energy tank counts the device's own damping B_m (Eq. (10)) as dissipation, as Theorem 1's
  /// P_diss = xdot^T (B_m + B_inj) xdot does: passive as long as the real B_m is not below the model's.
  bool credit_device_damping = false;

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("b_base", s.b_base, "N s/m", at_least(0), "b_base of Eq. (47)");
    v.number("gamma_T", s.gamma_T, "1/s", at_least(0),
             "gamma of Eq. (47): B_inj doubles at a 1/gamma_T round trip");
    v.choice("passivity_control", s.passivity_control, kPassivityControlNames,
             "the passivity layer: off, the energy tank or Ryu and Hannaford's TDPA", Stage::passivity_layer);
    v.number("b_max", s.b_max, "N s/m", above(0),
             "upper bound of the total injected damping (also the TDPA's alpha_max)");
    v.number("force_scale", s.force_scale, "N", at_least(0),
             "the delay term of Eq. (47) in proportion to min(1, |F*| / force_scale) (0: as printed)",
             Stage::force_scaled_damping);
    v.flag("credit_device_damping", s.credit_device_damping,
           "the energy tank counts the device's own damping B_m as dissipation", Stage::passivity_layer);
  }
  void validate() const { validate_fields(*this, "DampingInjectionParams"); }
};

/// Eq. (47): the scalar of B_inj = b_inj I, with the force rendered |F*| = `force` [N] (the delay
/// term in proportion to it when force_scale > 0).
template <typename S>
S injected_damping(const DampingInjectionParams<S>& p, S rtt, S force = S(0)) {
  const S T = std::isfinite(rtt) && rtt > S(0) ? rtt : S(0);
  return p.b_base * (S(1) + p.gamma_T * T * delay_share(force, p.force_scale));  // [force_scaled_damping]
}

template <typename S = double>
class DampingInjection {
 public:
  DampingInjection(const DampingInjectionParams<S>& p, const MasterDeviceParams<S>& m)
      : p_(p), m_(m), tdpa_(TimeDomainPassivityParams<S>{p.b_max, S(1e-4)}) {
    p_.validate();
    m_.validate();
  }
  explicit DampingInjection(const DampingInjectionParams<S>& p = {})
      : DampingInjection(p, MasterDeviceParams<S>{}) {}

  void reset() {
    tank_.reset();
    tdpa_.reset();
    cmd_ = Command{};
  }

  /// What to render this step (per axis): damping b [N s/m] and force F [N]. F_star: Eq. (45)'s
  /// output; xdot: device velocity; f_h: operator force (as in Eq. (45)); rtt [s]; dt [s]. Apply
  /// it with MasterDevice::step(f_h, F, b, dt).
  struct Command {
    Vec2<S> b = Vec2<S>::Zero();
    Vec2<S> F = Vec2<S>::Zero();
  };
  const Command& step(const Vec2<S>& F_star, const Vec2<S>& xdot, const Vec2<S>& f_h, S rtt, S dt) {
    const Vec2<S> F = F_star.allFinite() ? F_star : Vec2<S>::Zero();
    const Vec2<S> v = xdot.allFinite() ? xdot : Vec2<S>::Zero();
    const Vec2<S> fh = f_h.allFinite() ? f_h : Vec2<S>::Zero();
    b_inj_ = std::min(injected_damping(p_, rtt, F.norm()), p_.b_max);
    const S mass[2] = {m_.m_x, m_.m_y}, bm[2] = {m_.b_x, m_.b_y};
    if (p_.passivity_control == PassivityControl::tdpa) {
      // the observer sees the one-port's force F - B_inj v at the measured velocity
      tdpa_.step(F - b_inj_ * v, v, dt);
      cmd_.b.setConstant(b_inj_);
      cmd_.F = F - tdpa_.alpha().cwiseProduct(v);
      for (int i = 0; i < 2; ++i) {  // the same books as the tank keeps, for energy_absorbed()
        const S v_next = (mass[i] * v(i) + dt * (fh(i) + cmd_.F(i))) / (mass[i] + dt * (bm[i] + b_inj_));
        tank_.book(i, b_inj_, v_next, cmd_.F(i), dt);
      }
      return cmd_;
    }
    const bool enforce = p_.passivity_control == PassivityControl::energy_tank;  // [passivity_layer]
    for (int i = 0; i < 2; ++i) {
      S b = b_inj_, Fi = F(i);
      tank_.render(i, mass[i], bm[i], p_.credit_device_damping, v(i), fh(i), dt, p_.b_max, enforce, b, Fi);
      cmd_.b(i) = b;
      cmd_.F(i) = Fi;
    }
    return cmd_;
  }

  S b_inj() const { return b_inj_; }               ///< Last B_inj of Eq. (47) [N s/m].
  const Command& command() const { return cmd_; }  ///< Last command.
  /// Energy the feedback side has absorbed from the device, sum over the axes [J]: >= 0 with the
  /// energy tank (its invariant), any sign otherwise.
  S energy_absorbed() const { return tank_.level().sum(); }
  /// The tank of each axis [J].
  const Vec2<S>& tank() const { return tank_.level(); }
  const DampingInjectionParams<S>& params() const { return p_; }

 private:
  DampingInjectionParams<S> p_;
  MasterDeviceParams<S> m_;
  TimeDomainPassivity<S> tdpa_;
  EnergyTank<S> tank_{};
  Command cmd_{};
  S b_inj_ = S(0);
};

}  // namespace imavm
