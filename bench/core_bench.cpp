// Cost of the real-time steps on a 360-beam scan (figures in docs/performance.md):
//   build/release/bench/imavm_bench_core --benchmark_min_time=0.5 --benchmark_repetitions=5
//     --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "imavm/imavm.hpp"
#include "scan_fixtures.hpp"

namespace {
using namespace imavm;
using namespace imavm::test;

// A leader 0.5 m inside a U-trap mouth: every stage of the pipeline has work to do (hundreds of
// returns, virtual links, obstacles in range).
const Scan& trap_scan() {
  static const Scan s = make_scan(World::u_trap(1.5, 0.8, 2.0), pose(0.2, 0.1), 360);
  return s;
}

/// The leader's step on `scan`, taken at `at`, with the operator's command and the measured velocity.
void leader_step(benchmark::State& st, const Scan& scan, const Pose2<double>& at, const V2& v_cmd_B,
                 const V2& v_W) {
  LeaderController<double> leader;
  LeaderInput<double> in;
  in.scan = scan.view();
  in.pose = at;
  in.v_cmd_B = v_cmd_B;
  in.v_W = v_W;
  for (auto _ : st) {
    auto out = leader.step(in);
    benchmark::DoNotOptimize(out);
  }
}

void BM_LeaderStep(benchmark::State& st) {
  leader_step(st, trap_scan(), pose(0.2, 0.1), V2(0.5, 0.05), V2(0.1, 0.0));
}
BENCHMARK(BM_LeaderStep);

// The same scene with the rear quarter blind (one 270 deg scanner at the front, merged): the
// unseen_space stage remembers and reads out what the scan does not cover. Against BM_LeaderStep,
// its cost.
void BM_LeaderStepBlindRear(benchmark::State& st) {
  static const std::vector<unsigned char> covered = [] {
    std::vector<unsigned char> c(trap_scan().ranges.size());
    for (std::size_t b = 0; b < c.size(); ++b)
      c[b] = std::abs(trap_scan().view().angle(b)) <= 0.75 * kPi ? 1 : 0;
    return c;
  }();
  static const Scan blind = [] {
    Scan s = trap_scan();
    for (std::size_t b = 0; b < s.ranges.size(); ++b)
      if (!covered[b]) s.ranges[b] = std::numeric_limits<double>::infinity();
    return s;
  }();
  LeaderController<double> leader;
  LeaderInput<double> in;
  in.scan = blind.view();
  in.scan.covered = covered.data();
  in.pose = pose(0.2, 0.1);
  in.v_cmd_B = V2(0.5, 0.05);
  in.v_W = V2(0.1, 0.0);
  for (auto _ : st) {
    auto out = leader.step(in);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_LeaderStepBlindRear);

// A dense map scan: the leader in a 2.4 m corridor of a floor map, 3 m short of its closed end,
// with doors into rooms either side; every one of the 360 beams returns within the 5 m range.
const Scan& map_scan() {
  static const Scan s = [] {
    World w;
    for (const double y : {-1.2, 1.2}) {  // the corridor's walls, a 1 m door in each
      w.segments.push_back({{-4.5, y}, {-1.0, y}});
      w.segments.push_back({{0.0, y}, {3.0, y}});
    }
    w.segments.push_back({{3.0, -1.2}, {3.0, 1.2}});  // the closed end
    for (const double y : {-1.0, 1.0}) {              // the rooms behind the doors
      w.segments.push_back({{-3.0, 4.0 * y}, {2.0, 4.0 * y}});
      w.segments.push_back({{-3.0, 1.2 * y}, {-3.0, 4.0 * y}});
      w.segments.push_back({{2.0, 1.2 * y}, {2.0, 4.0 * y}});
    }
    w.segments.push_back({{-4.5, -1.2}, {-4.5, 1.2}});
    return make_scan(w, pose(0.0, 0.1), 360);
  }();
  return s;
}

void BM_LeaderStepMapScan(benchmark::State& st) {
  leader_step(st, map_scan(), pose(0.0, 0.1), V2(0.5, 0.0), V2(0.4, 0.0));
}
BENCHMARK(BM_LeaderStepMapScan);

void BM_FollowerFormationStep(benchmark::State& st) {
  FollowerController<double> f;
  f.reset(pose(0.2, 0.1));
  FollowerInput<double> in;
  in.scan = trap_scan().view();
  in.pose = pose(0.2, 0.1);
  in.leader.pose = pose(1.2, -0.7);
  in.leader.v_W = V2(0.4, 0.0);
  for (auto _ : st) {
    auto out = f.step_formation(in);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_FollowerFormationStep);

void BM_FollowerTorqueStep(benchmark::State& st) {
  FollowerController<double> f;
  f.reset(pose(0, 0));
  const Vec3<double> q(0.1, 0.2, 0.01), qd(0.3, 0.1, 0.0);
  for (auto _ : st) {
    auto out = f.step_torque(q, qd);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_FollowerTorqueStep);

// The safety filter alone between two walls of 121 points each (242 points, 5 cm apart), the robot
// driven along them: with the walls 0.3 m off its sides (the common step: every barrier can be kept)
// and squeezed 0.05 m off them (inside d_safe of both: the largest margin that can be kept, found by
// bisection).
void safety_filter_between_walls(benchmark::State& st, double gap) {
  SafetyFilter<double> sf(SafetyFilterParams<double>{}, 0.05);
  std::vector<V2> pts;
  for (int i = -60; i <= 60; ++i) {
    pts.emplace_back(0.05 * i, 0.2 + gap);
    pts.emplace_back(0.05 * i, -0.2 - gap);
  }
  const Pose2<double> at = pose(0.0, 0.0);
  const V2 v_des(0.4, 0.15);
  for (auto _ : st) {
    auto out = sf.filter(v_des, at, pts.data(), pts.size());
    benchmark::DoNotOptimize(out);
  }
}
void BM_SafetyFilterClear(benchmark::State& st) { safety_filter_between_walls(st, 0.3); }
void BM_SafetyFilterSqueezed(benchmark::State& st) { safety_filter_between_walls(st, 0.05); }
BENCHMARK(BM_SafetyFilterClear);
BENCHMARK(BM_SafetyFilterSqueezed);

// The safety filter among walkers (the moving_obstacles stage): the walls 0.3 m off both sides, six
// walkers at `dist` around the robot closing in at 0.6 m/s (each seen as 13 moving returns, and as
// the same points at rest), and eight give-way half-planes, which do not all fit.
void safety_filter_among_walkers(benchmark::State& st, double dist) {
  SafetyFilter<double> sf(SafetyFilterParams<double>{}, 0.05);
  std::vector<V2> pts;
  for (int i = -60; i <= 60; ++i) {
    pts.emplace_back(0.05 * i, 0.5);
    pts.emplace_back(0.05 * i, -0.5);
  }
  std::vector<MovingPoint<double>> movers;
  for (int w = 0; w < 6; ++w) {
    const double bearing = kPi / 3 * w + 0.3, d = dist + 0.05 * w;
    const V2 c = (d + 0.25) * V2(std::cos(bearing), std::sin(bearing));
    for (int k = -6; k <= 6; ++k) {
      const double a = bearing + kPi + 0.2 * k;
      const V2 q = c + 0.25 * V2(std::cos(a), std::sin(a));
      movers.push_back({q, -0.6 * V2(std::cos(bearing), std::sin(bearing))});
      pts.push_back(q);
    }
  }
  std::vector<HalfPlane<double>> give;
  for (int k = 0; k < 8; ++k) {
    const double a = kPi / 4 * k;
    give.push_back({V2(std::cos(a), std::sin(a)), -0.05});  // every one asks to move away along a
  }
  const Pose2<double> at = pose(0.0, 0.0);
  const V2 v_des(0.4, 0.1);
  for (auto _ : st) {
    auto out = sf.filter(v_des, at, pts.data(), pts.size(), nullptr, 0, movers.data(), movers.size(),
                         give.data(), int(give.size()));
    benchmark::DoNotOptimize(out);
  }
}
// Walkers 1.5-1.75 m away: the barrier holds, so after the solve with every half-plane, one solve
// per half-plane kept in turn (the soft set's rule at its most expensive).
void BM_SafetyFilterGiveWay(benchmark::State& st) { safety_filter_among_walkers(st, 1.5); }
// Walkers 0.6-0.85 m away: the barrier itself cannot be kept, so the half-planes are not tried in
// turn, and the margin's and then the closing share's bisections run.
void BM_SafetyFilterCrowd(benchmark::State& st) { safety_filter_among_walkers(st, 0.6); }
BENCHMARK(BM_SafetyFilterGiveWay);
BENCHMARK(BM_SafetyFilterCrowd);

// The 1 kHz master step as imavm_master runs it: MasterStation (Smith predictor (45), damping
// injection (46)-(47) with the energy tank, passivity observer, mapping (8)) over the device model.
void BM_MasterHapticStep(benchmark::State& st) {
  ModelHapticDevice<double> device;
  device.set_hand_force(V2(0.5, 0.1));
  MasterStation<double> master(MasterStationParams<double>{}, device, 1e-3, 0.2);
  MasterFeedback<double> fb;
  fb.F = V2(-0.3, 0.05);
  master.step(0.0, &fb);
  double t = 0;
  for (auto _ : st) {
    t += 1e-3;
    auto v = master.step(t, nullptr);
    benchmark::DoNotOptimize(v);
  }
}
BENCHMARK(BM_MasterHapticStep);

}  // namespace

BENCHMARK_MAIN();
