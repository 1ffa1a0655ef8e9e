// Zero heap allocations per real-time step, shown with a counting global allocator: the
// controllers and the torque loop, then the composition layer (the formation, the master station
// over the device model, a channel each way) run thousands of steps after construction and the
// allocation counter must not move.
#include <atomic>
#include <cstdlib>
#include <new>

#include "imavm/imavm.hpp"
#include "test_util.hpp"

// The replacement operators below pair malloc with free by design.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, std::align_val_t a) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  const std::size_t al = static_cast<std::size_t>(a);
  if (void* p = std::aligned_alloc(al, (n + al - 1) / al * al)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }

namespace imavm::test {
namespace {

TEST(Allocation, CounterSeesAllocations) {
  const long before = g_allocations.load();
  std::vector<int>* volatile v = new std::vector<int>(100);  // escapes: neither allocation can be elided
  delete v;
  EXPECT_GE(g_allocations.load() - before, 2);  // the counter works
}

TEST(Allocation, RealTimeStepsDoNotAllocate) {
  const World trap = World::u_trap(2.0, 0.8, 2.0);
  std::vector<Scan> scans;
  for (int i = 0; i < 20; ++i) scans.push_back(make_scan(trap, pose(0.05 * i, 0.0)));
  LeaderController<double> leader;
  FollowerController<double> follower;
  follower.reset(pose(-1, 0.8));

  // the other robots (team filter, “The robots are not obstacles of each other's scans”, and the safety
  // filter's robot barriers)
  std::vector<Pose2<double>> leader_team = {pose(-1, 0.8), pose(-1, -0.8)};
  std::vector<Pose2<double>> follower_team(2);

  const long before = g_allocations.load();
  for (int k = 0; k < 2000; ++k) {
    const Scan& sc = scans[std::size_t(k % 20)];
    LeaderInput<double> in;
    in.scan = sc.view();
    in.pose = pose(0.05 * (k % 20), 0.0);
    in.robots = leader_team.data();
    in.robot_count = leader_team.size();
    follower_team[0] = in.pose;
    follower_team[1] = leader_team[1];
    in.v_cmd_B = V2(0.5, k % 100 < 10 ? 0.25 : 0.0);
    in.v_W = V2(0.1, 0.0);
    const auto lo = leader.step(in);
    FollowerInput<double> fi;
    fi.scan = sc.view();
    fi.pose = pose(-1, 0.8);
    fi.leader.pose = in.pose;
    fi.leader.v_W = lo.v_L_W;
    fi.leader.sigma = lo.sigma;
    fi.robots = follower_team.data();
    fi.robot_count = follower_team.size();
    follower.step_formation(fi);
    follower.step_torque(Vec3<double>(-1, 0.8, 0), Vec3<double>(0.1, 0, 0));
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
}

// The composition layer too: the formation (leader, two followers, their torque loops, a brake and
// its release, Eq. (37) on ESCAPE), the master station over a device and a channel each way.
TEST(Allocation, FormationControllerMasterStationAndChannelDoNotAllocate) {
  const World trap = World::u_trap(2.0, 0.8, 2.0);
  std::vector<Scan> scans;
  for (int i = 0; i < 20; ++i) scans.push_back(make_scan(trap, pose(0.05 * i, 0.0)));
  FormationControllerParams<double> fp;
  fp.offsets = {V2(-1.0, 0.8), V2(-1.0, -0.8)};
  FormationController<double> formation(fp);
  std::vector<Pose2<double>> poses = {pose(0, 0), pose(-1, 0.8), pose(-1, -0.8)};
  std::vector<Vec3<double>> vels(3, Vec3<double>(0.1, 0, 0));
  std::vector<ScanView<double>> views(3);
  formation.reset(poses.data());
  ModelHapticDevice<double> device;
  device.set_hand_force(V2(0.5, 0.0));
  MasterStation<double> master(MasterStationParams<double>{}, device, 1e-3, 0.1);
  ChannelParams<double> cp;
  cp.jitter = 0.01;
  cp.loss = 0.05;
  Channel<V2> forward(cp, 1e-3, 1);
  Channel<MasterFeedback<double>> backward(cp, 0.05, 2);

  const long before = g_allocations.load();
  for (int k = 0; k < 2000; ++k) {
    const double t = 1e-3 * k;
    if (k % 50 == 0) {
      for (int i = 0; i < 3; ++i) views[std::size_t(i)] = scans[std::size_t((k / 50 + i) % 20)].view();
      poses[0] = pose(0.05 * ((k / 50) % 20), 0.0);
      formation.set_braking(k % 1000 >= 800);
      FormationInput<double> in;
      in.scans = views.data();
      in.poses = poses.data();
      in.velocities = vels.data();
      in.v_cmd_B = forward.receive(t);
      formation.step(in);
      MasterFeedback<double> fb;
      fb.F = formation.leader_output().haptic.F_final_B;
      fb.mode = formation.leader_output().mode;
      fb.echo_stamp = forward.stamp();
      backward.send(t, fb);
    }
    for (std::size_t i = 0; i < 3; ++i) formation.step_torque(i, Vec3<double>(0, 0, 0), vels[i]);
    const MasterFeedback<double>& fb = backward.receive(t);
    forward.send(t, master.step(t, backward.has_sample() ? &fb : nullptr));
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(is_ok(formation.status())) << to_string(formation.status());
}

/// Robots that replay the U-trap's scans while the leader advances (wheel-torque actuation, so
/// the station's inner loop runs too).
class ReplayRobots final : public FormationRobots<double> {
 public:
  explicit ReplayRobots(const std::vector<Scan>& scans) : scans_(scans) {}
  std::size_t size() const override { return 3; }
  Actuation actuation() const override { return Actuation::wheel_torque; }
  bool sense(double, ScanView<double>* scans, Pose2<double>* poses, Vec3<double>* velocities) override {
    for (std::size_t i = 0; i < 3; ++i) {
      scans[i] = scans_[(k_ + i) % scans_.size()].view();
      velocities[i] = Vec3<double>(0.1, 0, 0);
    }
    poses[0] = pose(0.05 * double(k_ % 20), 0.0);
    poses[1] = pose(-1, 0.8);
    poses[2] = pose(-1, -0.8);
    ++k_;
    return k_ % 40 != 39;  // a reading missing now and then
  }
  void apply_velocity(std::size_t, const V2&) override {}
  void joint_state(std::size_t, Vec3<double>& q, Vec3<double>& qdot) override {
    q.setZero();
    qdot = Vec3<double>(0.1, 0, 0);
  }
  void apply_torque(std::size_t, const TorqueOutput<double>& out) override { sum_ += out.tau_wheels.sum(); }

 private:
  const std::vector<Scan>& scans_;
  std::size_t k_ = 0;
  double sum_ = 0;
};

/// A zero-delay link in memory for run_teleop.
struct LoopbackLink {
  SlaveCommand<double> cmd;
  MasterFeedback<double> fb;
  bool have_cmd = false, fresh = false;
  bool poll(long, double) { return true; }
  const MasterFeedback<double>* feedback(double) { return fresh ? (fresh = false, &fb) : nullptr; }
  void send_command(long, double, const SlaveCommand<double>& c) { cmd = c, have_cmd = true; }
  const SlaveCommand<double>* command(double) { return have_cmd ? &cmd : nullptr; }
  void send_feedback(long, double, const MasterFeedback<double>& f) { fb = f, fresh = true; }
  void idle(long, double) {}
};

// The library's tick loop with its robot station and master station: no allocation per tick.
TEST(Allocation, TeleopLoopWithTheRobotStationDoesNotAllocate) {
  const World trap = World::u_trap(2.0, 0.8, 2.0);
  std::vector<Scan> scans;
  for (int i = 0; i < 20; ++i) scans.push_back(make_scan(trap, pose(0.05 * i, 0.0)));
  ReplayRobots robots(scans);
  RobotStationParams<double> rp;
  rp.formation.offsets = {V2(-1.0, 0.8), V2(-1.0, -0.8)};
  rp.control_ratio = 50;
  rp.duration = 3.0;
  RobotStation<double> slave(rp, robots);
  ModelHapticDevice<double> device;
  device.set_hand_force(V2(0.5, 0.0));
  MasterStation<double> master(MasterStationParams<double>{}, device, slave.dt(), 0.1);
  LoopbackLink link;
  SimulatedClock clock{slave.dt()};
  const TeleopStations<RobotStation<double>, MasterStation<double>> st{&slave, &master};
  run_teleop(st, link, clock, 100);  // the first steps (reset) outside the count
  const long before = g_allocations.load();
  const TeleopRecord rec = run_teleop(st, link, clock, 3000);
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_EQ(rec.ticks, 3000);
}

}  // namespace
}  // namespace imavm::test
