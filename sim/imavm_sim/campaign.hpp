#pragma once
/// @file campaign.hpp
/// A campaign: families of seeded random worlds (clutter, walls across the path, U-traps, gaps,
/// corridors, start and goal drawn on a site map), each world a complete imavm_sim scenario. The YAML
/// contract is documented in docs/campaigns.md; the loader is as strict as the scenario loader
/// (file:line:column, key path, allowed range). World I is a function of the campaign file and (seed + I)
/// alone: the same index always gives the same scenario text, on every machine, whatever runs beside it.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace imavm::sim {

/// A closed interval to draw from uniformly; lo == hi is a fixed value.
struct Range {
  double lo = 0, hi = 0;
};

/// A site map a map_patch family draws its worlds on (loaded once, shared by the family's copies).
struct SiteMap;

/// One family of worlds: what is in them and how they are driven.
struct FamilySpec {
  enum class Kind { clutter, wall, u_trap, gap, corridor, map_patch };
  std::string name;
  Kind kind = Kind::clutter;
  long count = 0;

  // clutter (every kind may add some): boxes and cylinders in a band along the path
  Range obstacles{4, 12};         ///< number (rounded down)
  Range obstacle_size{0.3, 2.0};  ///< box side or cylinder diameter [m]
  double cylinder_fraction = 0.5;
  double band = 10.0;  ///< width of the band the clutter is placed in [m]
  // the feature across the path (wall, u_trap, gap, corridor), at a fraction of the goal distance
  Range feature_at{0.35, 0.6};
  Range wall_length{3.0, 10.0};  ///< wall and gap: total length [m]
  Range wall_angle{-0.5, 0.5};   ///< wall: yaw from perpendicular to the path [rad]
  Range wall_offset{-2.0, 2.0};  ///< wall: lateral offset of its centre from the path [m]
  Range mouth{2.4, 4.0};         ///< U-trap: opening [m]
  Range depth{1.5, 3.0};         ///< U-trap [m]
  double arch_fraction = 0.3;    ///< U-trap: share with an arched (semicircular) back
  Range gap{0.8, 1.6};           ///< gap: width as a multiple of W_safe (virtual_linking.w_safe)
  Range gap_offset{-1.0, 1.0};   ///< gap: lateral offset from the path [m]
  double behind_fraction = 0.5;  ///< gap: share with a box 1-2.5 m behind the gap
  Range corridor_width{1.2, 3.0};
  Range corridor_length{4.0, 10.0};
  // map_patch: the world is a site map; start and goal are drawn in its free space, goal_distance
  // apart in a straight line, with a way between them; clutter goes into free cells only
  std::string map;                      ///< map_server YAML, absolute (resolved against the campaign file)
  std::shared_ptr<const SiteMap> site;  ///< the map, read once by load_campaign
  double start_clearance = 0.5;         ///< free radius about each robot's start and the goal [m]
  /// the longest way to the goal drawn, as a multiple of the straight distance: a goal-seeking
  /// operator steers straight for the goal, so a goal behind a long detour measures the operator
  double max_detour = 1.5;
  // formation and goal
  Range followers{2, 2};                     ///< number of followers (rounded down), 0..16
  std::vector<std::string> shapes{"wedge"};  ///< wedge | column | line | grid, drawn uniformly
  Range spacing{0.9, 1.2};                   ///< formation spacing [m]
  Range goal_distance{15, 25};               ///< [m]
  Range goal_lateral{-2, 2};                 ///< [m]
  bool rotate = true;                        ///< turn the whole world by a random angle
  std::string sensors = "lidar360";          ///< every robot's sensors.layout (scenario.hpp)
  // operator
  double push_fraction = 0.0;  ///< share of operators that push straight ahead instead of steering
  Range speed{0.5, 0.5};
  Range reaction_time{0.2, 0.5};
  Range noise{0.01, 0.04};
  Range force_yield{0.2, 0.4};
  // channel and disturbances
  Range delay{0.02, 0.08};  ///< one-way delay, each direction [s]
  double high_delay_fraction = 0.25;
  Range high_delay{0.15, 0.3};  ///< one-way delay of the high-delay share [s]
  Range jitter{0.0, 0.02};
  Range loss{0.0, 0.05};
  Range disturbance_force{0.0, 1.0};
  Range disturbance_torque{0.0, 0.1};
  // walkers (moving obstacles: people of radius 0.25 m who do not avoid the robots), drawn last
  Range walkers{0, 0};           ///< number (rounded down), 0..30
  Range walker_speed{0.3, 1.0};  ///< [m/s]
  /// crossing: across the path to and fro, timed to meet the leader; head_on: along the path
  /// towards the start; overtaking: along the path towards the goal, ahead of the formation;
  /// crowd: random walks in the middle stretch of the path
  std::string walker_pattern = "crossing";
  // run length: duration = duration_factor * goal_distance / speed + duration_extra
  double duration_factor = 1.8, duration_extra = 15.0;
  // > 0: the run lasts until the formation has arrived too (Scenario::formation_tolerance) [m]
  double formation_tolerance = 0.0;
};

struct CampaignSpec {
  std::string file;  ///< path it was read from
  std::string text;  ///< the file's bytes (copied into the output, compared by merge)
  std::string name;
  std::uint64_t seed = 0;
  double w_safe = 0.8;  ///< W_safe of the default parameters, for the gap widths [m]
  std::vector<FamilySpec> families;
  long total() const;
  /// The family of world `index` (families take consecutive index ranges in file order).
  const FamilySpec& family_of(long index) const;
};

/// Loads and validates a campaign file. Throws InputError (file:line:column: key: what, allowed).
CampaignSpec load_campaign(const std::string& path, double w_safe);

/// One generated world: its scenario YAML and the parameters that describe it (results.csv).
struct World {
  long index = 0;
  std::string name;      ///< CAMPAIGN_IIIIII
  std::string scenario;  ///< imavm_sim scenario YAML text
  /// (column, value) in a fixed order, the same columns for every world.
  std::vector<std::pair<std::string, std::string>> columns;
};

/// World `index` of the campaign, drawn from (seed + index) alone.
World generate_world(const CampaignSpec& c, long index);

/// Names of World::columns, in order (for the header of results.csv).
std::vector<std::string> world_columns();

}  // namespace imavm::sim
