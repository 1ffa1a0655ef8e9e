#pragma once
/// @file obstacle_tracker.hpp
/// Obstacle motion from the scans alone: the returns are grouped into clusters, the clusters small
/// enough to be a person, a cart or a robot are tracked scan to scan, and each track carries a
/// velocity with its uncertainty. No ground truth enters: what a controller knows of a walker is
/// what this estimates from its own LiDAR.
///
/// Why: the paper's field, modulation (Theorem 2), deadlock indices and the safety filter's barrier
/// all take obstacles at rest. A person crossing the formation's way is, to them, a wall that keeps
/// appearing where it was not; knowing it moves and how fast is the first step to giving way in
/// time and to not taking a passer-by for a trap.
///
/// The method (a standard multi-target tracker, kept small):
/// - clusters: consecutive returns (in beam order, the circle closed on a full scan) no further apart
///   than `cluster_gap`, or than a surface at `breakpoint_angle` to the beams would put them (the
///   adaptive breakpoint of Borges and Aldon: r sin(dphi) / sin(lambda - dphi) + 3 measurement_noise,
///   so a wall seen at a grazing angle stays one cluster); a cluster whose extent (the diagonal of
///   its bounding box) exceeds `max_extent` is structure (a wall, a shelf) and is not tracked, nor
///   is one that ends within two cluster gaps of the range limit (it may be the near part of a
///   wall the range cuts off), or one with a nearer return (or a blind beam) next to either end
///   (something stands in front of part of it: a fragment of a wall so cut slides along the wall
///   as the robot moves, and would be taken for a mover);
/// - each track is a constant-velocity Kalman filter on the cluster's centre (white acceleration of
///   `accel_noise`, centre noise `measurement_noise`), predicted to each scan; the centre is the
///   centroid of the returns moved away from the sensor by 0.35 of the cluster's extent, where the
///   centre of a disc seen so lies (its near side's returns average pi a / 4 short of the centre);
/// - association: the closest (track, cluster) pairs within `gate` of the prediction first, each
///   track and cluster used once; a cluster left over starts a tentative track (at rest, with the
///   velocity uncertainty of a walker, 1.5 m/s);
/// - a track is confirmed after `confirm` hits and dropped after `max_missed` scans without one; a
///   confirmed track is moving when its speed exceeds `moving_speed` and twice its standard
///   deviation along the velocity.
///
/// Storage is reserved at construction; update() does not allocate and does not throw.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "imavm/common.hpp"
#include "imavm/param_schema.hpp"
#include "imavm/perception/scan.hpp"

namespace imavm {

template <typename S = double>
struct ObstacleTrackerParams {
  S cluster_gap = S(0.2);        ///< Returns this close are one cluster [m], > 0 ...
  S breakpoint_angle = S(0.17);  ///< ... or as close as a surface at this angle to the beams puts them [rad].
  S max_extent = S(1.0);         ///< Wider clusters are structure, not tracked [m], > 0.
  S gate = S(0.6);               ///< A cluster this near a track's prediction updates it [m], > 0.
  S accel_noise = S(0.7);        ///< White-acceleration process noise [m/s^2], > 0 (a walker's).
  S measurement_noise = S(0.03);  ///< Std dev of a cluster's centre [m], > 0.
  int confirm = 3;                ///< Hits before a track is confirmed, >= 1.
  int max_missed = 5;             ///< Scans without a hit before a track is dropped, >= 0.
  S moving_speed = S(0.2);        ///< A confirmed track faster than this (and 2 sigma) moves [m/s], >= 0.
  int capacity = 32;              ///< Tracks held at most, >= 1.
  int history = 8;          ///< A mover's returns lay in space seen free this many scans back, [1, 64] ...
  S free_margin = S(0.10);  ///< ... by at least this much short of that scan's return [m], > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.number("cluster_gap", s.cluster_gap, "m", above(0), "returns this close are one cluster ...",
             Stage::moving_obstacles);
    v.number("breakpoint_angle", s.breakpoint_angle, "rad", open(0, 1.5),
             "... or as close as a surface at this angle to the beams puts them", Stage::moving_obstacles);
    v.number("max_extent", s.max_extent, "m", above(0), "wider clusters are structure, not tracked",
             Stage::moving_obstacles);
    v.number("gate", s.gate, "m", above(0), "a cluster this near a track's prediction updates it",
             Stage::moving_obstacles);
    v.number("accel_noise", s.accel_noise, "m/s^2", above(0), "white-acceleration process noise",
             Stage::moving_obstacles);
    v.number("measurement_noise", s.measurement_noise, "m", above(0), "std dev of a cluster's centroid",
             Stage::moving_obstacles);
    v.number("confirm", s.confirm, "", closed(1, 1000), "hits before a track is confirmed",
             Stage::moving_obstacles);
    v.number("max_missed", s.max_missed, "", closed(0, 1000), "scans without a hit before a track is dropped",
             Stage::moving_obstacles);
    v.number("moving_speed", s.moving_speed, "m/s", at_least(0), "a confirmed track faster than this moves",
             Stage::moving_obstacles);
    v.number("capacity", s.capacity, "", closed(1, 4096), "tracks held at most", Stage::moving_obstacles);
    v.number("history", s.history, "", closed(1, 64),
             "a mover's returns lay in space seen free this many scans back ...", Stage::moving_obstacles);
    v.number("free_margin", s.free_margin, "m", above(0),
             "... by at least this much short of that scan's return", Stage::moving_obstacles);
  }
  void validate() const { validate_fields(*this, "ObstacleTrackerParams"); }
};

/// One tracked obstacle (world frame).
template <typename S = double>
struct ObstacleTrack {
  int id = 0;                       ///< Unique per tracker (counts up from 1).
  Vec2<S> p = Vec2<S>::Zero();      ///< Estimated centroid [m].
  Vec2<S> v = Vec2<S>::Zero();      ///< Estimated velocity [m/s].
  Mat2<S> v_cov = Mat2<S>::Zero();  ///< The velocity's covariance [m^2/s^2].
  S age = S(0);                     ///< Since the track began [s].
  S extent = S(0);                  ///< The last cluster's extent [m].
  int hits = 0, missed = 0;
  int cluster = -1;  ///< The last scan's cluster it was matched to (-1: missed in that scan).
  bool confirmed = false;
  /// Some of its returns lay where the scan `history` scans back saw free space (latched): it is
  /// not a fragment of structure that seems to slide as the robot's view of it changes.
  bool seen_moving = false;
  int free_hits = 0;  ///< Scans in which the free-space test held, until seen_moving.
  bool moving = false;
  /// The standard deviation of the speed along the estimated velocity [m/s].
  S speed_sigma() const {
    const S n = v.norm();
    if (!(n > S(1e-9))) return std::sqrt(std::max(v_cov(0, 0), v_cov(1, 1)));
    const Vec2<S> u = v / n;
    return std::sqrt(std::max(S(0), u.dot(v_cov * u)));
  }
};

template <typename S = double>
class ObstacleTracker {
 public:
  /// `max_beams`: the largest scan it will be given.
  explicit ObstacleTracker(const ObstacleTrackerParams<S>& p = {}, std::size_t max_beams = 4096)
      : p_((p.validate(), p)),
        tracks_(std::size_t(p.capacity)),
        filters_(std::size_t(p.capacity)),
        pts_(max_beams),
        beam_(max_beams),
        dirs_(max_beams),
        cl_begin_(max_beams + 1),
        cl_centroid_(max_beams),
        cl_extent_(max_beams),
        cl_span_(max_beams),
        cl_used_(max_beams),
        tr_used_(std::size_t(p.capacity)),
        past_(std::size_t(p.history)),
        past_ranges_(std::size_t(p.history) * max_beams),
        past_covered_(std::size_t(p.history) * max_beams) {}

  void reset() {
    n_tracks_ = 0;
    next_id_ = 1;
    n_past_ = 0;
  }

  /// One scan taken at `pose` (odometry), `dt` after the last (the first: any). Returns
  /// Status::ok; non_finite_input for a NaN pose or dt (nothing changes); for an unusable scan (a
  /// NaN or negative range, more beams than the capacity) its status, every track then predicted
  /// and counted as missed.
  ///
  /// `seen`: the scan as sensed, when `scan` had returns taken out (a teammate's: a beam it blocked
  /// saw no free space beyond it); the free-space test remembers it. Same beams as `scan`.
  Status update(const ScanView<S>& scan, const Pose2<S>& pose, S dt, const ScanView<S>* seen = nullptr) {
    if (!pose.p_W.allFinite() || !std::isfinite(pose.theta) || !(dt >= S(0)) || !std::isfinite(dt))
      return Status::non_finite_input;
    for (std::size_t k = 0; k < n_tracks_; ++k) predict(k, dt);
    const Status st = cluster(scan, pose);
    if (!is_ok(st)) {
      miss_all();
      return st;
    }
    associate();
    evidence();
    remember(seen != nullptr && seen->count == scan.canonical().count ? seen->canonical() : scan.canonical(),
             pose);
    return Status::ok;
  }

  const ObstacleTrack<S>* tracks() const { return tracks_.data(); }
  std::size_t size() const { return n_tracks_; }

  /// The returns of the last scan that belong to a moving track, each with that track's velocity:
  /// at most `capacity` written to out; returns how many. What the safety filter's relative-velocity
  /// barrier reads (safety_filter.hpp).
  std::size_t moving_returns(MovingPoint<S>* out, std::size_t capacity) const {
    std::size_t m = 0;
    for_moving([&](std::size_t j, const ObstacleTrack<S>& t) {
      if (m < capacity) out[m++] = MovingPoint<S>{pts_[j], t.v, t.v_cov};
    });
    return m;
  }

  /// Sets ranges[i] to `value` for each beam i of the last scan whose return belongs to a moving
  /// track (ranges: that scan's, canonical, `count` beams): the scan with the passers-by taken out,
  /// which the deadlock indices read.
  void open_moving(S* ranges, std::size_t count, S value) const {
    for_moving([&](std::size_t j, const ObstacleTrack<S>&) {
      if (beam_[j] < count) ranges[beam_[j]] = value;
    });
  }

  /// Whether a track of the last scan moves.
  bool any_moving() const {
    for (std::size_t t = 0; t < n_tracks_; ++t)
      if (tracks_[t].moving && tracks_[t].cluster >= 0) return true;
    return false;
  }
  const ObstacleTrackerParams<S>& params() const { return p_; }

 private:
  using Mat4 = Eigen::Matrix<S, 4, 4>;
  struct Filter {
    Vec4<S> x = Vec4<S>::Zero();  ///< [px, py, vx, vy]
    Mat4 P = Mat4::Identity();
  };

  /// f(j, track) for each return j (an index of pts_) of the last scan in a moving track's cluster.
  template <class F>
  void for_moving(F&& f) const {
    for (std::size_t t = 0; t < n_tracks_; ++t) {
      const ObstacleTrack<S>& tr = tracks_[t];
      if (!tr.moving || tr.cluster < 0) continue;
      const Span& sp = cl_span_[std::size_t(tr.cluster)];
      for (std::size_t j = sp.b0; j < sp.e0; ++j) f(j, tr);
      for (std::size_t j = sp.b1; j < sp.e1; ++j) f(j, tr);
    }
  }

  void predict(std::size_t k, S dt) {
    Filter& f = filters_[k];
    tracks_[k].cluster = -1;
    Mat4 F = Mat4::Identity();
    F(0, 2) = F(1, 3) = dt;
    const S q = p_.accel_noise * p_.accel_noise;
    const S a = q * dt * dt * dt * dt / S(4), b = q * dt * dt * dt / S(2), c = q * dt * dt;
    Mat4 Q = Mat4::Zero();
    Q(0, 0) = Q(1, 1) = a;
    Q(0, 2) = Q(2, 0) = Q(1, 3) = Q(3, 1) = b;
    Q(2, 2) = Q(3, 3) = c;
    f.x = F * f.x;
    f.P = F * f.P * F.transpose() + Q;
    tracks_[k].age += dt;
    publish(k);
  }

  /// The clusters of the scan's returns (world frame), small ones only.
  Status cluster(const ScanView<S>& raw, const Pose2<S>& pose) {
    const ScanView<S> scan = raw.canonical();
    n_clusters_ = 0;
    if (scan.count > pts_.size() || !dirs_.update(scan)) return Status::invalid_input;
    const S c = std::cos(pose.theta), s = std::sin(pose.theta);
    const S dphi = scan.angle_increment;
    const S grazing =
        dphi < p_.breakpoint_angle ? std::sin(dphi) / std::sin(p_.breakpoint_angle - dphi) : S(0);
    // runs of returns on consecutive beams, split where neighbours lie further apart than the gap
    std::size_t n = 0, runs = 0;
    long last_beam = -2;
    bool starts_at_zero = false;
    for (std::size_t i = 0; i < scan.count; ++i) {
      const S r = scan.ranges[i];
      if (!(r >= S(0))) return range_status(r);
      if (!(r < scan.range_max)) continue;
      const Vec2<S>& u = dirs_[i];
      const Vec2<S> q(pose.p_W.x() + r * (c * u.x() - s * u.y()), pose.p_W.y() + r * (s * u.x() + c * u.y()));
      const S gap = std::max(p_.cluster_gap, r * grazing + S(3) * p_.measurement_noise);
      const bool joins =
          n > 0 && long(i) == last_beam + 1 && norm_at_most((q - pts_[n - 1]).squaredNorm(), gap);
      if (!joins) {
        cl_begin_[runs++] = n;
        if (i == 0) starts_at_zero = true;
      }
      beam_[n] = i;
      pts_[n++] = q;
      last_beam = long(i);
    }
    cl_begin_[runs] = n;
    // a full circle: the last run continues the first when the last beam and beam 0 both return
    // close together
    const bool wrap =
        scan.is_full_circle() && runs >= 2 && starts_at_zero && last_beam == long(scan.count) - 1 &&
        (pts_[n - 1] - pts_[0]).norm() <=
            std::max(p_.cluster_gap, (pts_[0] - pose.p_W).norm() * grazing + S(3) * p_.measurement_noise);
    for (std::size_t r = 0; r < (wrap ? runs - 1 : runs); ++r) {
      Vec2<S> lo = Vec2<S>::Constant(std::numeric_limits<S>::infinity()), hi = -lo, sum = Vec2<S>::Zero();
      std::size_t count = 0;
      auto add = [&](std::size_t b, std::size_t e) {
        for (std::size_t j = b; j < e; ++j) {
          lo = lo.cwiseMin(pts_[j]);
          hi = hi.cwiseMax(pts_[j]);
          sum += pts_[j];
          ++count;
        }
      };
      add(cl_begin_[r], cl_begin_[r + 1]);
      if (wrap && r == 0) add(cl_begin_[runs - 1], cl_begin_[runs]);
      const S extent = (hi - lo).norm();
      if (count < 2 || extent > p_.max_extent) continue;
      // the run's two ends (the first of the wrapped run is the last run's first point)
      const std::size_t first = wrap && r == 0 ? cl_begin_[runs - 1] : cl_begin_[r];
      const std::size_t last = cl_begin_[r + 1] - 1;
      const S edge = scan.range_max - S(2) * p_.cluster_gap;
      if ((pts_[first] - pose.p_W).norm() >= edge || (pts_[last] - pose.p_W).norm() >= edge) continue;
      // seen whole: past each end the beam returns from farther away or not at all (a nearer
      // return there hides part of it, and a fragment of a wall cut by what stands in front of it
      // slides along the wall as the robot moves)
      if (!free_standing(scan, beam_[first], -1) || !free_standing(scan, beam_[last], +1)) continue;
      // the centroid of the visible side, moved away from the sensor to where the centre of a disc
      // seen so would be (for a disc of radius a sampled evenly across, the side's points lie pi a / 4
      // = 0.35 of the cluster's extent nearer the sensor than its centre)
      const Vec2<S> centroid = sum / S(count), away = centroid - pose.p_W;
      const S d = away.norm();
      cl_centroid_[n_clusters_] = d > S(1e-9) ? Vec2<S>(centroid + S(0.35) * extent * away / d) : centroid;
      cl_extent_[n_clusters_] = extent;
      cl_span_[n_clusters_] = wrap && r == 0 ? Span{cl_begin_[r], cl_begin_[r + 1], cl_begin_[runs - 1], n}
                                             : Span{cl_begin_[r], cl_begin_[r + 1], 0, 0};
      ++n_clusters_;
    }
    return Status::ok;
  }

  /// Whether the beam next to beam b in direction `step` (the circle closed on a full scan) is covered
  /// and returns from farther than beam b, or not at all.
  static bool free_standing(const ScanView<S>& scan, std::size_t b, int step) {
    long k = long(b) + step;
    if (k < 0 || k >= long(scan.count)) {
      if (!scan.is_full_circle()) return false;  // the scan's edge: what lies past it is not known
      k = k < 0 ? long(scan.count) - 1 : 0;
    }
    const std::size_t j = std::size_t(k);
    if (scan.covered != nullptr && !scan.covered[j]) return false;
    const S r = scan.ranges[j];
    return !(r < scan.range_max) || r > scan.ranges[b];
  }

  /// The free-space test: a track not yet seen moving is, once in `confirm` scans enough of its
  /// cluster's returns (a third, at least three) lie where the oldest remembered scan saw free
  /// space: that scan's beams
  /// towards the return (it and its two neighbours, so that a surface at a grazing angle does not
  /// pass) reached free_margin beyond it (a beam without a return: free up to the range limit). A fragment of
  /// a wall slides along the wall, where no beam saw free space; a walker steps where the beams passed.
  void evidence() {
    if (n_past_ < past_.size()) return;
    const Past& old = past_[head_];  // the oldest: the next to be overwritten
    const float* r_old = past_ranges_.data() + head_ * pts_.size();
    const unsigned char* c_old = past_covered_.data() + head_ * pts_.size();
    const S c = std::cos(old.pose.theta), sn = std::sin(old.pose.theta);
    const long count = long(old.count);
    for (std::size_t t = 0; t < n_tracks_; ++t) {
      ObstacleTrack<S>& tr = tracks_[t];
      if (tr.seen_moving || tr.cluster < 0) continue;
      std::size_t seen = 0, total = 0;
      auto test = [&](std::size_t j) {
        ++total;
        const Vec2<S> d = pts_[j] - old.pose.p_W;
        const S dist = d.norm();
        const S a = std::atan2(-sn * d.x() + c * d.y(), c * d.x() + sn * d.y());  // old sensor frame
        S rel = wrap_angle(a - old.angle_min);
        if (rel < S(0)) rel += S(2) * pi<S>();
        const long k = long(std::lround(rel / old.angle_increment));
        S nearest = std::numeric_limits<S>::infinity();
        for (long q = k - 1; q <= k + 1; ++q) {
          long b = q;
          if (b < 0 || b >= count) {
            if (!old.full) return;
            b = (b % count + count) % count;
          }
          if (!c_old[b]) return;
          nearest = std::min(nearest, S(r_old[b]));
        }
        if (nearest > dist + p_.free_margin) ++seen;
      };
      const Span& sp = cl_span_[std::size_t(tr.cluster)];
      for (std::size_t j = sp.b0; j < sp.e0; ++j) test(j);
      for (std::size_t j = sp.b1; j < sp.e1; ++j) test(j);
      if (seen >= 2 && 6 * seen >= total && ++tr.free_hits >= p_.confirm) {
        tr.seen_moving = true;
        publish(t);
      }
    }
  }

  /// The scan joins the history (the oldest leaves it).
  void remember(const ScanView<S>& scan, const Pose2<S>& pose) {
    const std::size_t cap = pts_.size();
    Past& p = past_[head_];
    p.pose = pose;
    p.angle_min = scan.angle_min;
    p.angle_increment = scan.angle_increment;
    p.count = scan.count;
    p.full = scan.is_full_circle();
    p.range_max = scan.range_max;
    float* r = past_ranges_.data() + head_ * cap;
    unsigned char* cv = past_covered_.data() + head_ * cap;
    for (std::size_t i = 0; i < scan.count; ++i) {
      const S x = scan.ranges[i];
      r[i] = float(std::min(x, scan.range_max));  // no return: free up to the range limit, no further
      cv[i] = scan.covered == nullptr || scan.covered[i] ? 1 : 0;
    }
    head_ = head_ + 1 == past_.size() ? 0 : head_ + 1;
    n_past_ = std::min(n_past_ + 1, past_.size());
  }

  /// Closest pairs first within the gate; the rest start tracks or count a miss.
  void associate() {
    std::fill(cl_used_.begin(), cl_used_.begin() + long(n_clusters_), 0);
    std::fill(tr_used_.begin(), tr_used_.begin() + long(n_tracks_), 0);
    const S g2 = p_.gate * p_.gate;
    for (;;) {
      S best = g2;
      std::size_t bt = 0, bc = 0;
      bool found = false;
      for (std::size_t t = 0; t < n_tracks_; ++t) {
        if (tr_used_[t]) continue;
        const Vec2<S> pred = filters_[t].x.template head<2>();
        for (std::size_t k = 0; k < n_clusters_; ++k) {
          if (cl_used_[k]) continue;
          const S d2 = (cl_centroid_[k] - pred).squaredNorm();
          if (d2 <= best) {
            best = d2;
            bt = t;
            bc = k;
            found = true;
          }
        }
      }
      if (!found) break;
      tr_used_[bt] = cl_used_[bc] = 1;
      tracks_[bt].cluster = int(bc);
      correct(bt, cl_centroid_[bc], cl_extent_[bc]);
    }
    // tracks without a cluster: a miss; dropped after max_missed (compacted in place)
    std::size_t w = 0;
    for (std::size_t t = 0; t < n_tracks_; ++t) {
      if (!tr_used_[t]) ++tracks_[t].missed;
      if (tracks_[t].missed > p_.max_missed) continue;
      if (w != t) {
        tracks_[w] = tracks_[t];
        filters_[w] = filters_[t];
      }
      ++w;
    }
    n_tracks_ = w;
    for (std::size_t k = 0; k < n_clusters_; ++k)
      if (!cl_used_[k]) start(cl_centroid_[k], cl_extent_[k], int(k));
  }

  void correct(std::size_t k, const Vec2<S>& z, S extent) {
    Filter& f = filters_[k];
    const S r2 = p_.measurement_noise * p_.measurement_noise;
    const Mat2<S> Sm = f.P.template topLeftCorner<2, 2>() + r2 * Mat2<S>::Identity();
    const S det = Sm(0, 0) * Sm(1, 1) - Sm(0, 1) * Sm(1, 0);  // > 0: P is positive definite, r2 > 0
    Mat2<S> Si;
    Si << Sm(1, 1) / det, -Sm(0, 1) / det, -Sm(1, 0) / det, Sm(0, 0) / det;
    const Eigen::Matrix<S, 4, 2> K = f.P.template leftCols<2>() * Si;
    f.x += K * (z - f.x.template head<2>());
    f.P = (Mat4::Identity() - K * Eigen::Matrix<S, 2, 4>::Identity()) * f.P;
    f.P = S(0.5) * (f.P + f.P.transpose());
    ObstacleTrack<S>& t = tracks_[k];
    ++t.hits;
    t.missed = 0;
    t.extent = extent;
    if (t.hits >= p_.confirm) t.confirmed = true;
    publish(k);
  }

  void start(const Vec2<S>& z, S extent, int cluster) {
    if (n_tracks_ >= tracks_.size()) return;
    const std::size_t k = n_tracks_++;
    Filter& f = filters_[k];
    f.x << z.x(), z.y(), S(0), S(0);
    const S r2 = p_.measurement_noise * p_.measurement_noise, v2 = S(1.5) * S(1.5);
    f.P = Mat4::Zero();
    f.P(0, 0) = f.P(1, 1) = r2;
    f.P(2, 2) = f.P(3, 3) = v2;
    ObstacleTrack<S>& t = tracks_[k];
    t = ObstacleTrack<S>{};
    t.id = next_id_++;
    t.hits = 1;
    t.extent = extent;
    t.cluster = cluster;
    t.confirmed = p_.confirm <= 1;
    publish(k);
  }

  void miss_all() {
    for (std::size_t t = 0; t < n_tracks_; ++t) tr_used_[t] = 0;
    n_clusters_ = 0;
    associate();
  }

  void publish(std::size_t k) {
    const Filter& f = filters_[k];
    ObstacleTrack<S>& t = tracks_[k];
    t.p = f.x.template head<2>();
    t.v = f.x.template tail<2>();
    t.v_cov = f.P.template bottomRightCorner<2, 2>();
    const S speed = t.v.norm();
    t.moving = t.confirmed && t.seen_moving && speed > p_.moving_speed && speed > S(2) * t.speed_sigma();
  }

  ObstacleTrackerParams<S> p_;
  std::vector<ObstacleTrack<S>> tracks_;
  std::vector<Filter> filters_;
  std::size_t n_tracks_ = 0;
  int next_id_ = 1;
  /// A cluster's returns: pts_[b0, e0) and, for the run a full circle wraps, pts_[b1, e1).
  struct Span {
    std::size_t b0 = 0, e0 = 0, b1 = 0, e1 = 0;
  };
  std::vector<Vec2<S>> pts_;
  std::vector<std::size_t> beam_;  ///< the beam of pts_[j]
  BeamDirections<S> dirs_;
  std::vector<std::size_t> cl_begin_;
  std::vector<Vec2<S>> cl_centroid_;
  std::vector<S> cl_extent_;
  std::vector<Span> cl_span_;
  std::vector<unsigned char> cl_used_, tr_used_;
  std::size_t n_clusters_ = 0;
  /// A remembered scan (its ranges and coverage in past_ranges_, past_covered_ at slot * max_beams).
  struct Past {
    Pose2<S> pose{};
    S angle_min = S(0), angle_increment = S(1);
    std::size_t count = 0;
    bool full = false;
    S range_max = S(0);
  };
  std::vector<Past> past_;
  std::vector<float> past_ranges_;
  std::vector<unsigned char> past_covered_;
  std::size_t head_ = 0, n_past_ = 0;
};

/// The moving_obstacles stage as a robot runs it: an ObstacleTracker over the robot's own scan
/// (its teammates' returns already dropped) and the moving returns it yields, for the safety
/// filter's moving barrier; and, for the leader's deadlock indices, the scan with the moving
/// returns taken out. Inactive (the stage off): nothing is allocated and nothing moves.
template <typename S = double>
class MovingObstacles {
 public:
  MovingObstacles(const ObstacleTrackerParams<S>& p, std::size_t max_beams, bool active)
      : active_(active),
        tracker_(p, active ? max_beams : 1),
        moving_(active ? max_beams : 0),
        open_(active ? max_beams : 0) {}

  void reset() {
    tracker_.reset();
    n_ = 0;
  }

  /// One scan (canonical, the robot's own returns) at `pose`, `dt` after the last; `seen`: the
  /// same scan before the teammates' returns were taken out.
  void update(const ScanView<S>& scan, const ScanView<S>& seen, const Pose2<S>& pose, S dt) {
    n_ = 0;
    if (!active_) return;
    if (!is_ok(tracker_.update(scan, pose, dt, &seen))) return;
    n_ = tracker_.moving_returns(moving_.data(), moving_.size());
  }

  /// The last scan's returns that belong to moving tracks, with their velocities.
  const MovingPoint<S>* points() const { return moving_.data(); }
  std::size_t count() const { return n_; }

  /// `scan` (the last scan's beams) with the moving returns' ranges set to range_max: what the
  /// static structure around the robot looks like without the passers-by. `scan` itself when
  /// nothing moves.
  ScanView<S> without_moving(const ScanView<S>& scan) {
    if (n_ == 0 || scan.count > open_.size()) return scan;
    std::copy(scan.ranges, scan.ranges + scan.count, open_.begin());
    tracker_.open_moving(open_.data(), scan.count, scan.range_max);
    ScanView<S> out = scan;
    out.ranges = open_.data();
    return out;
  }

  /// Sets ranges[i] to `value` for the last scan's beams i that returned from a moving track.
  void open(S* ranges, std::size_t count, S value) const {
    if (n_ > 0) tracker_.open_moving(ranges, count, value);
  }

  const ObstacleTracker<S>& tracker() const { return tracker_; }

 private:
  bool active_;
  ObstacleTracker<S> tracker_;
  std::vector<MovingPoint<S>> moving_;
  std::vector<S> open_;
  std::size_t n_ = 0;
};

}  // namespace imavm
