#pragma once
/// @file sim_params.hpp
/// Every tunable parameter of a simulated run, in the groups of config/params/default.yaml (e.g.
/// "field.eta", "anftsmc.c1"), so that a scenario's `params:` and `--set params.KEY=VALUE` can
/// override them. The groups are the core's Params structs; each declares its fields once
/// (param_schema.hpp), and the loader, the printers and the docs page come from that declaration.

#include <string>
#include <type_traits>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "imavm/control/follower_controller.hpp"
#include "imavm/control/leader_controller.hpp"
#include "imavm/haptics/damping_injection.hpp"
#include "imavm/haptics/force_lead.hpp"
#include "imavm/haptics/smith_predictor.hpp"
#include "imavm/haptics/teleop_mapping.hpp"
#include "imavm_sim/yaml_reader.hpp"

namespace imavm::sim {

/// The simulated operator's hand holding the stylus (master_station.hpp).
struct OperatorHandParams {
  double stiffness = 150.0;  ///< [N/m]
  double damping = 2.0;      ///< [N s/m]

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("stiffness", s.stiffness, "N/m", above(0),
             "the simulated hand's grip: force per metre between its target and the stylus");
    v.number("damping", s.damping, "N s/m", at_least(0), "the simulated hand's damping");
  }
  void validate() const { validate_fields(*this, "OperatorHandParams"); }
};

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
  OperatorHandParams hand{};

  /// The parameter groups in the order of config/params/default.yaml: v.group(name, block, doc)
  /// for each, `block` being a Params struct with a fields() declaration.
  template <class Self, class V>
  static void groups(Self& s, V& v) {
    using Shared = std::conditional_t<std::is_const_v<Self>, const SharedControlParams<double>,
                                      SharedControlParams<double>>;
    v.group("field", s.leader.field, "the anisotropic distance field, Eqs. (13) and (15)");
    v.group("linking", s.leader.linking, "virtual linking, Eq. (14), and pocket closing");
    v.group("modulation", s.leader.modulation, "the modulation, Eqs. (19)-(22)");
    v.group("deadlock", s.leader.deadlock, "the deadlock indices and trigger, Eqs. (23)-(32)");
    v.group("escape", s.leader.escape, "the free-flux escape, Eqs. (33)-(36), and boundary following");
    v.group("arbitration", s.leader.arbitration, "the authority blend, Eqs. (37)-(39)");
    v.group("haptic", s.leader.haptic, "the haptic cues, Eqs. (40)-(44)");
    v.group("formation", s.leader.formation,
            "the formation, Eqs. (16)-(18) and (48)-(53), and the followers' stages");
    v.group("memory", s.follower.memory, "the followers' obstacle memory");
    v.group("safety", s.leader.safety, "the CBF safety filter");
    v.group("visibility", s.leader.visibility, "the unseen_space stage's memory of what the sensors saw");
    v.group("movers", s.leader.movers, "the moving_obstacles stage's tracker of the scans' clusters");
    v.group("orca", s.leader.orca, "the orca baseline's velocity obstacles");
    v.group("leader", static_cast<Shared&>(s.leader), "every robot's shared block");
    v.group("anftsmc", s.tracker.anftsmc, "the ANFTSMC torque law, Eqs. (54)-(59)");
    v.group("td", s.tracker.td, "the tracking differentiator ahead of the ANFTSMC");
    v.group("tracker", s.tracker, "the velocity tracker");
    v.group("teleop", s.teleop, "the master's mapping, Eqs. (7), (8) and (11)");
    v.group("master", s.master, "the master device, Eq. (10)");
    v.group("lead", s.lead, "the force_lead stage");
    v.group("smith", s.smith, "the Smith predictor, Eq. (45)");
    v.group("damping", s.damping, "the damping injection, Eqs. (46)-(47), and the passivity layer");
    v.group("operator_hand", s.hand, "the simulated operator's hand");
  }

  /// Sets the values one key gives several blocks (modulation.rho_0 = field.rho_0).
  void link();

  /// link(), then copies the shared sub-structs into the follower/tracker structs, applies the master's
  /// stages of leader.strategy (force_lead, passivity_layer) and validates all.
  void finalize();

  /// A master parameter that the controller's stages set: where `applies` (the stage there, or
  /// absent), finalize() sets it with `set`; `holds` says whether it has that value already. The
  /// scenario loader reports a scenario that gives it another value.
  struct StageSetting {
    const char *group, *key;
    bool (*applies)(const SimParams&);
    bool (*holds)(const SimParams&);
    void (*set)(SimParams&);
    const char* why;  ///< what the stage does to it, for the loader's message
  };
  /// Every StageSetting, declared once for finalize() and the loader's check.
  static const std::vector<StageSetting>& stage_settings();

  /// The built-in defaults, finalized (the default controller's master stages applied).
  static SimParams finalized_defaults() {
    SimParams s;
    s.finalize();
    return s;
  }
};

/// Reads a mapping of parameter groups (a parameter file's top level, a scenario's `params:`)
/// into s: each key is checked against its declared bounds at its own file:line:column, and an
/// unknown group or key is an error listing the allowed ones. `path` prefixes the keys in errors.
void read_params(const Reader& r, const YAML::Node& n, const std::string& path, SimParams& s);

/// One mapping read by read_params().
struct ParamSource {
  const Reader* reader;
  YAML::Node node;
  std::string path;
};

/// After every source is read: link()s s and checks the relations between fields (the fields'
/// require()), each reported at the key in the last source that sets it.
void check_params(const std::vector<ParamSource>& sources, SimParams& s);

/// The built-in defaults as the YAML of config/params/default.yaml: each group, then each key
/// with its value and a comment giving its unit, its allowed values, its stage and its meaning.
std::string default_params_yaml();

/// docs/parameters.md: a table per group (key, default, unit, allowed, stage, meaning).
std::string params_markdown();

/// Every parameter of `s` as a YAML mapping of groups (the `params:` of a resolved scenario).
YAML::Node params_node(const SimParams& s);

}  // namespace imavm::sim
