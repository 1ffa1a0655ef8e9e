#pragma once
/// @file leader_controller.hpp
/// The leader's shared controller at the formation rate (20 Hz): scan + delayed operator command +
/// odometry -> leader reference v_L (Eq. (39)), mode, deadlock indices, haptic force and the
/// formation scaling sigma. step() is the paper's pipeline (Fig. 3), the strategy's stages
/// (strategy.hpp, docs/stages.md) in brackets:
///   scan [moving_obstacles] -> points -> virtual linking (14) [pocket_closing] -> anisotropic field (13),
///   (15)
///   -> escape heading (33)-(36) over P_aug's free space
///   -> Omega (23), stagnation (24)-(25), conflict (26)-(30), D_lock (31) [progress], trigger (32)
///      and exit rule [boundary_follow]
///   -> chirality (19) [early_intent] -> modulation (20)-(22) -> arbitration (38)-(39)
///   -> haptics (40)-(44) -> [safety_filter]; sigma (48)-(50) from the same scan.
/// In ESCAPE the indices are measured against the escape reference (the operator is masked, so
/// "conflict" is between the robot and the reference it is given), and v_esc is passed through the
/// modulation too, so that Theorem 2 holds for the leader in both modes.
///
/// step() does not allocate and does not throw; an unusable input yields v_L = 0, zero force and
/// a negative status.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "imavm/control/shared_control_params.hpp"
#include "imavm/control/strategies/imavm.hpp"
#include "imavm/control/strategy.hpp"
#include "imavm/deadlock/arbitration.hpp"
#include "imavm/deadlock/boundary_follow.hpp"
#include "imavm/deadlock/deadlock.hpp"
#include "imavm/deadlock/free_flux.hpp"
#include "imavm/deadlock/progress.hpp"
#include "imavm/formation/formation.hpp"
#include "imavm/haptics/haptic_feedback.hpp"
#include "imavm/perception/obstacle_tracker.hpp"
#include "imavm/perception/perception.hpp"
#include "imavm/perception/team_filter.hpp"
#include "imavm/safety/safety_filter.hpp"
#include "imavm/shaping/modulation.hpp"

namespace imavm {

/// The leader's Params: the formation's shared blocks and its own.
template <typename S = double>
struct LeaderParams : SharedControlParams<S> {
  DeadlockParams<S> deadlock{};
  EscapeParams<S> escape{};
  ArbitrationParams<S> arbitration{};
  HapticFeedbackParams<S> haptic{};

  void validate() const {
    this->validate_shared("LeaderParams");
    deadlock.validate();
    escape.validate();
    arbitration.validate();
    haptic.validate();
  }
};

template <typename S = double>
struct LeaderInput {
  ScanView<S> scan{};                 ///< Leader LiDAR scan (body frame angles).
  Vec2<S> v_cmd_B = Vec2<S>::Zero();  ///< Delayed operator command v_cmd (Eq. (12)), body frame.
  Pose2<S> pose{};                    ///< Odometry pose.
  Vec2<S> v_W = Vec2<S>::Zero();      ///< Measured planar velocity, world frame.
  /// The other robots' poses (from the formation network), which the safety filter keeps clear of;
  /// none by default. Not owned; read during step() only.
  const Pose2<S>* robots = nullptr;
  std::size_t robot_count = 0;
};

template <typename S = double>
struct LeaderOutput {
  Status status = Status::ok;
  Mode mode = Mode::assist;
  bool escape_entered = false;            ///< True on the step that entered ESCAPE (Eq. (37)).
  Vec2<S> v_L_W = Vec2<S>::Zero();        ///< Eq. (39), world frame, after the safety filter.
  Vec2<S> v_nominal_W = Vec2<S>::Zero();  ///< Eq. (39) before the safety filter (the leader's intent).
  Vec2<S> v_cmd_W = Vec2<S>::Zero();
  Vec2<S> v_vortex_W = Vec2<S>::Zero();  ///< Eq. (22).
  Vec2<S> v_esc_W = Vec2<S>::Zero();     ///< Eq. (36).
  S theta_esc = S(0);                    ///< Eq. (34) [rad].
  int k_chi = 1;
  S omega = S(0), lambda_stagnation = S(0), lambda_conflict = S(0), D_lock = S(0), alpha = S(0);
  S lambda_progress = S(0);  ///< Net-progress index (ProgressMonitor), part of D_lock ...
  bool way_open = false;  ///< ... unless the way ahead is open (way_ahead_open(), “Slow is not stuck”).
  S sigma = S(1);
  S w_obs = std::numeric_limits<S>::quiet_NaN();  ///< Eq. (48); NaN when the step did not sense.
  S w_ahead = std::numeric_limits<S>::quiet_NaN();  ///< “The followers' slots lie along the leader's trail”:
                                                    ///< the passage ahead; NaN: not sensed.
  FieldSample<S> field{};
  ModulationFrame<S> modulation{};
  HapticOutput<S> haptic{};
  SafetyOutput<S> safety{};  ///< The safety filter's last result (v_L_W is its output).
  /// [unseen_space] Turn first, then back up: in ESCAPE, when the retreat of Eqs. (33)-(36) over
  /// the scan with unseen space taken as free would lead into unseen space, the yaw at which that
  /// direction is seen (turn_to_see()); NaN: no turn asked (FormationController turns the leader).
  S look_yaw_W = std::numeric_limits<S>::quiet_NaN();
  /// [unseen_space] Nothing seen lies within d_safe / 2 of the circle the footprint sweeps turning in
  /// place, nothing unseen inside it, and no other robot within twice its radius (turn_clear()).
  bool turn_clear = true;
};

template <typename S = double>
class LeaderController {
 public:
  explicit LeaderController(const LeaderParams<S>& p = {})
      : p_((p.validate(), p)),
        perception_(p.linking_in_use(), p.max_beams, p.max_points),
        team_(p.max_beams),
        visibility_(p.visibility, p.max_beams, p.max_points, p.strategy.has(Stage::unseen_space)),
        flux_work_(p.max_beams),
        free_ranges_(p.max_beams),
        look_(p.strategy.has(Stage::unseen_space) && p.visibility.look),
        look_ranges_(look_ ? p.max_beams : 0),
        look_work_(look_ ? p.max_beams : 0),
        chirality_(p.modulation, p.dt, p.strategy.has(Stage::early_intent)),
        stagnation_(p.deadlock, p.dt),
        progress_(p.deadlock, p.dt),
        supervisor_(p.deadlock),
        follow_(p.escape, p.deadlock.min_intent, p.deadlock.exit_distance, p.dt),
        arbitrator_(p.arbitration),
        haptic_(p.haptic),
        scaler_(p.formation),
        relative_(p.strategy.has(Stage::moving_obstacles)),
        movers_(p.movers, p.max_beams, p.tracks_obstacles()),
        orca_(p.orca, p.dt),
        safety_(p.safety_in_use(), p.dt) {}

  void reset() {
    visibility_.reset();
    movers_.reset();
    orca_.reset();
    heading_ = HeadingTracker<S>();
    chirality_.reset();
    stagnation_.reset();
    progress_.reset();
    supervisor_.reset();
    arbitrator_.reset();
    haptic_.reset();
    scaler_.reset();
    follow_.reset();
  }

  /// One control step: the paper's leader pipeline, with the strategy's stages in brackets.
  LeaderOutput<S> step(const LeaderInput<S>& in) {
    LeaderOutput<S> o;
    o.mode = supervisor_.mode();
    o.k_chi = chirality_.k_chi();
    o.sigma = scaler_.sigma();
    if (!in.v_cmd_B.allFinite() || !in.pose.p_W.allFinite() || !std::isfinite(in.pose.theta) ||
        !in.v_W.allFinite()) {
      o.status = Status::non_finite_input;
      return o;
    }
    // scan (a repeated last beam and the followers' returns dropped) [moving_obstacles: its
    // clusters tracked] [unseen_space: blind beams from memory] -> points -> virtual linking (14)
    // [pocket_closing] -> P_aug
    const ScanView<S> own =
        team_.apply(in.scan.canonical(), in.pose, in.robots, in.robot_count,
                    {p_.safety.half_length, p_.safety.half_width, p_.formation.team_margin});
    movers_.update(own, in.scan.canonical(), in.pose, p_.dt);
    const ScanView<S> scan = visibility_.update(own, in.pose, p_.dt, p_.safety.half_length,
                                                p_.safety.half_width, p_.safety.d_safe);
    const Status st = perception_.sense(scan, in.pose);
    if (!is_ok(st)) {
      o.status = st;
      return o;
    }
    o.v_cmd_W = rotation(in.pose.theta) * in.v_cmd_B;
    const S theta_h = heading_.update(o.v_cmd_W, in.pose.theta);
    o.field = perception_.field_at(p_.field, in.pose.p_W, theta_h);  // (13), (15)
    const ScanView<S> free_scan = escape_heading(scan, in.pose, o);  // (33)-(36)
    deadlock(in, scan, free_scan, o);  // (23)-(31) [progress], (32) and the exit rule [boundary_follow]
    look(scan, in, o);                 // [unseen_space] turn first, then back up
    const Vec2<S> v_in = o.mode == Mode::escape ? o.v_esc_W : o.v_cmd_W;
    const Vec2<S> v_mod = shape(v_in, in, o);  // (19)-(22) [early_intent]
    // in ESCAPE, what the operator's command would have become
    o.v_vortex_W = o.mode == Mode::assist ? v_mod : Vec2<S>(o.modulation.M * o.v_cmd_W);
    o.alpha = arbitrator_.update(o.omega, o.lambda_stagnation, o.lambda_conflict, o.mode, p_.dt);  // (38)
    o.v_L_W = p_.strategy.escape ? arbitrator_.reference(o.mode, v_mod, v_mod) : v_mod;            // (39)
    o.haptic = p_.strategy.haptics == HapticCue::avoid_and_guide  // (40)-(44)
                   ? haptic_.update(o.mode, o.field.F_env_W, o.v_esc_W, in.pose.theta)
                   : haptic_.update_raw(o.field.F_env_W, in.pose.theta);
    o.v_L_W = saturate_norm(o.v_L_W, p_.formation.max_speed);  // every robot's limit, |v_L| too
    o.v_nominal_W = o.v_L_W;
    if (p_.strategy.has(
            Stage::safety_filter)) {  // every mode: nothing the arbitration yields can leave the safe set
      const auto& pts = visibility_.with_unknown(perception_.augmented());  // [unseen_space]
      // [moving_obstacles] the closing speeds in the barrier; and giving way: ORCA's half-planes of
      // the moving tracks, kept where they fit with the barrier
      std::array<HalfPlane<S>, kMaxGiveWay> give{};
      const int n_give = relative_ ? moving_half_planes(movers_.tracker(), in.pose, in.v_W, circumradius(),
                                                        p_.orca, p_.dt, give.data(), kMaxGiveWay)
                                   : 0;
      o.safety = safety_.filter(o.v_L_W, in.pose, pts.data(), pts.size(), in.robots, in.robot_count,
                                relative_ ? movers_.points() : nullptr, movers_.count(), give.data(), n_give);
      o.v_L_W = o.safety.v_W;
    }
    scaling(scan, in.pose, o);  // (48)-(50), and the passage ahead for the trail stages
    o.status = o.safety.feasible ? st : worst(st, Status::blocked);
    return o;
  }

  const LeaderParams<S>& params() const { return p_; }
  int escape_activations() const { return supervisor_.activations(); }
  /// The side of the boundary-following escape: +1 left, -1 right, 0 not following.
  int escape_side() const { return follow_.side(); }
  /// The augmented point set of the last step (P_aug), for logging and plots.
  const PointBuffer<S>& augmented_points() const { return perception_.augmented(); }
  /// The virtual links of the last step (Eq. (14)): link_from[k] -> link_to[k], k < links (W).
  const LinkScratch<S>& virtual_links() const { return perception_.links(); }

 private:
  /// Eqs. (33)-(36): the escape heading over the free space of P_aug (a gap closed by virtual
  /// linking is not free: docs/equations.md, “The free flux is that of P_aug”), evaluated every step so that
  /// it can be logged. Returns the scan cut at the virtual links.
  ScanView<S> escape_heading(const ScanView<S>& scan, const Pose2<S>& pose, LeaderOutput<S>& o) {
    const LinkScratch<S>& links = perception_.links();
    cut_at_links(scan, perception_.directions(), pose, links.link_from.data(), links.link_to.data(),
                 links.links, free_ranges_.data(), links.link_from_beam.data(), links.link_to_beam.data());
    if (look_ && !visibility_.unknown_points().empty() &&
        scan.count <= look_ranges_.size())  // look() reads it
      std::copy(free_ranges_.begin(), free_ranges_.begin() + long(scan.count), look_ranges_.begin());
    visibility_.cut_free(free_ranges_.data(), scan.count);  // [unseen_space] not seen is not free
    ScanView<S> free_scan = scan;
    free_scan.ranges = free_ranges_.data();
    const FluxHeading<S> flux = max_flux_heading(free_scan, p_.escape, pose.theta, flux_work_.data());
    o.theta_esc = flux.theta_esc_W;
    o.v_esc_W = escape_velocity(p_.escape, flux.u_esc_W);
    return free_scan;
  }

  /// [unseen_space] Turn first, then back up (docs/equations.md, “Unknown is not free”). A robot with a
  /// blind sector cannot back into it (the unseen cells bind the safety filter and cut the free flux), so
  /// in ESCAPE the heading of Eqs. (33)-(35) is also taken over the scan with unseen space counted as free;
  /// when it points into unseen space, the leader asks to turn until it is seen (look_yaw_W), and the
  /// retreat follows once the memory has it. turn_clear says whether the turn in place is safe.
  void look(const ScanView<S>& scan, const LeaderInput<S>& in, LeaderOutput<S>& o) {
    if (!look_ || scan.covered == nullptr || scan.count > look_ranges_.size() || !scan.is_full_circle())
      return;
    const S hx = p_.safety.half_length, hy = p_.safety.half_width;
    const S radius = std::sqrt(hx * hx + hy * hy);
    o.turn_clear = turn_clear(perception_.augmented(), in.robots, in.robot_count, in.pose.p_W, radius,
                              S(0.5) * p_.safety.d_safe) &&
                   turn_clear(visibility_.unknown_points(), static_cast<const Pose2<S>*>(nullptr), 0,
                              in.pose.p_W, radius, S(0));
    if (o.mode != Mode::escape || visibility_.unknown_points().empty()) return;
    ScanView<S> uncut = scan;
    uncut.ranges = look_ranges_.data();
    const FluxHeading<S> f = max_flux_heading(uncut, p_.escape, in.pose.theta, look_work_.data());
    if (!std::isfinite(visibility_.known()[f.k_max])) return;  // seen (or remembered) free: back up
    o.look_yaw_W = turn_to_see(scan.covered, scan.count, f.k_max,
                               long(std::lround(p_.visibility.look_margin / scan.angle_increment)),
                               in.pose.theta, scan.angle_increment);
  }

  /// Eqs. (23)-(32): the indices (Omega over the scan, the way ahead over its free space) against the
  /// reference the robot is asked to follow (in ESCAPE the operator is masked, so "conflict" is between the
  /// robot and the escape reference), D_lock (31) or, with the progress stage, the net-progress index when
  /// larger (in ASSIST it counts only while something lies across the way ahead or the robot is at rest), the
  /// trigger (32) and the exit rule; the boundary_follow stage after the retreat.
  void deadlock(const LeaderInput<S>& in, const ScanView<S>& scan, const ScanView<S>& free_scan,
                LeaderOutput<S>& o) {
    const Vec2<S>& x = in.pose.p_W;
    const bool escape = p_.strategy.escape && supervisor_.mode() == Mode::escape;
    const Vec2<S> intent = escape ? o.v_esc_W : o.v_cmd_W;
    const Vec2<S> intent_B = rotation(in.pose.theta).transpose() * intent;
    const S heading_B =
        intent_B.norm() > p_.deadlock.min_intent ? std::atan2(intent_B.y(), intent_B.x()) : S(0);
    // [moving_obstacles] a passer-by is not a trap: Omega and the open way over the scan without it
    o.omega = entrapment_index(relative_ ? movers_.without_moving(scan) : scan, p_.deadlock, heading_B);
    if (relative_) movers_.open(free_ranges_.data(), free_scan.count, free_scan.range_max);
    o.lambda_stagnation = stagnation_.update(x, intent.norm() * p_.dt);
    o.lambda_conflict = conflict_index(intent, in.v_W, p_.deadlock.min_intent);
    o.lambda_progress = progress_.update(x, Vec2<S>(intent * p_.dt));
    o.way_open = !escape && intent_B.norm() > p_.deadlock.min_intent &&
                 o.lambda_stagnation <= p_.deadlock.open_way_max_stagnation &&
                 way_ahead_open(free_scan, perception_.directions(), heading_B, p_.deadlock.open_way_length,
                                p_.safety.half_width + p_.safety.d_safe + p_.deadlock.open_way_margin);
    o.D_lock = deadlock_index(o.omega, o.lambda_stagnation, o.lambda_conflict);
    if (p_.strategy.has(Stage::progress))
      o.D_lock = std::max(o.D_lock, o.way_open ? S(0) : o.lambda_progress);
    if (p_.strategy.escape) o.escape_entered = supervisor_.update(o.D_lock, p_.dt, x);
    if (p_.strategy.escape && p_.strategy.has(Stage::boundary_follow)) follow_escape(in, free_scan, o);
    o.mode = p_.strategy.escape ? supervisor_.mode() : Mode::assist;
  }

  /// The nominal velocity, shaped as the strategy asks: Eqs. (19)-(22) for IM-AVM (a strategy
  /// without escape stays in ASSIST). v_esc passes through the modulation too, so that Theorem 2
  /// holds for the leader in both modes.
  Vec2<S> shape(const Vec2<S>& v_in, const LeaderInput<S>& in, LeaderOutput<S>& o) {
    switch (p_.strategy.shaping) {
      case Shaping::chiral_modulation:
        o.k_chi = chirality_.update(o.field.n_W, v_in, o.field.has_obstacle());
        o.modulation = modulation_matrix(p_.modulation, o.field, o.k_chi, v_in, ModulationVariant::chiral);
        return modulated_velocity(p_.modulation, o.field, o.modulation, v_in, ModulationVariant::chiral);
      case Shaping::symmetric_modulation:
        o.k_chi = chirality_.k_chi();  // fixed side
        o.modulation = modulation_matrix(p_.modulation, o.field, o.k_chi, v_in, ModulationVariant::symmetric);
        return o.modulation.M * v_in;
      case Shaping::repulsion:
        return apf_velocity(v_in, o.field.F_env_W, p_.k_apf, p_.formation.max_speed);
      case Shaping::velocity_obstacles: {
        const auto& pts = perception_.augmented();
        return orca_.filter(v_in, in.pose, circumradius(), p_.formation.max_speed, pts.data(), pts.size(),
                            in.robots, in.robot_count, &movers_.tracker());
      }
      case Shaping::none:
        break;
    }
    return v_in;
  }

  /// Eqs. (48)-(50): w_obs and sigma from the same scan; and the passage ahead of the leader's
  /// nominal motion, which the trail stages read.
  void scaling(const ScanView<S>& scan, const Pose2<S>& pose, LeaderOutput<S>& o) {
    o.w_obs = passage_width(scan, p_.formation);
    o.sigma = scaler_.update(o.w_obs);
    const S speed = o.v_nominal_W.norm();
    const auto& pts = perception_.augmented();
    o.w_ahead = speed > S(0.05)
                    ? passage_width_ahead(pts.data(), pts.size(), pose.p_W, Vec2<S>(o.v_nominal_W / speed),
                                          p_.formation.ahead_distance, scan.range_max, p_.formation.d_off)
                    : std::numeric_limits<S>::infinity();
  }

  /// [boundary_follow] After the retreat of Eqs. (33)-(36), along the boundary until the operator's
  /// way is clear (boundary_follow.hpp); the stage decides, the leader acts.
  void follow_escape(const LeaderInput<S>& in, const ScanView<S>& scan, LeaderOutput<S>& o) {
    const BoundaryFollowStep<S> f = follow_.update(
        o.escape_entered, in.pose, in.v_cmd_B, o.field, scan, [&](S a) { return flux_at(scan, a); },
        chirality_.k_chi(), supervisor_.mode());
    if (f.hold_side) chirality_.force(-f.side, f.hold);
    if (f.end) {
      supervisor_.end_escape();
      if (f.passed) progress_.reset();
    }
    if (f.resume) supervisor_.resume_escape();
    if (f.steer) o.v_esc_W = f.v_esc_W;
  }

  /// The footprint's circumradius: the disc ORCA takes the robot for.
  S circumradius() const { return std::hypot(p_.safety.half_length, p_.safety.half_width); }

  /// The free flux of Eq. (33) of the beam nearest body angle a.
  S flux_at(const ScanView<S>& scan, S a) const {
    if (scan.count == 0) return S(0);
    const S rel = wrap_angle(a - scan.angle_min);
    long k = long(std::lround((rel < S(0) ? rel + S(2) * pi<S>() : rel) / scan.angle_increment));
    k = std::min<long>(std::max<long>(k, 0), long(scan.count) - 1);
    return flux_work_[std::size_t(k)];
  }

  LeaderParams<S> p_;
  ObstaclePerception<S> perception_;
  TeamFilter<S> team_;
  VisibilityMemory<S> visibility_;
  std::vector<S> flux_work_;
  std::vector<S> free_ranges_;              ///< the scan's ranges cut at the virtual links (cut_at_links)
  bool look_;                               ///< [unseen_space] turn first, then back up (look())
  std::vector<S> look_ranges_, look_work_;  ///< free_ranges_ before the cut at unseen space, its flux
  HeadingTracker<S> heading_{};
  ChiralitySelector<S> chirality_;
  StagnationMonitor<S> stagnation_;
  ProgressMonitor<S> progress_;
  EscapeSupervisor<S> supervisor_;
  BoundaryFollower<S> follow_;  ///< [boundary_follow]
  Arbitrator<S> arbitrator_;
  HapticFeedback<S> haptic_;
  FormationScaler<S> scaler_;
  bool relative_;  ///< [moving_obstacles] the closing speeds in the filter, passers-by out of Omega
  MovingObstacles<S> movers_;
  VelocityObstacleFilter<S> orca_;
  SafetyFilter<S> safety_;
};

}  // namespace imavm
