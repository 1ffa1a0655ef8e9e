#pragma once
/// @file shared_control_params.hpp
/// The parameter blocks every robot of the formation runs with the same values, defined once: the
/// strategy, the anisotropic field (13), (15), virtual linking (14), the modulation (20)-(30), the
/// formation geometry (48)-(50), the safety filter, the control period, the APF gain and the scan
/// capacities. LeaderParams and FollowerParams extend it with what is each one's own (the leader's
/// deadlock, escape, arbitration and haptics; a follower's offset, tracker and chassis), so one
/// assignment hands a follower the leader's blocks and no field is listed twice.

#include <cstddef>

#include "imavm/control/strategies/imavm.hpp"
#include "imavm/control/strategy.hpp"
#include "imavm/formation/formation.hpp"
#include "imavm/perception/obstacle_tracker.hpp"
#include "imavm/perception/perception.hpp"
#include "imavm/perception/visibility_memory.hpp"
#include "imavm/safety/safety_filter.hpp"
#include "imavm/shaping/modulation.hpp"
#include "imavm/shaping/velocity_obstacles.hpp"
#include "imavm/tracking/velocity_tracker.hpp"

namespace imavm {

template <typename S = double>
struct SharedControlParams {
  StrategySpec strategy = strategies::imavm;  ///< Which blocks and stages run (strategy.hpp).
  AnisotropicFieldParams<S> field{};
  VirtualLinkingParams<S> linking = formation_linking<S>();  ///< See formation_linking().
  ModulationParams<S> modulation{};
  FormationParams<S> formation{};
  SafetyFilterParams<S> safety{};     ///< The safety_filter stage's.
  VisibilityParams<S> visibility{};   ///< The unseen_space stage's.
  ObstacleTrackerParams<S> movers{};  ///< The moving_obstacles stage's tracker.
  VelocityObstacleParams<S> orca{};   ///< The orca baseline's (Shaping::velocity_obstacles).
  S dt = S(0.05);                     ///< Control period [s] (20 Hz), > 0.
  S k_apf = S(0.05);                  ///< APF baseline: velocity per unit repulsion [m/s], >= 0.
  std::size_t max_beams = 4096;       ///< Largest scan accepted.
  std::size_t max_points = 16384;     ///< Capacity of the augmented point set.

  /// The linking the perception runs: `linking`, its pocket closing only with the pocket_closing
  /// stage.
  VirtualLinkingParams<S> linking_in_use() const {
    VirtualLinkingParams<S> l = linking;
    if (!strategy.has(Stage::pocket_closing)) l.pocket_width = S(0);
    return l;
  }

  /// Whether the robots track obstacle motion: the moving_obstacles stage, or ORCA (which needs the
  /// moving tracks).
  bool tracks_obstacles() const {
    return strategy.has(Stage::moving_obstacles) || strategy.shaping == Shaping::velocity_obstacles;
  }

  /// The safety filter's parameters as the robots run them: the speed disc bounded by
  /// formation.max_speed.
  SafetyFilterParams<S> safety_in_use() const {
    SafetyFilterParams<S> f = safety;
    f.max_speed = formation.max_speed;
    return f;
  }

  /// A torque loop's parameters as this strategy runs them: without the bounded_integral stage
  /// the integral of Eq. (56) is unbounded, as printed.
  VelocityTrackerParams<S> tracker_in_use(VelocityTrackerParams<S> t) const {
    if (!strategy.has(Stage::bounded_integral)) t.anftsmc.integral_max = std::numeric_limits<S>::max();
    return t;
  }

  /// The leaves of this block (the sub-blocks declare their own).
  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("k_apf", s.k_apf, "m/s", at_least(0), "the apf baseline's velocity per unit repulsion");
    v.internal("dt", s.dt, "s", above(0), "control period, from rates.control");
    v.internal("max_beams", s.max_beams, "", above(0), "largest scan accepted");
    v.internal("max_points", s.max_points, "", above(0), "capacity of the augmented point set");
  }

  /// The shared blocks as a part of `owner`'s Params (named in the errors).
  void validate_shared(const char* owner) const {
    validate_fields(static_cast<const SharedControlParams&>(*this), owner);
    field.validate();
    linking.validate();
    modulation.validate();
    check_one_rho_0(owner, field, modulation);
    formation.validate();
    safety.validate(dt);
    visibility.validate();
    movers.validate();
    orca.validate();
    // an unseen cell beyond the horizon is left out of the filter: it must be one that cannot bind
    // (visibility_memory.hpp), n.v <= max_speed < gamma (horizon - d_safe)
    if (strategy.has(Stage::unseen_space) && strategy.has(Stage::safety_filter) &&
        !(visibility.horizon >= safety.d_safe + formation.max_speed / safety.gamma))
      throw Error(std::string(owner) + ": visibility.horizon = " + std::to_string(visibility.horizon) +
                  " is out of range: allowed [safety.d_safe + formation.max_speed / safety.gamma, 10] = [" +
                  std::to_string(safety.d_safe + formation.max_speed / safety.gamma) + ", 10] m");
    check_capacity(owner, max_beams, max_points);
  }
};

}  // namespace imavm
