#include "imavm_sim/run_metrics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "imavm_sim/shortest_path.hpp"

namespace imavm::sim {

RunMetrics::RunMetrics(const Scenario& sc, const RobotModel& model, PhysicsWorld& world)
    : sc_(sc),
      world_(world),
      clearance_(sc, model),
      n_(1 + sc.follower_offsets.size()),
      footprint_radius_(0.5 * std::hypot(model.length, model.width)),
      stop_at_(sc.duration),
      f_err_(n_, 0.0),
      in_collision_(n_, false),
      obstacle_contact_(n_, false),
      pair_contact_(n_ * n_, false),
      mover_contact_(n_ * sc.movers.size(), false),
      last_v_(n_, V2::Zero()),
      progress_(std::size_t(std::lround(10.0 * sc.control_rate)) + 1, sc.leader_pose.p_W),
      last_leader_(sc.leader_pose.p_W) {
  const double inf = std::numeric_limits<double>::infinity();
  sum_.scenario = sc.name;
  sum_.controller = sc.controller.name;
  sum_.min_clearance_m = sum_.min_clearance_leader_m = sum_.min_clearance_followers_m =
      sum_.min_robot_separation_m = sum_.min_clearance_moving_m = inf;
  if (sc.has_goal) {
    ShortestPathParams sp;
    sp.radius = 0.5 * model.width;  // single file: the narrowest way one robot fits
    // to the goal circle: the path to its centre less its radius (the circle is free)
    sum_.shortest_path_m =
        std::max(0.0, shortest_path(sc.obstacles, sc.leader_pose.p_W, sc.goal, sp).length_m - sc.goal_radius);
  }
}

double RunMetrics::control_tick(const Tick& k) {
  sum_.escape_activations = k.escape_activations;
  for (std::size_t i = 1; i < n_; ++i) {
    f_err_[i] = (k.slots[i - 1] - k.poses[i].head<2>()).norm();
    formation_sq_ += f_err_[i] * f_err_[i];
    ++formation_samples_;
  }
  const double min_c = update_contacts(k.t, k.poses, k.v_cmd, k.braking, k.v_refs);
  sum_.min_clearance_m = std::min(sum_.min_clearance_m, min_c);
  sum_.max_haptic_force_n = std::max(sum_.max_haptic_force_n, k.lo.haptic.F_final_B.norm());
  sum_.sigma_min = std::min(sum_.sigma_min, k.lo.sigma);
  sum_.max_rtt_s = std::max(sum_.max_rtt_s, k.rtt);
  const V2 leader = k.poses[0].head<2>();
  path_len_ += (leader - last_leader_).norm();
  last_leader_ = leader;
  if (!sum_.success) sum_.path_length_m = path_len_;
  if (sc_.has_goal && !sum_.success && (leader - sc_.goal).norm() <= sc_.goal_radius) {
    sum_.success = true;
    sum_.time_to_goal_s = k.t;
    if (!(sc_.formation_tolerance > 0.0)) stop_at_ = std::min(sc_.duration, k.t + 2.0);
  }
  // goal.formation_tolerance: the run lasts until the formation has arrived too (every follower
  // within the tolerance of its slot, none split from the leader), then 2 s
  if (sum_.success && sc_.formation_tolerance > 0.0 && sum_.formation_arrival_s < 0.0 &&
      !(split_stretch_s_ > 0.0) &&
      std::all_of(f_err_.begin() + 1, f_err_.end(), [&](double e) { return e <= sc_.formation_tolerance; })) {
    sum_.formation_arrival_s = k.t;
    stop_at_ = std::min(sc_.duration, k.t + 2.0);
  }
  return min_c;
}

double RunMetrics::update_contacts(double t, const std::vector<V3>& poses, const V2& v_cmd, bool brake,
                                   const std::vector<V2>* v_refs) {
  const double tick = 1.0 / sc_.control_rate;
  double min_c = std::numeric_limits<double>::infinity();
  const std::size_t first_event = contacts_.size();
  for (std::size_t i = 0; i < n_; ++i) {
    const double co = clearance_.obstacle_clearance(poses[i]);
    const bool hit = co <= 0.0 || world_.touched_obstacle(i);
    if (hit && !obstacle_contact_[i]) {
      ++(i == 0 ? sum_.contacts_leader_obstacle : sum_.contacts_follower_obstacle);
      contacts_.push_back(ContactEvent{t, i, ContactEvent::Kind::obstacle});
    }
    obstacle_contact_[i] = hit;
    double& worst = i == 0 ? sum_.min_clearance_leader_m : sum_.min_clearance_followers_m;
    worst = std::min(worst, co);
    min_c = std::min(min_c, co);
    for (std::size_t j = i + 1; j < n_; ++j) {
      // far apart: the centre distance less two bounding radii is a lower bound, and exact enough
      const double centres = (poses[j].head<2>() - poses[i].head<2>()).norm();
      const double sep = centres > 2 * footprint_radius_ + 1.0 ? centres - 2 * footprint_radius_
                                                               : clearance_.separation(poses[i], poses[j]);
      const bool touch = sep <= 0.0;
      if (touch && !pair_contact_[i * n_ + j]) {
        ++sum_.contacts_robot_robot;
        contacts_.push_back(ContactEvent{t, i, ContactEvent::Kind::robot, long(j)});
      }
      pair_contact_[i * n_ + j] = touch;
      sum_.min_robot_separation_m = std::min(sum_.min_robot_separation_m, sep);
      min_c = std::min(min_c, sep);
    }
  }
  // the moving obstacles: contact onsets, and whose doing (the robot's true velocity at the onset;
  // and what its controller commanded then, which a shove does not change)
  const std::size_t m = world_.mover_count();
  for (std::size_t i = 0; i < n_ && m > 0; ++i) {
    for (std::size_t k = 0; k < m; ++k) {
      const V2 c = world_.mover_position(k);
      const double d = clearance_.mover_clearance(poses[i], k, c);
      V2 v_onset = last_v_[i];  // the physics' touch keeps the velocity it found; else the last tick's
      const bool touched = world_.take_mover_touch(i, k, v_onset);
      const bool hit = d <= 0.0 || touched;
      if (hit && !mover_contact_[i * m + k]) {
        ++sum_.contacts_moving_obstacle;
        const V2 to = c - poses[i].head<2>();
        const double closing = to.norm() > 1e-9 ? v_onset.dot(to / to.norm()) : 0.0;
        if (closing > 0.05) ++sum_.contacts_moving_obstacle_at_fault;
        const bool commanded_known = v_refs && i < v_refs->size() && to.norm() > 1e-9;
        const double commanded =
            commanded_known ? (*v_refs)[i].dot(to / to.norm()) : std::numeric_limits<double>::quiet_NaN();
        if (commanded_known && commanded > 0.05) ++sum_.contacts_moving_obstacle_commanded;
        // touching_other is set below, once every contact of this tick is known
        contacts_.push_back(
            ContactEvent{t, i, ContactEvent::Kind::moving_obstacle, long(k), closing, commanded});
      }
      mover_contact_[i * m + k] = hit;
      sum_.min_clearance_moving_m = std::min(sum_.min_clearance_moving_m, d);
      min_c = std::min(min_c, d);
    }
  }
  // what else each robot met by a moving obstacle at this tick touches (an obstacle, a robot,
  // another moving obstacle), all of this tick's contacts known
  for (std::size_t q = first_event; q < contacts_.size(); ++q) {
    ContactEvent& e = contacts_[q];
    if (e.kind != ContactEvent::Kind::moving_obstacle) continue;
    const std::size_t i = e.robot;
    e.touching_other = obstacle_contact_[i];
    for (std::size_t j = 0; j < n_; ++j)
      if (j != i && pair_contact_[std::min(i, j) * n_ + std::max(i, j)]) e.touching_other = true;
    for (std::size_t k = 0; k < m; ++k)
      if (long(k) != e.other && mover_contact_[i * m + k]) e.touching_other = true;
  }
  for (std::size_t i = 0; i < n_ && m > 0; ++i) last_v_[i] = world_.velocity(i).head<2>();
  for (std::size_t i = 0; i < n_; ++i) in_collision_[i] = obstacle_contact_[i];
  for (std::size_t i = 0; i < n_; ++i)
    for (std::size_t k = 0; k < m; ++k)
      if (mover_contact_[i * m + k]) in_collision_[i] = true;
  for (std::size_t i = 0; i < n_; ++i)
    for (std::size_t j = i + 1; j < n_; ++j)
      if (pair_contact_[i * n_ + j]) in_collision_[i] = in_collision_[j] = true;
  sum_.collisions = sum_.contacts_leader_obstacle + sum_.contacts_follower_obstacle +
                    sum_.contacts_robot_robot + sum_.contacts_moving_obstacle;
  // progress checker: net displacement over the last 10 s
  const V2 p = poses[0].head<2>();
  const bool full = progress_count_ >= progress_.size();
  const V2 old = progress_[progress_head_];
  progress_[progress_head_] = p;
  progress_head_ = (progress_head_ + 1) % progress_.size();
  ++progress_count_;
  if (full && !brake && v_cmd.norm() > 0.05 && (p - old).norm() < 0.5) sum_.stuck_time_s += tick;
  bool split = false;
  for (std::size_t i = 1; i < n_ && !split; ++i) split = clearance_.segment_blocked(poses[i].head<2>(), p);
  split_stretch_s_ = split ? split_stretch_s_ + tick : 0.0;
  if (split) sum_.formation_split_s += tick;
  sum_.formation_rejoin_s = std::max(sum_.formation_rejoin_s, split_stretch_s_);
  return min_c;
}

RunSummary& RunMetrics::finish(double wall_s, double lateral_effort, double min_passivity) {
  sum_.formation_rms_m = formation_samples_ > 0 ? std::sqrt(formation_sq_ / double(formation_samples_)) : 0.0;
  sum_.mean_speed_mps = sum_.sim_time_s > 0 ? path_len_ / sum_.sim_time_s : 0.0;
  sum_.operator_lateral_effort = lateral_effort;
  sum_.min_passivity_margin_j = min_passivity;
  sum_.wall_time_s = wall_s;
  sum_.real_time_factor = wall_s > 0 ? sum_.sim_time_s / wall_s : 0.0;
  if (sum_.success && std::isfinite(sum_.shortest_path_m)) {
    sum_.path_efficiency = sum_.path_length_m > 0 ? sum_.shortest_path_m / sum_.path_length_m : std::nan("");
    const double speed =
        sc_.op.type == OperatorSpec::Type::goal ? sc_.op.speed : sc_.op.commands.front().v.norm();
    if (speed > 0 && sum_.time_to_goal_s > 0)
      sum_.time_efficiency = sum_.shortest_path_m / speed / sum_.time_to_goal_s;
  }
  return sum_;
}

}  // namespace imavm::sim
