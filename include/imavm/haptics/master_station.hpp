#pragma once
/// @file master_station.hpp
/// The operator side of Fig. 1 at the haptic rate, over any HapticDevice: the received force led
/// along the slave's output filter (force_lead.hpp, “The master leads the received force”), the Smith
/// predictor (45)-(46), the damping injection (47) with the passivity layer the benchmark picked
/// (docs/equations.md, “The passivity layer is chosen by measurement”), the passivity observer (62)-(68) and
/// the mapping (8) that turns the device's displacement into the task-space command v_s. imavm_sim and
/// imavm_master run this same station; a user's master (a vendor device, a gamepad) links imavm::core alone.
///
/// step() neither allocates nor throws.

#include <algorithm>
#include <limits>

#include "imavm/deadlock/deadlock.hpp"
#include "imavm/haptics/damping_injection.hpp"
#include "imavm/haptics/force_lead.hpp"
#include "imavm/haptics/haptic_device.hpp"
#include "imavm/haptics/master_device.hpp"
#include "imavm/haptics/passivity_observer.hpp"
#include "imavm/haptics/smith_predictor.hpp"
#include "imavm/haptics/teleop_mapping.hpp"
#include "imavm/param_schema.hpp"
#include "imavm/teleop/link.hpp"

namespace imavm {

template <typename S = double>
struct MasterStationParams {
  TeleopMappingParams<S> teleop{};  ///< Eq. (8).
  MasterDeviceParams<S> device{};   ///< The device model of Eq. (10) the predictor and the layer use.
  ForceLeadParams<S>
      lead{};  ///< The received force led along Eq. (43) (“The master leads the received force”).
  SmithPredictorParams<S> smith{};      ///< Eqs. (45)-(46).
  DampingInjectionParams<S> damping{};  ///< Eq. (47) and the passivity layer.
  S fade_s = S(0.1);  ///< How long the environment force takes to fade out (and back in) when the
                      ///< feedback link is declared lost (and found) [s], > 0.

  /// The leaves of this block (the sub-blocks declare their own).
  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.internal("fade_s", s.fade_s, "s", above(0),
               "how long the environment force fades out (and in) when the link is lost (found)");
  }
  void validate() const {
    teleop.validate();
    device.validate();
    lead.validate();
    smith.validate();
    damping.validate();
    validate_fields(*this, "MasterStationParams");
  }
};

template <typename S = double>
class MasterStation {
 public:
  /// `dt`: haptic period [s], > 0; `rtt0`: round-trip delay assumed until the first echo [s].
  MasterStation(const MasterStationParams<S>& p, HapticDevice<S>& device, S dt, S rtt0)
      : device_(device),
        dt_(dt),
        mapping_((p.validate(), check_positive("MasterStation", "dt", dt, "s"), p.teleop)),
        lead_(p.lead),
        smith_(p.smith, p.device, dt),
        injection_(p.damping, p.device),
        passivity_(p.device),
        fade_step_(dt / p.fade_s) {
    passivity_.reset();
    tel_.rtt = rtt0;
  }

  /// One haptic tick at time t [s] (the master's clock). `fb`: the feedback that arrived since
  /// the last tick, or nullptr; the device observe()s it before it is read. Returns the command
  /// v_s of Eq. (8) to send.
  Vec2<S> step(S t, const MasterFeedback<S>* fb) {
    if (fb) device_.observe(*fb);
    sample_ = device_.read(t);
    const DeviceSample<S>& s = sample_;
    if (fb) {
      fb_ = *fb;
      since_ = S(0);
      lead_.arrive(fb_.F_target);
      if (fb_.echo_stamp >= S(0) && t >= fb_.echo_stamp) tel_.rtt = t - fb_.echo_stamp;
    } else {
      since_ += dt_;
    }
    gain_ = lost_ ? std::max(S(0), gain_ - fade_step_) : std::min(S(1), gain_ + fade_step_);
    F_star_ = gain_ * smith_.step(s.f_h, lead_.step(fb_.F, tel_.rtt, since_), fb_.mode, tel_.rtt);
    const auto& cmd = injection_.step(F_star_, s.xdot, s.f_h, tel_.rtt, dt_);
    device_.command(cmd.F, cmd.b, dt_);
    passivity_.update(device_.velocity(), s.f_h, cmd.F, cmd.b, dt_);
    tel_.intent = s.intent;
    tel_.f_m = device_.force();
    tel_.passivity_margin = passivity_.passivity_margin();
    return mapping_.map_task(device_.position());
  }

  /// The feedback link as the caller's watchdog sees it (imavm_master: no feedback datagram for
  /// --watchdog s). While it is lost the environment force F*_env of Eq. (45) fades linearly to zero
  /// over fade_s, so the operator no longer feels a force held from a slave that may be gone, only
  /// the injected damping of Eq. (47); when it returns, the force fades back in over the same time.
  /// The damping injection renders g F*_env with g in [0, 1]: a smaller force into the same energy
  /// tanks, so its passivity argument is unchanged.
  void set_feedback_lost(bool lost) { lost_ = lost; }
  bool feedback_lost() const { return lost_; }
  /// The gain g on F*_env after the last step: 1 with a live link, 0 once faded out.
  S feedback_gain() const { return gain_; }
  /// F*_env of Eq. (45) in the last step, times the feedback gain: what the damping injection was
  /// given, before the passivity layer [N].
  const Vec2<S>& predicted_force() const { return F_star_; }
  /// The force the damping injection rendered in the last step (g F*_env after the passivity
  /// controller), without the damping term [N].
  const Vec2<S>& rendered_force() const { return injection_.command().F; }
  /// The damping rendered in the last step, per axis (B_inj of Eq. (47), or more when the
  /// passivity controller raised it) [N s/m].
  const Vec2<S>& rendered_damping() const { return injection_.command().b; }
  /// The device reading of the last step (displacement, velocity, hand force, intent).
  const DeviceSample<S>& sample() const { return sample_; }
  const MasterTelemetry<S>& telemetry() const { return tel_; }
  S min_passivity_margin() const { return passivity_.min_passivity_margin(); }
  /// Time since the feedback in use arrived [s] (the lead's hold, “The master leads the received force”).
  S feedback_age() const { return since_; }
  /// The feedback in use (the last that arrived).
  const MasterFeedback<S>& feedback() const { return fb_; }

 private:
  HapticDevice<S>& device_;
  S dt_;
  TeleopMapping<S> mapping_;
  ForceLead<S> lead_;
  SmithPredictor<S> smith_;
  DampingInjection<S> injection_;
  PassivityObserver<S> passivity_;
  MasterFeedback<S> fb_;
  MasterTelemetry<S> tel_;
  DeviceSample<S> sample_;
  Vec2<S> F_star_ = Vec2<S>::Zero();
  S fade_step_;     // gain change per tick, dt / fade_s
  S since_ = S(0);  // time since the last feedback arrived [s]
  S gain_ = S(1);
  bool lost_ = false;
};

}  // namespace imavm
