// imavm_campaign: every world of a campaign with every controller, in parallel processes.
//   imavm_campaign CAMPAIGN.yaml --out DIR [-j N] [--controllers imavm,modulation,apf] [--only I]
//                  [--shard K/N] [--seed S] [--set KEY=VALUE]... [--time-limit S] [--worst N] [--quiet]
//   imavm_campaign merge DIR... --out DIR
// Exit codes: 0 every run completed, 2 bad input (nothing written), 1 internal failure,
// 100 + n: n runs (at most 100 counted) crashed or hit the time limit (rows with status != ok).
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "cli_parse.hpp"
#include "imavm/version.hpp"
#include "imavm_sim/campaign.hpp"
#include "imavm_sim/input_error.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"

namespace fs = std::filesystem;
using imavm::sim::CampaignSpec;
using imavm::sim::InputError;

namespace {

using Clock = std::chrono::steady_clock;

/// A run's columns in results.csv (after the world's): controller, status, the summary figures
/// (imavm::sim::summary_figures(), as summary.json), message.
std::size_t summary_field_count() { return imavm::sim::summary_figures().size(); }

/// The position of sim_time_s among the summary figures (timing.csv reads it from a run's row).
std::size_t sim_time_field() {
  static const std::size_t k = [] {
    const auto& f = imavm::sim::summary_figures();
    return std::size_t(
        std::find_if(f.begin(), f.end(), [](const auto& x) { return std::string(x.name) == "sim_time_s"; }) -
        f.begin());
  }();
  return k;
}

std::string summary_fields(const imavm::sim::RunSummary& s) {
  std::string out;
  for (const auto& f : imavm::sim::summary_figures()) {
    const double x = f.value(s);
    out += (out.empty() ? "" : ",") + (std::isnan(x) ? std::string("") : imavm::sim::format_number(x));
  }
  return out;
}

/// A CSV field: quoted, with quotes doubled, newlines turned into spaces.
std::string csv_quote(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

/// Writes `text` to `p` through a temporary file renamed into place.
void write_atomic(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream o(tmp, std::ios::binary);
    o << text;
    if (!o) throw imavm::Error("cannot write " + tmp.string());
  }
  fs::rename(tmp, p);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  return out;
}

// ------------------------------------------------------------------ the process pool

struct Job {
  long world = 0;
  std::size_t controller = 0;  ///< index into the campaign's controller list
};

struct Outcome {
  std::string status = "ok";  ///< ok | timeout | crashed | error
  std::string fields;         ///< the summary fields (empty unless ok)
  std::string message;        ///< first line of the run's stderr when not ok
  double wall_s = 0, sim_s = 0;
};

struct RunContext {
  fs::path work;  ///< DIR/.work
  std::vector<std::string> controllers, sets;
  std::string params_file;  ///< the snapshot in WORK (see snapshot_inputs)
  std::string robot;        ///< the URDF snapshot in WORK
  double time_limit = 300;
  int jobs = 1;
  bool progress = false;
  std::string write_dir;  ///< non-empty: the runs write their files to write_dir/CONTROLLER
};

fs::path world_file(const RunContext& rc, long world) {
  char nm[32];
  std::snprintf(nm, sizeof nm, "%06ld.yaml", world);
  return rc.work / "worlds" / nm;
}

std::string job_stem(const RunContext& rc, const Job& j) {
  return std::to_string(j.world) + "_" + rc.controllers[j.controller];
}

/// The child: one run, its summary fields to WORK/rows/STEM.row. Never returns.
[[noreturn]] void run_child(const RunContext& rc, const Job& j) {
  const std::string stem = job_stem(rc, j);
  const int fd = ::open((rc.work / "err" / (stem + ".txt")).c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    ::dup2(fd, 2);
    ::close(fd);
  }
  const int null = ::open("/dev/null", O_WRONLY);
  if (null >= 0) ::dup2(null, 1);
  try {
    // a test hook: IMAVM_CAMPAIGN_FAULT=crash:I or hang:I makes world I's runs fail that way
    if (const char* f = std::getenv("IMAVM_CAMPAIGN_FAULT")) {
      const std::string s(f);
      if (s == "crash:" + std::to_string(j.world)) std::abort();
      if (s == "hang:" + std::to_string(j.world))
        for (;;) ::pause();
    }
    std::vector<std::string> sets = rc.sets;
    sets.push_back("controller=" + rc.controllers[j.controller]);
    if (!rc.robot.empty()) sets.push_back("robot=" + rc.robot);
    const auto sc = imavm::sim::load_scenario(world_file(rc, j.world).string(), sets, rc.params_file);
    imavm::sim::RunOptions opt;
    opt.write = !rc.write_dir.empty();
    if (opt.write) opt.out_dir = (fs::path(rc.write_dir) / rc.controllers[j.controller]).string();
    const auto s = imavm::sim::run_scenario(sc, opt);
    write_atomic(rc.work / "rows" / (stem + ".row"), summary_fields(s) + "\n");
    std::fflush(stderr);
    ::_exit(0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "run failed: %s\n", e.what());
  }
  std::fflush(stderr);
  ::_exit(1);
}

std::string first_line(const fs::path& p) {
  std::ifstream in(p);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) return line;
  return "";
}

std::string eta(double s) {
  char b[32];
  if (!std::isfinite(s) || s < 0) return "--";
  if (s >= 3600)
    std::snprintf(b, sizeof b, "%dh%02dm", int(s / 3600), int(std::fmod(s, 3600) / 60));
  else
    std::snprintf(b, sizeof b, "%dm%02ds", int(s / 60), int(std::fmod(s, 60)));
  return b;
}

volatile std::sig_atomic_t g_interrupted = 0;
void on_signal(int) { g_interrupted = 1; }

/// Runs the jobs in at most rc.jobs child processes; returns one outcome per job, in job order.
std::vector<Outcome> run_pool(const RunContext& rc, const std::vector<Job>& jobs) {
  std::vector<Outcome> out(jobs.size());
  struct Running {
    pid_t pid;
    std::size_t job;
    Clock::time_point start;
    bool killed;
  };
  std::vector<Running> running;
  std::size_t next = 0, done = 0, failed = 0;
  const auto t0 = Clock::now();
  auto show = [&] {
    if (!rc.progress) return;
    const double el = std::chrono::duration<double>(Clock::now() - t0).count();
    const double rate = el > 0 ? double(done) / el : 0;
    const int w = 28, fill = jobs.empty() ? w : int(double(w) * double(done) / double(jobs.size()));
    std::fprintf(stderr, "\r[%.*s%*s] %zu/%zu runs, %.1f runs/s, ETA %s, %zu failed   ", fill,
                 "############################", w - fill, "", done, jobs.size(), rate,
                 eta(rate > 0 ? double(jobs.size() - done) / rate : -1).c_str(), failed);
    std::fflush(stderr);
  };
  while ((next < jobs.size() || !running.empty())) {
    while (!g_interrupted && running.size() < std::size_t(rc.jobs) && next < jobs.size()) {
      std::fflush(stdout);
      std::fflush(stderr);
      const pid_t pid = ::fork();
      if (pid < 0) throw imavm::Error("fork failed");
      if (pid == 0) run_child(rc, jobs[next]);
      running.push_back({pid, next, Clock::now(), false});
      ++next;
    }
    if (g_interrupted && running.empty()) break;
    int st = 0;
    const pid_t pid = ::waitpid(-1, &st, WNOHANG);
    if (pid > 0) {
      const auto it =
          std::find_if(running.begin(), running.end(), [&](const Running& r) { return r.pid == pid; });
      if (it == running.end()) continue;
      Outcome& o = out[it->job];
      const Job& j = jobs[it->job];
      const std::string stem = job_stem(rc, j);
      o.wall_s = std::chrono::duration<double>(Clock::now() - it->start).count();
      const fs::path row = rc.work / "rows" / (stem + ".row"), err = rc.work / "err" / (stem + ".txt");
      if (it->killed) {
        o.status = "timeout";
        char b[64];
        std::snprintf(b, sizeof b, "no result after the %.0f s time limit", rc.time_limit);
        o.message = b;
      } else if (WIFEXITED(st) && WEXITSTATUS(st) == 0 && fs::exists(row)) {
        std::string f = read_text(row);
        while (!f.empty() && f.back() == '\n') f.pop_back();
        o.fields = f;
        const auto parts = split(f, ',');
        const std::size_t k = sim_time_field();
        o.sim_s = k < parts.size() ? std::atof(parts[k].c_str()) : 0.0;
      } else if (WIFSIGNALED(st)) {
        o.status = "crashed";
        o.message = "killed by signal " + std::to_string(WTERMSIG(st)) + " (" + strsignal(WTERMSIG(st)) +
                    "): " + first_line(err);
      } else {
        o.status = "error";
        o.message = first_line(err);
      }
      if (o.status != "ok") {
        ++failed;
        std::error_code ec;
        fs::create_directories(rc.work.parent_path() / "failures", ec);
        fs::copy_file(err, rc.work.parent_path() / "failures" / (stem + ".stderr.txt"),
                      fs::copy_options::overwrite_existing, ec);
      }
      std::error_code ec;
      fs::remove(row, ec);
      fs::remove(err, ec);
      running.erase(it);
      ++done;
      show();
      continue;
    }
    const auto now = Clock::now();
    for (auto& r : running)
      if (!r.killed &&
          (g_interrupted || std::chrono::duration<double>(now - r.start).count() > rc.time_limit)) {
        ::kill(r.pid, SIGKILL);
        r.killed = true;
      }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  if (rc.progress) std::fputc('\n', stderr);
  if (g_interrupted) throw imavm::Error("interrupted: nothing written");
  return out;
}

// ------------------------------------------------------------------ results

struct Row {
  long world;
  std::size_t controller;
  std::string text;  ///< the whole CSV line, without newline
};

std::string results_header() {
  std::string h;
  for (const auto& c : imavm::sim::world_columns()) h += (h.empty() ? "" : ",") + c;
  h += ",controller,status";
  for (const auto& f : imavm::sim::summary_figures()) h += std::string(",") + f.name;
  h += ",message";
  return h;
}

void sort_rows(std::vector<Row>& rows) {
  std::sort(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
    return a.world != b.world ? a.world < b.world : a.controller < b.controller;
  });
}

std::string results_text(const std::vector<Row>& rows) {
  std::string s = results_header() + "\n";
  for (const auto& r : rows) s += r.text + "\n";
  return s;
}

struct Manifest {
  std::string name, file, sha, shard;
  std::uint64_t seed = 0;
  long worlds_total = 0;
  std::vector<std::string> controllers, sets;
};

nlohmann::json to_json(const Manifest& m, long worlds_run) {
  return nlohmann::json{{"campaign", m.name},
                        {"file", m.file},
                        {"file_fnv1a", m.sha},
                        {"seed", m.seed},
                        {"worlds_total", m.worlds_total},
                        {"worlds_run", worlds_run},
                        {"shard", m.shard},
                        {"controllers", m.controllers},
                        {"sets", m.sets},
                        {"imavm_version", IMAVM_VERSION_STRING}};
}

/// The worst worlds of the first controller (goal missed, then most contacts, then least
/// clearance), for the trajectory grid.
std::vector<long> worst_worlds(const std::vector<Row>& rows, std::size_t n) {
  struct Score {
    long world;
    bool failed;
    double contacts, clearance;
  };
  std::vector<Score> s;
  const std::size_t base = imavm::sim::world_columns().size();
  for (const auto& r : rows) {
    if (r.controller != 0) continue;
    const auto f = split(r.text, ',');
    if (f.size() < base + 2 + summary_field_count() || f[base + 1] != "ok") continue;
    const double contacts = std::atof(f[base + 4].c_str()), clearance = std::atof(f[base + 8].c_str());
    s.push_back({r.world, f[base + 2] != "1", contacts, clearance});
  }
  std::sort(s.begin(), s.end(), [](const Score& a, const Score& b) {
    if (a.failed != b.failed) return a.failed;
    if (a.contacts != b.contacts) return a.contacts > b.contacts;
    if (a.clearance != b.clearance) return a.clearance < b.clearance;
    return a.world < b.world;
  });
  std::vector<long> w;
  for (std::size_t i = 0; i < s.size() && i < n; ++i) w.push_back(s[i].world);
  return w;
}

/// Copies the parameter file and the robot's URDF into WORK, so that every run of the campaign reads
/// the same inputs even if the files change while it runs (editing a parameter file mid-campaign
/// changes nothing until the next campaign).
void snapshot_inputs(RunContext& rc, const std::string& params_file) {
  fs::create_directories(rc.work);
  fs::copy_file(params_file, rc.work / "params.yaml", fs::copy_options::overwrite_existing);
  rc.params_file = (rc.work / "params.yaml").string();
  const fs::path urdf = fs::path(imavm::sim::data_dir()) / "urdf" / "mecanum.urdf";
  fs::copy_file(urdf, rc.work / "robot.urdf", fs::copy_options::overwrite_existing);
  rc.robot = fs::absolute(rc.work / "robot.urdf").string();
}

void write_worlds(const RunContext& rc, const CampaignSpec& c, const std::vector<long>& worlds) {
  fs::create_directories(rc.work / "worlds");
  for (long w : worlds) write_atomic(world_file(rc, w), imavm::sim::generate_world(c, w).scenario);
}

/// Reruns the worst worlds with full logs into DIR/worst/CONTROLLER/NAME, then writes report.md and
/// plots/ with scripts/campaign_report.py. Returns false when the report could not be made.
bool finish_report(RunContext rc, const CampaignSpec& c, const fs::path& dir, const std::vector<Row>& rows,
                   std::size_t worst_n, bool quiet) {
  const auto worst = worst_worlds(rows, worst_n);
  std::error_code ec;
  fs::remove_all(dir / "worst", ec);
  if (!worst.empty()) {
    write_worlds(rc, c, worst);
    std::vector<Job> jobs;
    for (long w : worst)
      for (std::size_t k = 0; k < rc.controllers.size(); ++k) jobs.push_back({w, k});
    rc.write_dir = (dir / "worst").string();
    if (!quiet)
      std::fprintf(stderr, "imavm_campaign: rerunning the %zu worst worlds with full logs\n", worst.size());
    (void)run_pool(rc, jobs);
  }
  const std::string script = imavm::sim::data_dir() + "/scripts/campaign_report.py";
  // Debian's interpreter, which has python3-matplotlib (a python3 earlier on PATH may not)
  const std::string python = fs::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = python + " '" + script + "' '" + dir.string() + "'" + (quiet ? " >/dev/null" : "");
  const int rcode = std::system(cmd.c_str());
  if (rcode != 0) {
    std::fprintf(stderr, "imavm_campaign: the report failed (%s); results.csv is complete\n", cmd.c_str());
    return false;
  }
  return true;
}

int usage_error(const std::string& m) {
  std::fprintf(stderr, "imavm_campaign: error: %s\n(try imavm_campaign --help)\n", m.c_str());
  return 2;
}

int exit_for(std::size_t failed) { return failed == 0 ? 0 : 100 + int(std::min<std::size_t>(failed, 100)); }

std::string controllers_of(const std::string& list, std::vector<std::string>& out) {
  out = split(list, ',');
  if (out.empty()) return "--controllers is empty (allowed: " + imavm::strategy_names() + ")";
  for (auto& c : out) {
    std::string why;
    const auto spec = imavm::parse_strategy(c, &why);
    if (!spec) return "--controllers: " + why;
    c = spec->name;  // canonical: the stages in kStages order
  }
  for (const auto& c : out)
    if (std::count(out.begin(), out.end(), c) > 1) return "--controllers: '" + c + "' is listed twice";
  return "";
}

int run_campaign(const std::string& file, const std::string& out, int jobs, const std::string& controllers,
                 long only, const std::string& shard, long seed, const std::vector<std::string>& sets,
                 double time_limit, std::size_t worst_n, std::string params, bool quiet) {
  RunContext rc;
  if (const std::string e = controllers_of(controllers, rc.controllers); !e.empty()) return usage_error(e);
  long k = 1, n = 1;
  if (!shard.empty()) {
    const auto p = split(shard, '/');
    char* e1 = nullptr;
    char* e2 = nullptr;
    if (p.size() == 2) {
      k = std::strtol(p[0].c_str(), &e1, 10);
      n = std::strtol(p[1].c_str(), &e2, 10);
    }
    if (p.size() != 2 || *e1 || *e2 || n < 1 || k < 1 || k > n)
      return usage_error("--shard '" + shard + "': expected K/N with 1 <= K <= N");
  }
  if (params.empty()) params = imavm::sim::data_dir() + "/config/params/default.yaml";
  CampaignSpec c = imavm::sim::load_campaign(file, imavm::sim::SimParams{}.leader.linking.w_safe);
  if (seed >= 0) c.seed = std::uint64_t(seed);
  const long total = c.total();
  if (only >= total)
    return usage_error("--only " + std::to_string(only) + " is out of range (allowed: 0 .. " +
                       std::to_string(total - 1) + ")");
  // every world of the shard must load: a bad --set or parameter file is reported before any run
  rc.sets = sets;
  rc.params_file = params;
  {
    const fs::path probe =
        fs::temp_directory_path() / ("imavm_campaign_probe_" + std::to_string(::getpid()) + ".yaml");
    const long w = only >= 0 ? only : (k - 1) % std::max(total, 1L);
    write_atomic(probe, imavm::sim::generate_world(c, w).scenario);
    try {
      (void)imavm::sim::load_scenario(probe.string(), sets, params);
    } catch (const InputError& e) {
      fs::remove(probe);
      std::string msg = e.what();
      const std::string where = "world " + std::to_string(w) + " of " + file;
      for (std::size_t at; (at = msg.find(probe.string())) != std::string::npos;)
        msg.replace(at, probe.string().size(), where);
      throw InputError(msg);
    } catch (...) {
      fs::remove(probe);
      throw;
    }
    fs::remove(probe);
  }
  if (only >= 0) {
    const auto w = imavm::sim::generate_world(c, only);
    fs::create_directories(out);
    const fs::path p = fs::path(out) / (w.name + ".yaml");
    write_atomic(p, w.scenario);
    std::printf("%s\n", p.c_str());
    return 0;
  }

  std::vector<long> worlds;
  for (long w = k - 1; w < total; w += n) worlds.push_back(w);
  const fs::path dir(out);
  fs::create_directories(dir);
  rc.work = dir / ".work";
  fs::remove_all(rc.work);
  fs::create_directories(rc.work / "rows");
  fs::create_directories(rc.work / "err");
  fs::remove_all(dir / "failures");
  snapshot_inputs(rc, params);
  rc.jobs = jobs;
  rc.time_limit = time_limit;
  rc.progress = !quiet && ::isatty(2);
  std::vector<Job> job_list;
  std::vector<imavm::sim::World> generated;
  generated.reserve(worlds.size());
  for (long w : worlds) {
    generated.push_back(imavm::sim::generate_world(c, w));
    for (std::size_t ci = 0; ci < rc.controllers.size(); ++ci) job_list.push_back({w, ci});
  }
  write_worlds(rc, c, worlds);
  if (!quiet)
    std::fprintf(stderr,
                 "imavm_campaign: %s, %zu worlds (shard %ld/%ld of %ld) x %zu controllers on %d processes\n",
                 c.name.c_str(), worlds.size(), k, n, total, rc.controllers.size(), jobs);
  const auto t0 = Clock::now();
  const auto outcomes = run_pool(rc, job_list);
  const double wall = std::chrono::duration<double>(Clock::now() - t0).count();

  std::vector<Row> rows;
  std::string timing = "world,controller,status,wall_s,sim_s\n";
  std::size_t failed = 0;
  for (std::size_t i = 0; i < job_list.size(); ++i) {
    const Job& j = job_list[i];
    const Outcome& o = outcomes[i];
    const auto& wc =
        generated[std::size_t(std::lower_bound(worlds.begin(), worlds.end(), j.world) - worlds.begin())];
    std::string line;
    for (const auto& col : wc.columns) line += (line.empty() ? "" : ",") + col.second;
    line += "," + rc.controllers[j.controller] + "," + o.status + ",";
    line += o.status == "ok" ? o.fields : std::string(summary_field_count() - 1, ',');
    line += "," + (o.message.empty() ? std::string() : csv_quote(o.message));
    rows.push_back({j.world, j.controller, line});
    char b[160];
    std::snprintf(b, sizeof b, "%ld,%s,%s,%.4f,%.3f\n", j.world, rc.controllers[j.controller].c_str(),
                  o.status.c_str(), o.wall_s, o.sim_s);
    timing += b;
    if (o.status != "ok") ++failed;
  }
  sort_rows(rows);
  Manifest m;
  m.name = c.name;
  m.file = file;
  char sha[24];
  std::snprintf(sha, sizeof sha, "%016llx", (unsigned long long)fnv1a(c.text));
  m.sha = sha;
  m.seed = c.seed;
  m.worlds_total = total;
  m.shard = std::to_string(k) + "/" + std::to_string(n);
  m.controllers = rc.controllers;
  m.sets = sets;
  nlohmann::json mj = to_json(m, long(worlds.size()));
  mj["wall_s"] = wall;
  mj["processes"] = jobs;
  write_atomic(dir / "campaign.yaml", c.text);
  write_atomic(dir / "timing.csv", timing);
  write_atomic(dir / "results.csv", results_text(rows));
  write_atomic(dir / "campaign.json", mj.dump(2) + "\n");
  if (!quiet)
    std::fprintf(
        stderr,
        "imavm_campaign: %zu runs in %.1f s (%.1f runs per CPU-minute), %zu failed to complete -> %s\n",
        job_list.size(), wall, wall > 0 ? double(job_list.size()) / (wall * jobs / 60.0) : 0.0, failed,
        (dir / "results.csv").c_str());
  const bool report = worst_n == 0 || finish_report(rc, c, dir, rows, worst_n, quiet);
  fs::remove_all(rc.work);
  if (!report) return 1;
  return exit_for(failed);
}

int merge(const std::vector<std::string>& dirs, const std::string& out, int jobs, std::size_t worst_n,
          const std::string& params_in, bool quiet) {
  std::vector<Row> rows;
  std::map<std::pair<long, std::string>, std::string> seen;
  nlohmann::json first;
  std::string timing = "world,controller,status,wall_s,sim_s\n", campaign_text;
  long worlds_run = 0;
  std::size_t failed = 0;
  const std::size_t base = imavm::sim::world_columns().size();
  for (const auto& d : dirs) {
    const fs::path mp = fs::path(d) / "campaign.json", rp = fs::path(d) / "results.csv";
    if (!fs::exists(mp) || !fs::exists(rp))
      throw InputError(d + ": not a campaign directory (no campaign.json and results.csv)");
    nlohmann::json m;
    try {
      m = nlohmann::json::parse(read_text(mp));
    } catch (const std::exception& e) {
      throw InputError(mp.string() + ": not valid JSON: " + e.what());
    }
    if (first.is_null()) {
      first = m;
      campaign_text = read_text(fs::path(d) / "campaign.yaml");
    } else {
      for (const char* key : {"campaign", "file_fnv1a", "seed", "worlds_total", "controllers", "sets"})
        if (m[key] != first[key])
          throw InputError(mp.string() + ": '" + key + "' is " + m[key].dump() + ", but " + dirs.front() +
                           " has " + first[key].dump() + " (only shards of one campaign can be merged)");
    }
    worlds_run += m["worlds_run"].get<long>();
    std::istringstream in(read_text(rp));
    std::string line;
    std::getline(in, line);
    if (line != results_header())
      throw InputError(rp.string() + ":1: the header is not that of this imavm_campaign version");
    const auto ctrls = m["controllers"].get<std::vector<std::string>>();
    long ln = 1;
    while (std::getline(in, line)) {
      ++ln;
      const auto f = split(line, ',');
      if (f.size() < base + 2) throw InputError(rp.string() + ":" + std::to_string(ln) + ": too few columns");
      const long w = std::atol(f[0].c_str());
      const auto ci = std::find(ctrls.begin(), ctrls.end(), f[base]);
      if (ci == ctrls.end())
        throw InputError(rp.string() + ":" + std::to_string(ln) + ": controller '" + f[base] +
                         "' is not in campaign.json");
      const auto key = std::make_pair(w, f[base]);
      if (seen.count(key))
        throw InputError(rp.string() + ":" + std::to_string(ln) + ": world " + std::to_string(w) + " with " +
                         f[base] + " is also in " + seen[key] + " (overlapping shards)");
      seen[key] = d;
      if (f[base + 1] != "ok") ++failed;
      rows.push_back({w, std::size_t(ci - ctrls.begin()), line});
    }
    std::istringstream tin(read_text(fs::path(d) / "timing.csv"));
    std::getline(tin, line);
    while (std::getline(tin, line)) timing += line + "\n";
  }
  sort_rows(rows);
  const fs::path dir(out);
  fs::create_directories(dir);
  first["worlds_run"] = worlds_run;
  first["shard"] = "merged from " + std::to_string(dirs.size()) + " directories";
  write_atomic(dir / "campaign.yaml", campaign_text);
  write_atomic(dir / "results.csv", results_text(rows));
  write_atomic(dir / "timing.csv", timing);
  write_atomic(dir / "campaign.json", first.dump(2) + "\n");
  if (!quiet)
    std::fprintf(stderr, "imavm_campaign: merged %zu runs of %ld worlds (of %ld) -> %s\n", rows.size(),
                 worlds_run, first["worlds_total"].get<long>(), (dir / "results.csv").c_str());
  if (worst_n > 0) {
    CampaignSpec c = imavm::sim::load_campaign((dir / "campaign.yaml").string(),
                                               imavm::sim::SimParams{}.leader.linking.w_safe);
    c.seed = first["seed"].get<std::uint64_t>();
    RunContext rc;
    rc.controllers = first["controllers"].get<std::vector<std::string>>();
    rc.sets = first["sets"].get<std::vector<std::string>>();
    rc.jobs = jobs;
    rc.work = dir / ".work";
    fs::remove_all(rc.work);
    snapshot_inputs(rc,
                    params_in.empty() ? imavm::sim::data_dir() + "/config/params/default.yaml" : params_in);
    fs::create_directories(rc.work / "rows");
    fs::create_directories(rc.work / "err");
    const bool ok = finish_report(rc, c, dir, rows, worst_n, quiet);
    fs::remove_all(rc.work);
    if (!ok) return 1;
  }
  return exit_for(failed);
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "imavm_campaign: runs every world of a campaign (config/campaigns/) with every controller, in "
      "parallel, and writes DIR/results.csv (a row per run), DIR/report.md and DIR/plots/.\n"
      "Exit codes: 0 all runs completed, 2 bad input (nothing written), 1 internal failure, 100 + n: "
      "n runs (up to 100) crashed or hit the time limit."};
  app.set_version_flag("--version", std::string("imavm_campaign ") + IMAVM_VERSION_STRING);
  std::string file, out, controllers = imavm::strategy_names(","), shard, params;
  int jobs = int(std::max(1u, std::thread::hardware_concurrency()));
  long only = -1, seed = -1;
  double time_limit = 300;
  std::size_t worst_n = 12;
  std::vector<std::string> sets;
  bool quiet = false;
  app.add_option("campaign", file, "campaign YAML (config/campaigns/standard.yaml)");
  app.add_option("--out", out, "output directory");
  app.add_option("-j,--jobs", jobs, "parallel runs (default: the number of CPUs)")
      ->check(CLI::Range(1, 1024));
  app.add_option("--controllers", controllers,
                 "comma-separated, each BASE[-STAGE|+STAGE]..., BASE one of: " + imavm::strategy_names() +
                     " (default: every base); STAGE one of: " + imavm::stage_names());
  app.add_option("--only", only, "write world I's scenario YAML to --out and run nothing")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--shard", shard, "run the worlds I with I mod N == K - 1 (K/N, 1-based)");
  app.add_option("--seed", seed, "override the campaign's seed (world I is drawn from seed + I)")
      ->check(CLI::Range(0L, 4000000000L));
  app.add_option("--set", sets, "override a key of every world's scenario (KEY=VALUE, as imavm_sim --set)")
      ->allow_extra_args(false);  // one KEY=VALUE per --set: the campaign may follow
  app.add_option("--params", params, "parameter defaults (default: config/params/default.yaml)");
  app.add_option("--time-limit", time_limit, "wall-clock limit per run [s] (default 300)")
      ->check(CLI::Range(0.01, 1e6));
  app.add_option("--worst", worst_n,
                 "worst worlds rerun with full logs for the report (default 12; 0: no report)")
      ->check(CLI::Range(0, 1000))
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app.add_flag("-q,--quiet", quiet, "no progress output");
  auto* merge_cmd =
      app.add_subcommand("merge", "merge the results of shards (imavm_campaign merge DIR... --out DIR)");
  std::vector<std::string> merge_dirs;
  std::string merge_out;
  merge_cmd->add_option("dirs", merge_dirs, "campaign output directories (shards of one campaign)")
      ->required();
  merge_cmd->add_option("--out", merge_out, "output directory")->required();
  merge_cmd->add_option("-j,--jobs", jobs, "parallel runs for the report's reruns")
      ->check(CLI::Range(1, 1024));
  merge_cmd->add_option("--worst", worst_n, "worst worlds rerun for the report (default 12; 0: no report)")
      ->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  merge_cmd->add_option("--params", params, "parameter defaults (default: config/params/default.yaml)");
  merge_cmd->add_flag("-q,--quiet", quiet, "no progress output");
  if (const int rc = imavm::apps::parse_command_line(app, argc, argv, "imavm_campaign"); rc >= 0) return rc;
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  try {
    if (*merge_cmd) return merge(merge_dirs, merge_out, jobs, worst_n, params, quiet);
    if (file.empty()) return usage_error("no campaign given");
    if (out.empty()) return usage_error("--out DIR is required");
    return run_campaign(file, out, jobs, controllers, only, shard, seed, sets, time_limit, worst_n, params,
                        quiet);
  } catch (const InputError& e) {
    std::fprintf(stderr, "imavm_campaign: error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "imavm_campaign: internal failure: %s\n", e.what());
    return 1;
  }
}
