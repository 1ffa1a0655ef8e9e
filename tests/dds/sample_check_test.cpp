// The checks every received sample passes before it reaches a mailbox (apps/dds/sample_check.hpp).
#include "dds/sample_check.hpp"

#include "imavm/haptics/haptic_feedback.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace imavm::dds {
namespace {

imavm_msgs_OperatorCommand command(std::uint64_t seq, double stamp) {
  imavm_msgs_OperatorCommand c{};
  c.seq = seq;
  c.stamp = stamp;
  c.sent = 100.0 + stamp;
  c.v_s[0] = 0.5;
  c.intent[0] = 0.5;
  c.f_m[1] = 0.3;
  c.rtt = 0.1;
  c.passivity_margin = 0.2;
  return c;
}

// Every floating-point field of a command, as a pointer to it.
std::vector<double*> fields(imavm_msgs_OperatorCommand& c) {
  return {&c.stamp,     &c.sent,   &c.v_s[0], &c.v_s[1], &c.intent[0],
          &c.intent[1], &c.f_m[0], &c.f_m[1], &c.rtt,    &c.passivity_margin};
}

TEST(SampleCheck, ACommandWithAnyNonFiniteFieldIsDroppedAndTheStreamGoesOn) {
  CommandCheck check;
  const std::uint64_t w = 7;
  std::uint64_t seq = 0;
  ASSERT_EQ(check.check(command(seq++, 0.0), w), Reject::none);
  const double bad[] = {std::nan(""), std::numeric_limits<double>::infinity(),
                        -std::numeric_limits<double>::infinity()};
  std::size_t n_fields = 0;
  for (double b : bad) {
    imavm_msgs_OperatorCommand probe = command(0, 0.0);
    n_fields = fields(probe).size();
    for (std::size_t i = 0; i < n_fields; ++i) {
      imavm_msgs_OperatorCommand c = command(seq, 0.001 * double(seq));
      *fields(c)[i] = b;
      EXPECT_EQ(check.check(c, w), Reject::non_finite) << "field " << i;
      ++seq;
      EXPECT_EQ(check.check(command(seq, 0.001 * double(seq)), w), Reject::none);  // the next good one
      ++seq;
    }
  }
  EXPECT_EQ(check.counts().get(Reject::non_finite), 3 * n_fields);
  EXPECT_EQ(check.counts().get(Reject::none), 3 * n_fields + 1);
}

TEST(SampleCheck, OutOfRangeValuesAreDropped) {
  CommandCheck check;
  auto with = [](auto f) {
    imavm_msgs_OperatorCommand c = command(1, 1.0);
    f(c);
    return c;
  };
  EXPECT_EQ(check.check(with([](auto& c) { c.stamp = -1.0; }), 1), Reject::out_of_range);
  EXPECT_EQ(check.check(with([](auto& c) { c.stamp = 1e30; }), 1), Reject::out_of_range);
  EXPECT_EQ(check.check(with([](auto& c) { c.v_s[0] = 1e30; }), 1), Reject::out_of_range);
  EXPECT_EQ(check.check(with([](auto& c) { c.rtt = -0.1; }), 1), Reject::out_of_range);
  EXPECT_EQ(check.check(with([](auto& c) { c.f_m[0] = 5e3; }), 1), Reject::out_of_range);
  EXPECT_FALSE(check.bound());  // nothing invalid binds the session
  EXPECT_EQ(check.check(command(1, 1.0), 1), Reject::none);
  // the limits are inclusive of what a robot can do: 10 m/s and 1 kN still pass
  EXPECT_EQ(check.check(with([](auto& c) {
                          c.seq = 2;
                          c.v_s[0] = 10.0;
                          c.f_m[0] = 1e3;
                          c.f_m[1] = 0.0;
                        }),
                        1),
            Reject::none);
}

TEST(SampleCheck, SeqAndStampMustNotGoBackAndTheFirstValidWriterBinds) {
  CommandCheck check;
  const std::uint64_t master = 11, other = 12;
  EXPECT_EQ(check.check(command(5, 1.0), master), Reject::none);
  EXPECT_EQ(check.check(command(5, 1.1), master), Reject::seq_back);  // a repeat
  EXPECT_EQ(check.check(command(4, 1.2), master), Reject::seq_back);  // reordered
  EXPECT_EQ(check.check(command(6, 0.5), master), Reject::stamp_back);
  EXPECT_EQ(check.check(command(100, 9.0), other), Reject::foreign_writer);  // even a valid one
  EXPECT_EQ(check.check(command(7, 1.3), master), Reject::none);             // the stream goes on
  EXPECT_EQ(check.counts().rejected(), 4u);
  EXPECT_EQ(check.counts().get(Reject::foreign_writer), 1u);
}

TEST(SampleCheck, FeedbackMayRepeatItsStepButNotGoBack) {
  FeedbackCheck check;
  imavm_msgs_EnvironmentFeedback f{};
  f.seq = 3;
  f.stamp = 0.15;
  f.echo_stamp = 0.05;
  f.F_final[0] = -1.0;
  EXPECT_EQ(check.check(f, 1), Reject::none);
  EXPECT_EQ(check.check(f, 1), Reject::none);  // the same control step, sent again next tick
  f.seq = 2;
  EXPECT_EQ(check.check(f, 1), Reject::seq_back);
  f.seq = 4;
  f.mode = 2;
  EXPECT_EQ(check.check(f, 1), Reject::out_of_range);
  f.mode = 1;
  f.F_final[1] = std::nan("");
  EXPECT_EQ(check.check(f, 1), Reject::non_finite);
  f.F_final[1] = 0.0;
  EXPECT_EQ(check.check(f, 2), Reject::foreign_writer);
  EXPECT_EQ(check.check(f, 1), Reject::none);
}

// Every floating-point field of a feedback sample, as a pointer to it.
std::vector<double*> fields(imavm_msgs_EnvironmentFeedback& f) {
  std::vector<double*> p = {&f.stamp,       &f.echo_stamp,        &f.echo_sent,       &f.hold,   &f.sent,
                            &f.forward_leg, &f.lambda_stagnation, &f.lambda_conflict, &f.d_lock, &f.alpha,
                            &f.sigma};
  for (double* a : {f.F_final, f.F_avoid, f.F_guide})
    for (int k = 0; k < 2; ++k) p.push_back(a + k);
  for (int k = 0; k < 3; ++k) p.push_back(f.leader_pose + k);
  return p;
}

TEST(SampleCheck, AFeedbackWithAnyNonFiniteFieldIsDropped) {
  FeedbackCheck check;
  imavm_msgs_EnvironmentFeedback good{};
  good.stamp = 1.0;
  const std::size_t n = fields(good).size();
  ASSERT_EQ(n, 20u);
  for (std::size_t i = 0; i < n; ++i) {
    imavm_msgs_EnvironmentFeedback f = good;
    *fields(f)[i] = std::nan("");
    EXPECT_EQ(check.check(f, 1), Reject::non_finite) << "field " << i;
    *fields(f)[i] = std::numeric_limits<double>::infinity();
    EXPECT_EQ(check.check(f, 1), Reject::non_finite) << "field " << i;
  }
  EXPECT_EQ(check.check(good, 1), Reject::none);
}

// The codec (codec.hpp): over 2000 seeded samples, a command survives encode and decode bit for
// bit, and so does the feedback, whose F_target comes back as the slave's HapticOutput::F_target_B
// (computed here by the haptic stage itself, in either mode).
TEST(Codec, CommandsAndFeedbackRoundTripExactly) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  HapticFeedback<double> haptic;
  for (int k = 0; k < 2000; ++k) {
    SlaveCommand<double> c;
    c.v_s = Vec2<double>(u(rng), u(rng));
    c.stamp = 10.0 + u(rng);
    c.telemetry.intent = Vec2<double>(u(rng), u(rng));
    c.telemetry.f_m = Vec2<double>(u(rng), u(rng));
    c.telemetry.rtt = std::abs(u(rng));
    c.telemetry.passivity_margin = u(rng);
    const imavm_msgs_OperatorCommand m = encode(c, std::uint64_t(k));
    EXPECT_EQ(m.seq, std::uint64_t(k));
    const SlaveCommand<double> back = decode(m);
    ASSERT_EQ(back.v_s, c.v_s);
    ASSERT_EQ(back.stamp, c.stamp);
    ASSERT_EQ(back.telemetry.intent, c.telemetry.intent);
    ASSERT_EQ(back.telemetry.f_m, c.telemetry.f_m);
    ASSERT_EQ(back.telemetry.rtt, c.telemetry.rtt);
    ASSERT_EQ(back.telemetry.passivity_margin, c.telemetry.passivity_margin);

    LeaderOutput<double> lo;
    lo.mode = k % 2 ? Mode::escape : Mode::assist;
    lo.haptic = haptic.update(lo.mode, Vec2<double>(u(rng), u(rng)), Vec2<double>(u(rng), u(rng)), u(rng));
    lo.lambda_stagnation = std::abs(u(rng));
    lo.sigma = 0.5 + 0.1 * u(rng);
    MasterFeedback<double> f;
    f.F = lo.haptic.F_final_B;
    f.F_target = lo.haptic.F_target_B;
    f.mode = lo.mode;
    f.echo_stamp = 5.0 + u(rng);
    f.leader.p_W = Vec2<double>(u(rng), u(rng));
    f.leader.theta = u(rng);
    const imavm_msgs_EnvironmentFeedback fm = encode(f, lo, std::uint64_t(k), 7.0);
    EXPECT_EQ(fm.lambda_stagnation, lo.lambda_stagnation);
    EXPECT_EQ(fm.sigma, lo.sigma);
    const MasterFeedback<double> fb = decode(fm);
    ASSERT_EQ(fb.F, f.F);
    ASSERT_EQ(fb.F_target, f.F_target) << "sample " << k;
    ASSERT_EQ(fb.mode, f.mode);
    ASSERT_EQ(fb.echo_stamp, f.echo_stamp);
    ASSERT_EQ(fb.leader.p_W, f.leader.p_W);
    ASSERT_EQ(fb.leader.theta, f.leader.theta);
    FeedbackCheck check;  // and what the codec writes, the check accepts
    EXPECT_EQ(check.check(fm, 1), Reject::none);
  }
}

// The state codec carries every robot up to the link's bound, and what it writes the check accepts.
TEST(Codec, StateCarriesEveryRobotUpToTheBound) {
  struct R {
    Vec3<double> pose, velocity;
    bool in_contact;
  };
  LeaderOutput<double> lo;
  lo.sigma = 0.7;
  lo.mode = Mode::escape;
  for (std::size_t n : {std::size_t(1), std::size_t(3), std::size_t(imavm_msgs_MAX_ROBOTS)}) {
    auto robot = [](std::size_t i) {
      const double x = double(i);
      return R{Vec3<double>(x, -x, 0.1 * x), Vec3<double>(0.5, 0.0, -0.1 * x), i % 2 == 1};
    };
    const imavm_msgs_FormationState st = encode_state(9, 2.5, lo, true, false, n, robot);
    ASSERT_EQ(st.robot_count, n);
    EXPECT_EQ(st.sigma, 0.7);
    EXPECT_EQ(st.mode, 1);
    EXPECT_TRUE(st.braking);
    for (std::size_t i = 0; i < n; ++i) {
      EXPECT_EQ(st.robots[i].pose[1], -double(i));
      EXPECT_EQ(st.robots[i].velocity[2], -0.1 * double(i));
      EXPECT_EQ(st.robots[i].in_contact, i % 2 == 1);
    }
    StateCheck check;
    EXPECT_EQ(check.check(st, 1), Reject::none);
  }
}

TEST(SampleCheck, StateCarriesOneToMaxRobotsOfFinitePoses) {
  StateCheck check;
  imavm_msgs_FormationState s{};
  s.seq = 1;
  s.t = 0.05;
  s.robot_count = 0;
  EXPECT_EQ(check.check(s, 1), Reject::out_of_range);
  s.robot_count = imavm_msgs_MAX_ROBOTS + 1;
  EXPECT_EQ(check.check(s, 1), Reject::out_of_range);
  s.robot_count = 3;
  s.robots[2].pose[1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(check.check(s, 1), Reject::non_finite);
  s.robots[2].pose[1] = 0.0;
  EXPECT_EQ(check.check(s, 1), Reject::none);
  s.robot_count = imavm_msgs_MAX_ROBOTS;  // the bound itself is valid
  s.seq = 2;
  EXPECT_EQ(check.check(s, 1), Reject::none);
}

TEST(SampleCheck, CountsAreJson) {
  CommandCheck check;
  check.check(command(1, 1.0), 1);
  check.check(command(1, 1.0), 2);
  // through the text, as the stats file is read
  const auto j = nlohmann::json::parse(reject_json(check.counts()).dump());
  ASSERT_EQ(j.size(), std::size_t(kRejectKinds)) << j;
  EXPECT_EQ(j.at("accepted"), 1) << j;
  EXPECT_EQ(j.at("foreign_writer"), 1) << j;
  for (const char* k : {"non_finite", "out_of_range", "seq_back", "stamp_back"}) EXPECT_EQ(j.at(k), 0) << k;
}

}  // namespace
}  // namespace imavm::dds
