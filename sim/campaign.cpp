#include "imavm_sim/campaign.hpp"

#include "imavm_sim/occupancy_map.hpp"
#include "imavm_sim/shortest_path.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "imavm_sim/scenario.hpp"
#include "imavm_sim/yaml_reader.hpp"

namespace imavm::sim {

struct SiteMap {
  OccupancyMap grid;
  std::vector<Obstacle> boxes;  ///< the occupied cells, as the scenario loader makes them
};

namespace {

constexpr double kPi = 3.14159265358979323846;

struct RangeKey {
  const char* key;
  Range FamilySpec::*member;
  double lo, hi;
  const char* unit;
};
struct NumberKey {
  const char* key;
  double FamilySpec::*member;
  double lo, hi;
  const char* unit;
};

// Every key of a family with its allowed values (docs/campaigns.md lists the same table).
const RangeKey kRangeKeys[] = {
    {"obstacles", &FamilySpec::obstacles, 0, 200, ""},
    {"obstacle_size", &FamilySpec::obstacle_size, 0.05, 10, "m"},
    {"feature_at", &FamilySpec::feature_at, 0.1, 0.9, "(fraction of the goal distance)"},
    {"wall_length", &FamilySpec::wall_length, 0.5, 50, "m"},
    {"wall_angle", &FamilySpec::wall_angle, -1.2, 1.2, "rad"},
    {"wall_offset", &FamilySpec::wall_offset, -20, 20, "m"},
    {"mouth", &FamilySpec::mouth, 0.5, 20, "m"},
    {"depth", &FamilySpec::depth, 0.5, 20, "m"},
    {"gap", &FamilySpec::gap, 0.1, 10, "(multiple of W_safe)"},
    {"gap_offset", &FamilySpec::gap_offset, -10, 10, "m"},
    {"corridor_width", &FamilySpec::corridor_width, 0.6, 20, "m"},
    {"corridor_length", &FamilySpec::corridor_length, 0.5, 100, "m"},
    {"followers", &FamilySpec::followers, 0, double(kMaxFollowers), ""},
    {"spacing", &FamilySpec::spacing, 0.9, 5, "m"},
    {"goal_distance", &FamilySpec::goal_distance, 3, 500, "m"},
    {"goal_lateral", &FamilySpec::goal_lateral, -100, 100, "m"},
    {"speed", &FamilySpec::speed, 0.05, 2, "m/s"},
    {"reaction_time", &FamilySpec::reaction_time, 0, 5, "s"},
    {"noise", &FamilySpec::noise, 0, 1, "m/s"},
    {"force_yield", &FamilySpec::force_yield, 0, 10, "m/s/N"},
    {"delay", &FamilySpec::delay, 0, 1, "s"},
    {"high_delay", &FamilySpec::high_delay, 0, 1, "s"},
    {"jitter", &FamilySpec::jitter, 0, 0.5, "s"},
    {"loss", &FamilySpec::loss, 0, 0.99, ""},
    {"disturbance_force", &FamilySpec::disturbance_force, 0, 100, "N"},
    {"disturbance_torque", &FamilySpec::disturbance_torque, 0, 100, "N m"},
    {"walkers", &FamilySpec::walkers, 0, 30, ""},
    {"walker_speed", &FamilySpec::walker_speed, 0.05, 3, "m/s"},
};
const NumberKey kNumberKeys[] = {
    {"cylinder_fraction", &FamilySpec::cylinder_fraction, 0, 1, ""},
    {"band", &FamilySpec::band, 1, 200, "m"},
    {"arch_fraction", &FamilySpec::arch_fraction, 0, 1, ""},
    {"behind_fraction", &FamilySpec::behind_fraction, 0, 1, ""},
    {"push_fraction", &FamilySpec::push_fraction, 0, 1, ""},
    {"high_delay_fraction", &FamilySpec::high_delay_fraction, 0, 1, ""},
    {"duration_factor", &FamilySpec::duration_factor, 1, 20, ""},
    {"duration_extra", &FamilySpec::duration_extra, 0, 1000, "s"},
    {"formation_tolerance", &FamilySpec::formation_tolerance, 0, 10, "m"},
    {"start_clearance", &FamilySpec::start_clearance, 0.2, 5, "m"},
    {"max_detour", &FamilySpec::max_detour, 1, 100, "(shortest way / straight distance)"},
};

std::string allowed_family_keys(bool with_identity) {
  std::string s = with_identity ? "name, kind, count, " : "";
  for (const auto& k : kRangeKeys) s += std::string(k.key) + ", ";
  for (const auto& k : kNumberKeys) s += std::string(k.key) + ", ";
  return s + "shapes, rotate, map, sensors, walker_pattern";
}

std::string fmt(double v, const char* f = "%.4f") {
  char b[40];
  std::snprintf(b, sizeof b, f, std::abs(v) < 5e-7 ? 0.0 : v);
  return b;
}

Range read_range(const Reader& r, const YAML::Node& n, const std::string& path, const RangeKey& k) {
  Range out;
  if (n.IsSequence()) {
    if (n.size() != 2) r.fail(n, path, "expected a number or [lo, hi]");
    out.lo = r.number(n[0], path + "[0]", k.lo, k.hi, false, false, k.unit);
    out.hi = r.number(n[1], path + "[1]", k.lo, k.hi, false, false, k.unit);
    if (out.hi < out.lo)
      r.fail(n, path, "[lo, hi] with hi < lo (" + fmt(out.hi, "%g") + " < " + fmt(out.lo, "%g") + ")");
  } else {
    out.lo = out.hi = r.number(n, path, k.lo, k.hi, false, false, k.unit);
  }
  return out;
}

/// Applies the keys of `n` to `f` (defaults or a family).
void read_family_keys(const Reader& r, const YAML::Node& n, const std::string& path, FamilySpec& f,
                      bool identity) {
  if (!n.IsMap()) r.fail(n, path, "expected a mapping");
  for (const auto& kv : n) {
    const std::string k = kv.first.Scalar();
    const std::string p = path + "." + k;
    const YAML::Node v = kv.second;
    if (identity && k == "name") {
      f.name = r.text(v, p);
      if (f.name.empty() || f.name.find_first_of("/,\" \t") != std::string::npos)
        r.fail(v, p, "must be non-empty, without '/', ',', '\"' or spaces");
    } else if (identity && k == "kind") {
      const std::string s = r.choice(v, p, {"clutter", "wall", "u_trap", "gap", "corridor", "map_patch"});
      f.kind = s == "clutter"    ? FamilySpec::Kind::clutter
               : s == "wall"     ? FamilySpec::Kind::wall
               : s == "u_trap"   ? FamilySpec::Kind::u_trap
               : s == "gap"      ? FamilySpec::Kind::gap
               : s == "corridor" ? FamilySpec::Kind::corridor
                                 : FamilySpec::Kind::map_patch;
    } else if (identity && k == "count") {
      f.count = r.integer(v, p, 1, 10000000);
    } else if (k == "shapes") {
      const YAML::Node list = v.IsSequence() ? v : YAML::Node();
      if (!v.IsSequence() || v.size() == 0)
        r.fail(v, p, "expected a non-empty list of wedge | column | line | grid");
      f.shapes.clear();
      for (std::size_t i = 0; i < list.size(); ++i)
        f.shapes.push_back(
            r.choice(list[i], p + "[" + std::to_string(i) + "]", {"wedge", "column", "line", "grid"}));
    } else if (k == "map") {
      // relative to the campaign file, made absolute so that a world file runs from anywhere
      const std::filesystem::path mp(r.text(v, p));
      f.map =
          std::filesystem::absolute(mp.is_absolute() ? mp : std::filesystem::path(r.file).parent_path() / mp)
              .lexically_normal()
              .string();
      auto site = std::make_shared<SiteMap>();
      site->grid = read_occupancy_map(f.map, r, v, p);
      site->boxes = site->grid.boxes();
      f.site = std::move(site);
    } else if (k == "rotate") {
      const std::string s = r.choice(v, p, {"true", "false"});
      f.rotate = s == "true";
    } else if (k == "sensors") {
      f.sensors = r.choice(v, p, {"lidar360", "front270", "two270"});
    } else if (k == "walker_pattern") {
      f.walker_pattern = r.choice(v, p, {"crossing", "head_on", "overtaking", "crowd"});
    } else {
      const auto rk = std::find_if(std::begin(kRangeKeys), std::end(kRangeKeys),
                                   [&](const RangeKey& x) { return k == x.key; });
      const auto nk = std::find_if(std::begin(kNumberKeys), std::end(kNumberKeys),
                                   [&](const NumberKey& x) { return k == x.key; });
      if (rk != std::end(kRangeKeys)) {
        f.*(rk->member) = read_range(r, v, p, *rk);
      } else if (nk != std::end(kNumberKeys)) {
        f.*(nk->member) = r.number(v, p, nk->lo, nk->hi, false, false, nk->unit);
      } else {
        r.fail(kv.first, p, "unknown key '" + k + "' (allowed: " + allowed_family_keys(identity) + ")");
      }
    }
  }
}

// ------------------------------------------------------------------ generation

/// Uniform doubles from a standard-specified engine (std::mt19937_64 is the same everywhere; the
/// standard distributions are not), so a world is the same on every machine.
struct Draw {
  std::mt19937_64 eng;
  explicit Draw(std::uint64_t seed) : eng(seed) {}
  double u() { return double(eng() >> 11) * (1.0 / 9007199254740992.0); }
  double in(const Range& r) { return r.lo + (r.hi - r.lo) * u(); }
  long count(const Range& r) { return long(std::floor(in(r) + 1e-9)); }
  bool chance(double p) { return u() < p; }
  std::size_t pick(std::size_t n) { return std::min(n - 1, std::size_t(u() * double(n))); }
};

/// What has been placed: walls as thick segments, clutter as bounding discs.
struct Occupancy {
  struct Disc {
    V2 c;
    double r;
  };
  std::vector<Disc> discs, keep_out;
  std::vector<std::pair<V2, V2>> segments;
  double thickness = 0.15;

  /// Free distance from a disc (c, r) to everything placed (negative: overlap).
  double room(const V2& c, double r) const {
    double best = 1e9;
    for (const auto& d : discs) best = std::min(best, (d.c - c).norm() - d.r - r);
    for (const auto& d : keep_out) best = std::min(best, (d.c - c).norm() - d.r - r);
    for (const auto& s : segments)
      best = std::min(best, point_segment_distance(c, s.first, s.second) - 0.5 * thickness - r);
    return best;
  }
};

/// The world's obstacles in the canonical frame, and what they occupy.
struct Builder {
  std::vector<Obstacle> obstacles;
  double area = 0;
  Occupancy occ;

  void wall(const std::vector<V2>& pts) {
    Obstacle o;
    o.type = Obstacle::Type::wall;
    o.points = pts;
    o.thickness = occ.thickness;
    for (std::size_t i = 1; i < pts.size(); ++i) {
      occ.segments.emplace_back(pts[i - 1], pts[i]);
      area += o.thickness * (pts[i] - pts[i - 1]).norm();
    }
    obstacles.push_back(o);
  }
  void box(const V2& c, const V2& size, double yaw) {
    Obstacle o;
    o.type = Obstacle::Type::box;
    o.center = c;
    o.size = size;
    o.yaw = yaw;
    occ.discs.push_back({c, 0.5 * size.norm()});
    area += size.x() * size.y();
    obstacles.push_back(o);
  }
  void cylinder(const V2& c, double radius) {
    Obstacle o;
    o.type = Obstacle::Type::cylinder;
    o.center = c;
    o.radius = radius;
    occ.discs.push_back({c, radius});
    area += kPi * radius * radius;
    obstacles.push_back(o);
  }
};

std::vector<V2> formation_offsets(const std::string& shape, long n, double s) {
  std::vector<V2> o;
  for (long k = 1; k <= n; ++k) {
    if (shape == "wedge") {
      const long row = (k + 1) / 2;
      o.emplace_back(-s * double(row), (k % 2 ? 1.0 : -1.0) * 0.8 * s * double(row));
    } else if (shape == "column") {
      o.emplace_back(-s * double(k), 0.0);
    } else if (shape == "line") {
      o.emplace_back(-s, (double(k) - 0.5 * double(n + 1)) * s);
      if (o.back().norm() < 0.9) o.back().x() = -std::max(s, 0.9);
    } else {  // grid: rows of four behind the leader
      const long row = (k - 1) / 4 + 1, col = (k - 1) % 4;
      o.emplace_back(-s * double(row), (double(col) - 1.5) * s);
    }
  }
  return o;
}

/// An obstacle of the canonical frame (the leader at the origin facing +x) in the world frame, where
/// the start lies at `origin` and the canonical frame is turned by `phi`.
Obstacle placed(Obstacle o, const V2& origin, double phi) {
  const Mat2<double> R = rotation(phi);
  o.center = origin + R * o.center;
  o.yaw += phi;
  for (V2& p : o.points) p = origin + R * p;
  return o;
}

const char* kind_name(FamilySpec::Kind k) {
  switch (k) {
    case FamilySpec::Kind::clutter:
      return "clutter";
    case FamilySpec::Kind::wall:
      return "wall";
    case FamilySpec::Kind::u_trap:
      return "u_trap";
    case FamilySpec::Kind::gap:
      return "gap";
    case FamilySpec::Kind::corridor:
      return "corridor";
    case FamilySpec::Kind::map_patch:
      return "map_patch";
  }
  return "?";
}

}  // namespace

long CampaignSpec::total() const {
  long n = 0;
  for (const auto& f : families) n += f.count;
  return n;
}

const FamilySpec& CampaignSpec::family_of(long index) const {
  for (const auto& f : families) {
    if (index < f.count) return f;
    index -= f.count;
  }
  throw Error("world index out of range");
}

CampaignSpec load_campaign(const std::string& path, double w_safe) {
  CampaignSpec c;
  c.file = path;
  c.w_safe = w_safe;
  {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError(path + ": cannot read the file");
    std::ostringstream ss;
    ss << in.rdbuf();
    c.text = ss.str();
  }
  const YAML::Node root = load_file(path);
  const Reader r{path};
  if (root.IsNull()) throw InputError(path + ": the campaign is empty (expected name, seed, families)");
  r.map(root, "", {"name", "seed", "defaults", "families", "extends", "overrides"});
  if (!root["name"]) r.fail(root, "", "missing key 'name'");
  c.name = r.text(root["name"], "name");
  if (c.name.empty() || c.name.find_first_of("/,\" \t") != std::string::npos)
    r.fail(root["name"], "name", "must be non-empty, without '/', ',', '\"' or spaces");
  // `extends: FILE`: the families (and defaults and seed) of another campaign file, with
  // `overrides` applied over every family's own keys
  std::string base_path = path;
  if (const YAML::Node e = root["extends"]) {
    for (const char* own : {"families", "defaults"})
      if (root[own])
        r.fail(root[own], own,
               "a campaign that extends another takes its families and defaults (give overrides)");
    const std::filesystem::path bp(r.text(e, "extends"));
    base_path =
        (bp.is_absolute() ? bp : std::filesystem::path(path).parent_path() / bp).lexically_normal().string();
    if (!std::filesystem::is_regular_file(base_path))
      r.fail(e, "extends", "file '" + base_path + "' does not exist");
    std::ifstream in(base_path, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    c.text += "\n# extends " + base_path + ":\n" + ss.str();
  }
  // (a node of its own: assigning to a YAML::Node copied from root would overwrite root)
  const YAML::Node base = root["extends"] ? load_file(base_path) : root;
  const Reader br{base_path};
  if (root["extends"]) {
    if (!base.IsMap()) br.fail(base, "", "expected a campaign mapping");
    br.map(base, "", {"name", "seed", "defaults", "families"});
  }
  if (root["seed"])
    c.seed = std::uint64_t(r.integer(root["seed"], "seed", 0, 4000000000L));
  else if (base["seed"])
    c.seed = std::uint64_t(br.integer(base["seed"], "seed", 0, 4000000000L));
  FamilySpec defaults;
  if (base["defaults"]) read_family_keys(br, base["defaults"], "defaults", defaults, false);
  const YAML::Node over = root["overrides"];
  if (over && !root["extends"])
    r.fail(over, "overrides", "only a campaign that extends another has overrides");
  const YAML::Node fams = base["families"];
  if (!fams || !fams.IsSequence() || fams.size() == 0)
    br.fail(fams ? fams : base, "families", "expected a non-empty list of families");
  for (std::size_t i = 0; i < fams.size(); ++i) {
    const std::string p = "families[" + std::to_string(i) + "]";
    FamilySpec f = defaults;
    if (!fams[i].IsMap()) br.fail(fams[i], p, "expected a mapping with name, kind, count");
    for (const char* need : {"name", "kind", "count"})
      if (!fams[i][need]) br.fail(fams[i], p, std::string("missing key '") + need + "'");
    read_family_keys(br, fams[i], p, f, true);
    if (over) read_family_keys(r, over, "overrides", f, false);
    if (f.kind == FamilySpec::Kind::map_patch && !f.site)
      br.fail(fams[i], p, "a map_patch family needs 'map' (a map_server YAML file)");
    if (f.kind != FamilySpec::Kind::map_patch && f.site)
      br.fail(fams[i]["map"] ? fams[i]["map"] : fams[i], p + ".map",
              "only a map_patch family draws its worlds on a map (this family's kind is " +
                  std::string(kind_name(f.kind)) + ")");
    for (const auto& g : c.families)
      if (g.name == f.name) br.fail(fams[i]["name"], p + ".name", "'" + f.name + "' names two families");
    c.families.push_back(f);
  }
  if (c.total() > 100000000L) br.fail(fams, "families", "more than 10^8 worlds in all");
  return c;
}

std::vector<std::string> world_columns() {
  return {"world",
          "family",
          "kind",
          "world_seed",
          "followers",
          "shape",
          "obstacles",
          "clutter_density",
          "goal_distance",
          "feature_width",
          "forward_delay",
          "backward_delay",
          "jitter",
          "loss",
          "disturbance_force",
          "operator",
          "operator_speed",
          "duration",
          "walkers"};
}

namespace {

/// World `index` drawn from `draw_seed`; `reachable` says whether the goal can be reached.
World draw_world(const CampaignSpec& c, long index, std::uint64_t draw_seed, bool& reachable) {
  const FamilySpec& f = c.family_of(index);
  Draw draw(draw_seed);
  World w;
  w.index = index;
  char nm[32];
  std::snprintf(nm, sizeof nm, "_%06ld", index);
  w.name = c.name + nm;

  // canonical frame: the leader at the origin facing +x, the goal ahead
  // a pushing operator drives straight ahead, so its goal lies on the start heading
  const bool push = draw.chance(f.push_fraction);
  const double D = draw.in(f.goal_distance), lateral = draw.in(f.goal_lateral);
  const V2 goal(D, push || f.site ? 0.0 : lateral);  // a map world faces its goal
  const long n_f = draw.count(f.followers);
  const std::string shape = f.shapes[draw.pick(f.shapes.size())];
  const double spacing = draw.in(f.spacing);
  const auto offsets = formation_offsets(shape, n_f, spacing);
  // a map_patch world: the canonical frame sits at a free start on the map, facing a free goal
  // D ahead; every robot's start and the goal keep start_clearance from the occupied cells
  V2 origin_w = V2::Zero();
  double heading = 0.0;
  if (f.site) {
    bool started = false;
    for (int attempt = 0; attempt < 2000 && !started; ++attempt) {
      origin_w = f.site->grid.point_at(draw.u(), draw.u());
      heading = 2.0 * kPi * draw.u() - kPi;
      const Mat2<double> R = rotation(heading);
      started = f.site->grid.free_within(origin_w, f.start_clearance) &&
                f.site->grid.free_within(origin_w + R * goal, f.start_clearance);
      for (std::size_t k = 0; started && k < offsets.size(); ++k)
        started = f.site->grid.free_within(origin_w + R * offsets[k], f.start_clearance);
    }
    if (!started) {
      reachable = false;
      return w;
    }
  }
  const Mat2<double> R_site = rotation(heading);
  Builder b;
  b.occ.keep_out.push_back({V2::Zero(), 1.0});
  for (const auto& o : offsets) b.occ.keep_out.push_back({o, 1.0});
  b.occ.keep_out.push_back({goal, 1.5});
  auto path_y = [&](double x) { return goal.y() * std::clamp(x / D, 0.0, 1.0); };

  // the feature across the path
  double feature_width = 0;
  const double x_f = draw.in(f.feature_at) * D;
  switch (f.kind) {
    case FamilySpec::Kind::clutter:
    case FamilySpec::Kind::map_patch:
      break;
    case FamilySpec::Kind::wall: {
      const double L = draw.in(f.wall_length), a = draw.in(f.wall_angle);
      const V2 ctr(x_f, path_y(x_f) + draw.in(f.wall_offset)), dir(-std::sin(a), std::cos(a));
      b.wall({ctr - 0.5 * L * dir, ctr + 0.5 * L * dir});
      feature_width = L;
      break;
    }
    case FamilySpec::Kind::u_trap: {
      const double m = draw.in(f.mouth), h = draw.in(f.depth);
      const bool arch = draw.chance(f.arch_fraction);
      const double y0 = path_y(x_f) + draw.in(f.gap_offset);
      const double x0 = std::min(x_f, D - h - (arch ? 0.5 * m : 0.0) - 2.5);
      std::vector<V2> pts{{x0, y0 + 0.5 * m}, {x0 + h, y0 + 0.5 * m}};
      if (arch) {
        for (int k = 1; k < 8; ++k) {
          const double phi = 0.5 * kPi - kPi * double(k) / 8.0;
          pts.emplace_back(x0 + h + 0.5 * m * std::cos(phi), y0 + 0.5 * m * std::sin(phi));
        }
      }
      pts.emplace_back(x0 + h, y0 - 0.5 * m);
      pts.emplace_back(x0, y0 - 0.5 * m);
      b.wall(pts);
      // the trap's inside stays empty: clutter only outside it
      for (double x = x0 + 0.25 * m; x < x0 + h + (arch ? 0.5 * m : 0.0); x += 0.25 * m)
        b.occ.keep_out.push_back({V2(x, y0), 0.5 * m});
      feature_width = m;
      break;
    }
    case FamilySpec::Kind::gap: {
      const double g = draw.in(f.gap) * c.w_safe, off = draw.in(f.gap_offset);
      const double L = std::max(draw.in(f.wall_length), 2.0 * (std::abs(off) + 0.5 * g) + 1.0);
      const double yc = path_y(x_f), t2 = 0.5 * 0.15;
      b.wall({{x_f, yc - 0.5 * L}, {x_f, yc + off - 0.5 * g - t2}});
      b.wall({{x_f, yc + off + 0.5 * g + t2}, {x_f, yc + 0.5 * L}});
      if (draw.chance(f.behind_fraction)) {
        const double s = 0.6 + 0.9 * draw.u();
        b.box(V2(x_f + 1.0 + 1.5 * draw.u() + 0.5 * s, yc + off + draw.u() - 0.5), V2(s, s), 0.0);
      }
      feature_width = g;
      break;
    }
    case FamilySpec::Kind::corridor: {
      const double wdt = draw.in(f.corridor_width);
      const double len = std::min(draw.in(f.corridor_length), D - x_f - 2.5);
      const double yc = path_y(x_f);
      if (len > 0.5) {
        b.wall({{x_f, yc + 0.5 * wdt}, {x_f + len, yc + 0.5 * wdt}});
        b.wall({{x_f, yc - 0.5 * wdt}, {x_f + len, yc - 0.5 * wdt}});
      }
      feature_width = wdt;
      break;
    }
  }
  // clutter in a band along the path, never on the start, the goal or the feature
  const long n_obs = draw.count(f.obstacles);
  for (long k = 0; k < n_obs; ++k) {
    const bool cyl = draw.chance(f.cylinder_fraction);
    const double s1 = draw.in(f.obstacle_size), s2 = draw.in(f.obstacle_size), yaw = kPi * draw.u();
    const double bound = cyl ? 0.5 * s1 : 0.5 * std::hypot(s1, s2);
    for (int attempt = 0; attempt < 50; ++attempt) {
      const double x = -1.0 + (D + 3.0) * draw.u();
      const V2 ctr(x, path_y(x) + f.band * (draw.u() - 0.5));
      if (b.occ.room(ctr, bound) < 0.05) continue;
      if (f.site && !f.site->grid.free_within(origin_w + R_site * ctr, bound + 0.05)) continue;
      if (cyl)
        b.cylinder(ctr, 0.5 * s1);
      else
        b.box(ctr, V2(s1, s2), yaw);
      break;
    }
  }

  // a world whose goal no robot can reach (single file, the default robot's half width) is drawn again
  double way = D;  // map_patch: the length of that way, which sets the run's duration
  {
    ShortestPathParams sp;
    sp.radius = 0.2;
    sp.cell = 0.1;  // coarser than the runs' yardstick: cheaper, and it only ever redraws more
    if (f.site) {
      std::vector<Obstacle> all = f.site->boxes;
      for (const Obstacle& o : b.obstacles) all.push_back(placed(o, origin_w, heading));
      const ShortestPath path = shortest_path(all, origin_w, origin_w + R_site * goal, sp);
      reachable = path.found && path.length_m <= f.max_detour * D;
      way = path.length_m;
    } else {
      reachable = shortest_path(b.obstacles, V2::Zero(), goal, sp).found;
    }
  }
  if (!reachable) return w;

  // the whole world turned by a random angle about the start (a map's worlds face their goal)
  const double phi = f.site ? heading : f.rotate ? 2.0 * kPi * draw.u() - kPi : 0.0;

  // operator and channel
  const double speed = draw.in(f.speed), reaction = draw.in(f.reaction_time), noise = draw.in(f.noise),
               yield = draw.in(f.force_yield);
  const bool high = draw.chance(f.high_delay_fraction);
  const double fwd = draw.in(high ? f.high_delay : f.delay), bwd = draw.in(high ? f.high_delay : f.delay);
  const double jitter = draw.in(f.jitter), loss = draw.in(f.loss);
  const double dforce = draw.in(f.disturbance_force), dtorque = draw.in(f.disturbance_torque);
  const double duration = f.duration_factor * way / speed + f.duration_extra;
  const V2 goal_w = origin_w + rotation(phi) * goal;

  // walkers, drawn last (a family without them draws nothing more: its worlds stay as they were)
  std::vector<MovingObstacle> walkers;
  if (f.walkers.hi > 0) {
    const long n_w = draw.count(f.walkers);
    for (long k = 0; k < n_w; ++k) {
      MovingObstacle m;
      m.shape.type = Obstacle::Type::cylinder;
      m.shape.radius = 0.25;
      Motion& mo = m.motion;
      mo.speed = draw.in(f.walker_speed);
      const double side = draw.chance(0.5) ? 1.0 : -1.0;
      for (int attempt = 0; attempt < 50; ++attempt) {
        if (f.walker_pattern == "crossing") {
          // across the path at x, from one side to the other and back, timed to reach the path as
          // the leader does (within +-3 s)
          const double x = (0.25 + 0.6 * draw.u()) * D, half = 2.5 + 1.5 * draw.u();
          m.shape.center = V2(x, path_y(x) + side * half);
          mo.waypoints = {V2(x, path_y(x) - side * half)};
          mo.loop = true;
          mo.start = std::max(0.0, x / speed - half / mo.speed + 6.0 * (draw.u() - 0.5));
        } else if (f.walker_pattern == "head_on") {
          const double x = (0.6 + 0.4 * draw.u()) * D + 2.0, dy = 1.2 * (draw.u() - 0.5);
          m.shape.center = V2(x, path_y(x) + dy);
          mo.waypoints = {V2(-4.0, dy)};
          mo.start = 2.0 * draw.u();
        } else if (f.walker_pattern == "overtaking") {
          const double x = 2.5 + (0.4 * D - 2.5) * draw.u(), dy = 1.2 * (draw.u() - 0.5);
          m.shape.center = V2(x, path_y(x) + dy);
          mo.waypoints = {V2(D + 4.0, goal.y() + dy)};
        } else {  // crowd
          mo.kind = Motion::Kind::walk;
          mo.area_lo = V2(0.2 * D, std::min(0.0, goal.y()) - 3.0);
          mo.area_hi = V2(0.8 * D, std::max(0.0, goal.y()) + 3.0);
          m.shape.center = mo.area_lo + V2(draw.u(), draw.u()).cwiseProduct(mo.area_hi - mo.area_lo);
          mo.turn = 1.0;
        }
        // clear of the robots' starts, the goal and the obstacles at rest at its own start
        if (b.occ.room(m.shape.center, 0.35) >= 0.05 && m.shape.center.norm() > 2.5) break;
        mo.waypoints.clear();
      }
      if (mo.kind == Motion::Kind::path && mo.waypoints.empty()) continue;  // no room for it
      walkers.push_back(m);
    }
  }

  // the world as a scenario, every value as the world file carries it (fmt's digits), written by
  // the loader's own writer (scenario_node): the file reads back as exactly these values
  auto q = [](double v, const char* f = "%.4f") { return std::strtod(fmt(v, f).c_str(), nullptr); };
  auto q2 = [&](const V2& v) { return V2(q(v.x()), q(v.y())); };
  Scenario sc;
  sc.name = w.name;
  sc.duration = q(duration, "%.2f");
  sc.seed = (c.seed + std::uint64_t(index)) & 0xffffffffull;
  sc.leader_pose.p_W = q2(origin_w);
  sc.leader_pose.theta = q(phi, "%.6f");
  sc.follower_offsets.clear();
  for (const auto& o : offsets) sc.follower_offsets.push_back(q2(o));
  sc.map_file = f.map;
  sc.sensor_layout = f.sensors;
  for (const Obstacle& canonical : b.obstacles) {
    Obstacle o = placed(canonical, origin_w, phi);
    o.center = q2(o.center);
    o.size = q2(o.size);
    o.radius = q(o.radius);
    o.thickness = q(o.thickness);
    o.yaw = o.type == Obstacle::Type::box ? q(std::remainder(o.yaw, 2 * kPi)) : 0.0;
    for (V2& p : o.points) p = q2(p);
    sc.obstacles.push_back(o);
  }
  for (MovingObstacle m : walkers) {  // after the obstacles at rest, in world.obstacles
    m.index = sc.obstacles.size() + sc.movers.size();
    m.shape = placed(m.shape, origin_w, phi);
    m.shape.center = q2(m.shape.center);
    m.shape.yaw = 0.0;
    const Mat2<double> R = rotation(phi);
    for (V2& p : m.motion.waypoints) p = q2(origin_w + R * p);
    if (m.motion.kind ==
        Motion::Kind::walk) {  // the area stays axis-aligned: the bounding box of the turned one
      const V2 a = m.motion.area_lo, c = m.motion.area_hi;
      V2 lo = V2::Constant(1e18), hi = V2::Constant(-1e18);
      for (const V2& corner : {a, c, V2(a.x(), c.y()), V2(c.x(), a.y())}) {
        const V2 w_ = origin_w + R * corner;
        lo = lo.cwiseMin(w_);
        hi = hi.cwiseMax(w_);
      }
      m.motion.area_lo = q2(V2(lo - V2::Constant(1e-3)));  // rounded, the centre stays inside
      m.motion.area_hi = q2(V2(hi + V2::Constant(1e-3)));
    }
    m.motion.speed = q(m.motion.speed);
    m.motion.start = q(m.motion.start, "%.2f");
    sc.movers.push_back(m);
  }
  if (push) {
    sc.op.type = OperatorSpec::Type::script;
    sc.op.commands = {{0.0, V2(q(speed), 0.0)}};
  } else {
    sc.op.type = OperatorSpec::Type::goal;
    sc.op.goal = q2(goal_w);
    sc.op.speed = q(speed);
    sc.op.reaction_time = q(reaction);
    sc.op.noise = q(noise);
    sc.op.force_yield = q(yield);
  }
  sc.has_goal = true;
  sc.goal = q2(goal_w);
  sc.goal_radius = 1.0;
  sc.formation_tolerance = f.formation_tolerance > 0 ? q(f.formation_tolerance) : 0.0;
  sc.forward_delay = q(fwd);
  sc.backward_delay = q(bwd);
  sc.jitter = q(jitter);
  sc.loss = q(loss);
  sc.dist_force = q(dforce);
  sc.dist_torque = q(dtorque);
  std::ostringstream y;
  y << "# world " << index << " of campaign '" << c.name << "' (family " << f.name << ", "
    << kind_name(f.kind) << "), drawn from seed " << (c.seed + std::uint64_t(index)) << "\n";
  w.scenario = y.str() + yaml_text(scenario_node(sc, ScenarioKeys::world));

  const double band_area = f.band * (D + 3.0);
  w.columns = {{"world", std::to_string(index)},
               {"family", f.name},
               {"kind", kind_name(f.kind)},
               {"world_seed", std::to_string(c.seed + std::uint64_t(index))},
               {"followers", std::to_string(n_f)},
               {"shape", shape},
               {"obstacles", std::to_string(b.obstacles.size())},
               {"clutter_density", fmt(b.area / band_area)},
               {"goal_distance", fmt(D, "%.3f")},
               {"feature_width", fmt(feature_width, "%.3f")},
               {"forward_delay", fmt(fwd)},
               {"backward_delay", fmt(bwd)},
               {"jitter", fmt(jitter)},
               {"loss", fmt(loss)},
               {"disturbance_force", fmt(dforce, "%.3f")},
               {"operator", push ? "push" : "goal"},
               {"operator_speed", fmt(speed, "%.3f")},
               {"duration", fmt(duration, "%.2f")},
               {"walkers", std::to_string(walkers.size())}};
  return w;
}

}  // namespace

World generate_world(const CampaignSpec& c, long index) {
  // the first draw from seed + index, as always; a world with no way to its goal is drawn again
  // from a stream of its own (SplitMix64 of seed + index and the attempt)
  const std::uint64_t base = c.seed + std::uint64_t(index);
  for (std::uint64_t attempt = 0; attempt < 50; ++attempt) {
    bool reachable = false;
    World w = draw_world(c, index, attempt == 0 ? base : mix_seed(base, attempt), reachable);
    if (reachable) return w;
  }
  throw InputError("campaign '" + c.name + "': world " + std::to_string(index) + " (family " +
                   c.family_of(index).name +
                   "): 50 draws in a row left no way to the goal; widen the family's gaps");
}

}  // namespace imavm::sim
