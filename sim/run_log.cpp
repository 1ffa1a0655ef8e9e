#include "imavm_sim/run_log.hpp"

#include <cmath>
#include <iterator>

#include "imavm_sim/input_error.hpp"
#include "imavm_sim/number_format.hpp"
#include "imavm_sim/scenario.hpp"

namespace fs = std::filesystem;

namespace imavm::sim {

namespace {

/// What a control tick's leader block of signals.csv is read from.
struct Tick {
  const V2& v_cmd;
  const MasterTelemetry& m;
  const LeaderOutput<double>& lo;
  V2 leader_err;  ///< the leader's velocity against v_L
};

/// The leader's block of signals.csv, each column's name beside its value: the header and every
/// row are written from this one table.
struct LeaderColumn {
  const char* name;
  double (*value)(const Tick&);
};
using TickRef = const Tick&;
const LeaderColumn kLeaderColumns[] = {
    {"intent_long", [](TickRef k) { return k.m.intent.x(); }},
    {"intent_lat", [](TickRef k) { return k.m.intent.y(); }},
    {"cmd_long", [](TickRef k) { return k.v_cmd.x(); }},
    {"cmd_lat", [](TickRef k) { return k.v_cmd.y(); }},
    {"vL_x", [](TickRef k) { return k.lo.v_L_W.x(); }},
    {"vL_y", [](TickRef k) { return k.lo.v_L_W.y(); }},
    {"mode", [](TickRef k) { return double(k.lo.mode); }},
    {"k_chi", [](TickRef k) { return double(k.lo.k_chi); }},
    {"omega_index", [](TickRef k) { return k.lo.omega; }},
    {"lambda_stagnation", [](TickRef k) { return k.lo.lambda_stagnation; }},
    {"lambda_conflict", [](TickRef k) { return k.lo.lambda_conflict; }},
    {"D_lock", [](TickRef k) { return k.lo.D_lock; }},
    {"alpha", [](TickRef k) { return k.lo.alpha; }},
    {"sigma", [](TickRef k) { return k.lo.sigma; }},
    {"F_avoid_x", [](TickRef k) { return k.lo.haptic.F_avoid_B.x(); }},
    {"F_avoid_y", [](TickRef k) { return k.lo.haptic.F_avoid_B.y(); }},
    {"F_guide_x", [](TickRef k) { return k.lo.haptic.F_guide_B.x(); }},
    {"F_guide_y", [](TickRef k) { return k.lo.haptic.F_guide_B.y(); }},
    {"F_master_x", [](TickRef k) { return k.m.f_m.x(); }},
    {"F_master_y", [](TickRef k) { return k.m.f_m.y(); }},
    {"rtt", [](TickRef k) { return k.m.rtt; }},
    {"passivity_margin", [](TickRef k) { return k.m.passivity_margin; }},
    {"leader_err_x", [](TickRef k) { return k.leader_err.x(); }},
    {"leader_err_y", [](TickRef k) { return k.leader_err.y(); }},
};

/// Every robot's block of signals.csv (leader_x, ..., f1_x, ...): name suffix and value.
struct RobotTick {
  const V3& pose;  ///< [x, y, theta] (W), the truth
  const V3& vel;   ///< [vx, vy, omega] (W), the truth
};
struct RobotColumn {
  const char* suffix;
  double (*value)(const RobotTick&);
};
const RobotColumn kRobotColumns[] = {
    {"x", [](const RobotTick& r) { return r.pose(0); }},
    {"y", [](const RobotTick& r) { return r.pose(1); }},
    {"theta", [](const RobotTick& r) { return r.pose(2); }},
    {"vx", [](const RobotTick& r) { return r.vel(0); }},
    {"vy", [](const RobotTick& r) { return r.vel(1); }},
    {"omega", [](const RobotTick& r) { return r.vel(2); }},
};

/// Every follower's block after the leader's (f1_formation_err, ...).
struct FollowerTick {
  double formation_err;  ///< to its slot [m]
  const V3& tau;         ///< the torque loop's generalized force (W)
  const V2& v_ref;  ///< the reference its torque loop tracks (after the safety filter); zero while braking
};
struct FollowerColumn {
  const char* suffix;
  double (*value)(const FollowerTick&);
};
const FollowerColumn kFollowerColumns[] = {
    {"formation_err", [](const FollowerTick& f) { return f.formation_err; }},
    {"tau_x", [](const FollowerTick& f) { return f.tau(0); }},
    {"tau_y", [](const FollowerTick& f) { return f.tau(1); }},
    {"vref_x", [](const FollowerTick& f) { return f.v_ref.x(); }},
    {"vref_y", [](const FollowerTick& f) { return f.v_ref.y(); }},
};

}  // namespace

std::size_t signals_columns(std::size_t robots, std::size_t movers) {
  return 1 + std::size(kRobotColumns) * robots + std::size(kLeaderColumns) +
         std::size(kFollowerColumns) * (robots - 1) + 1 + 2 * movers;
}

RunLog::RunLog(const std::string& out_dir, const std::string& name, std::size_t robots, std::size_t movers,
               RowTap tap)
    : tap_(std::move(tap)),
      final_dir_(fs::path(out_dir) / name),
      tmp_dir_(fs::path(out_dir) / ("." + name + ".tmp")),
      n_(robots),
      movers_(movers) {
  std::error_code ec;
  fs::create_directories(out_dir, ec);
  fs::remove_all(tmp_dir_, ec);
  if (!fs::create_directories(tmp_dir_, ec))
    throw InputError("--out " + out_dir + ": cannot create the output directory " + tmp_dir_.string() + ": " +
                     ec.message());
  csv_.open(tmp_dir_ / "signals.csv");
  if (!csv_) throw InputError("--out " + out_dir + ": cannot write " + (tmp_dir_ / "signals.csv").string());
  open_ = true;
  std::string header = "t";
  for (std::size_t i = 0; i < n_; ++i) {
    const std::string r = i == 0 ? "leader" : "f" + std::to_string(i);
    for (const RobotColumn& c : kRobotColumns) header += "," + r + "_" + c.suffix;
  }
  for (const LeaderColumn& c : kLeaderColumns) header += std::string(",") + c.name;
  for (std::size_t i = 1; i < n_; ++i)
    for (const FollowerColumn& c : kFollowerColumns) header += ",f" + std::to_string(i) + "_" + c.suffix;
  header += ",min_clearance";
  for (std::size_t k = 0; k < movers_; ++k)
    header += ",mover" + std::to_string(k) + "_x,mover" + std::to_string(k) + "_y";
  csv_ << header << "\n";
  if (tap_) tap_(header, true);
  // removed when the run finishes; after a kill it says what the directory holds
  std::ofstream mark(tmp_dir_ / "PARTIAL");
  mark << "This run did not finish (the process was killed or stopped): signals.csv is valid up to its\n"
          "last complete line, written at most one simulated second before the end; summary.json is "
          "missing.\n";
}

RunLog::~RunLog() {
  if (open_) {  // not committed: leave nothing half-written
    csv_.close();
    std::error_code ec;
    fs::remove_all(tmp_dir_, ec);
  }
}

/// Appends "v," to the row (the last ',' becomes the newline).
void RunLog::put(double v) {
  append_number(row_, v);
  row_ += ',';
}

void RunLog::write(const Row& r) {
  // one buffer for every row: its capacity is kept, so a row allocates nothing after the first
  row_.clear();
  put(r.t);
  for (std::size_t i = 0; i < n_; ++i)
    for (const RobotColumn& c : kRobotColumns) put(c.value(RobotTick{r.poses[i], r.vels[i]}));
  const Tick tick{r.v_cmd, r.m, r.lo, r.vels[0].head<2>() - r.lo.v_L_W};
  for (const LeaderColumn& c : kLeaderColumns) put(c.value(tick));
  for (std::size_t i = 1; i < n_; ++i) {
    const FollowerTick f{r.f_err[i], r.tau[i], r.v_ref[i]};
    for (const FollowerColumn& c : kFollowerColumns) put(c.value(f));
  }
  put(r.min_clearance);
  for (std::size_t k = 0; k < movers_ && r.movers; ++k) {
    put((*r.movers)[k].x());
    put((*r.movers)[k].y());
  }
  row_.back() = '\n';
  csv_ << row_;
  if (tap_) {
    row_.pop_back();
    tap_(row_, false);
  }
  if (r.t >= next_flush_) {
    csv_.flush();
    next_flush_ = r.t + 1.0;
  }
}

namespace {

/// contacts.csv: a header, then one line per contact onset (closing and commanded speeds empty
/// where they do not apply).
std::string contacts_csv(const std::vector<ContactEvent>& contacts) {
  std::string out = "t,robot,kind,other,closing_mps,commanded_mps,touching_other\n";
  for (const ContactEvent& e : contacts) {
    append_number(out, e.t);
    out += ',' + std::to_string(e.robot) + ',';
    out += e.kind == ContactEvent::Kind::obstacle ? "obstacle"
           : e.kind == ContactEvent::Kind::robot  ? "robot"
                                                  : "moving_obstacle";
    out += ',' + (e.other >= 0 ? std::to_string(e.other) : std::string()) + ',';
    if (std::isfinite(e.closing_mps)) append_number(out, e.closing_mps);
    out += ',';
    if (std::isfinite(e.commanded_mps)) append_number(out, e.commanded_mps);
    out += e.kind == ContactEvent::Kind::moving_obstacle ? (e.touching_other ? ",1\n" : ",0\n") : ",\n";
  }
  return out;
}

}  // namespace

std::string RunLog::commit(const RunSummary& sum, const YAML::Node& resolved,
                           const std::vector<ContactEvent>& contacts) {
  csv_.close();
  {
    std::error_code mark_ec;
    fs::remove(tmp_dir_ / "PARTIAL", mark_ec);
  }
  if (!csv_) throw Error("writing " + (tmp_dir_ / "signals.csv").string() + " failed");
  {
    std::ofstream cs(tmp_dir_ / "contacts.csv");
    cs << contacts_csv(contacts);
    std::ofstream js(tmp_dir_ / "summary.json");
    js << summary_json(sum);
    std::ofstream ys(tmp_dir_ / "scenario.yaml");
    ys << "# resolved scenario: every key with the value this run used\n" << yaml_text(resolved);
    if (!cs || !js || !ys) throw Error("writing the run's files in " + tmp_dir_.string() + " failed");
  }
  std::error_code ec;
  fs::remove_all(final_dir_, ec);
  fs::rename(tmp_dir_, final_dir_, ec);
  if (ec)
    throw Error("cannot move " + tmp_dir_.string() + " to " + final_dir_.string() + ": " + ec.message());
  open_ = false;
  return final_dir_.string();
}

}  // namespace imavm::sim
