#pragma once
/// @file damping_injection.hpp
/// Delay-adaptive damping injection, Eqs. (46)-(47): f_m = F*_env - B_inj(T_RTT) xdot_m,
/// B_inj = b_base (1 + gamma_T T_RTT) I, and an energy-based passivity controller that makes
/// Theorem 1's hypothesis P_diss >= P_active hold instead of assuming it.
///
/// Passivity controller (in the spirit of Ryu & Hannaford's observer/controller and of energy
/// tanks): per axis, a tank E_i counts the energy the feedback side (channel, predictor, injected
/// damping) has absorbed from the device, dE_i = dt (b_i xdot_i^2 - F_i xdot_i) with the post-step
/// velocity. Each step, if the tank would go negative:
///  1. the damping b_i >= B_inj is raised to the smallest value that keeps E_i >= 0 (closed form:
///     the larger root of a quadratic in b_i from the device's one-step model
///     MasterDevice::next_velocity, in the form without cancellation, stepped up by a few ulps
///     when it rounds below), at most b_max (what the hardware can render);
///  2. if b_max is not enough, the rendered force is scaled, F_i = kappa_i F*_i with kappa_i in
///     [0, 1] found by bisection (kappa = 0 always satisfies the tank), so the channel can never
///     return more energy than it has absorbed.
/// With every E_i >= 0 and B_m >= 0 the device's energy balance (Eqs. (64)-(68)) gives
/// int f_h . xdot >= -V(0): the operator port is passive, in discrete time too.
///
/// The passivity layer is selectable (PassivityControl): the predictive energy tank above (the
/// default, the one imavm_bench_haptic picks), the reactive observer/controller of Ryu & Hannaford
/// (time_domain_passivity.hpp, the baseline), or none, in which case (46)-(47) act alone and are
/// not passive (docs/equations.md, “Theorem 1 assumes P_diss ≥ P_active” and “The passivity layer is chosen
/// by measurement”).

#include <cmath>
#include <cstdint>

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
  const S share =
      p.force_scale > S(0) ? (std::isfinite(force) ? std::min(S(1), force / p.force_scale) : S(1)) : S(1);
  return p.b_base * (S(1) + p.gamma_T * T * share);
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
    E_.setZero();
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
        E_(i) += dt * (b_inj_ * v_next * v_next - cmd_.F(i) * v_next);
      }
      return cmd_;
    }
    for (int i = 0; i < 2; ++i) {
      // the tank counts the damping c = b + credit, credit the device's own B_m when it is credited
      const S cr = p_.credit_device_damping ? bm[i] : S(0);
      const S mp = mass[i] + dt * (bm[i] - cr);  // m' (the part of m + dt B_m not in c)
      const S mv = mass[i] * v(i) + dt * fh(i);
      S b = b_inj_, Fi = F(i);
      if (p_.passivity_control == PassivityControl::energy_tank &&
          !(tank_after(i, b + cr, mp, mv, Fi, dt) >= S(0))) {
        b = min_damping(i, mp, mv + dt * Fi, Fi, dt, b_inj_ + cr, p_.b_max + cr) - cr;
        // the root is exact up to round-off: step it up by a few ulps rather than scale the force
        for (int k = 0; k < 8 && b < p_.b_max && !(tank_after(i, b + cr, mp, mv, Fi, dt) >= S(0)); ++k)
          b = std::min(p_.b_max, b + (std::abs(b) + S(1)) * S(1e-14) * S(1 << (2 * k)));
        if (!(tank_after(i, b + cr, mp, mv, Fi, dt) >= S(0))) {
          S lo = S(0), hi = S(1);  // tank_after(kappa = lo) >= 0 holds
          for (int it = 0; it < 40; ++it) {
            const S mid = S(0.5) * (lo + hi);
            if (tank_after(i, b + cr, mp, mv, mid * Fi, dt) >= S(0))
              lo = mid;
            else
              hi = mid;
          }
          Fi *= lo;
        }
      }
      cmd_.b(i) = b;
      cmd_.F(i) = Fi;
      const S v_next = (mv + dt * Fi) / (mp + dt * (b + cr));
      E_(i) += dt * ((b + cr) * v_next * v_next - Fi * v_next);
    }
    return cmd_;
  }

  S b_inj() const { return b_inj_; }               ///< Last B_inj of Eq. (47) [N s/m].
  const Command& command() const { return cmd_; }  ///< Last command.
  /// Energy the feedback side has absorbed from the device, sum over the axes [J]: >= 0 with the
  /// energy tank (its invariant), any sign otherwise.
  S energy_absorbed() const { return E_.sum(); }
  /// The tank of each axis [J].
  const Vec2<S>& tank() const { return E_; }
  const DampingInjectionParams<S>& params() const { return p_; }

 private:
  // Tank of axis i after a step with counted damping b and force F; mv = m xdot + dt f_h, mp the
  // rest of the step's denominator.
  S tank_after(int i, S b, S mp, S mv, S F, S dt) const {
    const S v = (mv + dt * F) / (mp + dt * b);
    return E_(i) + dt * (b * v * v - F * v);
  }
  // Smallest b in [lo, hi] with tank_after >= 0: q(b) = e dt^2 b^2 + (U - phi dt + 2 e m' dt) b
  // + (e m'^2 - phi m') >= 0, with e = E_i / dt, U = u^2, phi = F u.
  S min_damping(int i, S mp, S u, S F, S dt, S lo, S hi) const {
    const S e = std::max(E_(i), S(0)) / dt, U = u * u, phi = F * u;
    const S qa = e * dt * dt, qb = U - phi * dt + S(2) * e * mp * dt, qc = e * mp * mp - phi * mp;
    S b = hi;
    if (qa > S(0)) {
      const S disc = qb * qb - S(4) * qa * qc;
      if (disc >= S(0)) {
        // the larger root, in the form without cancellation (qa is tiny next to qb: e dt^2)
        const S r = std::sqrt(disc);
        b = qb >= S(0) ? (qb + r > S(0) ? S(-2) * qc / (qb + r) : S(0)) : (-qb + r) / (S(2) * qa);
      }
    } else if (qb > S(0)) {
      b = -qc / qb;
    }
    return clamp(b, lo, hi);
  }

  DampingInjectionParams<S> p_;
  MasterDeviceParams<S> m_;
  TimeDomainPassivity<S> tdpa_;
  Vec2<S> E_ = Vec2<S>::Zero();
  Command cmd_{};
  S b_inj_ = S(0);
};

}  // namespace imavm
