// The checks every received sample passes before it reaches a mailbox (apps/dds/sample_check.hpp).
#include "dds/sample_check.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <limits>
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
