// Controllers as the paper's pipeline plus named stages (strategy.hpp, strategy_registry.hpp):
// the names, the parser, and the `paper` controller running the equations as printed.
#include <algorithm>
#include <cstring>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "imavm/control/follower_controller.hpp"
#include "imavm/control/leader_controller.hpp"
#include "imavm/control/strategy_registry.hpp"
#include "scan_fixtures.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

constexpr int kStageCount = int(Stage::count_);

TEST(Stages, TableFollowsTheEnumAndNamesAreUniqueAndFound) {
  std::set<std::string> names;
  for (int i = 0; i < kStageCount; ++i) {
    const StageInfo& s = kStages[i];
    EXPECT_EQ(int(s.stage), i) << s.name;
    EXPECT_TRUE(names.insert(s.name).second) << s.name << " twice";
    EXPECT_EQ(find_stage(s.name), s.stage) << s.name;
    EXPECT_EQ(std::string(stage_name(s.stage)), s.name);
    // a name the parser can split: no '+' or '-' in it
    EXPECT_EQ(std::string(s.name).find_first_of("+-"), std::string::npos) << s.name;
  }
  EXPECT_EQ(find_stage("frobnicate"), Stage::count_);
  for (const StrategySpec* b : kStrategyRegistry) EXPECT_EQ(names.count(b->name), 0u) << b->name;
}

// `paper` is the method as printed (Shaping, cues, escape and compliant gain of the paper, no
// stage); `imavm` is the same blocks with every stage.
TEST(Strategies, PaperIsThePublishedMethodAndImavmAddsEveryStage) {
  const StrategySpec& p = strategies::paper;
  EXPECT_EQ(p.shaping, Shaping::chiral_modulation);
  EXPECT_EQ(p.haptics, HapticCue::avoid_and_guide);
  EXPECT_TRUE(p.escape);
  EXPECT_TRUE(p.compliant_gain);
  for (const StageInfo& s : kStages) {
    EXPECT_FALSE(p.has(s.stage)) << s.name;
    EXPECT_TRUE(strategies::imavm.has(s.stage)) << s.name;
  }
  const StrategySpec& im = strategies::imavm;
  EXPECT_EQ(im.shaping, p.shaping);
  EXPECT_EQ(im.haptics, p.haptics);
  EXPECT_EQ(im.escape, p.escape);
  EXPECT_EQ(im.compliant_gain, p.compliant_gain);
  // leaving every stage out of imavm is the paper's stage set, and the other way round
  std::string name = "imavm", back = "paper";
  for (const StageInfo& s : kStages) {
    name += std::string("-") + s.name;
    back += std::string("+") + s.name;
  }
  const auto none = parse_strategy(name), all = parse_strategy(back);
  ASSERT_TRUE(none && all);
  EXPECT_EQ(none->stages, p.stages);
  EXPECT_EQ(all->stages, im.stages);
}

// Any list of stages on any base, in any order, parses to exactly that set, under one canonical
// name (the stages in kStages order) that parses back to itself: 5000 seeded lists.
TEST(Strategies, AnyStageListParsesToThatSetUnderOneCanonicalName) {
  std::mt19937 rng(2024);
  const int bases = int(sizeof(kStrategyRegistry) / sizeof(kStrategyRegistry[0]));
  for (int trial = 0; trial < 5000; ++trial) {
    const StrategySpec& base = *kStrategyRegistry[rng() % unsigned(bases)];
    StageSet want = base.stages;
    std::vector<int> order(kStageCount);
    for (int i = 0; i < kStageCount; ++i) order[std::size_t(i)] = i;
    std::shuffle(order.begin(), order.end(), rng);
    std::string name = base.name;
    for (int i : order) {
      if (rng() % 3 != 0) continue;
      const Stage s = Stage(i);
      name += (want.has(s) ? "-" : "+") + std::string(stage_name(s));
      want = want.has(s) ? want.without(s) : want.with(s);
    }
    std::string why;
    const auto got = parse_strategy(name, &why);
    ASSERT_TRUE(got) << name << ": " << why;
    ASSERT_EQ(got->stages, want) << name;
    EXPECT_EQ(got->shaping, base.shaping) << name;
    EXPECT_EQ(got->escape, base.escape) << name;
    const auto again = parse_strategy(got->name);
    ASSERT_TRUE(again) << got->name;
    EXPECT_STREQ(again->name, got->name);
    EXPECT_EQ(again->stages, want);
    EXPECT_EQ(*again, *got);
    // the canonical name lists exactly the stages that differ from the base
    int differ = 0;
    for (const StageInfo& s : kStages) differ += base.has(s.stage) != want.has(s.stage);
    EXPECT_EQ(std::count_if(got->name, got->name + std::strlen(got->name),
                            [](char c) { return c == '+' || c == '-'; }),
              differ)
        << got->name;
  }
  const auto two = parse_strategy("imavm-slew_limit-trail");
  ASSERT_TRUE(two);
  EXPECT_STREQ(two->name, "imavm-trail-slew_limit");
}

TEST(Strategies, BadNamesAreRefusedNamingWhatIsAllowed) {
  struct Case {
    const char* name;
    const char* message;
  } cases[] = {
      {"magic", "'magic' is not a controller (allowed: imavm | paper | modulation | apf | cbf | orca)"},
      {"", "'' is not a controller"},
      {"imavm-frobnicate", "'frobnicate' in 'imavm-frobnicate' is not a stage (allowed: safety_filter | "},
      {"imavm-", "'' in 'imavm-' is not a stage"},
      {"imavm--trail", "'' in 'imavm--trail' is not a stage"},
      {"paper-trail", "'paper-trail' leaves out 'trail', which it does not have"},
      {"imavm+trail", "'imavm+trail' adds 'trail', which it already has"},
      {"imavm-trail-trail", "'imavm-trail-trail' leaves out 'trail', which it does not have"},
  };
  for (const Case& c : cases) {
    std::string why;
    EXPECT_FALSE(parse_strategy(c.name, &why)) << c.name;
    EXPECT_NE(why.find(c.message), std::string::npos) << c.name << ": " << why;
  }
}

/// A U-shaped trap open towards the robot, its inside 1.6 m wide, 2 m ahead.
World u_trap() {
  World w;
  w.segments = {{V2(2.0, 0.8), V2(4.0, 0.8)}, {V2(4.0, 0.8), V2(4.0, -0.8)}, {V2(4.0, -0.8), V2(2.0, -0.8)}};
  return w;
}

// The paper's leader runs Eqs. (31) and (39) as printed: D_lock is the product of the three
// indices at every step, and nothing filters the arbitrated reference (v_L = v_nominal). With
// every stage, D_lock is never below that product (the progress index only adds).
// A kinematic robot driven straight into the trap.
TEST(Strategies, PaperLeaderRunsEquations31And39AsPrinted) {
  const World w = u_trap();
  for (const StrategySpec& spec : {strategies::paper, strategies::imavm}) {
    LeaderParams<double> p;
    p.strategy = spec;
    LeaderController<double> c(p);
    Pose2<double> ps = pose(0, 0);
    V2 v = V2::Zero();
    int steps_near = 0;
    double most = 0.0;
    for (int k = 0; k < 600; ++k) {
      const Scan sc = make_scan(w, ps);
      LeaderInput<double> in;
      in.scan = sc.view();
      in.pose = ps;
      in.v_W = v;
      in.v_cmd_B = V2(0.5, 0.0);
      const auto o = c.step(in);
      ASSERT_TRUE(is_ok(o.status)) << spec.name << " step " << k;
      const double product = o.omega * o.lambda_stagnation * o.lambda_conflict;
      if (spec == strategies::paper) {
        ASSERT_EQ(o.D_lock, product) << "step " << k;
        ASSERT_EQ(o.v_L_W, o.v_nominal_W) << "step " << k;
        ASSERT_FALSE(o.safety.modified);
      } else {
        ASSERT_GE(o.D_lock, product) << "step " << k;
      }
      most = std::max(most, product);
      steps_near += o.field.has_obstacle();
      v = o.v_L_W;
      ps.p_W += v * p.dt;
    }
    EXPECT_GT(steps_near, 100) << spec.name << ": the trap was not reached";
    EXPECT_GT(most, 0.0) << spec.name << ": the indices never rose: the test tests nothing";
  }
}

// The paper's follower runs Eqs. (16)-(18), (51)-(53) as printed, over 3000 seeded scenes
// (random walls and a post, random leader poses, velocities and scalings): the slot is Eq. (16),
// the feedforward Eq. (17), k_p* = k_p / (1 + lambda_c |F_env|) whatever the direction of the
// error, v_raw = v_ff + k_p* e_p (saturated at the robot's limit) and v_safe = M v_raw (53),
// with the constraints of the other walls in range where the post and a wall are both near (the
// reading of Theorem 2 where D_min is not smooth), nothing after it.
TEST(Strategies, PaperFollowerRunsEquations16To18And51To53AsPrinted) {
  std::mt19937 rng(77);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  FollowerParams<double> fp;
  fp.strategy = strategies::paper;
  int near = 0, corners = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const World w = random_walls_and_post(rng);
    FollowerController<double> f(fp);
    const Pose2<double> me = pose(3 * u(rng), 3 * u(rng), u(rng));
    f.reset(me);
    const Scan sc = make_scan(w, me);
    FollowerInput<double> in;
    in.scan = sc.view();
    in.pose = me;
    in.leader.pose = pose(me.p_W.x() + 1.0 + u01(rng), me.p_W.y() + u(rng), 0.5 * u(rng));
    in.leader.v_W = 0.6 * V2(u(rng), u(rng));
    in.leader.omega = 0.3 * u(rng);
    in.leader.sigma = 0.35 + 0.65 * u01(rng);
    in.leader.k_chi = rng() % 2 ? 1 : -1;
    in.leader.v_nominal_W = in.leader.v_W;
    const FollowerOutput<double> o = f.step_formation(in);
    ASSERT_TRUE(is_ok(o.status)) << trial;
    const FormationParams<double>& fm = fp.formation;
    const double sigma = clamp(in.leader.sigma, fm.sigma_min, 1.0);
    const V2 p_d = desired_position(in.leader.pose.p_W, in.leader.pose.theta, sigma, fp.offset);
    const V2 v_ff =
        feedforward_velocity(in.leader.v_W, in.leader.omega, in.leader.pose.theta, sigma, fp.offset);
    ASSERT_EQ(o.p_d_W, p_d) << trial;
    ASSERT_EQ(o.p_ref_W, p_d) << trial;
    ASSERT_EQ(o.v_ff_W, v_ff) << trial;
    ASSERT_FALSE(o.on_trail);
    ASSERT_FALSE(o.giving_way);
    ASSERT_EQ(o.k_p_star, compliant_gain(fm, o.field.F_env_W)) << trial;
    const V2 v_raw = saturate_norm(V2(v_ff + o.k_p_star * (p_d - me.p_W)), fm.max_speed);
    ASSERT_EQ(o.v_raw_W, v_raw) << trial;
    // Eq. (53), M v_raw, with the constraint of every other wall in range (Theorem 2 where D_min
    // is not smooth; M v_raw itself with one wall)
    const V2 v_safe =
        modulated_velocity(fp.modulation, o.field, o.modulation, v_raw, ModulationVariant::chiral);
    ASSERT_EQ(o.v_safe_W, saturate_norm(v_safe, fm.max_speed)) << trial;
    corners += !(v_safe == V2(o.modulation.M * v_raw));
    ASSERT_FALSE(o.safety.modified);
    near += o.field.has_obstacle() && o.k_p_star < fm.k_p;
  }
  EXPECT_GT(near, 300) << "too few scenes with an obstacle in range: the sweep tests little";
  EXPECT_GT(corners, 0) << "no scene with another wall's constraint active";
}

}  // namespace
}  // namespace imavm::test
