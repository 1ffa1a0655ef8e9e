#pragma once
// Scan fixtures shared by the core tests and benchmarks: an analytic 2-D ray caster that builds
// scans of segments and circles (so the core tests need no simulator), and a random-input sweep.

#include <Eigen/LU>
#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "imavm/imavm.hpp"

namespace imavm::test {

using V2 = Vec2<double>;
constexpr double kPi = 3.14159265358979323846;

struct Segment {
  V2 a, b;
};
struct Circle {
  V2 c;
  double r;
};

/// World description for the ray caster.
struct World {
  std::vector<Segment> segments;
  std::vector<Circle> circles;

  /// A U-shaped trap opening towards -x: back wall at x = x_back, arms of length `depth` at
  /// y = +-half_width.
  static World u_trap(double x_back, double half_width, double depth) {
    World w;
    w.segments.push_back({{x_back, -half_width}, {x_back, half_width}});
    w.segments.push_back({{x_back - depth, half_width}, {x_back, half_width}});
    w.segments.push_back({{x_back - depth, -half_width}, {x_back, -half_width}});
    return w;
  }
  /// A closed regular polygon ring of radius r around c.
  static World ring(V2 c, double r, int sides = 64) {
    World w;
    for (int i = 0; i < sides; ++i) {
      const double a0 = 2 * kPi * i / sides, a1 = 2 * kPi * (i + 1) / sides;
      w.segments.push_back({c + r * V2(std::cos(a0), std::sin(a0)), c + r * V2(std::cos(a1), std::sin(a1))});
    }
    return w;
  }

  /// The world mirrored about the x axis.
  World mirrored() const {
    World m;
    for (const auto& s : segments) m.segments.push_back({{s.a.x(), -s.a.y()}, {s.b.x(), -s.b.y()}});
    for (const auto& c : circles) m.circles.push_back({{c.c.x(), -c.c.y()}, c.r});
    return m;
  }

  double cast(V2 o, V2 d, double range_max) const {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& s : segments) {
      const V2 e = s.b - s.a;
      const double den = cross2(d, e);
      if (std::abs(den) < 1e-12) continue;
      const V2 w = s.a - o;
      const double t = cross2(w, e) / den;
      const double u = cross2(w, d) / den;
      if (t > 0 && u >= 0 && u <= 1) best = std::min(best, t);
    }
    for (const auto& c : circles) {
      const V2 m = o - c.c;
      const double b = m.dot(d), cc = m.squaredNorm() - c.r * c.r;
      const double disc = b * b - cc;
      if (disc < 0) continue;
      const double t = -b - std::sqrt(disc);
      if (t > 0) best = std::min(best, t);
    }
    return best < range_max ? best : std::numeric_limits<double>::infinity();
  }
};

/// A scan taken from pose (body-frame beams over [-pi, pi)).
struct Scan {
  std::vector<double> ranges;
  double angle_min = -kPi;
  double angle_increment = 0;
  double range_max = 5.0;
  ScanView<double> view() const {
    return {ranges.data(), ranges.size(), angle_min, angle_increment, range_max};
  }
};

inline Scan make_scan(const World& w, const Pose2<double>& pose, int beams = 360, double range_max = 5.0,
                      double fov = 2 * kPi) {
  Scan s;
  s.range_max = range_max;
  s.angle_increment = fov / beams;
  s.angle_min = -fov / 2;
  s.ranges.resize(std::size_t(beams));
  for (int i = 0; i < beams; ++i) {
    const double a = pose.theta + s.angle_min + i * s.angle_increment;
    s.ranges[std::size_t(i)] = w.cast(pose.p_W, V2(std::cos(a), std::sin(a)), range_max);
  }
  return s;
}

inline Pose2<double> pose(double x, double y, double th = 0) {
  Pose2<double> p;
  p.p_W = V2(x, y);
  p.theta = th;
  return p;
}

/// A random scene for the scan sweeps: three segments with ends in [-4, 4]^2 and a post centred
/// in [-3, 3]^2, radius 0.1 to 0.1 + r_span.
inline World random_walls_and_post(std::mt19937& rng, double r_span = 0.5) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), m01(0.0, 1.0);
  World w;
  for (int k = 0; k < 3; ++k) w.segments.push_back({V2(4 * u(rng), 4 * u(rng)), V2(4 * u(rng), 4 * u(rng))});
  w.circles.push_back({V2(3 * u(rng), 3 * u(rng)), 0.1 + r_span * m01(rng)});
  return w;
}

/// The corners of a rectangle of half extents (hx, hy) at pose q, counter-clockwise.
inline std::array<V2, 4> footprint_corners(const Pose2<double>& q, double hx, double hy) {
  const V2 ax(std::cos(q.theta), std::sin(q.theta)), ay(-ax.y(), ax.x());
  return {q.p_W + hx * ax + hy * ay, q.p_W - hx * ax + hy * ay, q.p_W - hx * ax - hy * ay,
          q.p_W + hx * ax - hy * ay};
}

/// A robot's footprint added to the world as its four sides (a teammate the scan sees).
inline void add_footprint(World& w, const Pose2<double>& q, double hx, double hy) {
  const auto c = footprint_corners(q, hx, hy);
  for (std::size_t k = 0; k < 4; ++k) w.segments.push_back({c[k], c[(k + 1) % 4]});
}

/// Values for random sweeps, with NaN, +-Inf, zero, tiny and huge magnitudes mixed in.
class Sweep {
 public:
  explicit Sweep(unsigned seed) : rng_(seed) {}
  double value(double scale = 1.0) {
    const int k = int(pick_(rng_));
    switch (k) {
      case 0:
        return std::numeric_limits<double>::quiet_NaN();
      case 1:
        return std::numeric_limits<double>::infinity();
      case 2:
        return -std::numeric_limits<double>::infinity();
      case 3:
        return 0.0;
      case 4:
        return 1e-12 * normal_(rng_);
      case 5:
        return 1e6 * normal_(rng_);
      default:
        return scale * normal_(rng_);
    }
  }
  double finite(double scale = 1.0) { return scale * normal_(rng_); }
  double uniform(double lo, double hi) { return std::uniform_real_distribution<double>(lo, hi)(rng_); }
  V2 vec(double scale = 1.0) { return V2(value(scale), value(scale)); }
  std::mt19937& rng() { return rng_; }

 private:
  std::mt19937 rng_;
  std::uniform_int_distribution<int> pick_{0, 19};
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace imavm::test
