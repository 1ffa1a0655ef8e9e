// The early_intent stage (early_intent.hpp): a lean given before the obstacle is in range picks the
// side Eq. (19) takes when it comes into range.
#include "imavm/shaping/early_intent.hpp"

#include <random>

#include "imavm/shaping/modulation.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

using MP = ModulationParams<double>;

V2 rotated(const V2& v, double a) {
  return V2(std::cos(a) * v.x() - std::sin(a) * v.y(), std::sin(a) * v.x() + std::cos(a) * v.y());
}

// Over 5000 seeded command histories (a cruise in any direction with small wobble, a lean of any
// size to either side, a wait): the side remembered is the one the lean asks for (the tangent of
// Eq. (19) turns the way of the lean: a lean to the left, counter-clockwise, gives k_chi = -1
// against an obstacle ahead) exactly when the lean's sine exceeds delta_hyst and the wait is
// within intent_memory; it does not depend on the direction of the cruise (the history turned
// through any angle remembers the same side), the mirrored history remembers the other side, and
// the return from a lean is not a lean the other way.
TEST(EarlyIntent, RemembersTheSideOfALeanBeyondDeltaHystWithinTheMemory) {
  const MP p;
  const double dt = 0.05;
  std::mt19937_64 rng(19);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int remembered = 0, none = 0;
  for (int trial = 0; trial < 5000; ++trial) {
    const double heading = 6.283 * u(rng), turn = 6.283 * u(rng);
    const double lean = (u(rng) < 0.5 ? -1 : 1) * std::asin(std::min(0.95, 2.5 * p.delta_hyst * u(rng)));
    const double wobble = 0.3 * std::asin(p.delta_hyst);
    const int wait = int(140 * u(rng));
    std::vector<V2> history;
    for (int i = 0; i < 40; ++i) history.push_back(rotated(V2(1, 0), heading + wobble * (2 * u(rng) - 1)));
    for (int i = 0; i < 8; ++i) history.push_back(rotated(V2(1, 0), heading + lean));
    for (int i = 0; i < wait; ++i) history.push_back(rotated(V2(1, 0), heading));
    auto side_of = [&](double angle, double mirror) {
      EarlyIntent<double> e(p.delta_hyst, p.intent_memory, dt);
      for (const V2& c : history) {
        e.tick();
        V2 v = rotated(c, angle);
        if (mirror < 0) v.y() = -v.y();
        e.observe(v);
      }
      return e.take();
    };
    const int k = side_of(0.0, 1);
    // the lean against the cruise's average, whose wobble averages out
    const bool beyond = std::abs(std::sin(lean)) > p.delta_hyst + wobble;
    const bool below = std::abs(std::sin(lean)) < p.delta_hyst - wobble;
    const bool recent = (wait + 0.5) * dt < p.intent_memory;
    const bool old = (wait - 0.5) * dt > p.intent_memory + 8 * dt;
    if (beyond && recent) {
      ASSERT_EQ(k, lean > 0 ? -1 : 1) << "trial " << trial;
      ++remembered;
    }
    if (below || old) {
      ASSERT_EQ(k, 0) << "trial " << trial;
      ++none;
    }
    ASSERT_EQ(side_of(turn, 1), k) << "trial " << trial;
    ASSERT_EQ(side_of(0.0, -1), -k) << "trial " << trial;
  }
  EXPECT_GT(remembered, 1000);
  EXPECT_GT(none, 1000);
}

// Taken once: the side is forgotten when the obstacle comes into range, and by forget().
TEST(EarlyIntent, ASideIsTakenOnceAndForgotten) {
  const MP p;
  EarlyIntent<double> e(p.delta_hyst, p.intent_memory, 0.05);
  for (int i = 0; i < 40; ++i) e.tick(), e.observe(V2(1, 0));
  e.tick();
  e.observe(V2(std::cos(0.5), std::sin(0.5)));
  EXPECT_EQ(e.take(), -1);
  EXPECT_EQ(e.take(), 0);
  e.tick();
  e.observe(V2(std::cos(0.5), -std::sin(0.5)));
  e.forget();
  EXPECT_EQ(e.take(), 0);
}

// The early_intent stage: a lean given before the obstacle is in range chooses the side of the
// next obstacle (the same k_chi a lean in range would give), mirrored leans give mirrored sides,
// the return from a lean is not a lean the other way, and an old lean is forgotten. Without the
// stage (Eq. (19) as printed) no lean out of range chooses anything.
TEST(EarlyIntent, ALeanBeforeTheObstacleChoosesItsSide) {
  MP p;
  const double dt = 0.05;
  const V2 n_ahead(-1, 0);  // the obstacle's normal once it is in range, straight ahead
  auto run = [&](double lat, int wait_steps, bool early = true) {
    ChiralitySelector<double> c(p, dt, early);
    for (int i = 0; i < 40; ++i) c.update(n_ahead, V2(0.5, 0.0), false);  // cruising
    for (int i = 0; i < 10; ++i) c.update(n_ahead, V2(0.5, lat), false);  // a 0.5 s lean
    for (int i = 0; i < wait_steps; ++i) c.update(n_ahead, V2(0.5, 0.0), false);
    return c.update(n_ahead, V2(0.5, 0.0), true);  // engages, command straight
  };
  // what Eq. (19) gives for the same lean in range
  auto in_range = [&](double lat) {
    ChiralitySelector<double> c(p, dt);
    c.update(n_ahead, V2(0.5, 0.0), true);
    return c.update(n_ahead, V2(0.5, lat), true);
  };
  for (double lat : {0.25, -0.25, 0.4, -0.4}) {
    EXPECT_EQ(run(lat, 20), in_range(lat)) << lat;           // 1 s later
    EXPECT_EQ(run(lat, 80), in_range(lat)) << lat;           // 4 s later: still within intent_memory
    EXPECT_EQ(run(lat, 20), -run(-lat, 20)) << lat;          // mirror symmetry
    EXPECT_EQ(run(lat, 200), p.initial_k_chi) << lat;        // 10 s later: forgotten
    EXPECT_EQ(run(lat, 20, false), p.initial_k_chi) << lat;  // without the stage: Eq. (19) alone
  }
  // a lean below delta_hyst is not a lean
  EXPECT_EQ(run(-0.05, 20), p.initial_k_chi);
  EXPECT_EQ(run(0.05, 20), p.initial_k_chi);
}

}  // namespace
}  // namespace imavm::test
