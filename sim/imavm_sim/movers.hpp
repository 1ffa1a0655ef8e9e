#pragma once
/// @file movers.hpp
/// Where the moving obstacles (world.obstacles[].motion, scenario.hpp's Motion) are at each
/// physics step: the ground truth the physics, the LiDARs and the metrics use. A path is a function
/// of time; a random walk is integrated step by step from its own random stream (the scenario's
/// seed and the obstacle's index), so adding walkers changes no other random input of a run.

#include <cstddef>
#include <random>
#include <vector>

#include "imavm_sim/scenario.hpp"

namespace imavm::sim {

class MoverTracks {
 public:
  explicit MoverTracks(const Scenario& sc);

  /// Moves every obstacle on to time t (>= the last t; a walk advances by the difference).
  void advance(double t);
  std::size_t size() const { return movers_.size(); }
  const V2& position(std::size_t k) const { return p_[k]; }
  const V2& velocity(std::size_t k) const { return v_[k]; }
  const MovingObstacle& mover(std::size_t k) const { return movers_[k]; }

  /// A path's position and velocity at time t (t < start: at its centre, at rest).
  static void path_state(const MovingObstacle& m, double t, V2& p, V2& v);

 private:
  std::vector<MovingObstacle> movers_;
  std::vector<V2> p_, v_;
  std::vector<double> heading_;
  std::vector<std::mt19937_64> rng_;
  double t_ = 0.0;
};

}  // namespace imavm::sim
