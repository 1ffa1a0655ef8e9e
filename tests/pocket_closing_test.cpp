// The pocket_closing stage (pocket_closing.hpp): pockets whose mouth is narrower than pocket_width
// are closed in the pass of Eq. (14).
#include "imavm/perception/pocket_closing.hpp"

#include <random>

#include "imavm/perception/virtual_linking.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

V2 turned(const V2& v, double a) {
  return V2(std::cos(a) * v.x() - std::sin(a) * v.y(), std::sin(a) * v.x() + std::cos(a) * v.y());
}

bool segments_cross(const V2& a, const V2& b, const V2& c, const V2& d) {
  const double d1 = cross2(V2(b - a), V2(c - a)), d2 = cross2(V2(b - a), V2(d - a));
  const double d3 = cross2(V2(d - c), V2(a - c)), d4 = cross2(V2(d - c), V2(b - c));
  return d1 * d2 < 0 && d3 * d4 < 0;
}

// A U-trap mouth narrower than pocket_width is closed when seen from outside; a
// corridor of the same width (open at the far end) is not.
TEST(PocketClosing, ClosesAUTrapMouthButNotACorridor) {
  VirtualLinkingParams<double> p;
  p.pocket_width = 2.6;
  auto mouth_points = [&](const World& w, double x_lip) {
    const auto s = make_scan(w, pose(2.0, 0.0), 360);
    PointBuffer<double> pts(4096), aug(16384);
    scan_to_points(s.view(), pose(2.0, 0.0), pts);
    EXPECT_EQ(link_points(pts, true, p, aug, V2(2.0, 0.0)), Status::ok);
    int across = 0;
    for (std::size_t i = 0; i < aug.size(); ++i)
      if (std::abs(aug[i].x() - x_lip) < 0.15 && std::abs(aug[i].y()) < 1.0) ++across;
    return across;
  };
  const World trap = World::u_trap(6.0, 1.2, 2.0);  // mouth 2.4 m at x = 4
  EXPECT_GT(mouth_points(trap, 4.0), 20);
  World corridor;
  corridor.segments.push_back({{4.0, 1.2}, {12.0, 1.2}});
  corridor.segments.push_back({{4.0, -1.2}, {12.0, -1.2}});
  EXPECT_EQ(mouth_points(corridor, 4.0), 0);
  // a mouth wider than pocket_width stays open
  EXPECT_EQ(mouth_points(World::u_trap(6.0, 1.5, 2.0), 4.0), 0);
}
// Over 1500 seeded U-traps (mouth 1.0-3.2 m wide, 2.7-3.2 m deep, turned through any angle, seen
// from 0.8-1.3 m in front of the mouth) and as many corridors of the same width open at the far
// end, with pocket_width = 2.6 m: a link crosses the way from the sensor into the pocket exactly
// when the mouth is narrower than pocket_width (each side kept 5 cm clear of it), never in a
// corridor, and never without the stage; the stage only appends to Eq. (14)'s P_aug (the output
// without it is a prefix of the output with it); and the mirrored scene gives the same verdict
// and as many points.
TEST(PocketClosing, ClosesExactlyTheMouthsNarrowerThanPocketWidth) {
  std::mt19937_64 rng(14);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  VirtualLinkingParams<double> with;
  with.pocket_width = 2.6;
  VirtualLinkingParams<double> without = with;
  without.pocket_width = 0;
  PointBuffer<double> pts(4096), aug(16384), aug0(16384), pts_m(4096), aug_m(16384);
  LinkScratch<double> scratch(4096), scratch0(4096), scratch_m(4096);
  int closed = 0, open = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    const bool corridor = trial % 2 == 1;
    const double h = 0.5 + 1.1 * u(rng), depth = 2.7 + 0.5 * u(rng), d0 = 0.8 + 0.5 * u(rng);
    const double turn = 6.283 * u(rng), y0 = 0.8 * (u(rng) - 0.5) * std::min(h, 1.0);
    if (std::abs(2 * h - with.pocket_width) < 0.05) continue;
    const double x_back = depth + d0;  // the sensor at the origin, the mouth at x = d0
    World w;
    const V2 a0(d0, h), a1(x_back, h), b0(d0, -h), b1(x_back, -h);
    w.segments.push_back({turned(a0, turn), turned(corridor ? V2(20, h) : a1, turn)});
    w.segments.push_back({turned(b0, turn), turned(corridor ? V2(20, -h) : b1, turn)});
    if (!corridor) w.segments.push_back({turned(b1, turn), turned(a1, turn)});
    const V2 inside = turned(V2(d0 + 0.5 * depth, 0.0), turn);  // mid-way into the pocket
    const V2 sensor = turned(V2(0.0, y0), turn);
    const Pose2<double> me_turned = pose(sensor.x(), sensor.y());
    auto link = [&](const World& world, const Pose2<double>& at, const VirtualLinkingParams<double>& p,
                    PointBuffer<double>& points, PointBuffer<double>& out, LinkScratch<double>& sc) {
      const Scan scan = make_scan(world, at, 360);
      scan_to_points(scan.view(), at, points);
      EXPECT_EQ(link_points(points, true, p, out, at.p_W, sc), Status::ok);
    };
    auto crossing = [&](const LinkScratch<double>& sc, const V2& from, const V2& to) {
      for (std::size_t i = 0; i < sc.links; ++i)
        if (segments_cross(sc.link_from[i], sc.link_to[i], from, to)) return true;
      return false;
    };
    link(w, me_turned, with, pts, aug, scratch);
    link(w, me_turned, without, pts, aug0, scratch0);
    const bool shut = crossing(scratch, sensor, inside);
    ASSERT_EQ(shut, !corridor && 2 * h < with.pocket_width) << "trial " << trial << " h " << h;
    ASSERT_FALSE(crossing(scratch0, sensor, inside)) << "trial " << trial;
    ASSERT_GE(aug.size(), aug0.size()) << "trial " << trial;
    for (std::size_t i = 0; i < aug0.size(); ++i)
      ASSERT_EQ(aug[i], aug0[i]) << "trial " << trial << " point " << i;
    (shut ? closed : open)++;
    // the mirrored scene (about the world's x axis)
    const World m = w.mirrored();
    const Pose2<double> me_m = pose(sensor.x(), -sensor.y());
    link(m, me_m, with, pts_m, aug_m, scratch_m);
    ASSERT_EQ(crossing(scratch_m, me_m.p_W, V2(inside.x(), -inside.y())), shut) << "trial " << trial;
    ASSERT_EQ(aug_m.size(), aug.size()) << "trial " << trial;
  }
  EXPECT_GT(closed, 400);
  EXPECT_GT(open, 1500);
}

}  // namespace
}  // namespace imavm::test
