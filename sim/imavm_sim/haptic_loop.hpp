#pragma once
/// @file haptic_loop.hpp
/// The bilateral loop of Fig. 1 reduced to what the haptic channel sees, for the haptic benchmark
/// (imavm_bench_haptic) and the passivity tests: a hand model holds the master device; the same
/// MasterStation as imavm_sim and imavm_master (Smith predictor (45), damping injection (46)-(47)
/// and the selected passivity layer) turns its displacement into a rate command (8); a Channel per
/// direction (12) carries it to a kinematic slave at the control rate, whose environment returns a
/// force saturated at F_max (44) over the backward channel. It runs the library's one tick loop
/// (run_teleop, imavm/teleop/loop.hpp): the channels are the transport, the slave and its
/// measurements are a station.
///
/// Environments: virtual walls (stiff, soft) and a spring, functions of the slave's position, and
/// force streams recorded from the simulator's scenarios, replayed as they were (exogenous).
///
/// Measures, per run:
///  - passivity: the smallest energy the hand has put into the device, min_t int f_h . xdot dt
///    (Theorem 1: passive iff >= -V(0) = 0, the device starting at rest);
///  - transparency: RMS and peak of |f_m - F_env(t)|, the force on the hand against the force the
///    environment exerts at the same instant (delay-free);
///  - drift: largest |x_s(t) - x_s*(t - T_f)|, the slave against the slave a loss-free channel of
///    constant delay T_f would have produced from the same master commands;
///  - oscillation: RMS of the device velocity above 2 Hz (second-order Butterworth high-pass);
///  - the fraction of haptic ticks in which the passivity layer changed what (46)-(47) render.

#include <cstdint>
#include <string>
#include <vector>

#include "imavm/haptics/damping_injection.hpp"
#include "imavm/haptics/force_lead.hpp"
#include "imavm/haptics/smith_predictor.hpp"
#include "imavm/teleop/channel.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/sim_params.hpp"

namespace imavm::sim {

/// A recorded force stream: samples of the slave's feedback force, as the slave computed it.
struct ForceStream {
  std::string name;
  double dt = 1e-3;          ///< sample period [s]
  std::vector<V2> F;         ///< F_final of Eq. (44), leader body frame [N]
  std::vector<V2> f_h;       ///< the operator force of the recorded run [N]
  std::vector<V2> F_recv;    ///< what the master received [N]
  std::vector<V2> F_target;  ///< Eq. (43)'s input at the slave (“The master leads the received force”) [N]
  std::vector<V2> F_target_recv;  ///< Eq. (43)'s input the master received with F_recv [N]
  std::vector<double> since;      ///< time since the master's feedback arrived [s]
  std::vector<double> rtt;
  std::vector<Mode> mode;
  /// The stream's force at time t (held between samples, the last sample after the end).
  V2 at(double t) const;
  /// Eq. (43)'s input at time t, held the same way.
  V2 target_at(double t) const;
};

/// Records the master's view of a run of `scenario` (a path to a YAML file) for up to `seconds`.
/// `overrides`: scenario keys as imavm_sim --set takes them (e.g. "channel.backward_delay=0.2").
ForceStream record_stream(const std::string& scenario, double seconds,
                          const std::vector<std::string>& overrides = {});

/// RMS distance to the slave's present force (ForceStream::F) over a stream [N]: of the received
/// force, of Eq. (45)'s F* with the paper's gains (K_h, k_guide, no lead) and of F* through `lead`
/// and `smith` (as MasterStation chains them), each replayed with the stream's own f_h, F_recv,
/// target, RTT and arrival times.
struct SmithReplay {
  double recv = 0, paper = 0, predictor = 0;
};
SmithReplay replay_smith(const ForceStream& stream, const ForceLeadParams<double>& lead,
                         const SmithPredictorParams<double>& smith);

struct HapticEnvironment {
  enum class Kind { wall, spring, stream };
  std::string name;
  Kind kind = Kind::wall;
  double stiffness = 400;               ///< [N/m] (wall: along x beyond wall_x; spring: towards the origin)
  double wall_x = 0.1;                  ///< [m]
  const ForceStream* stream = nullptr;  ///< Kind::stream
  /// The environment force at time t on a slave at x_s [N], before saturation.
  V2 force(double t, const V2& x_s) const;
  /// Eq. (43)'s input the slave sends with the force (“The master leads the received force”): the stream's;
  /// NaN for a wall or a spring, which have no output filter.
  V2 target(double t) const;
};

/// The operator's hand: a spring-damper pulling the handle to a target, f_h = K (x_target - x) -
/// B xdot. The target is the displacement at which the hand's intended force holds the handle at
/// rest: a push forward and back with a slow side sway (a moving hand), or a constant forward push
/// (a holding hand, as the simulator's scripted operator holds the handle).
struct HandModel {
  std::string name;
  double stiffness = 150;  ///< [N/m]
  double damping = 1.0;    ///< [N s/m]
  bool holding = false;    ///< true: a constant forward push instead of the push-and-pull
  double push = 1.0;       ///< the holding hand's intended force [N]
  V2 target(double t) const;
};

/// A passivity layer under test: the damping injection's parameters and the Smith predictor's
/// (model gains K = 0: F* = the received force).
struct HapticLayer {
  std::string name;
  DampingInjectionParams<double> damping;
  ForceLeadParams<double> lead;
  SmithPredictorParams<double> smith;
};

struct HapticRunSpec {
  HapticEnvironment env;
  HandModel hand;
  HapticLayer layer;
  double rtt = 0.2;        ///< nominal round trip 2 T_0 [s]
  double variation = 0.0;  ///< amplitude of the delay variation, as a fraction of T_0
  double jitter = 0.0;     ///< [s]
  double loss = 0.0;       ///< per sample, each direction
  std::uint64_t seed = 1;
  /// The real device against the model the master uses (sp.master): B_m and M_m of the simulated
  /// device are these multiples of the model's.
  double device_damping_scale = 1.0;
  double device_mass_scale = 1.0;
  double duration = 20.0;       ///< [s]
  double haptic_rate = 1000.0;  ///< [Hz]
  double control_rate = 20.0;   ///< the slave's rate [Hz]
};

struct HapticRunResult {
  double min_energy_j = 0;      ///< min_t int f_h . xdot dt [J]
  double rms_error_n = 0;       ///< transparency [N]
  double peak_error_n = 0;      ///< [N]
  double max_drift_m = 0;       ///< [m]
  double oscillation_mps = 0;   ///< RMS device velocity above 2 Hz [m/s]
  double changed_fraction = 0;  ///< ticks in which the passivity layer changed the rendering
  double rms_env_force_n = 0;   ///< RMS |F_env|, the scale the errors compare with [N]
  double hand_energy_j = 0;     ///< int f_h . xdot dt at the end [J]
  bool passive(double tol = 1e-9) const { return min_energy_j >= -tol; }
};

/// One run. `sp`: the parameters of the master chain (SimParams defaults unless overridden); the
/// layer's damping and predictor parameters replace sp.damping and sp.smith.
HapticRunResult run_haptic(const HapticRunSpec& spec, const SimParams& sp = SimParams{});

}  // namespace imavm::sim
