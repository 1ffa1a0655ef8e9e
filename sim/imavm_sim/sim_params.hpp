#pragma once
/// @file sim_params.hpp
/// Every tunable parameter of a simulated run, addressable by the keys of
/// config/params/default.yaml (e.g. "field.eta", "anftsmc.c1"), so that a scenario's `params:` and
/// `--set params.KEY=VALUE` can override them.

#include <functional>
#include <string>
#include <vector>

#include "imavm/damping_injection.hpp"
#include "imavm/follower_controller.hpp"
#include "imavm/force_lead.hpp"
#include "imavm/leader_controller.hpp"
#include "imavm/smith_predictor.hpp"
#include "imavm/teleop_mapping.hpp"

namespace imavm::sim {

struct SimParams {
  LeaderParams<double> leader{};
  FollowerParams<double> follower{};  ///< offset and robot are set per follower
  VelocityTrackerParams<double> tracker{};
  TeleopMappingParams<double> teleop{};
  MasterDeviceParams<double> master{};
  /// The received force led along Eq. (43) (“The master leads the received force”); its model of the slave's
  /// filter (lambda, period, F_max) is the leader's own, set by master_station_params.
  ForceLeadParams<double> lead{};
  /// Eq. (45) at the paper's gains (K_h, k_guide); K = 0 with the force_lead stage (finalize).
  SmithPredictorParams<double> smith = SmithPredictorParams<double>::paper();
  DampingInjectionParams<double> damping{};
  double hand_stiffness = 150.0;  ///< virtual operator's hand [N/m]
  double hand_damping = 2.0;      ///< [N s/m]
  /// The master's passivity layer (PassivityControl): 0 off, 1 energy tank, 2 TDPA.
  double passivity_control = 1.0;

  /// Copies the shared sub-structs into the follower/tracker structs, applies the master's stages
  /// of leader.strategy (force_lead, passivity_layer) and validates all.
  void finalize();

  /// The built-in defaults, finalized (the default controller's master stages applied).
  static SimParams finalized_defaults() {
    SimParams s;
    s.finalize();
    return s;
  }
};

/// One addressable parameter.
struct ParamBinding {
  std::string key;  ///< e.g. "field.eta"
  std::string unit;
  std::function<double&(SimParams&)> ref;
};

/// All keys, in the order of config/params/default.yaml.
const std::vector<ParamBinding>& param_bindings();

/// The built-in defaults as the YAML of config/params/default.yaml (groups, then keys, with units).
std::string default_params_yaml();

}  // namespace imavm::sim
