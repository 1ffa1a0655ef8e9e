#pragma once
/// @file master_station.hpp
/// The operator side of Fig. 1 at the haptic rate: a HapticDevice (a simulated operator on the
/// impedance model (10), or real hardware), the Smith predictor (45)-(46) and the damping injection
/// (47) with its energy tanks, the passivity observer (62)-(68) and the mapping (8) that turns the
/// device displacement into the task-space command v_s. The same station runs inside imavm_sim and in
/// the imavm_master executable, so both give the same master behaviour.

#include <cstdint>
#include <random>

#include "imavm/damping_injection.hpp"
#include "imavm/master_device.hpp"
#include "imavm/passivity_observer.hpp"
#include "imavm/smith_predictor.hpp"
#include "imavm/teleop_mapping.hpp"
#include "imavm_sim/link.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

/// One reading of the master device.
struct DeviceSample {
  V2 x = V2::Zero();       ///< displacement [m]
  V2 xdot = V2::Zero();    ///< velocity [m/s]
  V2 f_h = V2::Zero();     ///< hand force [N] (zero when the device cannot measure it)
  V2 intent = V2::Zero();  ///< the operator's intent in the leader's body frame [m/s], when known
};

/// A master device. Implementations: VirtualDevice (simulated operator and device) and, in the
/// imavm_master executable, the Linux joystick. A vendor device (e.g. a Geomagic Touch through
/// OpenHaptics) implements read() from its encoders and command() by sending the force to its motors.
class HapticDevice {
 public:
  virtual ~HapticDevice() = default;
  virtual const char* name() const = 0;
  /// Samples the device at time t [s]; `leader` is the latest leader pose known to the master (a
  /// simulated operator steers by it).
  virtual DeviceSample read(double t, const Pose2<double>& leader) = 0;
  /// Renders the master force F [N] with injected damping b [N s/m] for the next dt [s].
  virtual void command(const V2& F, const V2& b, double dt) = 0;
  /// Displacement and velocity after the last command().
  virtual V2 position() const = 0;
  virtual V2 velocity() const = 0;
  /// The force on the operator's hand after the last command() [N].
  virtual V2 force() const = 0;
};

/// The operator of a scenario (a script or a goal seeker) as the device's hand: intent in the
/// leader's body frame [v_long, v_lat].
class OperatorModel {
 public:
  OperatorModel(const OperatorSpec& spec, std::uint64_t seed);
  /// `felt_B`: the force the hand feels now [N].
  V2 intent(double t, const Pose2<double>& leader, const V2& felt_B);

 private:
  OperatorSpec spec_;
  std::mt19937_64 rng_;
  double next_decision_ = 0;
  V2 held_ = V2::Zero();
};

/// The scenario's operator holding a simulated device of the impedance model (10): the hand is a
/// spring-damper pulling the handle to the displacement that maps to the intent.
class VirtualDevice final : public HapticDevice {
 public:
  VirtualDevice(const Scenario& sc, const SimParams& sp);
  const char* name() const override { return "virtual"; }
  DeviceSample read(double t, const Pose2<double>& leader) override;
  void command(const V2& F, const V2& b, double dt) override;
  V2 position() const override { return device_.x(); }
  V2 velocity() const override { return device_.xdot(); }
  V2 force() const override { return device_.f_m(); }

 private:
  SimParams sp_;
  OperatorModel op_;
  TeleopMapping<double> mapping_;
  MasterDevice<double> device_;
  V2 f_h_ = V2::Zero();
};

/// The master station. step() neither allocates nor throws.
class MasterStation {
 public:
  /// `dt`: haptic period [s]; `rtt0`: round-trip delay assumed until the first echo [s];
  /// `fade_s`: how long the environment force takes to fade out (and back in) when the feedback
  /// link is declared lost (and found) through set_feedback_lost() [s], > 0.
  MasterStation(const SimParams& sp, HapticDevice& device, double dt, double rtt0, double fade_s = 0.1);

  /// One haptic tick at time t [s] (the master's clock). `fb` is the feedback that arrived since
  /// the last tick, or nullptr. Returns the command v_s of Eq. (8) to send.
  V2 step(double t, const Pose2<double>& leader, const Feedback* fb);

  /// The feedback link as the caller's watchdog sees it (imavm_master: no feedback datagram for
  /// --watchdog s). While it is lost the environment force F*_env of Eq. (45) fades linearly to zero
  /// over fade_s, so the operator no longer feels a force held from a slave that may be gone, only
  /// the injected damping of Eq. (47); when it returns, the force fades back in over the same time.
  /// The damping injection renders g F*_env with g in [0, 1]: a smaller force into the same energy
  /// tanks, so its passivity argument is unchanged. imavm_sim never calls it (no link to lose).
  void set_feedback_lost(bool lost) { lost_ = lost; }
  bool feedback_lost() const { return lost_; }
  /// The gain g on F*_env after the last step: 1 with a live link, 0 once faded out.
  double feedback_gain() const { return gain_; }
  /// F*_env of Eq. (45) in the last step, times the feedback gain: what the damping injection was
  /// given, before the passivity layer [N].
  const V2& predicted_force() const { return F_star_; }
  /// The force the damping injection rendered in the last step (g F*_env after the passivity
  /// controller), without the damping term [N].
  const V2& rendered_force() const { return injection_.command().F; }
  /// The damping rendered in the last step, per axis (B_inj of Eq. (47), or more when the
  /// passivity controller raised it) [N s/m].
  const V2& rendered_damping() const { return injection_.command().b; }
  /// The device reading of the last step (displacement, velocity, hand force, intent).
  const DeviceSample& sample() const { return sample_; }

  const MasterTelemetry& telemetry() const { return tel_; }
  double min_passivity_margin() const { return passivity_.min_passivity_margin(); }
  const Feedback& feedback() const { return fb_; }

 private:
  HapticDevice& device_;
  double dt_;
  TeleopMapping<double> mapping_;
  SmithPredictor<double> smith_;
  DampingInjection<double> injection_;
  PassivityObserver<double> passivity_;
  Feedback fb_;
  MasterTelemetry tel_;
  DeviceSample sample_;
  V2 F_star_ = V2::Zero();
  double fade_step_;  // gain change per tick, dt / fade_s
  double gain_ = 1;
  bool lost_ = false;
};

}  // namespace imavm::sim
