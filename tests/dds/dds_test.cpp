// The DDS master/slave pair as real processes on loopback (Cyclone DDS confined to 127.0.0.1, no
// multicast): the U-trap over the link gives imavm_sim's outcome; the emulated channel
// (time-varying delay, loss) acts over the link as in imavm_sim; killing the master makes the slave
// brake the formation, and a link that returns makes it resume; killing the slave makes the master
// fade the force feedback out; the RTT is measured from echoed stamps; without real-time permission
// both warn and still run; a lost peer and bad input are clear errors. Also the pieces the
// executables are made of: the loop statistics and the joystick device (fed through a FIFO with the
// Linux joystick API's event records).
#include <fcntl.h>
#include <gtest/gtest.h>
#include <linux/joystick.h>
#include <signal.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numeric>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dds/joystick_device.hpp"
#include "dds/link.hpp"
#include "dds/loop_timer.hpp"
#include "imavm_sim/runner.hpp"
#include "imavm_sim/scenario.hpp"
#include "test_files.hpp"

extern char** environ;
namespace fs = std::filesystem;

namespace {

const std::string kSource = IMAVM_TEST_SOURCE_DIR;
const std::string kParams = kSource + "/config/params/default.yaml";
const std::string kUTrap = kSource + "/config/scenarios/u_trap.yaml";

fs::path scratch(const std::string& name) { return imavm::test::scratch("imavm_dds_test", name); }
using imavm::test::column;
using imavm::test::slurp;

/// The first number under "key" in a JSON text; NaN when absent.
double json_number(const std::string& text, const std::string& key) {
  const std::regex re("\"" + key + "\": (-?[0-9.eE+-]+|true|false)");
  std::smatch m;
  if (!std::regex_search(text, m, re)) return std::nan("");
  if (m[1] == "true") return 1;
  if (m[1] == "false") return 0;
  return std::stod(m[1]);
}

/// The first number under "key" after the first occurrence of "object" in a JSON text; NaN when
/// either is absent.
double json_number_in(const std::string& text, const std::string& object, const std::string& key) {
  const std::size_t at = text.find("\"" + object + "\"");
  return at == std::string::npos ? std::nan("") : json_number(text.substr(at), key);
}

/// The latest wake-up of a loop after its deadline in a stats file ("haptic_loop" of
/// master_stats.json, "physics_loop" of slave_stats.json) [s]: how long the machine kept the loop
/// from running. A bound on a time the loop measures holds up to this much.
double loop_lateness_s(const std::string& stats, const std::string& loop) {
  return 1e-6 * json_number_in(stats, loop, "latency_max_us");
}

/// One watchdog trip as a stats file records it (the first under `object`): it came on the first
/// tick after the 0.2 s timeout (the file keeps 1 us, so equality is allowed), at most `tick` later
/// plus the time `loop` was held up, and after the run's start. Returns the trip's time.
double expect_trip_after_timeout(const std::string& stats, const std::string& object, const std::string& loop,
                                 double tick) {
  const double silence = json_number_in(stats, object, "silence_s");
  const double t = json_number_in(stats, object, "t");
  EXPECT_GE(silence, 0.2) << stats;
  EXPECT_LE(silence, 0.2 + tick + loop_lateness_s(stats, loop)) << stats;
  EXPECT_GT(t, 1.0) << "the trip came at the start, not when the peer went silent\n" << stats;
  return t;
}

/// A child process with its output in a file.
class Process {
 public:
  Process(const std::vector<std::string>& args, const fs::path& log) : log_(log) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    const int rc = posix_spawn(&pid_, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    if (rc != 0) pid_ = -1;
  }
  Process(const Process&) = delete;
  Process& operator=(const Process&) = delete;
  ~Process() {
    if (pid_ > 0 && !done_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  /// Exit code, or -signal, or -1000 on timeout (the process is then killed).
  int wait(double timeout_s) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
    while (std::chrono::steady_clock::now() < end) {
      int st = 0;
      if (::waitpid(pid_, &st, WNOHANG) == pid_) {
        done_ = true;
        return WIFEXITED(st) ? WEXITSTATUS(st) : -WTERMSIG(st);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1000;
  }
  void kill_hard() { signal(SIGKILL); }
  void signal(int sig) { ::kill(pid_, sig); }
  bool started() const { return pid_ > 0; }
  std::string output() const { return slurp(log_); }

 private:
  pid_t pid_ = -1;
  fs::path log_;
  bool done_ = false;
};

/// Loopback-only Cyclone DDS for every child (see the project's DEPENDENCIES notes).
class LoopbackDds : public ::testing::Environment {
 public:
  void SetUp() override {
    ::setenv("CYCLONEDDS_URI",
             "<General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
             "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto"
             "</ParticipantIndex><MaxAutoParticipantIndex>32</MaxAutoParticipantIndex><Peers><Peer "
             "address=\"127.0.0.1\"/></Peers></Discovery>",
             1);
  }
  void TearDown() override { imavm::test::remove_scratch("imavm_dds_test"); }
};
const auto* const kEnv = ::testing::AddGlobalTestEnvironment(new LoopbackDds);

std::vector<std::string> cmd(const char* exe, const std::string& scenario, const fs::path& out, int domain,
                             std::vector<std::string> extra) {
  std::vector<std::string> v{exe,      scenario, "--out", out.string(), "--domain", std::to_string(domain),
                             "--quiet"};
  v.insert(v.end(), extra.begin(), extra.end());
  return v;
}

/// The rows of a CSV log after its header, each checked to have the header's number of fields
/// (a log cut by a kill must end on a whole line).
std::size_t complete_rows(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  std::size_t rows = 0;
  if (!std::getline(in, line)) {
    ADD_FAILURE() << csv << " has no header";
    return 0;
  }
  const auto fields = std::count(line.begin(), line.end(), ',');
  while (std::getline(in, line)) {
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), fields) << csv << " row " << rows << ": " << line;
    ++rows;
  }
  return rows;
}

/// An imavm_slave and an imavm_master on `domain` running the U-trap for 9 s, their logs and
/// files in `out` (the master's in out/master).
struct UTrapPair {
  UTrapPair(const fs::path& out, int domain)
      : slave(cmd(IMAVM_SLAVE_EXE, kUTrap, out, domain, {"--set", "duration=9"}), out / "slave.log"),
        master(cmd(IMAVM_MASTER_EXE, kUTrap, out / "master", domain, {"--set", "duration=9"}),
               out / "master.log") {}
  bool started() const { return slave.started() && master.started(); }
  Process slave, master;
};

}  // namespace

// Two processes over Cyclone DDS complete the U-trap with the outcome imavm_sim gives: goal
// reached past the trap, no collision, the same time within the jitter of a real clock; the master
// measures the round trip from its echoed stamps (the scenario's 50 + 50 ms channel plus the link).
// A site map over the link: the slave reads world.map (the master does not read the world at all)
// and the formation drives the warehouse's aisle for 4 s, touching nothing, with the map's yardstick
// in the summary as imavm_sim has it.
TEST(MasterSlave, ASiteMapRunsOverDds) {
  const fs::path out = scratch("map");
  const std::string warehouse = kSource + "/config/scenarios/warehouse.yaml";
  const imavm::sim::Scenario sc = imavm::sim::load_scenario(warehouse, {"duration=4"}, kParams);
  imavm::sim::RunOptions opt;
  opt.write = false;
  const imavm::sim::RunSummary ref = imavm::sim::run_scenario(sc, opt);
  Process slave(cmd(IMAVM_SLAVE_EXE, warehouse, out / "dds", 26, {"--set", "duration=4"}), out / "slave.log");
  Process master(cmd(IMAVM_MASTER_EXE, warehouse, out / "master", 26, {"--set", "duration=4"}),
                 out / "master.log");
  ASSERT_TRUE(slave.started() && master.started());
  ASSERT_EQ(master.wait(40), 0) << master.output();
  ASSERT_EQ(slave.wait(10), 0) << slave.output();
  const std::string s = slurp(out / "dds/warehouse/summary.json");
  EXPECT_EQ(json_number(s, "collisions"), 0) << s;
  EXPECT_NEAR(json_number(s, "sim_time_s"), 4.0, 1e-6) << s;
  EXPECT_NEAR(json_number(s, "shortest_path_m"), ref.shortest_path_m, 1e-3) << s;  // summary.json: 6 digits
  EXPECT_GT(json_number(s, "min_clearance_m"), 0.0) << s;
  EXPECT_NE(
      slurp(out / "dds/warehouse/scenario.yaml").find("map: " + kSource + "/config/maps/warehouse.yaml"),
      std::string::npos);
}

// The slave takes the scenario's sensors: two 270 deg scanners on opposite corners, merged, the
// unseen_space stage on; the run over DDS keeps clear and resolves the layout in its scenario.yaml.
TEST(MasterSlave, MountedScannersRunOverDds) {
  const fs::path out = scratch("two270");
  const std::vector<std::string> sets{"--set", "duration=6", "--set", "sensors.layout=two270"};
  Process slave(cmd(IMAVM_SLAVE_EXE, kUTrap, out / "dds", 31, sets), out / "slave.log");
  Process master(cmd(IMAVM_MASTER_EXE, kUTrap, out / "master", 31, sets), out / "master.log");
  ASSERT_TRUE(slave.started() && master.started());
  ASSERT_EQ(master.wait(40), 0) << master.output();
  ASSERT_EQ(slave.wait(10), 0) << slave.output();
  const std::string s = slurp(out / "dds/u_trap/summary.json");
  EXPECT_EQ(json_number(s, "collisions"), 0) << s;
  EXPECT_GT(json_number(s, "mean_speed_mps"), 0.1) << s;  // it drove
  EXPECT_NE(slurp(out / "dds/u_trap/scenario.yaml").find("layout: two270"), std::string::npos);
}

TEST(MasterSlave, UTrapOverDdsMatchesImavmSim) {
  const fs::path out = scratch("utrap");
  const imavm::sim::Scenario sc = imavm::sim::load_scenario(kUTrap, {}, kParams);
  imavm::sim::RunOptions opt;
  opt.out_dir = (out / "sim").string();
  const imavm::sim::RunSummary ref = imavm::sim::run_scenario(sc, opt);
  ASSERT_TRUE(ref.success);

  Process slave(cmd(IMAVM_SLAVE_EXE, kUTrap, out / "dds", 21, {}), out / "slave.log");
  Process master(cmd(IMAVM_MASTER_EXE, kUTrap, out / "master", 21, {}), out / "master.log");
  ASSERT_TRUE(slave.started() && master.started());
  ASSERT_EQ(master.wait(sc.duration + 40), 0) << master.output();
  ASSERT_EQ(slave.wait(10), 0) << slave.output();

  const std::string s = slurp(out / "dds/u_trap/summary.json");
  EXPECT_EQ(json_number(s, "success"), 1) << s;
  EXPECT_EQ(json_number(s, "collisions"), 0) << s;
  EXPECT_NEAR(json_number(s, "time_to_goal_s"), ref.time_to_goal_s, 1.5) << s;
  // the same pass: the leader no nearer the trap than in imavm_sim by more than the 0.045 m this
  // test has allowed since it was written. The followers' distances (to the walls and to each other)
  // are not compared with imavm_sim's: they follow the leader's path, which the real clock's jitter
  // in the command stream bends, and under load they differed by 0.14 m (0.138 against 0.277 m)
  // with nothing touching. What must hold for them holds in every run: no contact.
  EXPECT_GT(json_number(s, "min_clearance_leader_m"), ref.min_clearance_leader_m - 0.045) << s;
  EXPECT_EQ(json_number(s, "contacts_follower_obstacle"), 0) << s;
  EXPECT_EQ(json_number(s, "contacts_robot_robot"), 0) << s;
  EXPECT_EQ(json_number(s, "escape_activations"), ref.escape_activations) << s;
  // the same log format as imavm_sim
  const std::string head_sim = slurp(out / "sim/u_trap/signals.csv").substr(0, 400);
  const std::string head_dds = slurp(out / "dds/u_trap/signals.csv").substr(0, 400);
  EXPECT_EQ(head_sim.substr(0, head_sim.find('\n')), head_dds.substr(0, head_dds.find('\n')));

  const std::string m = slurp(out / "master/master_stats.json");
  EXPECT_EQ(json_number(m, "slave_finished"), 1) << m;
  EXPECT_GT(json_number(m, "samples"), 100) << m;
  const double rtt_ms = json_number(m, "median");  // rtt_control_ms comes first
  EXPECT_GE(rtt_ms, 100.0) << m;                   // never less than the emulated channel
  EXPECT_LE(rtt_ms, 100.0 + 50.0 + 5.0) << m;      // + at most one control period + the link
  // the link alone (the slave's hold removed): positive, and far below the emulated channel
  const double link_us = json_number_in(m, "rtt_link_us", "median");
  EXPECT_GT(link_us, 0.0) << m;
  EXPECT_LT(link_us, 20000.0) << m;
  // the feedback streams at the physics rate (1 kHz like the commands), not at the 20 Hz of its content
  EXPECT_GT(json_number_in(m, "feedback_samples", "arrived"), 0.5 * json_number(m, "commands_sent")) << m;
  EXPECT_EQ(json_number_in(m, "feedback_watchdog", "trip_count"), 0) << m;
  EXPECT_EQ(json_number(m, "force_feedback_gain_at_stop"), 1) << m;
  // the master's 1 kHz log: a row per haptic tick, the force at full gain, the port passive, the
  // feedback entering at the 20 Hz control rate
  const fs::path hcsv = out / "master/master_signals.csv";
  const auto ht = column(hcsv, "t"), gain = column(hcsv, "feedback_gain");
  const auto margin = column(hcsv, "passivity_margin"), fresh = column(hcsv, "fresh_feedback");
  EXPECT_EQ(double(ht.size()), json_number(m, "commands_sent"));
  ASSERT_GT(ht.size(), 1000u);
  // a row per loop iteration: the rows' mean period is the loop's own
  EXPECT_NEAR((ht.back() - ht.front()) / double(ht.size() - 1),
              1e-6 * json_number_in(m, "haptic_loop", "period_mean_us"), 2e-6);
  EXPECT_EQ(*std::min_element(gain.begin(), gain.end()), 1.0);
  EXPECT_GE(*std::min_element(margin.begin(), margin.end()), 0.0);
  const double entered = std::accumulate(fresh.begin(), fresh.end(), 0.0);
  EXPECT_GT(entered, 0.8 * 20 * ht.back()) << entered;
  EXPECT_LE(entered, 20 * ht.back() + 2) << entered;
  const std::string st = slurp(out / "dds/u_trap/slave_stats.json");
  EXPECT_EQ(json_number(st, "master_ended_session"), 0) << st;
  EXPECT_EQ(st.find("\"watchdog_trips\": [\n"), std::string::npos) << "the watchdog tripped:\n" << st;
}

// A second program on the domain, writing commands as a master would (backwards-left, some of
// them NaN, and a burst of stop = true at the end) while the real pair runs: the slave is bound to
// the master whose commands came first, so not one of the intruder's samples reaches its loop
// (its log never shows the intruder's intent), the session does not end on the intruder's stop,
// and the intruder's samples are counted as foreign in slave_stats.json.
TEST(MasterSlave, AnIntruderOnTheDomainIsIgnoredAndCounted) {
  const fs::path out = scratch("intruder");
  UTrapPair pair(out, 20);
  ASSERT_TRUE(pair.started());
  std::this_thread::sleep_for(
      std::chrono::milliseconds(2500));  // the slave has started on the master's commands
  {
    imavm::dds::Link intruder(imavm::dds::Role::master, 20);
    for (int k = 0; k < 3000; ++k) {
      imavm_msgs_OperatorCommand c{};
      c.seq = std::uint64_t(k);
      c.stamp = 1e-3 * k;
      c.sent = imavm::dds::monotonic_now();
      c.v_s[0] = k % 7 == 0 ? std::nan("") : -0.5;
      c.v_s[1] = 0.5;
      c.intent[0] = -0.7;
      c.intent[1] = 0.7;
      c.stop = k >= 2980;
      intruder.send(c);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  ASSERT_EQ(pair.master.wait(30), 0) << pair.master.output();
  ASSERT_EQ(pair.slave.wait(10), 0) << pair.slave.output();
  const std::string st = slurp(out / "u_trap/slave_stats.json");
  EXPECT_EQ(json_number(st, "master_ended_session"), 0) << st;
  EXPECT_GT(json_number_in(st, "commands_checked", "foreign_writer"), 1000) << st;
  EXPECT_EQ(json_number_in(st, "commands_checked", "non_finite"), 0)
      << st;  // foreign first: not counted twice
  EXPECT_GT(json_number_in(st, "commands_checked", "accepted"), 5000) << st;
  EXPECT_NE(pair.slave.output().find("foreign writer"), std::string::npos) << pair.slave.output();
  const auto intent = column(out / "u_trap/signals.csv", "intent_long");
  ASSERT_GT(intent.size(), 100u);
  EXPECT_GE(*std::min_element(intent.begin(), intent.end()), 0.0);
  const std::string s = slurp(out / "u_trap/summary.json");
  EXPECT_EQ(json_number(s, "collisions"), 0) << s;
}

// A burst of NaN and inf commands from the session's own master (here a program in the test that
// commands the slave alone: forward, then 500 non-finite commands, then forward again, then stop)
// is dropped sample by sample and counted, the watchdog treating the burst as silence; the run goes
// on to the master's stop with exit 0, its files complete, no NaN in the log.
TEST(MasterSlave, ANanBurstFromTheMasterIsDroppedAndTheRunGoesOn) {
  const fs::path out = scratch("nan_burst");
  Process slave(cmd(IMAVM_SLAVE_EXE, kUTrap, out, 17, {"--set", "duration=30"}), out / "slave.log");
  ASSERT_TRUE(slave.started());
  {
    imavm::dds::Link master(imavm::dds::Role::master, 17);
    const double t0 = imavm::dds::monotonic_now();
    std::uint64_t seq = 0;
    auto send = [&](double vx, bool stop) {
      imavm_msgs_OperatorCommand c{};
      c.seq = seq++;
      c.stamp = imavm::dds::monotonic_now() - t0;
      c.sent = imavm::dds::monotonic_now();
      c.v_s[0] = vx;
      c.intent[0] = std::isfinite(vx) ? vx : 0.0;
      c.rtt = 0.1;
      c.stop = stop;
      master.send(c);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    };
    for (int k = 0; k < 4000; ++k) send(0.3, false);  // waits out the slave's start, then drives
    for (int k = 0; k < 500; ++k) send(k % 2 ? std::nan("") : std::numeric_limits<double>::infinity(), false);
    for (int k = 0; k < 2000; ++k) send(0.3, false);
    for (int k = 0; k < 20; ++k) send(0.0, true);
  }
  ASSERT_EQ(slave.wait(20), 0) << slave.output();
  const std::string st = slurp(out / "u_trap/slave_stats.json");
  EXPECT_EQ(json_number(st, "master_ended_session"), 1) << st;
  EXPECT_EQ(json_number_in(st, "commands_checked", "non_finite"), 500) << st;
  EXPECT_NE(slave.output().find("commands in the last second (non-finite "), std::string::npos)
      << slave.output();
  // dropped commands are silence: 0.5 s of them trips the 0.2 s watchdog (the formation brakes),
  // and the valid commands after them restore the link
  EXPECT_NE(slave.output().find("watchdog: no command for"), std::string::npos) << slave.output();
  EXPECT_NE(slave.output().find("link restored"), std::string::npos) << slave.output();
  for (const char* col : {"cmd_long", "leader_x", "F_master_x"}) {
    const auto v = column(out / "u_trap/signals.csv", col);
    ASSERT_GT(v.size(), 50u);
    EXPECT_TRUE(std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) << col;
  }
}

// DDS Security (scripts/make_security.sh, --security DIR): the pair completes the U-trap
// authenticated and encrypted; a program on the domain without credentials never reaches the slave
// at all (not one of its 3000 commands arrives, so none is even counted as foreign), and a master
// whose identity another CA signed cannot join (exit 3 after its wait).
TEST(MasterSlave, DdsSecurityAdmitsOnlyTheAuthenticatedPair) {
  const fs::path out = scratch("security");
  const fs::path sec = out / "sec", other = out / "other_ca";
  for (const fs::path& d : {sec, other}) {
    const std::string mk =
        kSource + "/scripts/make_security.sh " + d.string() + " > " + (out / "mk.log").string() + " 2>&1";
    ASSERT_EQ(std::system(mk.c_str()), 0) << slurp(out / "mk.log");
  }
  const std::vector<std::string> secure = {"--set", "duration=9", "--security", sec.string()};
  Process slave(cmd(IMAVM_SLAVE_EXE, kUTrap, out, 18, secure), out / "slave.log");
  Process master(cmd(IMAVM_MASTER_EXE, kUTrap, out / "master", 18, secure), out / "master.log");
  ASSERT_TRUE(slave.started() && master.started());
  std::this_thread::sleep_for(std::chrono::milliseconds(2500));
  {
    imavm::dds::Link intruder(imavm::dds::Role::master, 18);  // no credentials
    for (int k = 0; k < 3000; ++k) {
      imavm_msgs_OperatorCommand c{};
      c.seq = std::uint64_t(k);
      c.stamp = 1e-3 * k;
      c.v_s[0] = -0.5;
      c.intent[0] = -0.7;
      c.stop = k >= 2980;
      intruder.send(c);
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  Process impostor(cmd(IMAVM_MASTER_EXE, kUTrap, out / "impostor", 18,
                       {"--set", "duration=9", "--security", other.string(), "--wait", "2"}),
                   out / "impostor.log");
  ASSERT_EQ(master.wait(30), 0) << master.output();
  ASSERT_EQ(slave.wait(10), 0) << slave.output();
  EXPECT_EQ(impostor.wait(15), 3) << impostor.output();
  EXPECT_NE(impostor.output().find("no imavm_slave on DDS domain 18"), std::string::npos)
      << impostor.output();
  const std::string st = slurp(out / "u_trap/slave_stats.json");
  EXPECT_EQ(json_number_in(st, "commands_checked", "foreign_writer"), 0) << st;
  EXPECT_GT(json_number_in(st, "commands_checked", "accepted"), 5000) << st;
  EXPECT_EQ(json_number(st, "master_ended_session"), 0) << st;
  const auto intent = column(out / "u_trap/signals.csv", "intent_long");
  ASSERT_GT(intent.size(), 100u);
  EXPECT_GE(*std::min_element(intent.begin(), intent.end()), 0.0);
}

// The delay experiments over the real link: with the channel of Eq. (12) varying sinusoidally
// (T0 = 0.1 s, A = 0.08 s each way, period 3 s), each side emulating its half on its own clock,
// the round trip the master's Smith predictor measures swings between the trough 2 (T0 - A) and
// the crest 2 (T0 + A), as in imavm_sim, and the operator port stays passive.
TEST(MasterSlave, TimeVaryingDelayOverTheLink) {
  const fs::path out = scratch("tvdelay");
  const std::vector<std::string> sets{"--set", "duration=8",
                                      "--set", "channel.forward_delay=0.1",
                                      "--set", "channel.backward_delay=0.1",
                                      "--set", "channel.delay_amplitude=0.08",
                                      "--set", "channel.delay_period=3"};
  Process slave(cmd(IMAVM_SLAVE_EXE, kUTrap, out, 28, sets), out / "slave.log");
  Process master(cmd(IMAVM_MASTER_EXE, kUTrap, out / "master", 28, sets), out / "master.log");
  ASSERT_TRUE(slave.started() && master.started());
  ASSERT_EQ(master.wait(40), 0) << master.output();
  ASSERT_EQ(slave.wait(10), 0) << slave.output();
  // the master's RTT as it travels with each command (the slave logs it per control step)
  const auto rtt = column(out / "u_trap/signals.csv", "rtt");
  ASSERT_GT(rtt.size(), 100u);
  const auto [lo, hi] = std::minmax_element(rtt.begin() + 40, rtt.end());
  const std::string m = slurp(out / "master/master_stats.json");
  const std::string st = slurp(out / "u_trap/slave_stats.json");
  const auto at = [&](auto it) { return " at row " + std::to_string(it - rtt.begin()) + "\n" + m + st; };
  EXPECT_LT(*lo, 0.2 - 0.1) << at(lo);  // the trough: 0.04 s plus the hold
  EXPECT_GT(*hi, 0.2 + 0.1) << at(hi);  // the crest: 0.36 s
  // + at most one control period, the link, and the time either loop was held up
  const double late = loop_lateness_s(m, "haptic_loop") + loop_lateness_s(st, "physics_loop");
  EXPECT_LE(*hi, 0.36 + 0.05 + 0.005 + late) << at(hi);
  EXPECT_GE(json_number(m, "min_passivity_margin_j"), 0.0) << m;
  EXPECT_EQ(json_number_in(m, "feedback_watchdog", "trip_count"), 0) << m;
}

// The emulated channel drops the feedback per control step, as imavm_sim's channel does, although
// the slave repeats each step's sample every physics tick: a repeat must not stand in for a step
// the emulation lost. Forward, each 1 kHz command is dropped on its own.
TEST(MasterSlave, EmulatedLossDropsWholeControlSteps) {
  const fs::path out = scratch("loss");
  const std::vector<std::string> sets{"--set", "duration=4", "--set", "channel.loss=0.3"};
  Process slave(cmd(IMAVM_SLAVE_EXE, kUTrap, out, 25, sets), out.parent_path() / "loss_s.log");
  Process master(cmd(IMAVM_MASTER_EXE, kUTrap, out / "master", 25, sets), out.parent_path() / "loss_m.log");
  ASSERT_TRUE(slave.started() && master.started());
  ASSERT_EQ(master.wait(40), 0) << master.output();
  ASSERT_EQ(slave.wait(10), 0) << slave.output();
  const std::string m = slurp(out / "master/master_stats.json");
  const double arrived = json_number_in(m, "feedback_samples", "arrived");
  const double lost = json_number(m, "feedback_dropped_by_emulation");
  const double steps = 4.0 * 20.0;  // control steps in the run
  EXPECT_GT(arrived, 10 * steps) << m;
  // binomial(80, 0.3): mean 24, sd 4.1; per-sample loss would drop ~0.3 of the arrivals (> 800)
  EXPECT_GE(lost, 8) << m;
  EXPECT_LE(lost, 45) << m;
  const std::string st = slurp(out / "u_trap/slave_stats.json");
  const double received = json_number(st, "commands_received");
  const double dropped = json_number(st, "commands_dropped_by_emulation");
  EXPECT_NEAR(dropped / received, 0.3, 0.06) << st;
}

// Killing the master (SIGKILL: no goodbye) leaves the slave without commands: within the watchdog
// timeout plus one control period it brakes every robot, says so, and the formation comes to rest;
// the run's files are still complete.
TEST(MasterSlave, KillingTheMasterBrakesTheFormation) {
  const fs::path out = scratch("kill");
  UTrapPair pair(out, 22);
  ASSERT_TRUE(pair.started());
  Process &slave = pair.slave, &master = pair.master;
  // let the formation get going (the slave starts on the first command)
  std::this_thread::sleep_for(std::chrono::milliseconds(3500));
  master.kill_hard();
  ASSERT_EQ(master.wait(5), -SIGKILL);
  ASSERT_EQ(slave.wait(30), 0) << slave.output();
  EXPECT_NE(slave.output().find("watchdog: no command for"), std::string::npos) << slave.output();
  const std::string st = slurp(out / "u_trap/slave_stats.json");
  // within the timeout + one control period (+ clock granularity)
  expect_trip_after_timeout(st, "watchdog_trips", "physics_loop", 0.05 + 0.005);
  const double stopped = json_number(st, "stopped_after_s");
  EXPECT_GE(stopped, 0.0) << "the robots did not come to rest:\n" << st;
  EXPECT_LE(stopped, 2.0) << st;
  EXPECT_EQ(json_number(st, "restored_t"), -1) << st;
  const std::string s = slurp(out / "u_trap/summary.json");
  EXPECT_EQ(json_number(s, "collisions"), 0) << s;
  // the master's files after its kill -9: its 1 kHz log streamed up to a quarter second before,
  // whole lines only, and its stats saying the run is partial
  const std::string ms = slurp(out / "master/master_stats.json");
  EXPECT_EQ(json_number(ms, "partial"), 1) << ms;
  EXPECT_GT(complete_rows(out / "master/master_signals.csv"),
            2500u);  // 3.5 s at 1 kHz after the start, less the master's wait and one flush
}

// Killing the slave (SIGKILL) leaves the operator without feedback: within the watchdog timeout
// plus one haptic tick the master fades the force feedback out, so the hand no longer feels a
// force held from a slave that is gone; after 5 s of silence it stops with exit 3 and a complete
// master_stats.json.
TEST(MasterSlave, KillingTheSlaveFadesTheForceFeedbackOut) {
  const fs::path out = scratch("kill_slave");
  UTrapPair pair(out, 27);
  ASSERT_TRUE(pair.started());
  Process &slave = pair.slave, &master = pair.master;
  std::this_thread::sleep_for(std::chrono::milliseconds(3500));
  slave.kill_hard();
  ASSERT_EQ(slave.wait(5), -SIGKILL);
  ASSERT_EQ(master.wait(15), 3) << master.output();
  EXPECT_NE(master.output().find("watchdog: no feedback for"), std::string::npos) << master.output();
  EXPECT_NE(master.output().find("the slave went silent for 5 s"), std::string::npos) << master.output();
  const std::string m = slurp(out / "master/master_stats.json");
  EXPECT_EQ(json_number(m, "slave_finished"), 0) << m;
  EXPECT_EQ(json_number_in(m, "feedback_watchdog", "trip_count"), 1) << m;
  // within the timeout + one haptic tick (+ clock granularity)
  const double trip_t = expect_trip_after_timeout(m, "feedback_watchdog", "haptic_loop", 0.002);
  EXPECT_EQ(json_number_in(m, "feedback_watchdog", "restored_t"), -1) << m;
  EXPECT_EQ(json_number(m, "force_feedback_gain_at_stop"), 0) << m;
  EXPECT_EQ(json_number(m, "env_force_at_stop_n"), 0) << m;
  // the fade in the 1 kHz log: from the trip's tick to zero in 0.1 s, linearly, then no force
  const fs::path hcsv = out / "master/master_signals.csv";
  const auto t = column(hcsv, "t"), gain = column(hcsv, "feedback_gain");
  const auto Fx = column(hcsv, "F_render_x"), Fy = column(hcsv, "F_render_y");
  std::size_t first = 0;
  while (first < gain.size() && gain[first] == 1.0) ++first;
  ASSERT_LT(first, gain.size());
  EXPECT_NEAR(t[first], trip_t, 1e-6);  // both files keep the master's time to 1 us
  for (std::size_t i = first; i < t.size(); ++i) {
    const std::size_t n = i - first + 1;  // ticks since the trip
    EXPECT_NEAR(gain[i], std::max(0.0, 1.0 - 0.01 * double(n)), 1e-6) << "tick " << n;
    if (gain[i] == 0.0) {
      EXPECT_EQ(Fx[i], 0.0) << "tick " << n;
      EXPECT_EQ(Fy[i], 0.0) << "tick " << n;
    }
  }
  EXPECT_EQ(gain.back(), 0.0);
  EXPECT_EQ(json_number(m, "partial"), 0) << m;
  // the slave's files after its kill -9: the run's hidden directory, marked PARTIAL, with its
  // signals.csv flushed once per simulated second, whole lines only
  const fs::path tmp = out / ".u_trap.tmp";
  EXPECT_TRUE(fs::exists(tmp / "PARTIAL"));
  EXPECT_FALSE(fs::exists(out / "u_trap"));
  EXPECT_GE(complete_rows(tmp / "signals.csv"),
            20u);  // at least the first simulated second at 20 Hz, before the kill at 3.5 s
}

// SIGTERM or SIGINT ends a session cleanly: both executables stop their loops, write every file of
// the run so far and exit 130 (the slave 0 when the master's goodbye reached it first); nothing is
// left marked partial.
TEST(MasterSlave, SigtermWritesTheRunSoFar) {
  const fs::path out = scratch("sigterm");
  UTrapPair pair(out, 19);
  ASSERT_TRUE(pair.started());
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  // both at once (the slave may see the master's goodbye first: then it ends the session normally)
  pair.master.signal(SIGINT);
  pair.slave.signal(SIGTERM);
  ASSERT_EQ(pair.master.wait(10), 130) << pair.master.output();
  const int slave_code = pair.slave.wait(10);
  EXPECT_TRUE(slave_code == 130 || slave_code == 0) << slave_code << "\n" << pair.slave.output();
  const std::string s = slurp(out / "u_trap/summary.json");
  EXPECT_GT(json_number(s, "sim_time_s"), 0.5) << s;
  EXPECT_LT(json_number(s, "sim_time_s"), 8.5) << s;
  EXPECT_FALSE(fs::exists(out / ".u_trap.tmp"));
  EXPECT_TRUE(fs::exists(out / "u_trap/slave_stats.json"));
  const std::string m = slurp(out / "master/master_stats.json");
  EXPECT_EQ(json_number(m, "partial"), 0) << m;
  EXPECT_GT(column(out / "master/master_signals.csv", "t").size(), 1000u);
}

// A link that goes silent and comes back: the master is stopped (SIGSTOP: every thread, Cyclone's
// too) for 1.2 s and continued. The slave brakes within the watchdog timeout plus one control
// period, says so, the formation comes to rest, the slave resumes when the commands return, and the
// formation drives on under the operator's commands; the run completes normally on both sides.
TEST(MasterSlave, ALinkThatReturnsResumesTheFormation) {
  const fs::path out = scratch("pause");
  UTrapPair pair(out, 26);
  ASSERT_TRUE(pair.started());
  Process &slave = pair.slave, &master = pair.master;
  std::this_thread::sleep_for(std::chrono::milliseconds(3500));
  master.signal(SIGSTOP);
  std::this_thread::sleep_for(std::chrono::milliseconds(1200));
  master.signal(SIGCONT);
  ASSERT_EQ(master.wait(30), 0) << master.output();
  ASSERT_EQ(slave.wait(10), 0) << slave.output();
  EXPECT_NE(slave.output().find("watchdog: no command for"), std::string::npos) << slave.output();
  EXPECT_NE(slave.output().find("link restored at t ="), std::string::npos) << slave.output();
  const std::string st = slurp(out / "u_trap/slave_stats.json");
  EXPECT_EQ(json_number(st, "watchdog_trip_count"), 1) << st;
  const double trip_t = expect_trip_after_timeout(st, "watchdog_trips", "physics_loop", 0.05 + 0.005);
  const double restored_t = json_number_in(st, "watchdog_trips", "restored_t");
  // the commands return when the master runs again: 1.2 s - 0.2 s after the trip, plus its wake-up
  EXPECT_GE(restored_t - trip_t, 0.9) << st;
  EXPECT_LE(restored_t - trip_t, 1.5) << st;
  // every robot came to rest (below 0.02 m/s) before the link returned (0.7 s traced, 0.65 s under ASan)
  const double stopped = json_number(st, "stopped_after_s");
  EXPECT_GE(stopped, 0.0) << "the robots did not come to rest:\n" << st;
  EXPECT_LT(stopped, restored_t - trip_t) << st;

  // the leader's speed: driving before the link went silent and again after it returned
  const fs::path csv = out / "u_trap/signals.csv";
  const auto t = column(csv, "t"), vx = column(csv, "leader_vx"), vy = column(csv, "leader_vy");
  double before = 0, after = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    const double v = std::hypot(vx[i], vy[i]);
    if (t[i] > trip_t - 1.0 && t[i] < trip_t) before = std::max(before, v);
    if (t[i] > restored_t + 0.5 && t[i] < restored_t + 3.0) after = std::max(after, v);
  }
  EXPECT_GT(before, 0.1) << "the formation was not moving when the link went silent";
  EXPECT_GT(after, 0.1) << "the formation did not drive on after the link returned";
  const std::string s = slurp(out / "u_trap/summary.json");
  EXPECT_EQ(json_number(s, "collisions"), 0) << s;
  const std::string m = slurp(out / "master/master_stats.json");
  EXPECT_EQ(json_number(m, "slave_finished"), 1) << m;
}

// Without permission to schedule in real time (RLIMIT_RTPRIO 0 and, for root, CAP_SYS_NICE out of
// the bounding set) both executables warn, fall back to normal priority and still complete a run.
TEST(MasterSlave, WithoutRealTimePermissionBothWarnAndStillRun) {
  const fs::path out = scratch("nort");
  std::vector<std::string> wrap{"/usr/bin/prlimit", "--rtprio=0:0"};
  if (::geteuid() == 0) wrap.insert(wrap.end(), {"/usr/bin/setpriv", "--bounding-set=-sys_nice", "--"});
  auto unprivileged = [&](std::vector<std::string> c) {
    c.insert(c.begin(), wrap.begin(), wrap.end());
    return c;
  };
  const std::vector<std::string> sets{"--set", "duration=2"};
  Process slave(unprivileged(cmd(IMAVM_SLAVE_EXE, kUTrap, out, 29, sets)), out / "slave.log");
  Process master(unprivileged(cmd(IMAVM_MASTER_EXE, kUTrap, out / "master", 29, sets)), out / "master.log");
  ASSERT_TRUE(slave.started() && master.started());
  ASSERT_EQ(master.wait(40), 0) << master.output();
  ASSERT_EQ(slave.wait(10), 0) << slave.output();
  const std::string warning = "warning: running without real-time priority (SCHED_FIFO priority";
  EXPECT_NE(master.output().find("imavm_master: " + warning), std::string::npos) << master.output();
  EXPECT_NE(slave.output().find("imavm_slave: " + warning), std::string::npos) << slave.output();
  const std::string m = slurp(out / "master/master_stats.json");
  EXPECT_GT(json_number_in(m, "haptic_loop", "iterations"), 1000) << m;
  EXPECT_EQ(json_number(m, "slave_finished"), 1) << m;
  EXPECT_TRUE(fs::exists(out / "u_trap/summary.json"));
}

// No master: the slave says so, exits 3 and writes nothing.
TEST(MasterSlave, NoPeerIsALinkErrorAndWritesNothing) {
  const fs::path out = scratch("nopeer");
  Process slave(cmd(IMAVM_SLAVE_EXE, kUTrap, out, 23, {"--wait", "1"}), out.parent_path() / "nopeer.log");
  EXPECT_EQ(slave.wait(20), 3);
  EXPECT_NE(slave.output().find("no command from an imavm_master on DDS domain 23"), std::string::npos)
      << slave.output();
  EXPECT_TRUE(fs::is_empty(out)) << "the slave left files behind";
  Process master(cmd(IMAVM_MASTER_EXE, kUTrap, out, 23, {"--wait", "1"}), out.parent_path() / "nopeer_m.log");
  EXPECT_EQ(master.wait(20), 3);
  EXPECT_NE(master.output().find("no imavm_slave on DDS domain 23"), std::string::npos) << master.output();
}

// The master reads only the blocks it uses: a world, followers, sensors or disturbance that only
// the robot side reads are the slave's to reject (exit 2 there), and the master goes on to wait
// for its peer (exit 3 alone). What both sides read, both reject.
TEST(MasterSlave, EachSideReadsAndChecksOnlyTheBlocksItUses) {
  const fs::path out = scratch("sides");
  const std::vector<std::string> robot_only{"world.obstacles[0].radius=-1", "sensors.lidar.beams=3",
                                            "disturbance.force=-2"};
  int i = 0;
  for (const std::string& set : robot_only) {
    Process m(cmd(IMAVM_MASTER_EXE, kUTrap, out / "m", 32, {"--wait", "0.5", "--set", set}),
              out.parent_path() / ("sides_m" + std::to_string(i) + ".log"));
    EXPECT_EQ(m.wait(20), 3) << set << ": " << m.output();
    Process s(cmd(IMAVM_SLAVE_EXE, kUTrap, out / "s", 32, {"--wait", "0.5", "--set", set}),
              out.parent_path() / ("sides_s" + std::to_string(i++) + ".log"));
    EXPECT_EQ(s.wait(20), 2) << set << ": " << s.output();
    EXPECT_FALSE(fs::exists(out / "s")) << "nothing is written on bad input";
  }
  Process m(cmd(IMAVM_MASTER_EXE, kUTrap, out / "m", 32, {"--wait", "0.5", "--set", "rates.control=30"}),
            out.parent_path() / "sides_both.log");
  EXPECT_EQ(m.wait(20), 2) << m.output();
}

// Bad input: exit 2 and a message naming what is wrong and what is allowed.
TEST(MasterSlave, BadInputIsExit2WithAClearMessage) {
  const fs::path out = scratch("bad");
  struct Case {
    std::vector<std::string> extra;
    std::string message;
  };
  const std::vector<Case> cases{
      {{"--set", "channel.loss=2"}, "channel.loss: 2 is out of range"},
      {{"--set", "channel.delay_amplitude=0.2"}, "channel.delay_amplitude: 0.2 is out of range"},
      {{"--device", "js:/nonexistent/js9"}, "cannot open the joystick /nonexistent/js9"},
      {{"--device", "haptx"}, "--device: 'haptx' is not allowed (allowed: virtual | js | js:PATH | web)"},
      {{"--device", "web"}, "--device web needs --console"},
      {{"--console", "--console-port", "70000"}, "--console-port"},
      {{"--domain", "999"}, "--domain: '999' is out of range (allowed: integer 0..230)"},
      {{"--watchdog", "0"}, "--watchdog: '0' is out of range (allowed: 0.01..10 s)"},
      {{"--feedback-every", "2"}, "The following arguments were not expected: 2 --feedback-every"},
      {{"--max-output", "1e5"}, "the session could write up to 3.02e+07 bytes, more than --max-output 1e+05"},
      {{"--security", "/nonexistent"}, "--security: '/nonexistent' is not a directory"},
      {{"--bogus"}, "The following argument was not expected: --bogus"}};
  int i = 0;
  for (const auto& c : cases) {
    Process m(cmd(IMAVM_MASTER_EXE, kUTrap, out, 24, c.extra), out / ("m" + std::to_string(i++) + ".log"));
    EXPECT_EQ(m.wait(20), 2) << m.output();
    EXPECT_NE(m.output().find(c.message), std::string::npos) << m.output();
  }
  const std::vector<Case> slave_cases{
      {{"--watchdog", "-1"}, "--watchdog: '-1' is out of range (allowed: 0.01..10 s)"},
      {{"--max-output", "1000"},
       "the session could write up to 1.43e+06 bytes, more than --max-output 1e+03"},
      {{"--spin", "901"}, "--spin: '901' is out of range (allowed: 0..900 us)"},
      {{"--feedback-every", "0"}, "--feedback-every: '0' is out of range (allowed: integer 1..1000 ticks)"},
      {{"--dds-cpu", "4096"}, "--dds-cpu: '4096' is out of range (allowed: integer -1.."}};
  for (const auto& c : slave_cases) {
    Process s(cmd(IMAVM_SLAVE_EXE, kUTrap, out / "s", 24, c.extra),
              out / ("s" + std::to_string(i++) + ".log"));
    EXPECT_EQ(s.wait(20), 2) << s.output();
    EXPECT_NE(s.output().find(c.message), std::string::npos) << s.output();
    EXPECT_FALSE(fs::exists(out / "s")) << "nothing is written on bad input";
  }
}

// Period statistics: jitter is |T_k - T|, a catch-up loop counts its late iterations.
TEST(LoopStats, JitterAndPercentilesFromRecordedWakeUps) {
  imavm::dds::PeriodStats ps(1e-3, 100);
  double t = 0;
  for (int k = 0; k < 100; ++k) {
    t += 1e-3 + (k == 50 ? 400e-6 : 0.0) - (k == 51 ? 400e-6 : 0.0);
    ps.record(t, double(k + 1) * 1e-3);
  }
  const auto s = ps.stats();
  EXPECT_EQ(s.iterations, 100);
  EXPECT_NEAR(s.period_mean_s, 1e-3, 1e-9);
  EXPECT_NEAR(s.jitter_max_s, 400e-6, 1e-9);
  EXPECT_NEAR(s.jitter_median_s, 0.0, 1e-9);
  EXPECT_NEAR(s.latency_max_s, 400e-6, 1e-9);
  EXPECT_EQ(imavm::dds::percentile({3, 1, 2}, 0.5), 2.0);
  EXPECT_EQ(imavm::dds::percentile({}, 0.99), 0.0);
}

// A gamepad through the Linux joystick API: events from /dev/input/jsN (here a FIFO carrying the
// same js_event records) move the handle; stick up / left = +x / +y; the dead zone holds; when the
// device goes away the handle returns to rest.
TEST(Joystick, AxisEventsMoveTheHandle) {
  const fs::path dir = scratch("js");
  const fs::path fifo = dir / "js0";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const int wfd = ::open(fifo.c_str(), O_RDWR | O_NONBLOCK);  // keeps the FIFO open for the reader
  ASSERT_GE(wfd, 0);
  imavm::dds::JoystickParams p;
  p.path = fifo.string();
  imavm::dds::JoystickDevice js(p, 0.05);
  auto send = [&](std::uint8_t axis, std::int16_t value) {
    js_event e{};
    e.type = JS_EVENT_AXIS;
    e.number = axis;
    e.value = value;
    ASSERT_EQ(::write(wfd, &e, sizeof e), ssize_t(sizeof e));
  };
  send(1, -32767);  // stick fully up
  send(0, 16384);   // half right
  auto s = js.read(0.0);
  EXPECT_NEAR(s.x.x(), 0.05, 1e-9);
  EXPECT_NEAR(s.x.y(), -0.025, 1e-5);
  send(1, 1000);  // inside the 5 % dead zone
  s = js.read(0.001);
  EXPECT_EQ(s.x.x(), 0.0);
  EXPECT_LT(s.xdot.x(), 0.0);  // the handle moved back
  js.command(imavm::sim::V2(1.0, 0.0), imavm::sim::V2::Zero(), 1e-3);
  EXPECT_EQ(js.force().x(), 1.0);  // recorded, not rendered
  ::close(wfd);                    // unplugged
  s = js.read(0.002);
  EXPECT_FALSE(js.connected());
  EXPECT_EQ(s.x.norm(), 0.0);
}
