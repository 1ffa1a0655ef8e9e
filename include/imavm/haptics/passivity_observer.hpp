#pragma once
/// @file passivity_observer.hpp
/// Energy bookkeeping of Theorem 1, Eqs. (62)-(68), on the master device port:
///   P_in = xdot^T f_h, P_diss = xdot^T (B_m + B_inj) xdot, P_active = xdot^T F*_env,
///   V = 1/2 xdot^T M_m xdot, and dV/dt = P_in - P_diss + P_active (Eq. (66)).
/// It measures; it does not act (the damping injection's passivity controller acts).

#include "imavm/haptics/master_device.hpp"

namespace imavm {

template <typename S = double>
class PassivityObserver {
 public:
  explicit PassivityObserver(const MasterDeviceParams<S>& m = {}) : m_(m) { m_.validate(); }

  void reset(const Vec2<S>& xdot0 = Vec2<S>::Zero()) {
    E_in_ = E_diss_ = E_active_ = S(0);
    V0_ = energy(xdot0);
    min_margin_ = V0_;
  }

  /// Accumulates one step: xdot the device velocity over the step (MasterDevice::xdot() after
  /// step()), f_h the operator force, F_star the predicted environment force, b_inj the injected
  /// damping per axis of this step, dt [s].
  void update(const Vec2<S>& xdot, const Vec2<S>& f_h, const Vec2<S>& F_star, const Vec2<S>& b_inj, S dt) {
    E_in_ += xdot.dot(f_h) * dt;
    E_diss_ += ((m_.b_x + b_inj.x()) * xdot.x() * xdot.x() + (m_.b_y + b_inj.y()) * xdot.y() * xdot.y()) * dt;
    E_active_ += xdot.dot(F_star) * dt;
    const S margin = E_in_ + V0_;
    if (margin < min_margin_) min_margin_ = margin;
  }

  S E_in() const { return E_in_; }          ///< int f_h^T xdot (left side of Eq. (62)) [J].
  S E_diss() const { return E_diss_; }      ///< int P_diss [J].
  S E_active() const { return E_active_; }  ///< int P_active [J].
  S V0() const { return V0_; }
  /// Eq. (62) holds while this is >= 0: E_in + V(0) [J].
  S passivity_margin() const { return E_in_ + V0_; }
  /// Smallest passivity margin seen since reset() [J].
  S min_passivity_margin() const { return min_margin_; }
  S energy(const Vec2<S>& xdot) const {
    return S(0.5) * (m_.m_x * xdot.x() * xdot.x() + m_.m_y * xdot.y() * xdot.y());
  }

 private:
  MasterDeviceParams<S> m_;
  S E_in_ = S(0), E_diss_ = S(0), E_active_ = S(0), V0_ = S(0), min_margin_ = S(0);
};

}  // namespace imavm
