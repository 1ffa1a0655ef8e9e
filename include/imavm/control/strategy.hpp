#pragma once
/// @file strategy.hpp
/// A controller as the robots run it: the paper's pipeline (Fig. 3) with its blocks chosen, plus
/// the named stages inserted into it.
///
/// The paper's pipeline, top to bottom, as the controllers run it:
///   leader:   scan -> virtual linking (14) -> anisotropic field (13), (15)
///             -> Omega (23), stagnation (24)-(25), conflict (26)-(30), D_lock (31), trigger (32)
///             -> free-flux escape heading (33)-(36) -> chirality (19) -> modulation (20)-(22)
///             -> arbitration (38)-(39) -> haptics (40)-(44); sigma (48)-(50) from the same scan
///   follower: slot (16) -> feedforward (17) -> compliant pull (51)-(52) -> modulation (53)
///             -> ANFTSMC (54)-(59)
///   master:   mapping (7)-(8), (11) -> Smith predictor (45) -> damping injection (46)-(47)
///
/// A Stage is one addition to that pipeline, with its own header, parameters and tests; the table
/// kStages names each, where it sits and what it does (docs/stages.md: what each buys, measured by
/// leaving it out). A StrategySpec is a base (the paper's blocks: Shaping, HapticCue, escape,
/// compliant gain) and a StageSet. The registered bases (strategy_registry.hpp) are `paper` (the
/// method as printed, no stage), `imavm` (every stage) and the baselines; a controller is named
/// `BASE`, `BASE-STAGE` (a stage left out) or `BASE+STAGE` (one added), e.g. `imavm-slew_limit`
/// or `paper+safety_filter`, on the command line, in a scenario's `controller:` and in a
/// campaign's `--controllers`. The controllers branch on the blocks and the stages, never on a name.

#include <cstdint>
#include <cstring>

#include "imavm/common.hpp"

namespace imavm {

/// How a robot's nominal velocity is shaped from its command before any safety filter.
enum class Shaping : int {
  chiral_modulation,     ///< Eqs. (19)-(22): the asymmetric vortex modulation, chirality from intent.
  symmetric_modulation,  ///< Eq. (22) with a symmetric M and a fixed tangent side.
  repulsion,             ///< Eq. (15) added to the command: v = v_cmd + k_apf F_env.
  none,                  ///< The command unchanged.
  velocity_obstacles,    ///< ORCA (velocity_obstacles.hpp): the command within every obstacle's half-plane.
};

/// What the operator feels.
enum class HapticCue : int {
  avoid_and_guide,  ///< Eqs. (41)-(44): log-scaled avoidance, plus escape guidance in ESCAPE.
  raw_force,        ///< The field's force F_env of Eq. (15), saturated.
};

/// The additions to the paper's pipeline. Each is on or off as a whole; none is gated again by a
/// parameter.
enum class Stage : int {
  safety_filter,         ///< Leader, followers: the CBF safety filter on the final velocity.
  team_filter,           ///< Every robot: every teammate's returns dropped, robot barriers in the filter.
  unseen_space,          ///< Leader, followers: what the sensors have not seen recently counts as occupied.
  moving_obstacles,      ///< Leader, followers: tracked obstacles' closing speeds in the filter, passers-by
                         ///< out of the deadlock indices.
  pocket_closing,        ///< Perception: pockets narrower than the formation closed like Eq. (14) gaps.
  progress,              ///< Leader: the net-progress index in D_lock, gated by the open way ahead.
  boundary_follow,       ///< Leader: after the escape's retreat, follow the boundary until the way is clear.
  early_intent,          ///< Leader, followers: a lean given before an obstacle is in range picks its side.
  leader_side,           ///< Followers: the leader's chirality k_chi instead of their own.
  trail,                 ///< Followers (small formations): slots laid along the leader's trail.
  trail_sight,           ///< Followers (large formations): a hidden slot is reached along the trail.
  obstacle_memory,       ///< Followers: the trail's sight tests remember what a teammate hides.
  give_way,              ///< Followers on the trail: move on ahead of a leader backing towards them.
  directional_gain,      ///< Followers: Eq. (51)'s compliance spares corrections away from the obstacle
                         ///< and the braking of a follower ahead of its slot.
  slew_limit,            ///< Followers: the reference changes by at most formation.accel_max per second.
  bounded_integral,      ///< Torque loops: each component of the integral of Eq. (56) within +-integral_max.
  force_lead,            ///< Master: the received force led along the slave's output filter, instead of
                         ///< the internal model of Eq. (45).
  passivity_layer,       ///< Master: the passivity layer (damping.passivity_control: the energy tank).
  force_scaled_damping,  ///< Master: the delay term of Eq. (47) in proportion to the force.
  count_                 ///< Not a stage: their number.
};

/// A stage's name (as controllers spell it), where it sits and what it does.
struct StageInfo {
  Stage stage;
  const char* name;
  const char* where;  ///< leader, followers, perception, master, every robot.
  const char* summary;
};

inline constexpr StageInfo kStages[] = {
    {Stage::safety_filter, "safety_filter", "leader, followers",
     "CBF-QP filter of the final velocity over the LiDAR points (safety_filter.hpp): the robots' "
     "footprint kept d_safe clear"},
    {Stage::team_filter, "team_filter", "every robot",
     "every teammate's returns dropped from the scans, the robots kept apart by the filter's robot "
     "barriers (team_filter.hpp)"},
    {Stage::unseen_space, "unseen_space", "leader, followers",
     "with blind sectors (scan_merge.hpp), what was seen is remembered as the robot moves and what was "
     "not seen within visibility.memory counts as occupied within visibility.horizon: points for the "
     "safety filter, a bound on the escape's free space (visibility_memory.hpp)"},
    {Stage::moving_obstacles, "moving_obstacles", "leader, followers",
     "the returns' clusters tracked scan to scan (obstacle_tracker.hpp); a moving one's closing speed "
     "enters the safety filter's barrier (safety_filter.hpp, moving CBF) and its beams leave the "
     "leader's entrapment index and open-way test, so a passer-by is neither met nor taken for a trap"},
    {Stage::pocket_closing, "pocket_closing", "perception",
     "pockets with a mouth narrower than linking.pocket_width closed like Eq. (14) gaps "
     "(pocket_closing.hpp)"},
    {Stage::progress, "progress", "leader",
     "the net-progress index joins D_lock of Eq. (31), unless the way ahead is open (progress.hpp)"},
    {Stage::boundary_follow, "boundary_follow", "leader",
     "after the retreat of Eqs. (33)-(36), the escape follows the boundary until the operator's way "
     "is clear (boundary_follow.hpp)"},
    {Stage::early_intent, "early_intent", "leader, followers",
     "a lean given before the obstacle is in range (within modulation.intent_memory) picks the side "
     "Eq. (19) takes when it comes into range (early_intent.hpp)"},
    {Stage::leader_side, "leader_side", "followers",
     "the followers turn to the side the leader took (its k_chi) instead of their own Eq. (19) "
     "(leader_side.hpp)"},
    {Stage::trail, "trail", "followers",
     "formations of at most formation.trail_max_followers hold slots along the leader's trail, in "
     "single file through passages narrower than sigma_min allows (leader_trail.hpp)"},
    {Stage::trail_sight, "trail_sight", "followers",
     "larger formations keep Eq. (16)'s slots; a follower whose slot is out of sight steers for the "
     "last point of the leader's trail in sight (trail_sight.hpp)"},
    {Stage::obstacle_memory, "obstacle_memory", "followers",
     "the trail's sight tests also see what a teammate hid from the scan (obstacle_memory.hpp)"},
    {Stage::give_way, "give_way", "followers",
     "a follower on the trail in the way of the leader's nominal motion moves on ahead of it "
     "(give_way.hpp)"},
    {Stage::directional_gain, "directional_gain", "followers",
     "Eq. (51)'s compliance relaxes only the pull into the obstacle: a correction away from it, and "
     "the braking of a follower ahead of its slot, keep k_p (directional_gain.hpp)"},
    {Stage::slew_limit, "slew_limit", "followers",
     "the follower's reference changes by at most formation.accel_max per second (slew_limit.hpp)"},
    {Stage::bounded_integral, "bounded_integral", "torque loops",
     "each component of the ANFTSMC's integral of Eq. (56) is held within anftsmc.integral_max "
     "(conditional integration), so a robot held back does not pay back its lag (bounded_integral.hpp)"},
    {Stage::force_lead, "force_lead", "master",
     "the received force led along the slave's output filter by the sample's age (force_lead.hpp); "
     "the internal model of Eq. (45) is off"},
    {Stage::passivity_layer, "passivity_layer", "master",
     "the passivity layer of damping.passivity_control (the energy tank) keeps the port passive "
     "(energy_tank.hpp)"},
    {Stage::force_scaled_damping, "force_scaled_damping", "master",
     "the delay term of Eq. (47) grows with the rendered force, b_base (1 + gamma T_RTT min(1, |F*| / "
     "damping.force_scale)), so free motion is not braked more the longer the round trip "
     "(force_scaled_damping.hpp)"},
};
static_assert(sizeof(kStages) / sizeof(kStages[0]) == std::size_t(Stage::count_), "one entry per stage");

/// A set of stages.
class StageSet {
 public:
  constexpr StageSet() = default;
  /// Every stage.
  static constexpr StageSet all() { return StageSet((1u << unsigned(Stage::count_)) - 1u); }
  constexpr bool has(Stage s) const { return (bits_ >> unsigned(s)) & 1u; }
  constexpr StageSet with(Stage s) const { return StageSet(bits_ | (1u << unsigned(s))); }
  constexpr StageSet without(Stage s) const { return StageSet(bits_ & ~(1u << unsigned(s))); }
  constexpr bool operator==(const StageSet& o) const { return bits_ == o.bits_; }
  constexpr bool operator!=(const StageSet& o) const { return bits_ != o.bits_; }
  constexpr std::uint32_t bits() const { return bits_; }

 private:
  explicit constexpr StageSet(std::uint32_t b) : bits_(b) {}
  std::uint32_t bits_ = 0;
};

/// The stage called `name` (as kStages spells it), or Stage::count_.
inline Stage find_stage(const char* name) {
  for (const StageInfo& s : kStages)
    if (std::strcmp(name, s.name) == 0) return s.stage;
  return Stage::count_;
}

inline const char* stage_name(Stage s) { return kStages[std::size_t(s)].name; }

struct StrategySpec {
  /// As scenarios, --controller and the campaign spell it: the base's name, then each stage left
  /// out of the base as `-stage` and each one added as `+stage`, in kStages order.
  char name[384];
  const char* summary;  ///< The base's one line for --help and the docs, with its source.
  Shaping shaping;      ///< Leader and followers.
  HapticCue haptics;    ///< The leader's feedback to the master.
  bool escape;          ///< Deadlock detection (23)-(32), escape (33)-(36), arbitration (37)-(40).
  bool compliant_gain;  ///< Followers relax the formation pull near obstacles (Eq. (51)).
  StageSet stages;      ///< The additions in the pipeline.

  bool has(Stage s) const { return stages.has(s); }
  bool operator==(const StrategySpec& o) const { return std::strcmp(name, o.name) == 0; }
  bool operator!=(const StrategySpec& o) const { return !(*this == o); }
};

/// APF velocity: v = v_cmd + k_apf F_env (no modulation), saturated at max_speed.
template <typename S>
Vec2<S> apf_velocity(const Vec2<S>& v_cmd_W, const Vec2<S>& F_env_W, S k_apf, S max_speed) {
  return saturate_norm(Vec2<S>(v_cmd_W + k_apf * F_env_W), max_speed);
}

}  // namespace imavm
