// The progress stage (progress.hpp): the leader's net-progress index.
#include "imavm/deadlock/progress.hpp"

#include <random>
#include <vector>

#include "test_util.hpp"

namespace imavm::test {
namespace {

using DP = DeadlockParams<double>;

TEST(Progress, ChatteringInPlaceIsNoProgressWhereStagnationSeesMotion) {
  DP p;
  const double dt = 0.05;
  ProgressMonitor<double> chatter(p, dt), moving(p, dt), back(p, dt), idle(p, dt);
  StagnationMonitor<double> chatter_stag(p, dt);
  const V2 cmd(0.5 * dt, 0.0);
  for (int k = 0; k < 200; ++k) {
    const V2 c(0.15 * std::sin(0.8 * k), 0.2 * std::sin(0.5 * k));  // a few cm per step, going nowhere
    chatter.update(c, cmd);
    chatter_stag.update(c, cmd.norm());
    moving.update(V2(0.5 * dt * k, 0.02 * std::sin(0.3 * k)), cmd);
    back.update(V2(-0.2 * dt * k, 0.0), cmd);
    idle.update(V2::Zero(), V2::Zero());
  }
  EXPECT_GT(chatter.lambda(), 0.95);
  EXPECT_LT(chatter_stag.lambda(), 0.5);  // what Eqs. (24)-(25) alone see
  EXPECT_LT(moving.lambda(), 1e-3);
  EXPECT_EQ(back.lambda(), 1.0);
  EXPECT_EQ(idle.lambda(), 0.0);
}

// lambda_progress is the conflict function of Eqs. (28)-(30) of the net displacement against the
// commanded path over the window: over 3000 seeded windows (any direction, speed, achieved share
// from backwards to beyond the command, a wobble across the way, a varying command), from the
// first step the index equals conflict_index(c, P(t) - P(t - T_p)) with c the command summed
// over the periods since P(t - T_p), and it is 0 while less than min_progress_path was commanded.
TEST(Progress, IsTheConflictFunctionOfTheNetDisplacementOverTheWindow) {
  std::mt19937 rng(31);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double dt = 0.05;
  for (int trial = 0; trial < 3000; ++trial) {
    DP p;
    p.t_progress = 1.0 + 6.0 * u(rng);
    p.min_progress_path = 0.2 + 2.0 * u(rng);
    ProgressMonitor<double> m(p, dt);
    const std::size_t window = StagnationMonitor<double>::window_samples(p.t_progress, dt) + 1;
    const double phi = 2 * kPi * u(rng), speed = 0.05 + 0.6 * u(rng), share = -0.5 + 2.0 * u(rng);
    const V2 dir(std::cos(phi), std::sin(phi)), across(-dir.y(), dir.x());
    std::vector<V2> pos, cmd;
    V2 at(4 * u(rng) - 2, 4 * u(rng) - 2);
    const int steps = int(window) + 1 + int(u(rng) * 40);
    for (int k = 0; k < steps; ++k) {
      const V2 c = (speed * (0.7 + 0.6 * u(rng)) * dt) * dir;
      at += share * c + (0.02 * (u(rng) - 0.5)) * across;
      pos.push_back(at);
      cmd.push_back(c);
      const double got = m.update(at, c);
      const std::size_t n = std::min(pos.size(), window);
      V2 sum = V2::Zero();
      double path = 0;
      for (std::size_t j = pos.size() - n + 1; j < pos.size(); ++j) {  // the commands after the oldest
        sum += cmd[j];
        path += cmd[j].norm();
      }
      if (path < p.min_progress_path) {
        ASSERT_EQ(got, 0.0) << "trial " << trial << " step " << k;
        continue;
      }
      const double want = conflict_index(sum, V2(pos.back() - pos[pos.size() - n]), 0.0);
      ASSERT_NEAR(got, want, 1e-9) << "trial " << trial << " step " << k << " share " << share;
    }
  }
}

}  // namespace
}  // namespace imavm::test
