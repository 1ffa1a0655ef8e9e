#pragma once
/// @file haptic_device.hpp
/// The master device as the master station drives it (Fig. 1, operator side): read the handle,
/// render a force with a damping. A device driver implements HapticDevice and links imavm::core
/// alone: a vendor device (e.g. a Geomagic Touch through OpenHaptics) reads its encoders in read()
/// and sends the force to its motors in command(); the simulator's VirtualDevice is a scenario's
/// operator holding the impedance model of Eq. (10).

#include "imavm/common.hpp"
#include "imavm/teleop/link.hpp"

namespace imavm {

/// One reading of the master device.
template <typename S = double>
struct DeviceSample {
  Vec2<S> x = Vec2<S>::Zero();       ///< Displacement [m].
  Vec2<S> xdot = Vec2<S>::Zero();    ///< Velocity [m/s].
  Vec2<S> f_h = Vec2<S>::Zero();     ///< Hand force [N] (zero when the device cannot measure it).
  Vec2<S> intent = Vec2<S>::Zero();  ///< The operator's intent, leader body frame [m/s], when known.
};

template <typename S = double>
class HapticDevice {
 public:
  virtual ~HapticDevice() = default;
  virtual const char* name() const = 0;
  /// Samples the device at time t [s]. Called once per haptic tick.
  virtual DeviceSample<S> read(S t) = 0;
  /// What reached the master of the remote site, when a feedback arrives (before that tick's
  /// read()). Hardware ignores it; a simulated operator steers by its leader pose.
  virtual void observe(const MasterFeedback<S>&) {}
  /// Renders the force F [N] with the injected damping b [N s/m] per axis for the next dt [s].
  virtual void command(const Vec2<S>& F, const Vec2<S>& b, S dt) = 0;
  /// Displacement and velocity after the last command().
  virtual Vec2<S> position() const = 0;
  virtual Vec2<S> velocity() const = 0;
  /// The force on the operator's hand after the last command() [N].
  virtual Vec2<S> force() const = 0;
};

}  // namespace imavm
