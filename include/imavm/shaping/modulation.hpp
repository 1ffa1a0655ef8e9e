#pragma once
/// @file modulation.hpp
/// Intent-mediated asymmetric vortex modulation: chirality with hysteresis (Eq. (19)), chiral
/// tangent (Eq. (20)), modulation matrix (Eq. (21)) and the modulated velocity (Eqs. (22), (53)).
///
/// Matrix. M = E Lambda E^-1 with E = [r_chi, t_chi], Lambda = diag(lambda_n, lambda_t):
///  - t_chi = k_chi e_z x n = k_chi (-n_y, n_x), the tangent on the side the operator leans to
///    (t_chi . v_cmd = |(n x v_cmd) . e_z| > 0 once k_chi has switched). Eq. (20) as printed,
///    n x (k e_z) = k (n_y, -n_x), combined with Eq. (19) would turn the detour *against* the
///    intent; we keep (19) and flip the order of the cross product in (20).
///  - r_chi = cos(phi) n + sin(phi) t_chi, the normal tilted towards the chiral side by
///    phi = phi_max w(h). This is what makes M asymmetric: with E orthonormal (phi = 0) M is
///    symmetric and a command pointing straight at a symmetric obstacle is only damped, which
///    leaves a stationary point on the boundary (Khansari-Zadeh & Billard 2012). The tilt maps the
///    approaching normal component into tangential motion.
///  Closed form: M = lambda_n n n^T + lambda_t t t^T + (lambda_n - lambda_t) tan(phi) t n^T.
///  Since n is orthogonal to t, n^T M = lambda_n n^T for every phi, which is what Theorem 2 (Eqs. (69)-(74))
///  uses.
///
/// Eigenvalue schedules (the paper gives none). With h = D_min - r_safe the clearance beyond the
/// safety radius and s = clamp(h / (rho_0 - r_safe), 0, 1), the weight w = (1 - s)^2 is 1 on the
/// boundary, 0 from rho_0 on (C^1 there):
///   lambda_n = 1 - w   (0 on the boundary, 1 far away)
///   lambda_t = 1 + kappa_t w   (> 1 near, 1 far away)
/// so M = I exactly outside the influence radius. Tail effect off: when the command leaves the
/// obstacle (n . v >= 0) lambda_n = 1 and phi = 0 (nothing damps or deflects a retreat); both
/// changes multiply n . v, so the modulated velocity stays continuous in v.

#include <algorithm>
#include <cmath>
#include <string>

#include "imavm/param_schema.hpp"
#include "imavm/perception/anisotropic_field.hpp"
#include "imavm/shaping/early_intent.hpp"
#include "imavm/shaping/half_planes.hpp"

namespace imavm {

/// Which modulation to build.
enum class ModulationVariant {
  chiral,     ///< IM-AVM: asymmetric (tilted) matrix on the operator's side, normal of Theorem 2.
  straight,   ///< Orthonormal E on the normal of Theorem 2: no vortex to either side (a follower
              ///< steering for a trail point in sight).
  symmetric,  ///< Baseline: orthonormal E (Khansari-Zadeh & Billard 2012) on the F_env direction,
              ///< fixed tangent side.
};

template <typename S = double>
struct ModulationParams {
  S rho_0 = S(1.2);          ///< Influence radius [m] (Table 1); M = I for D_min >= rho_0. > r_safe.
  S r_safe = S(0.40);        ///< Safety radius [m]: the boundary dS is D_min = r_safe (footprint
                             ///< radius plus margin). >= 0.
  S kappa_t = S(0.6);        ///< Tangential gain: lambda_t = 1 + kappa_t on the boundary. >= 0.
  S phi_max = S(0.7854);     ///< Chiral tilt on the boundary [rad], in [0, 1.4] (tan(phi) <= 5.8).
  S delta_hyst = S(0.15);    ///< delta_hyst of Eq. (19) (Table 1), on the normalised command, [0, 1).
  int initial_k_chi = 1;     ///< k_chi before the operator first leans to a side: +1 or -1.
  S intent_memory = S(5.0);  ///< A lean given while no obstacle is in range chooses the side of
                             ///< the next one met within this long [s], >= 0 (0: forgotten).
  bool tail_effect = false;  ///< true: damp the normal component also when moving away.
  S corner_band = S(0.1);    ///< Clearance [m] beyond r_safe within which a second wall in range
                             ///< constrains the modulated velocity (modulated_velocity(): the
                             ///< speed towards it is cut in proportion to h_j / corner_band). > 0.

  template <class Self, class V>
  static void fields(Self& s, V& v) {
    using namespace bounds;
    v.internal("rho_0", s.rho_0, "m", above(0), "M = I for D_min >= rho_0; set from field.rho_0");
    v.number("r_safe", s.r_safe, "m", at_least(0), "safety radius: the boundary dS is D_min = r_safe");
    v.number("kappa_t", s.kappa_t, "", at_least(0),
             "tangential gain: lambda_t = 1 + kappa_t on the boundary (Eq. (21))");
    v.number("phi_max", s.phi_max, "rad", closed(0, 1.4), "chiral tilt on the boundary (Eq. (20))");
    v.number("delta_hyst", s.delta_hyst, "", right_open(0, 1),
             "delta_hyst of Eq. (19) on the normalised command (Table 1)");
    v.number("initial_k_chi", s.initial_k_chi, "", closed(-1, 1),
             "k_chi before the operator first leans to a side");
    v.number("intent_memory", s.intent_memory, "s", at_least(0),
             "a lean given with no obstacle in range picks the side of the next one met within this long",
             Stage::early_intent);
    v.flag("tail_effect", s.tail_effect,
           "damp the normal component also when moving away (Eq. (22) without the tail rule)");
    v.number("corner_band", s.corner_band, "m", above(0),
             "clearance beyond r_safe within which a second wall in range constrains the velocity (Theorem 2 "
             "at corners)");
    v.require(s.r_safe < s.rho_0, "r_safe", "r_safe < field.rho_0");
    v.require(s.initial_k_chi != 0, "initial_k_chi", "initial_k_chi = -1 or 1");
  }
  void validate() const { validate_fields(*this, "ModulationParams"); }
};

/// rho_0 is one symbol of Eqs. (15) and (21): the field acts where the modulation does. Throws
/// imavm::Error naming `owner` when the field's and the modulation's differ (docs/equations.md
/// “One knob per symbol”).
template <typename S>
void check_one_rho_0(const char* owner, const AnisotropicFieldParams<S>& field,
                     const ModulationParams<S>& m) {
  if (field.rho_0 != m.rho_0)
    throw Error(std::string(owner) + ": field.rho_0 = " + std::to_string(field.rho_0) +
                " and modulation.rho_0 = " + std::to_string(m.rho_0) +
                " differ: allowed equal (one symbol, rho_0 of Eqs. (15) and (21))");
}

/// M and its ingredients at one position for one command.
template <typename S = double>
struct ModulationFrame {
  Mat2<S> M = Mat2<S>::Identity();
  Vec2<S> n = Vec2<S>::UnitX();  ///< Unit normal (away from the obstacles).
  Vec2<S> t = Vec2<S>::UnitY();  ///< Chiral unit tangent t_chi.
  S lambda_n = S(1);
  S lambda_t = S(1);
  S phi = S(0);                              ///< Tilt of r_chi [rad].
  S weight = S(0);                           ///< w(h) in [0, 1].
  S h = std::numeric_limits<S>::infinity();  ///< Clearance D_min - r_safe [m].
};

/// Eq. (20) (order of the cross product fixed, see file comment): t_chi = k e_z x n.
template <typename S>
Vec2<S> chiral_tangent(const Vec2<S>& n, int k_chi) {
  return S(k_chi) * Vec2<S>(-n.y(), n.x());
}

/// The schedule weight w(h), 1 on the boundary and 0 from rho_0 on.
template <typename S>
S modulation_weight(const ModulationParams<S>& p, S D_min) {
  const S h = D_min - p.r_safe;
  const S s = clamp(h / (p.rho_0 - p.r_safe), S(0), S(1));
  return (S(1) - s) * (S(1) - s);
}

/// The modulation's normal: n = normalise((1 - w) n_F + w n_D), with n_F the direction of F_env,
/// n_D = grad D_min / |grad D_min| and w the schedule weight (1 on the boundary, 0 from rho_0 on).
/// On the boundary n = n_D exactly, so that n^T M v = lambda_n n^T v = 0 there is the rate of change
/// of D_min itself (Theorem 2, Eqs. (69)-(74), holds as proved); away from it the smooth aggregate
/// direction keeps the detour free of the jumps of the nearest point (at the bisector of a corner
/// n_D switches between the walls). The paper's n_i of Eq. (15) is read as this normal; with
/// n = n_F alone the modulated velocity can decrease D_min on the boundary (tested).
template <typename S>
Vec2<S> modulation_normal(const ModulationParams<S>& p, const FieldSample<S>& f) {
  const S w = modulation_weight(p, f.D_min);
  const Vec2<S> n = (S(1) - w) * f.n_W + w * f.n_nearest_W;
  const S len = n.norm();
  return len > S(1e-6) ? Vec2<S>(n / len) : f.n_nearest_W;
}

/// Eq. (21) for command v_in (v_in only decides the tail-effect rule).
template <typename S>
ModulationFrame<S> modulation_matrix(const ModulationParams<S>& p, const FieldSample<S>& f, int k_chi,
                                     const Vec2<S>& v_in,
                                     ModulationVariant variant = ModulationVariant::chiral) {
  ModulationFrame<S> m;
  // IM-AVM builds M on the normal Theorem 2 needs; the plain-modulation baseline stays as it was
  // compared (the F_env direction), so that its figures are those of the method as published here
  m.n = variant == ModulationVariant::symmetric ? f.n_W : modulation_normal(p, f);
  m.t = chiral_tangent(m.n, k_chi);
  m.h = f.D_min - p.r_safe;
  if (!f.has_obstacle() || !(f.D_min < p.rho_0)) return m;  // M = I
  m.weight = modulation_weight(p, f.D_min);
  m.lambda_n = S(1) - m.weight;
  m.lambda_t = S(1) + p.kappa_t * m.weight;
  m.phi = variant == ModulationVariant::chiral ? p.phi_max * m.weight : S(0);
  if (!p.tail_effect && m.n.dot(v_in) >= S(0)) {
    m.lambda_n = S(1);
    m.phi = S(0);
  }
  m.M = m.lambda_n * m.n * m.n.transpose() + m.lambda_t * m.t * m.t.transpose() +
        (m.lambda_n - m.lambda_t) * std::tan(m.phi) * m.t * m.n.transpose();
  return m;
}

/// Eq. (22) wherever D_min is not smooth: v = M v_in, then the velocity nearest to it that keeps
/// every active constraint of the field (FieldSample::constraints, the local minima of D_i: one
/// per wall or object in range) from closing faster than its clearance allows,
///
///   n_j . v >= c(h_j) min(0, n_j . v_in, n_j . M v_in)   for every other minimum j,
///   n_0 . v >= min(0, n_0 . M v_in)                       for the nearest (M's own),
///
/// with h_j = D_j - r_safe and c(h) = clamp(h / corner_band, 0, 1), 0 on the boundary like
/// lambda_n and 1 from corner_band on (the bound is then slack). M is built on the nearest
/// point's normal, so on the boundary of that point alone Eq. (21) gives n_0 . M v_in >= 0; at a
/// concave corner a second wall j is then approached at whatever rate the vortex's tangent
/// has towards it, and D_min (the smaller of the two) decreases once the two are tied: the corner's
/// apex attracts (Theorem 2 holds for a smooth D_min only). The constraints make Theorem 2 hold for
/// every active constraint: on the boundary of wall j c = 0, so n_j . v >= 0 (Nagumo's condition
/// for the non-smooth D_min = min_j D_j), while beyond corner_band the bound is slack (so v is
/// continuous in x). M's own constraint keeps what Eq. (21) gave for the nearest. Every bound is <= 0, so
/// standing still is always feasible and |v| <= |M v_in|; with one wall in range v = M v_in exactly. Only the
/// modulations on the normal of Theorem 2 (chiral, straight) carry the constraints; the symmetric baseline is
/// M v_in as published. docs/equations.md, "Theorem 2 where D_min is not smooth".
template <typename S>
Vec2<S> modulated_velocity(const ModulationParams<S>& p, const FieldSample<S>& f, const ModulationFrame<S>& m,
                           const Vec2<S>& v_in, ModulationVariant variant) {
  const Vec2<S> v = m.M * v_in;
  if (variant == ModulationVariant::symmetric || f.n_constraints < 2 || !(f.D_min < p.rho_0)) return v;
  HalfPlane<S> c[FieldSample<S>::kMaxConstraints];  // -n_j . v <= -bound_j
  int k = 0;
  bool binding = false;
  for (std::size_t j = 0; j < f.n_constraints; ++j) {
    const FieldConstraint<S>& fc = f.constraints[j];
    const S nv = fc.n_W.dot(v);
    const S bound = fc.index == f.nearest ? std::min(S(0), nv)
                                          : clamp((fc.D - p.r_safe) / p.corner_band, S(0), S(1)) *
                                                std::min({S(0), fc.n_W.dot(v_in), nv});
    c[k++] = HalfPlane<S>{Vec2<S>(-fc.n_W), -bound};
    binding = binding || nv < bound;
  }
  if (!binding) return v;
  bool feasible = false;
  const Vec2<S> out = closest_in_half_planes(v, c, k, std::numeric_limits<S>::infinity(), feasible);
  return feasible ? out : Vec2<S>::Zero();  // 0 satisfies every bound
}

/// Eq. (19): the chirality factor with hysteresis. The cross product uses the normalised command,
/// so delta_hyst compares the sine of the angle between n and v_cmd (dimensionless). k_chi only
/// changes while an obstacle is in range and the command is non-zero.
///
/// Reference normal: the cross product is taken with the normal the obstacle had when it came into
/// range (held until no obstacle is in range), not the instantaneous one. Sliding along a wall the
/// normal rotates by tens of degrees at its ends; with the instantaneous normal a straight command
/// would then read as a lean to the other side and k_chi would flip back and forth (the detour
/// oscillates). Holding the engagement normal keeps Eq. (19) a test of the operator's intent, which
/// is what the paper asks of it ("inheriting the topological detour direction").
///
/// The early_intent stage (early_intent.hpp): a lean given before the obstacle is in range picks
/// the side taken when it comes into range.
template <typename S = double>
class ChiralitySelector {
 public:
  /// `early_intent`: remember a lean given before the obstacle is in range (early_intent.hpp).
  explicit ChiralitySelector(const ModulationParams<S>& p = {}, S dt = S(0.05), bool early_intent = true)
      : k0_(p.initial_k_chi),
        delta_(p.delta_hyst),
        dt_(dt),
        use_early_(early_intent),
        early_(p.delta_hyst, p.intent_memory, dt) {
    k_ = k0_;
  }
  void reset() {
    k_ = k0_;
    engaged_ = false;
    early_.reset();
  }
  int update(const Vec2<S>& n, const Vec2<S>& v_cmd, bool obstacle_in_range) {
    const S speed = v_cmd.norm();
    const bool moving = speed > S(1e-6) && v_cmd.allFinite();
    early_.tick();
    if (hold_ > S(0)) {  // a side handed over by the escape: held, engaged on the current normal
      hold_ -= dt_;
      engaged_ = obstacle_in_range && n.allFinite();
      if (engaged_) n_ref_ = n;
      return k_;
    }
    if (!obstacle_in_range || !n.allFinite()) {
      engaged_ = false;
      if (use_early_ && moving) early_.observe(Vec2<S>(v_cmd / speed));  // [early_intent]
      return k_;
    }
    if (!engaged_) {
      n_ref_ = n;
      engaged_ = true;
      const int k = early_.take();
      if (use_early_ && k != 0) k_ = k;  // [early_intent]
    }
    if (!moving) return k_;
    const S c = cross2(n_ref_, Vec2<S>(v_cmd / speed));
    if (std::abs(c) > delta_) k_ = c > S(0) ? 1 : -1;
    return k_;
  }
  int k_chi() const { return k_; }
  /// Sets the side to k (+1 or -1) and holds it for `hold` seconds against the operator's lean
  /// (the boundary-following escape hands its side over to ASSIST).
  void force(int k, S hold) {
    k_ = k;
    hold_ = hold;
    early_.forget();
  }

 private:
  int k0_;
  S delta_, dt_;
  bool use_early_;
  EarlyIntent<S> early_;
  S hold_ = S(0);
  int k_ = 1;
  bool engaged_ = false;
  Vec2<S> n_ref_ = Vec2<S>::UnitX();
};

}  // namespace imavm
