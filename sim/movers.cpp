#include "imavm_sim/movers.hpp"

#include <algorithm>
#include <cmath>

namespace imavm::sim {

MoverTracks::MoverTracks(const Scenario& sc)
    : movers_(sc.movers),
      p_(sc.movers.size()),
      v_(sc.movers.size(), V2::Zero()),
      heading_(sc.movers.size(), 0.0) {
  for (std::size_t k = 0; k < movers_.size(); ++k) {
    p_[k] = movers_[k].shape.center;
    rng_.emplace_back(mix_seed(sc.seed, 0x3A1C0000u + movers_[k].index));
    std::uniform_real_distribution<double> u(-pi<double>(), pi<double>());
    heading_[k] = u(rng_.back());
  }
  advance(0.0);
}

void MoverTracks::path_state(const MovingObstacle& m, double t, V2& p, V2& v) {
  const Motion& mo = m.motion;
  p = m.shape.center;
  v = V2::Zero();
  double s = mo.speed * std::max(0.0, t - mo.start);  // arc length travelled
  if (!(s > 0.0)) return;
  // the legs: centre -> waypoints[0] -> ... (-> centre with loop)
  const std::size_t legs = mo.waypoints.size() + (mo.loop ? 1 : 0);
  auto node = [&](std::size_t i) {
    return i == 0 || i > mo.waypoints.size() ? m.shape.center : mo.waypoints[i - 1];
  };
  double length = 0.0;
  for (std::size_t i = 0; i < legs; ++i) length += (node(i + 1) - node(i)).norm();
  if (!(length > 0.0)) return;
  if (mo.loop) {
    s = std::fmod(s, length);
  } else if (s >= length) {
    p = node(legs);
    return;
  }
  for (std::size_t i = 0; i < legs; ++i) {
    const V2 a = node(i), d = node(i + 1) - a;
    const double l = d.norm();
    if (s <= l && l > 0.0) {
      p = a + (s / l) * d;
      v = (mo.speed / l) * d;
      return;
    }
    s -= l;
  }
  p = node(legs);
}

void MoverTracks::advance(double t) {
  const double dt = std::max(0.0, t - t_);
  t_ = std::max(t_, t);
  for (std::size_t k = 0; k < movers_.size(); ++k) {
    const MovingObstacle& m = movers_[k];
    if (m.motion.kind == Motion::Kind::path) {
      path_state(m, t_, p_[k], v_[k]);
      continue;
    }
    // walk: the heading diffuses, the position follows it, reflected at the area's edges
    const Motion& mo = m.motion;
    if (t_ <= mo.start || !(dt > 0.0)) {
      v_[k] = t_ <= mo.start ? V2::Zero() : v_[k];
      continue;
    }
    std::normal_distribution<double> n(0.0, 1.0);
    heading_[k] = wrap_angle(heading_[k] + mo.turn * std::sqrt(dt) * n(rng_[k]));
    V2 u(std::cos(heading_[k]), std::sin(heading_[k]));
    V2 p = p_[k] + mo.speed * dt * u;
    for (int a = 0; a < 2; ++a) {
      if (p(a) < mo.area_lo(a)) {
        p(a) = 2 * mo.area_lo(a) - p(a);
        u(a) = -u(a);
      } else if (p(a) > mo.area_hi(a)) {
        p(a) = 2 * mo.area_hi(a) - p(a);
        u(a) = -u(a);
      }
      p(a) = std::clamp(p(a), mo.area_lo(a), mo.area_hi(a));
    }
    heading_[k] = std::atan2(u.y(), u.x());
    p_[k] = p;
    v_[k] = mo.speed * u;
  }
}

}  // namespace imavm::sim
