// “A follower remembers what a teammate hides” (obstacle_memory.hpp): a robot remembers the obstacle returns
// it has seen, gives back those a teammate now hides, and forgets those a beam passes through or not seen for
// `time`.
#include "imavm/perception/obstacle_memory.hpp"

#include <array>
#include <cstdio>
#include <map>
#include <random>
#include <tuple>

#include "test_util.hpp"

using namespace imavm;
using namespace imavm::test;

namespace {

PointBuffer<double> points_of(const ScanView<double>& s, const Pose2<double>& at) {
  PointBuffer<double> out(s.count);
  EXPECT_EQ(scan_to_points(s, at, out), Status::ok);
  return out;
}

// The range of the beam of scan s (taken at `at`) nearest the direction of p, or of a neighbour.
double beam_range(const Scan& s, const Pose2<double>& at, const V2& p, int offset = 0) {
  const long n = long(s.ranges.size());
  long i = ObstacleMemory<double>::beam_index(s.view(), at, p - at.p_W, 1.0 / s.angle_increment) + offset;
  i = ((i % n) + n) % n;
  return s.ranges[std::size_t(i)];
}

}  // namespace

// 2000 random scenes: walls and a post seen from a pose, then a teammate steps in front (its
// returns dropped by the team filter, as the followers have them). Every remembered point is a
// return seen before, never made up; every earlier return now behind the teammate (its beam stops
// short of it) is given back; and once the walls are gone, nothing in open view is given back: what
// is left of the memory lies behind the teammate. Without a sighting for `time`, all is forgotten.
TEST(ObstacleMemory, RecallsWhatATeammateHidesAndForgetsWhatIsSeenThrough) {
  std::mt19937 rng(65);
  std::uniform_real_distribution<double> u(-1.0, 1.0), m01(0.0, 1.0);
  TeamFilter<double> team(360);
  long hidden = 0, recalled = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    ObstacleMemoryParams<double> mp;
    mp.cell = 0.05 + 0.1 * m01(rng);
    mp.time = 5.0;
    ObstacleMemory<double> memory(mp);
    const World walls = random_walls_and_post(rng, 0.4);
    const Pose2<double> self = pose(0.3 * u(rng), 0.3 * u(rng), kPi * u(rng));
    const double bearing = kPi * u(rng), dist = 0.7 + 0.8 * m01(rng);
    const Pose2<double> mate =
        pose(self.p_W.x() + dist * std::cos(bearing), self.p_W.y() + dist * std::sin(bearing), kPi * u(rng));
    // 1. the walls in full view
    const Scan s1 = make_scan(walls, self, 360, 5.0);
    const PointBuffer<double> seen1 = points_of(s1.view(), self);
    memory.update(s1.view(), self, seen1, 0.05);
    ASSERT_EQ(memory.recalled().size(), 0u) << trial;  // all of it is in view
    // 2. the teammate in front of part of them
    World with_mate = walls;
    add_footprint(with_mate, mate, kHalfLength, kHalfWidth);
    const Scan s2 = make_scan(with_mate, self, 360, 5.0);
    const ScanView<double> f2 = team.apply(s2.view(), self, &mate, 1, {kHalfLength, kHalfWidth, 0.05});
    const PointBuffer<double> seen2 = points_of(f2, self);
    memory.update(s2.view(), self, seen2, 0.05);
    const PointBuffer<double>& r2 = memory.recalled();
    auto nearest = [](const PointBuffer<double>& b, const V2& p) {
      double best = std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < b.size(); ++i) best = std::min(best, (b[i] - p).norm());
      return best;
    };
    for (std::size_t i = 0; i < r2.size(); ++i)
      ASSERT_LT(nearest(seen1, r2[i]), 1e-12) << trial << ": a point never seen";
    for (std::size_t i = 0; i < seen1.size(); ++i) {
      const V2& p = seen1[i];
      const double d = (p - self.p_W).norm();
      if (beam_range(s2, self, p) >= d - mp.cell) continue;  // not behind the teammate
      ++hidden;
      // its cell is held: given back, or seen now (another return in the cell)
      EXPECT_LT(std::min(nearest(r2, p), nearest(seen2, p)), mp.cell * std::sqrt(2.0))
          << trial << ": a hidden return forgotten";
    }
    recalled += long(r2.size());
    // 3. the walls gone, the teammate still there: only what it hides may be left
    World mate_only;
    add_footprint(mate_only, mate, kHalfLength, kHalfWidth);
    const Scan s3 = make_scan(mate_only, self, 360, 5.0);
    const ScanView<double> f3 = team.apply(s3.view(), self, &mate, 1, {kHalfLength, kHalfWidth, 0.05});
    memory.update(s3.view(), self, points_of(f3, self), 0.05);
    const PointBuffer<double>& r3 = memory.recalled();
    for (std::size_t i = 0; i < r3.size(); ++i) {
      const double d = (r3[i] - self.p_W).norm();
      bool behind = false;  // some beam of the three nearest stops short of it
      for (int o = -1; o <= 1; ++o) behind = behind || beam_range(s3, self, r3[i], o) <= d + mp.cell;
      EXPECT_TRUE(behind) << trial << ": a point in open view kept";
    }
    // 4. far away, nothing seen: forgotten after `time`
    const Pose2<double> away = pose(100, 100);
    const Scan empty = make_scan(World{}, away, 360, 5.0);
    const PointBuffer<double> none = points_of(empty.view(), away);
    ASSERT_EQ(memory.size(), r3.size()) << trial;  // what it holds is what it gives back
    for (int k = 0; k < 90; ++k) memory.update(empty.view(), away, none, 0.05);  // 4.6 s unseen
    EXPECT_EQ(memory.size(), r3.size()) << trial;
    for (int k = 0; k < 20; ++k) memory.update(empty.view(), away, none, 0.05);  // 5.6 s
    EXPECT_EQ(memory.size(), 0u) << trial;
    EXPECT_EQ(memory.recalled().size(), 0u) << trial;
  }
  std::printf("hidden returns %ld, given back %ld\n", hidden, recalled);
  EXPECT_GT(hidden, 2000 * 5);  // the scenes do hide returns (several per scene)
  EXPECT_GT(recalled, 2000 * 5);
}

// The table (open addressing, deletion by backward shift) against a model kept in a std::map:
// 300 runs of 200 updates, each with random returns in a small area (many per cell, cells coming
// and going) and a random scan that sees through some. The same points are held and given back.
TEST(ObstacleMemory, MatchesAModelOfItsRules) {
  std::mt19937 rng(650);
  std::uniform_real_distribution<double> u(-1.0, 1.0), m01(0.0, 1.0);
  for (int run = 0; run < 300; ++run) {
    ObstacleMemoryParams<double> mp;
    mp.cell = 0.2;
    mp.time = 0.5 + 2 * m01(rng);
    mp.capacity = run % 3 == 0 ? 40 : 4096;  // a full table too
    ObstacleMemory<double> memory(mp);
    struct Entry {
      V2 p;
      double t;
    };
    std::map<std::pair<long, long>, Entry> model;
    double now = 0;
    for (int step = 0; step < 200; ++step) {
      const Pose2<double> at = pose(0.5 * u(rng), 0.5 * u(rng), kPi * u(rng));
      Scan s;
      s.range_max = 5.0;
      s.angle_increment = 2 * kPi / 64;
      s.angle_min = -kPi;
      s.ranges.resize(64);
      for (double& r : s.ranges)
        r = m01(rng) < 0.2 ? std::numeric_limits<double>::infinity() : 0.3 + 4 * m01(rng);
      PointBuffer<double> seen(50);
      const int k = int(m01(rng) * 50);
      for (int i = 0; i < k; ++i) seen.push(V2(3 * u(rng), 3 * u(rng)));
      memory.update(s.view(), at, seen, 0.05);
      // the model
      now += 0.05;
      for (std::size_t i = 0; i < seen.size(); ++i) {
        const auto key =
            std::make_pair(long(std::floor(seen[i].x() / mp.cell)), long(std::floor(seen[i].y() / mp.cell)));
        auto it = model.find(key);
        if (it != model.end())
          it->second = {seen[i], now};
        else if (model.size() < mp.capacity)
          model[key] = {seen[i], now};
      }
      std::vector<std::tuple<double, double>> want, got;
      for (auto it = model.begin(); it != model.end();) {
        const Entry& e = it->second;
        bool forget = false;
        if (e.t != now) {
          forget = now - e.t > mp.time;
          const double d = (e.p - at.p_W).norm();
          if (!forget && d < s.range_max) {
            forget = true;
            for (int o = -1; o <= 1; ++o) {
              const double r = beam_range(s, at, e.p, o);
              forget = forget && (!(r < s.range_max) || r > d + mp.cell);
            }
          }
        }
        if (forget) {
          it = model.erase(it);
          continue;
        }
        if (e.t != now) want.emplace_back(e.p.x(), e.p.y());
        ++it;
      }
      const PointBuffer<double>& r = memory.recalled();
      for (std::size_t i = 0; i < r.size(); ++i) got.emplace_back(r[i].x(), r[i].y());
      std::sort(want.begin(), want.end());
      std::sort(got.begin(), got.end());
      ASSERT_EQ(got, want) << "run " << run << " step " << step;
      ASSERT_EQ(memory.size(), model.size()) << "run " << run << " step " << step;
      ASSERT_LE(memory.size(), mp.capacity);
    }
  }
}

// The bearing behind the beam index: within 2e-6 rad of std::atan2 in every direction (10^6
// random ones, and the axes), a fifth of a thousandth of a beam of a 360-beam scan.
TEST(ObstacleMemory, ItsBearingIsAtan2) {
  std::mt19937 rng(6502);
  std::uniform_real_distribution<double> u(-kPi, kPi), s(-12.0, 3.0);
  double worst = 0;
  for (int k = 0; k < 1000000; ++k) {
    const double a = u(rng), r = std::pow(10.0, s(rng));
    const double y = r * std::sin(a), x = r * std::cos(a);
    worst =
        std::max(worst, std::abs(wrap_angle(ObstacleMemory<double>::fast_atan2(y, x) - std::atan2(y, x))));
  }
  for (const auto& [y, x] :
       std::vector<std::pair<double, double>>{{0, 1}, {1, 0}, {0, -1}, {-1, 0}, {1, 1}, {-1, -1}})
    worst =
        std::max(worst, std::abs(wrap_angle(ObstacleMemory<double>::fast_atan2(y, x) - std::atan2(y, x))));
  EXPECT_LT(worst, 2e-6);
  EXPECT_EQ(ObstacleMemory<double>::fast_atan2(0.0, 0.0), 0.0);
}

TEST(ObstacleMemory, NoMemoryWithTimeZeroAndBadParamsThrow) {
  ObstacleMemoryParams<double> mp;
  mp.time = 0;
  ObstacleMemory<double> memory(mp);
  const Pose2<double> at = pose(0, 0);
  World w;
  w.segments.push_back({{1, -1}, {1, 1}});
  const Scan s = make_scan(w, at, 360, 5.0);
  const PointBuffer<double> seen = points_of(s.view(), at);
  memory.update(s.view(), at, seen, 0.05);
  const Scan none = make_scan(World{}, pose(50, 50), 360, 5.0);
  memory.update(none.view(), pose(50, 50), PointBuffer<double>(1), 0.05);
  EXPECT_EQ(memory.size(), 0u);
  EXPECT_EQ(memory.recalled().size(), 0u);
  ObstacleMemoryParams<double> bad;
  bad.cell = -0.1;
  EXPECT_THROW(bad.validate(), Error);
  bad = {};
  bad.time = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(bad.validate(), Error);
  bad = {};
  bad.capacity = 0;
  EXPECT_THROW(bad.validate(), Error);
}
