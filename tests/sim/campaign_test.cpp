// Campaigns: the world generator's guarantees over thousands of seeded worlds, the summary figures
// of the simulator (contacts by kind, formation split, stuck time) against independent geometry,
// and imavm_campaign as a user runs it (determinism across -j, sharding and merging, the GNU
// parallel script, failure rows for crashed and hung runs, bad input -> exit 2 and nothing written,
// the repro line of a world giving the same figures).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "imavm_sim/campaign.hpp"
#include "imavm_sim/clearance.hpp"
#include "imavm_sim/robot_model.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"
#include "imavm_sim/shortest_path.hpp"
#include "sim/sim_fixture.hpp"
#include "test_files.hpp"

namespace fs = std::filesystem;
using namespace imavm::sim;
using imavm::Mat2;
using imavm::rotation;
using imavm::Vec3;

namespace {

using imavm::test::kParams;
using imavm::test::kSource;
const std::string kCampaign = IMAVM_CAMPAIGN_EXE;

fs::path campaign_scratch(const std::string& name) {
  return imavm::test::scratch("imavm_campaign_test", name);
}
using imavm::test::slurp;

class ScratchCleanup : public ::testing::Environment {
 public:
  void TearDown() override { imavm::test::remove_scratch("imavm_campaign_test"); }
};
const auto* const kCleanup = ::testing::AddGlobalTestEnvironment(new ScratchCleanup);

using imavm::test::Proc;
using imavm::test::sh;

fs::path write(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
  return p;
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream in(s);
  for (std::string c; std::getline(in, c, sep);) out.push_back(c);
  return out;
}

/// Every family kind, small and short (for the generator sweep and the CLI tests).
const char* kAllKinds = R"(name: t
seed: 11
defaults: {goal_distance: [8, 12], obstacles: [2, 8], duration_factor: 1.2, duration_extra: 2,
           shapes: [wedge, column, line, grid], followers: [0, 5]}
families:
  - {name: c, kind: clutter, count: 3, obstacles: [10, 25], obstacle_size: [0.2, 0.8], band: 6}
  - {name: w, kind: wall, count: 3}
  - {name: u, kind: u_trap, count: 3, arch_fraction: 0.5}
  - {name: g, kind: gap, count: 3, behind_fraction: 0.5}
  - {name: r, kind: corridor, count: 3}
)";

// ------------------------------------------------------------------ exact 2D oracle

double cross(const V2& a, const V2& b) { return a.x() * b.y() - a.y() * b.x(); }
bool segments_cross(const V2& p, const V2& q, const V2& a, const V2& b) {
  const double d1 = cross(q - p, a - p), d2 = cross(q - p, b - p), d3 = cross(b - a, p - a),
               d4 = cross(b - a, q - a);
  return ((d1 > 0) != (d2 > 0)) && ((d3 > 0) != (d4 > 0));
}
bool inside_polygon(const V2& p, const std::array<V2, 4>& c) {  // convex, counter-clockwise
  for (int k = 0; k < 4; ++k)
    if (cross(c[(k + 1) % 4] - c[k], p - c[k]) < 0) return false;
  return true;
}
std::array<V2, 4> corners(const V2& ctr, const V2& size, double yaw) {
  const Mat2<double> R = rotation(yaw);
  const V2 h = 0.5 * size;
  return {ctr + R * V2(-h.x(), -h.y()), ctr + R * V2(h.x(), -h.y()), ctr + R * V2(h.x(), h.y()),
          ctr + R * V2(-h.x(), h.y())};
}
/// A segment meets a rectangle iff an end is inside or it crosses an edge (orientation tests).
bool segment_meets_rectangle(const V2& p, const V2& q, const std::array<V2, 4>& c) {
  if (inside_polygon(p, c) || inside_polygon(q, c)) return true;
  for (int k = 0; k < 4; ++k)
    if (segments_cross(p, q, c[k], c[(k + 1) % 4])) return true;
  return false;
}
double point_segment(const V2& p, const V2& a, const V2& b) {
  const V2 d = b - a;
  const double s = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (a + s * d - p).norm();
}

}  // namespace

// The generator's guarantees, over 2000 worlds of every kind: each world is a valid scenario (the
// strict loader accepts it), nothing overlaps a robot's start footprint or the goal, the gap of a
// gap world has the drawn width, the same index gives the same text, and the text read and written
// again is the same text.
TEST(CampaignWorlds, EveryWorldIsValidAndKeepsTheStartAndGoalFree) {
  const fs::path dir = campaign_scratch("worlds");
  const fs::path file = write(dir / "c.yaml", R"(name: sweep
seed: 5000
defaults: {followers: [0, 16], shapes: [wedge, column, line, grid], rotate: true}
families:
  - {name: c, kind: clutter, count: 400, obstacles: [0, 40], obstacle_size: [0.1, 3.0], band: 6}
  - {name: w, kind: wall, count: 400, obstacles: [0, 10]}
  - {name: u, kind: u_trap, count: 400, obstacles: [0, 10], arch_fraction: 0.5}
  - {name: g, kind: gap, count: 400, obstacles: [0, 10], behind_fraction: 0.5}
  - {name: r, kind: corridor, count: 400, obstacles: [0, 10]}
)");
  const CampaignSpec c = load_campaign(file.string(), 0.8);
  ASSERT_EQ(c.total(), 2000);
  const RobotModel robot = load_robot_model(kSource + "/urdf/mecanum.urdf");
  const std::size_t n_cols = world_columns().size();
  int gaps = 0;
  for (long i = 0; i < c.total(); ++i) {
    const World w = generate_world(c, i);
    ASSERT_EQ(w.scenario, generate_world(c, i).scenario);
    ASSERT_EQ(w.columns.size(), n_cols);
    const fs::path f = write(dir / "w.yaml", w.scenario);
    Scenario sc;
    ASSERT_NO_THROW(sc = load_scenario(f.string(), {}, kParams)) << "world " << i << ":\n" << w.scenario;
    ASSERT_TRUE(sc.has_goal);
    if (i % 10 == 0) {  // the generator's guarantee, on a sample of the worlds
      ShortestPathParams coarse;
      coarse.cell = 0.1;
      EXPECT_TRUE(shortest_path(sc.obstacles, sc.leader_pose.p_W, sc.goal, coarse).found) << "world " << i;
    }
    // the world file is the loader's own writer's text: read and written again, it is the same
    // text (no key lost, no value changed on the way)
    const std::string text = yaml_text(scenario_node(sc, ScenarioKeys::world));
    ASSERT_EQ(w.scenario.substr(w.scenario.find('\n') + 1), text) << "world " << i;
    const ClearanceMonitor mon(sc, robot);
    // the start footprints: the leader and every follower (offsets in the leader's frame)
    std::vector<Vec3<double>> starts{
        Vec3<double>(sc.leader_pose.p_W.x(), sc.leader_pose.p_W.y(), sc.leader_pose.theta)};
    for (const auto& o : sc.follower_offsets) {
      const V2 p = sc.leader_pose.p_W + rotation(sc.leader_pose.theta) * o;
      starts.emplace_back(p.x(), p.y(), sc.leader_pose.theta);
    }
    for (std::size_t k = 0; k < starts.size(); ++k) {
      EXPECT_GT(mon.obstacle_clearance(starts[k]), 0.3) << "world " << i << " robot " << k;
      for (std::size_t j = k + 1; j < starts.size(); ++j)
        EXPECT_GT(mon.separation(starts[k], starts[j]), 0.1) << "world " << i << " robots " << k << ", " << j;
    }
    EXPECT_GT(mon.obstacle_clearance(Vec3<double>(sc.goal.x(), sc.goal.y(), 0.0)), 0.3) << "world " << i;
    if (c.family_of(i).kind == FamilySpec::Kind::gap) {
      // the two wall pieces are collinear: their facing ends are the drawn width apart
      const auto &a = sc.obstacles[0].points, &b = sc.obstacles[1].points;
      const double clear = (b[0] - a[1]).norm() - sc.obstacles[0].thickness;
      const double drawn = std::stod(w.columns[9].second);
      EXPECT_NEAR(clear, drawn, 2e-3) << "world " << i;
      EXPECT_GE(drawn, 0.8 * 0.8 - 1e-3);
      EXPECT_LE(drawn, 1.6 * 0.8 + 1e-3);
      ++gaps;
    }
  }
  EXPECT_EQ(gaps, 400);
}

/// The distance from p to a box obstacle (0 inside).
double point_box(const V2& p, const Obstacle& o) {
  const V2 q = rotation(o.yaw).transpose() * (p - o.center);
  const V2 out(std::max(std::abs(q.x()) - 0.5 * o.size.x(), 0.0),
               std::max(std::abs(q.y()) - 0.5 * o.size.y(), 0.0));
  return out.norm();
}

// A map_patch family's guarantees, over 400 worlds on the two shipped maps: each world is a valid
// scenario on its map (the loader's own footprint checks), every robot's start and the goal keep
// start_clearance from every occupied cell (distances to the map's boxes computed here), start and
// goal lie goal_distance apart, a way joins them no longer than max_detour times that, and the
// starts spread over the whole map.
TEST(CampaignWorlds, MapPatchWorldsStartAndEndInFreeSpaceWithAWayBetween) {
  const fs::path dir = campaign_scratch("map_patch");
  const fs::path file = write(dir / "c.yaml",
                              "name: sites\nseed: 7000\n"
                              "defaults: {followers: [0, 4], shapes: [wedge, column, line], "
                              "goal_distance: [6, 14], obstacles: [0, 4], obstacle_size: [0.3, 0.8]}\n"
                              "families:\n"
                              "  - {name: o, kind: map_patch, count: 200, max_detour: 1.3, map: " +
                                  kSource +
                                  "/config/maps/office.yaml}\n"
                                  "  - {name: w, kind: map_patch, count: 200, start_clearance: 0.6, map: " +
                                  kSource + "/config/maps/warehouse.yaml}\n");
  const CampaignSpec c = load_campaign(file.string(), 0.8);
  ASSERT_EQ(c.total(), 400);
  double lo_x = 1e9, hi_x = -1e9;
  for (long i = 0; i < c.total(); ++i) {
    const FamilySpec& f = c.family_of(i);
    const World w = generate_world(c, i);
    ASSERT_EQ(w.scenario, generate_world(c, i).scenario);
    const fs::path wf = write(dir / "w.yaml", w.scenario);
    Scenario sc;
    ASSERT_NO_THROW(sc = load_scenario(wf.string(), {}, kParams)) << "world " << i << ":\n" << w.scenario;
    ASSERT_EQ(sc.map_file, f.map);
    ASSERT_GT(sc.map_boxes, 0u);
    const std::vector<Obstacle> map_boxes(sc.obstacles.end() - long(sc.map_boxes), sc.obstacles.end());
    std::vector<V2> points{sc.leader_pose.p_W, sc.goal};
    for (const auto& o : sc.follower_offsets)
      points.push_back(sc.leader_pose.p_W + rotation(sc.leader_pose.theta) * o);
    for (std::size_t k = 0; k < points.size(); ++k) {
      double nearest = 1e9;
      for (const Obstacle& b : map_boxes) nearest = std::min(nearest, point_box(points[k], b));
      EXPECT_GE(nearest, f.start_clearance - 2e-4) << "world " << i << " point " << k;
    }
    const double straight = (sc.goal - sc.leader_pose.p_W).norm();
    EXPECT_GE(straight, 6.0 - 1e-3) << "world " << i;
    EXPECT_LE(straight, 14.0 + 1e-3) << "world " << i;
    EXPECT_NEAR(straight, std::stod(w.columns[8].second), 2e-3) << "world " << i;
    // the leader starts facing its goal
    EXPECT_NEAR(std::remainder(
                    std::atan2(sc.goal.y() - sc.leader_pose.p_W.y(), sc.goal.x() - sc.leader_pose.p_W.x()) -
                        sc.leader_pose.theta,
                    2 * M_PI),
                0.0, 1e-3)
        << "world " << i;
    ShortestPathParams coarse;
    coarse.cell = 0.1;
    const ShortestPath way = shortest_path(sc.obstacles, sc.leader_pose.p_W, sc.goal, coarse);
    ASSERT_TRUE(way.found) << "world " << i;
    EXPECT_LE(way.length_m, f.max_detour * straight + 0.05) << "world " << i;
    lo_x = std::min(lo_x, sc.leader_pose.p_W.x());
    hi_x = std::max(hi_x, sc.leader_pose.p_W.x());
  }
  EXPECT_LT(lo_x, 8.0);  // both maps start at x = 0 and are 30 and 40 m wide
  EXPECT_GT(hi_x, 30.0);
}

// Every campaign file shipped in config/campaigns/ loads, and its first and last worlds of every
// family are scenarios the strict loader accepts.
TEST(CampaignWorlds, EveryShippedCampaignLoadsAndItsWorldsAreValid) {
  const fs::path dir = campaign_scratch("shipped");
  int files = 0;
  for (const auto& entry : fs::directory_iterator(kSource + "/config/campaigns")) {
    if (entry.path().extension() != ".yaml") continue;
    ++files;
    const CampaignSpec c = load_campaign(entry.path().string(), 0.8);
    ASSERT_GT(c.total(), 0) << entry.path();
    long first = 0;
    for (const FamilySpec& f : c.families) {
      for (long i : {first, first + f.count - 1}) {
        const fs::path w = write(dir / "w.yaml", generate_world(c, i).scenario);
        EXPECT_NO_THROW(load_scenario(w.string(), {}, kParams)) << entry.path() << " world " << i;
      }
      first += f.count;
    }
    EXPECT_EQ(first, c.total()) << entry.path();
  }
  EXPECT_GE(files, 3);  // smoke, standard, large_formations
}

// A campaign that extends another draws the same worlds (every draw of every family), with its
// overrides applied: standard_two270 is the standard campaign with every robot's sensors.layout
// two270, world for world (the worlds' text equal but for the name and the sensors key).
TEST(CampaignWorlds, AnExtendingCampaignDrawsTheBasesWorldsWithItsOverrides) {
  const CampaignSpec base = load_campaign(kSource + "/config/campaigns/standard.yaml", 0.8);
  for (const char* layout : {"front270", "two270"}) {
    const CampaignSpec ext =
        load_campaign(kSource + "/config/campaigns/standard_" + std::string(layout) + ".yaml", 0.8);
    ASSERT_EQ(ext.total(), base.total());
    EXPECT_EQ(ext.seed, base.seed);
    EXPECT_NE(ext.text.find("families:"), std::string::npos);  // the base's bytes, for merge's check
    for (long i = 0; i < base.total(); i += 17) {
      const std::string a = generate_world(base, i).scenario;
      std::string b = generate_world(ext, i).scenario;
      const std::string tag = std::string("sensors:\n  layout: ") + layout + "\n";
      const std::size_t at = b.find(tag);
      ASSERT_NE(at, std::string::npos) << layout << " world " << i;
      b.erase(at, tag.size());
      // the header comment and the world's name carry the campaign's name
      const std::string name = std::string("standard_") + layout;
      for (std::size_t k; (k = b.find(name)) != std::string::npos;) b.replace(k, name.size(), "standard");
      EXPECT_EQ(a, b) << layout << " world " << i;
    }
  }
}

// Walker families (config/campaigns/walkers.yaml), over 100 worlds of each pattern: every world is
// a valid scenario with the drawn number of walkers, none starting on a robot; a crossing walker's
// path crosses the straight line from start to goal, a head-on one walks towards the start, an
// overtaking one towards the goal slower than the operator, a crowd walks at random about the
// path's middle; and the walkers are drawn last: the same family without them draws the same world
// but for the walkers.
TEST(CampaignWorlds, WalkerFamiliesDrawTheirPatternsAndLeaveTheRestAsItWas) {
  const fs::path dir = campaign_scratch("walker_worlds");
  const char* head =
      "seed: 7000\ndefaults: {followers: [0, 3], obstacles: [0, 4], goal_distance: [12, 20]}\nfamilies:\n";
  const fs::path with =
      write(dir / "with.yaml",
            std::string("name: with\n") + head +
                "  - {name: x, kind: clutter, count: 100, walkers: [1, 3], walker_speed: [0.3, 1.2], "
                "walker_pattern: crossing}\n"
                "  - {name: h, kind: clutter, count: 100, walkers: [1, 2], walker_pattern: head_on}\n"
                "  - {name: o, kind: clutter, count: 100, walkers: [1, 3], walker_speed: [0.15, 0.35], "
                "walker_pattern: overtaking}\n"
                "  - {name: c, kind: clutter, count: 100, walkers: [5, 15], walker_pattern: crowd}\n");
  const fs::path without =
      write(dir / "without.yaml",
            std::string("name: with\n") + head +
                "  - {name: x, kind: clutter, count: 100}\n  - {name: h, kind: clutter, count: 100}\n"
                "  - {name: o, kind: clutter, count: 100}\n  - {name: c, kind: clutter, count: 100}\n");
  const CampaignSpec c = load_campaign(with.string(), 0.8), bare = load_campaign(without.string(), 0.8);
  const RobotModel robot = load_robot_model(kSource + "/urdf/mecanum.urdf");
  int crossings = 0;
  for (long i = 0; i < c.total(); ++i) {
    const World w = generate_world(c, i);
    const Scenario sc = load_scenario(write(dir / "w.yaml", w.scenario).string(), {}, kParams);
    const Scenario plain =
        load_scenario(write(dir / "p.yaml", generate_world(bare, i).scenario).string(), {}, kParams);
    const FamilySpec& f = c.family_of(i);
    ASSERT_LE(double(sc.movers.size()), f.walkers.hi) << i;
    EXPECT_GE(double(sc.movers.size()), std::floor(f.walkers.lo) - (f.walker_pattern == "crowd" ? 0 : 1))
        << i;
    EXPECT_EQ(w.columns.back().second, std::to_string(sc.movers.size()));
    // the rest of the world as it was
    ASSERT_EQ(sc.obstacles.size(), plain.obstacles.size()) << i;
    for (std::size_t k = 0; k < sc.obstacles.size(); ++k)
      EXPECT_EQ(sc.obstacles[k].center, plain.obstacles[k].center) << i;
    EXPECT_EQ(sc.goal, plain.goal) << i;
    EXPECT_EQ(sc.leader_pose.p_W, plain.leader_pose.p_W) << i;
    const V2 s0 = sc.leader_pose.p_W, along = (sc.goal - s0).normalized();
    for (const MovingObstacle& m : sc.movers) {
      EXPECT_GT((m.shape.center - s0).norm(), 2.5) << i;
      EXPECT_GE(m.motion.speed, f.walker_speed.lo - 1e-4) << i;
      EXPECT_LE(m.motion.speed, f.walker_speed.hi + 1e-4) << i;
      if (f.walker_pattern == "crowd") {
        EXPECT_EQ(m.motion.kind, Motion::Kind::walk) << i;
        continue;
      }
      ASSERT_EQ(m.motion.kind, Motion::Kind::path) << i;
      const V2 d = m.motion.waypoints.back() - m.shape.center;
      if (f.walker_pattern == "crossing") {
        // the two ends lie on opposite sides of the start-goal line
        auto side = [&](const V2& p) { return along.x() * (p - s0).y() - along.y() * (p - s0).x(); };
        EXPECT_LT(side(m.shape.center) * side(m.motion.waypoints.back()), 0.0) << i;
        EXPECT_TRUE(m.motion.loop) << i;
        ++crossings;
      } else if (f.walker_pattern == "head_on") {
        EXPECT_LT(d.normalized().dot(along), -0.8) << i;
      } else {
        EXPECT_GT(d.normalized().dot(along), 0.8) << i;
        EXPECT_LT(m.motion.speed, sc.op.speed) << i;
      }
    }
  }
  EXPECT_GT(crossings, 100);
}

// segment_blocked (the formation-split metric) against an exact oracle (orientation tests and
// point-segment distances), over 20000 seeded segments and obstacles of every type.
TEST(CampaignMetrics, SegmentBlockedMatchesExactGeometry) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const RobotModel robot = load_robot_model(kSource + "/urdf/mecanum.urdf");
  int blocked = 0, total = 0;
  for (int world = 0; world < 200; ++world) {
    Scenario sc;
    Obstacle box, cyl, wall;
    box.type = Obstacle::Type::box;
    box.center = V2(u(rng), u(rng));
    box.size = V2(0.2 + std::abs(u(rng)), 0.2 + std::abs(u(rng)));
    box.yaw = 3 * u(rng);
    cyl.type = Obstacle::Type::cylinder;
    cyl.center = V2(3 + u(rng), u(rng));
    cyl.radius = 0.1 + 0.5 * std::abs(u(rng));
    wall.type = Obstacle::Type::wall;
    wall.points = {V2(-3 + u(rng), u(rng)), V2(-3 + u(rng), 2 + u(rng)), V2(-1 + u(rng), 2 + u(rng))};
    wall.thickness = 0.05 + 0.2 * std::abs(u(rng));
    sc.obstacles = {box, cyl, wall};
    const ClearanceMonitor mon(sc, robot);
    for (int k = 0; k < 100; ++k) {
      const V2 p(5 * u(rng), 3 * u(rng)), q(5 * u(rng), 3 * u(rng));
      bool hit = segment_meets_rectangle(p, q, corners(box.center, box.size, box.yaw));
      hit = hit || std::min(point_segment(cyl.center, p, q), 1e9) <= cyl.radius;
      for (std::size_t s = 1; s < wall.points.size(); ++s) {
        const V2 a = wall.points[s - 1], b = wall.points[s], d = b - a;
        hit = hit ||
              segment_meets_rectangle(p, q,
                                      corners(0.5 * (a + b), V2(d.norm() + wall.thickness, wall.thickness),
                                              std::atan2(d.y(), d.x())));
      }
      EXPECT_EQ(mon.segment_blocked(p, q), hit) << "world " << world << " segment " << k;
      blocked += hit;
      ++total;
    }
  }
  // both outcomes are well represented, so the comparison is not vacuous
  EXPECT_GT(blocked, total / 5);
  EXPECT_LT(blocked, 4 * total / 5);
}

// Contacts are told apart by kind: a follower started inside a box is a follower-obstacle contact,
// two followers started overlapping are a robot-robot contact, and the leader touches nothing.
TEST(CampaignMetrics, ContactsAreCountedByKind) {
  // two followers on each other and one in a box from the start: the loader refuses such a file
  // (they would be thrown apart), so the overlaps are set on the loaded scenario
  const fs::path dir = campaign_scratch("contacts");
  const fs::path f = write(dir / "s.yaml", R"(name: contacts
duration: 3
formation:
  leader: {pose: [0.0, 0.0, 0.0]}
operator: {type: script, commands: [{t: 0, v: [0.0, 0.0]}]}
)");
  Scenario sc = load_scenario(f.string(), {}, kParams);
  sc.follower_offsets = {V2(-1.5, 0.15), V2(-1.5, -0.15), V2(-1.0, 3.0)};
  Obstacle box;
  box.type = Obstacle::Type::box;
  box.center = V2(-1.0, 3.2);
  box.size = V2(0.4, 0.4);
  sc.obstacles.push_back(box);
  RunOptions opt;
  opt.write = false;
  const RunSummary s = run_scenario(sc, opt);
  EXPECT_EQ(s.contacts_leader_obstacle, 0);
  EXPECT_GE(s.contacts_follower_obstacle, 1);
  EXPECT_GE(s.contacts_robot_robot, 1);
  EXPECT_EQ(s.collisions, s.contacts_leader_obstacle + s.contacts_follower_obstacle + s.contacts_robot_robot);
  EXPECT_EQ(s.min_clearance_followers_m, 0.0);
  EXPECT_GT(s.min_clearance_leader_m, 1.0);
  EXPECT_EQ(s.min_robot_separation_m, 0.0);
}

// Stuck time follows its definition. Boxed in (0.1 m of play on each side, so the net displacement
// can never reach 0.5 m) under a constant push, the leader is stuck from the first tick at which the
// 10 s window is full to the end: duration - 10 s, to one control tick. In the open it is zero.
TEST(CampaignMetrics, StuckTimeCountsOnlyCommandedMotionWithoutProgress) {
  const fs::path dir = campaign_scratch("stuck");
  const std::string head = R"(duration: 40
formation: {followers: []}
operator: {type: script, commands: [{t: 0, v: [0.5, 0.0]}]}
)";
  const fs::path boxed = write(dir / "b.yaml", "name: boxed\n" + head + R"(world:
  obstacles:
    - {type: wall, points: [[-0.4, -0.35], [0.4, -0.35], [0.4, 0.35], [-0.4, 0.35], [-0.4, -0.35]], thickness: 0.1}
)");
  const fs::path open = write(dir / "o.yaml", "name: open\n" + head);
  RunOptions opt;
  opt.write = false;
  const RunSummary b = run_scenario(load_scenario(boxed.string(), {}, kParams), opt);
  const RunSummary o = run_scenario(load_scenario(open.string(), {}, kParams), opt);
  EXPECT_EQ(o.stuck_time_s, 0.0);
  EXPECT_GE(b.stuck_time_s, 40.0 - 10.0 - 0.05 - 1e-9);
  EXPECT_LE(b.stuck_time_s, 40.0 - 10.0 + 1e-9);
}

// Split and rejoin time follow their definitions. A follower held at its slot with a wall between
// it and the leader is split for the whole run, in one stretch: both figures are the duration, to
// one control tick. Two followers, one behind a wall, one in the open: the same (the formation is
// split while any follower is). Nothing between them: both zero. The leader strafing out of the
// wall's shadow and back after 5 s still: the follower comes into sight and goes out of it again,
// so the longest stretch (at least the first 5 s) is shorter than the split time.
TEST(CampaignMetrics, SplitAndRejoinTimeFollowTheirDefinitions) {
  const fs::path dir = campaign_scratch("split");
  const std::string head = R"(duration: 20
operator: {type: script, commands: [{t: 0, v: [0.0, 0.0]}]}
)";
  const std::string wall = R"(world:
  obstacles:
    - {type: wall, points: [[-0.75, -1.0], [-0.75, 1.0]], thickness: 0.1}
)";
  const fs::path behind = write(
      dir / "b.yaml", "name: behind\n" + head + "formation: {followers: [{offset: [-1.5, 0.0]}]}\n" + wall);
  const fs::path one = write(
      dir / "one.yaml", "name: one\n" + head +
                            "formation: {followers: [{offset: [-1.5, 0.0]}, {offset: [0.0, 2.0]}]}\n" + wall);
  const fs::path open =
      write(dir / "o.yaml", "name: open\n" + head + "formation: {followers: [{offset: [-1.5, 0.0]}]}\n");
  RunOptions opt;
  opt.write = false;
  for (const fs::path& f : {behind, one}) {
    const RunSummary s = run_scenario(load_scenario(f.string(), {}, kParams), opt);
    EXPECT_GE(s.formation_split_s, 20.0 - 0.05 - 1e-9) << f;
    EXPECT_LE(s.formation_split_s, 20.0 + 1e-9) << f;
    EXPECT_DOUBLE_EQ(s.formation_rejoin_s, s.formation_split_s) << f;
  }
  const RunSummary o = run_scenario(load_scenario(open.string(), {}, kParams), opt);
  EXPECT_EQ(o.formation_split_s, 0.0);
  EXPECT_EQ(o.formation_rejoin_s, 0.0);
  const fs::path twice =
      write(dir / "t.yaml",
            "name: twice\nduration: 25\n"
            "operator: {type: script, commands: [{t: 0, v: [0.0, 0.0]}, {t: 5, v: [0.0, 0.5]}, "
            "{t: 10, v: [0.0, -0.5]}, {t: 15, v: [0.0, 0.0]}]}\n"
            "formation: {followers: [{offset: [-1.5, 0.0]}]}\n" +
                wall);
  const RunSummary t = run_scenario(load_scenario(twice.string(), {}, kParams), opt);
  EXPECT_GE(t.formation_rejoin_s, 5.0 - 0.05 - 1e-9);
  EXPECT_LT(t.formation_rejoin_s, t.formation_split_s);
  EXPECT_LT(t.formation_split_s, 25.0);
}

// goal.formation_tolerance: the run lasts after the leader's goal until the formation has arrived
// (every follower within the tolerance of its slot and in sight of the leader), then 2 s. The
// leader drives 4 m to its goal and stops, its follower starting 2 m off its slot: the formation
// arrives after the leader and the run ends 2 s after that, one control tick at most; without
// the tolerance it ends 2 s after the leader's goal, whatever the follower does. A follower held
// behind a wall (the leader at its goal from the start) never arrives: the run lasts its duration.
TEST(CampaignMetrics, AFormationToleranceRunsUntilTheFormationHasArrived) {
  const fs::path dir = campaign_scratch("arrival");
  const double tick = 0.05;
  const fs::path drive = write(dir / "d.yaml", R"(name: drive
duration: 40
operator: {type: script, commands: [{t: 0, v: [0.5, 0.0]}, {t: 8, v: [0.0, 0.0]}]}
formation: {followers: [{offset: [-1.2, 0.0]}]}
goal: {position: [3.5, 0.0], radius: 0.3}
)");
  RunOptions opt;
  opt.write = false;
  const RunSummary plain = run_scenario(load_scenario(drive.string(), {}, kParams), opt);
  ASSERT_TRUE(plain.success);
  EXPECT_LT(plain.formation_arrival_s, 0.0);  // not measured
  EXPECT_NEAR(plain.sim_time_s, plain.time_to_goal_s + 2.0, tick + 1e-9);
  for (const double tol : {0.5, 0.1}) {
    const RunSummary s = run_scenario(
        load_scenario(drive.string(), {"goal.formation_tolerance=" + std::to_string(tol)}, kParams), opt);
    ASSERT_TRUE(s.success) << tol;
    EXPECT_DOUBLE_EQ(s.time_to_goal_s, plain.time_to_goal_s) << tol;  // nothing else changes before the goal
    ASSERT_GE(s.formation_arrival_s, s.time_to_goal_s) << tol;
    EXPECT_NEAR(s.sim_time_s, s.formation_arrival_s + 2.0, tick + 1e-9) << tol;
    if (tol < 0.5) {  // a tighter tolerance is met no earlier
      const RunSummary loose =
          run_scenario(load_scenario(drive.string(), {"goal.formation_tolerance=0.5"}, kParams), opt);
      EXPECT_GE(s.formation_arrival_s, loose.formation_arrival_s);
    }
  }
  const fs::path held = write(dir / "h.yaml", R"(name: held
duration: 12
operator: {type: script, commands: [{t: 0, v: [0.0, 0.0]}]}
formation: {followers: [{offset: [-1.5, 0.0]}]}
goal: {position: [0.0, 0.0], radius: 0.5, formation_tolerance: 0.5}
world:
  obstacles:
    - {type: wall, points: [[-0.75, -1.0], [-0.75, 1.0]], thickness: 0.1}
)");
  const RunSummary h = run_scenario(load_scenario(held.string(), {}, kParams), opt);
  ASSERT_TRUE(h.success);
  EXPECT_LT(h.formation_arrival_s, 0.0);
  EXPECT_NEAR(h.sim_time_s, 12.0, tick + 1e-9);
  EXPECT_GE(h.formation_split_s, 12.0 - tick - 1e-9);
}

// The shipped smoke campaign (every family, every registered controller) runs without a failure, and the
// shard/merge contract holds on it: shards 1/2 and 2/2, merged, give a results.csv byte-identical
// to one run of the whole campaign on two processes; GNU parallel with three shards gives the same;
// merging a shard twice is refused.
TEST(CampaignCli, SmokeCampaignShardsMergedEqualOneRunByteForByte) {
  const fs::path dir = campaign_scratch("shards");
  const std::string file = kSource + "/config/campaigns/smoke.yaml";
  const std::string base = kCampaign + " " + file + " -q ";
  const Proc full = sh(base + "-j 2 --worst 3 --out " + (dir / "full").string());
  ASSERT_EQ(full.code, 0) << full.out;
  const std::string results = slurp(dir / "full" / "results.csv");
  EXPECT_EQ(std::count(results.begin(), results.end(), '\n'),
            1 + 30 * long(std::size(imavm::kStrategyRegistry)));
  EXPECT_EQ(results.find(",crashed,"), std::string::npos);
  EXPECT_EQ(results.find(",timeout,"), std::string::npos);
  for (const char* f : {"report.md", "plots/rates_per_family.png", "plots/clearance_cdf.png",
                        "plots/worst_trajectories.png", "campaign.json", "timing.csv"})
    EXPECT_TRUE(fs::exists(dir / "full" / f)) << f;
  {  // timing.csv's simulated seconds are each run's sim_time_s, row for row
    std::istringstream res(results), tim(slurp(dir / "full" / "timing.csv"));
    std::string r_line, t_line;
    std::getline(res, r_line);
    std::getline(tim, t_line);
    const std::vector<std::string> head = split(r_line, ',');
    const long col = long(std::find(head.begin(), head.end(), "sim_time_s") - head.begin());
    ASSERT_LT(col, long(head.size()));
    int rows = 0;
    while (std::getline(res, r_line) && std::getline(tim, t_line)) {
      const double sim = std::stod(split(r_line, ',')[std::size_t(col)]);
      EXPECT_GT(sim, 1.0) << r_line;
      EXPECT_NEAR(std::stod(split(t_line, ',').back()), sim, 5e-4) << t_line << "\n" << r_line;
      ++rows;
    }
    EXPECT_EQ(rows, 30 * long(std::size(imavm::kStrategyRegistry)));
  }
  ASSERT_EQ(sh(base + "-j 2 --worst 0 --shard 1/2 --out " + (dir / "s1").string()).code, 0);
  ASSERT_EQ(sh(base + "-j 1 --worst 0 --shard 2/2 --out " + (dir / "s2").string()).code, 0);
  const Proc m = sh(kCampaign + " merge -q --worst 0 " + (dir / "s1").string() + " " + (dir / "s2").string() +
                    " --out " + (dir / "merged").string());
  ASSERT_EQ(m.code, 0) << m.out;
  EXPECT_EQ(slurp(dir / "merged" / "results.csv"), results);
  const Proc twice = sh(kCampaign + " merge -q " + (dir / "s1").string() + " " + (dir / "s1").string() +
                        " --out " + (dir / "twice").string());
  EXPECT_EQ(twice.code, 2);
  EXPECT_NE(twice.out.find("overlapping shards"), std::string::npos) << twice.out;
  EXPECT_FALSE(fs::exists(dir / "twice"));
  // the same through GNU parallel (three shards, two at a time, on this host), for one controller:
  // a run's row does not depend on which other controllers ran, so it is the full run's imavm rows
  const Proc par =
      sh("JOBS=2 IMAVM_CAMPAIGN=" + kCampaign + " " + kSource + "/scripts/campaign_parallel.sh " + file +
         " " + (dir / "par").string() + " 3 --worst 0 --controllers imavm");
  ASSERT_EQ(par.code, 0) << par.out;
  std::string imavm_rows;
  std::istringstream lines(results);
  for (std::string line; std::getline(lines, line);)
    if (imavm_rows.empty() || line.find(",imavm,") != std::string::npos) imavm_rows += line + "\n";
  EXPECT_EQ(slurp(dir / "par" / "merged" / "results.csv"), imavm_rows);
}

// A world's repro line (--only I, then imavm_sim) reruns exactly the campaign's run.
TEST(CampaignCli, OnlyWritesAWorldThatImavmSimRerunsIdentically) {
  const fs::path dir = campaign_scratch("only");
  const fs::path file = write(dir / "t.yaml", kAllKinds);
  ASSERT_EQ(
      sh(kCampaign + " " + file.string() + " -q --worst 0 --controllers imavm --out " + (dir / "c").string())
          .code,
      0);
  const Proc only = sh(kCampaign + " " + file.string() + " --only 7 --out " + (dir / "repro").string());
  ASSERT_EQ(only.code, 0) << only.out;
  const fs::path world = dir / "repro" / "t_000007.yaml";
  ASSERT_TRUE(fs::exists(world)) << only.out;
  const Scenario sc = load_scenario(world.string(), {"controller=imavm"}, kParams);
  RunOptions opt;
  opt.write = false;
  const RunSummary s = run_scenario(sc, opt);
  // row 7 of results.csv (after the header)
  const auto lines = split(slurp(dir / "c" / "results.csv"), '\n');
  const auto head = split(lines[0], ','), row = split(lines[8], ',');
  auto field = [&](const std::string& k) {
    return row[std::size_t(std::find(head.begin(), head.end(), k) - head.begin())];
  };
  EXPECT_EQ(field("world"), "7");
  EXPECT_EQ(field("success"), s.success ? "1" : "0");
  EXPECT_EQ(field("collisions"), std::to_string(s.collisions));
  EXPECT_EQ(field("min_clearance_m"), format_number(s.min_clearance_m));
  EXPECT_EQ(field("formation_rms_m"), format_number(s.formation_rms_m));
  EXPECT_EQ(field("formation_rejoin_s"), format_number(s.formation_rejoin_s));
  EXPECT_EQ(field("sim_time_s"), format_number(s.sim_time_s));
}

// A run that crashes or hangs is a failure row with its stderr, the campaign goes on, and the exit
// code counts the failed runs (100 + n).
TEST(CampaignCli, CrashedAndHungRunsAreFailureRows) {
  const fs::path dir = campaign_scratch("faults");
  const fs::path file = write(dir / "t.yaml", kAllKinds);
  // short runs (3 s simulated) and a limit far above their cost, also under the sanitizers
  const std::string cmd = kCampaign + " " + file.string() +
                          " -q --worst 0 --controllers imavm --set duration=3 --time-limit 20 --out ";
  const Proc crash = sh("IMAVM_CAMPAIGN_FAULT=crash:4 " + cmd + (dir / "crash").string());
  EXPECT_EQ(crash.code, 101) << crash.out;
  const Proc hang = sh("IMAVM_CAMPAIGN_FAULT=hang:9 " + cmd + (dir / "hang").string());
  EXPECT_EQ(hang.code, 101) << hang.out;
  for (const auto& [d, world, status] :
       {std::tuple<std::string, std::string, std::string>{"crash", "4", "crashed"},
        {"hang", "9", "timeout"}}) {
    const auto lines = split(slurp(dir / d / "results.csv"), '\n');
    ASSERT_EQ(lines.size(), 16u) << d;
    int bad = 0;
    for (std::size_t i = 1; i < lines.size(); ++i) {
      const auto f = split(lines[i], ',');
      const std::string st = f[world_columns().size() + 1];
      if (f[0] == world) {
        EXPECT_EQ(st, status) << lines[i];
        ++bad;
      } else {
        EXPECT_EQ(st, "ok") << lines[i];
      }
    }
    EXPECT_EQ(bad, 1) << d;
    EXPECT_TRUE(fs::exists(dir / d / "failures" / (world + "_imavm.stderr.txt"))) << d;
  }
}

// Bad input: a message naming file:line:column, the key and the allowed range, exit 2, nothing written.
TEST(CampaignCli, BadInputIsExit2AndWritesNothing) {
  const fs::path dir = campaign_scratch("bad");
  struct Bad {
    const char* name;
    std::string yaml, args, message;
  };
  const std::string ok = kAllKinds;
  const std::vector<Bad> cases = {
      {"unknown_key", "name: t\nfamilies:\n  - {name: a, kind: clutter, count: 2, colour: red}\n", "",
       ":3:40: families[0].colour: unknown key 'colour'"},
      {"negative_count", "name: t\nfamilies:\n  - {name: a, kind: clutter, count: -1}\n", "",
       "families[0].count: -1 is out of range (allowed: [1, 1e+07])"},
      {"range_order",
       "name: t\ndefaults: {goal_distance: [20, 10]}\nfamilies:\n  - {name: a, kind: wall, count: 1}\n", "",
       ":2:27: defaults.goal_distance: [lo, hi] with hi < lo"},
      {"bad_kind", "name: t\nfamilies:\n  - {name: a, kind: maze, count: 1}\n", "",
       "families[0].kind: 'maze' is not allowed (allowed: clutter | wall | u_trap | gap | corridor | "
       "map_patch)"},
      {"map_patch_without_map", "name: t\nfamilies:\n  - {name: a, kind: map_patch, count: 1}\n", "",
       ":3:5: families[0]: a map_patch family needs 'map'"},
      {"map_on_a_clutter_family",
       "name: t\nfamilies:\n  - {name: a, kind: clutter, count: 1, map: " + kSource +
           "/config/maps/office.yaml}\n",
       "", "families[0].map: only a map_patch family draws its worlds on a map"},
      {"missing_map", "name: t\nfamilies:\n  - {name: a, kind: map_patch, count: 1, map: nowhere.yaml}\n", "",
       ":3:47: families[0].map: file '"},
      {"bad_detour", "name: t\nfamilies:\n  - {name: a, kind: clutter, count: 1, max_detour: 0.5}\n", "",
       "families[0].max_detour: 0.5 is out of range (allowed: [1, 100]"},
      {"too_many_followers", "name: t\nfamilies:\n  - {name: a, kind: clutter, count: 1, followers: 80}\n",
       "", "families[0].followers: 80 is out of range (allowed: [0, 64]"},
      {"malformed", "name: t\nfamilies: [\n", "", "malformed YAML"},
      {"bad_sensors", "name: t\nfamilies:\n  - {name: a, kind: clutter, count: 1, sensors: sonar}\n", "",
       "families[0].sensors: 'sonar' is not allowed (allowed: lidar360 | front270 | two270)"},
      {"extends_nothing", "name: t\nextends: nowhere.yaml\n", "", ":2:10: extends: file '"},
      {"extends_with_families",
       "name: t\nextends: " + kSource +
           "/config/campaigns/smoke.yaml\nfamilies:\n  - {name: a, kind: wall, count: 1}\n",
       "", "families: a campaign that extends another takes its families and defaults"},
      {"overrides_alone",
       "name: t\noverrides: {sensors: two270}\nfamilies:\n  - {name: a, kind: wall, count: 1}\n", "",
       ":2:12: overrides: only a campaign that extends another has overrides"},
      {"bad_override",
       "name: t\nextends: " + kSource + "/config/campaigns/smoke.yaml\noverrides: {sensors: sonar}\n", "",
       "overrides.sensors: 'sonar' is not allowed"},
      {"duplicate_family",
       "name: t\nfamilies:\n  - {name: a, kind: wall, count: 1}\n  - {name: a, kind: gap, count: 1}\n", "",
       "families[1].name: 'a' names two families"},
      {"bad_controller", ok, "--controllers imavm,pid",
       "--controllers: 'pid' is not a controller (allowed: imavm | paper"},
      {"bad_shard", ok, "--shard 3/2", "--shard '3/2': expected K/N with 1 <= K <= N"},
      {"only_out_of_range", ok, "--only 15", "--only 15 is out of range (allowed: 0 .. 14)"},
      {"bad_set", ok, "--set params.field.eta=-1", "world 0 of "},
  };
  for (const Bad& b : cases) {
    const fs::path f = write(dir / b.name / "c.yaml", b.yaml);
    const fs::path out = dir / b.name / "out";
    const Proc p = sh(kCampaign + " " + f.string() + " -q " + b.args + " --out " + out.string());
    EXPECT_EQ(p.code, 2) << b.name << ": " << p.out;
    EXPECT_NE(p.out.find(b.message), std::string::npos) << b.name << ": got\n"
                                                        << p.out << "expected\n"
                                                        << b.message;
    EXPECT_FALSE(fs::exists(out)) << b.name << ": wrote output";
  }
}
