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

void BM_LeaderStep(benchmark::State& st) {
  LeaderController<double> leader;
  LeaderInput<double> in;
  in.scan = trap_scan().view();
  in.pose = pose(0.2, 0.1);
  in.v_cmd_B = V2(0.5, 0.05);
  in.v_W = V2(0.1, 0.0);
  for (auto _ : st) {
    auto out = leader.step(in);
    benchmark::DoNotOptimize(out);
  }
}
BENCHMARK(BM_LeaderStep);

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

void BM_MasterHapticStep(benchmark::State& st) {
  const double dt = 1e-3;
  MasterDeviceParams<double> mp;
  MasterDevice<double> dev(mp);
  SmithPredictor<double> smith(SmithPredictorParams<double>{}, mp, dt);
  DampingInjection<double> inj(DampingInjectionParams<double>{}, mp);
  PassivityObserver<double> obs(mp);
  TeleopMapping<double> map;
  const V2 f_h(0.5, 0.1), F_recv(-0.3, 0.05);
  for (auto _ : st) {
    const V2 F = smith.step(f_h, F_recv, Mode::assist, 0.2);
    const auto& c = inj.step(F, dev.xdot(), f_h, 0.2, dt);
    dev.step(f_h, c.F, c.b, dt);
    obs.update(dev.xdot(), f_h, c.F, c.b, dt);
    auto v = map.map_task(dev.x());
    benchmark::DoNotOptimize(v);
  }
}
BENCHMARK(BM_MasterHapticStep);

}  // namespace

BENCHMARK_MAIN();
