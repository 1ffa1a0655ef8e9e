// The master chain closed over a delayed channel (haptic_loop.hpp): Theorem 1's passivity of the
// operator port with the default parameters, over a seeded sweep of environments, hands, devices
// and channels; and the same sweep without the passivity layer, to show that it is the layer, not
// the sweep, that holds the property.
#include <gtest/gtest.h>

#include <random>

#include "imavm/haptics/smith_predictor.hpp"
#include "imavm_sim/haptic_loop.hpp"
#include "imavm_sim/master_station.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {
namespace {

std::vector<HapticRunSpec> seeded_sweep(int n, const ForceStream& stream, std::uint64_t seed = 1215) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto log_u = [&](double lo, double hi) { return lo * std::pow(hi / lo, u(rng)); };
  const SimParams defaults = SimParams::finalized_defaults();  // the master's stages applied
  std::vector<HapticRunSpec> specs;
  for (int k = 0; k < n; ++k) {
    HapticRunSpec s;
    switch (k % 3) {
      case 0:
        s.env = {"wall", HapticEnvironment::Kind::wall, log_u(10.0, 2000.0), 0.2 * u(rng), nullptr};
        break;
      case 1:
        s.env = {"spring", HapticEnvironment::Kind::spring, log_u(0.5, 50.0), 0.0, nullptr};
        break;
      default:
        s.env = {"stream", HapticEnvironment::Kind::stream, 0.0, 0.0, &stream};
    }
    s.hand = {"random", log_u(20.0, 800.0), log_u(0.1, 4.0)};
    s.layer = {"default", defaults.damping, defaults.lead, defaults.smith};
    s.rtt = u(rng);  // 0-1 s
    s.variation = 0.3 * u(rng);
    s.jitter = 0.02 * u(rng);
    s.loss = 0.1 * u(rng);
    s.seed = 100 + std::uint64_t(k);
    s.device_damping_scale = 0.5 + u(rng);  // the real device's B_m: 50-150 % of the model's
    s.device_mass_scale = 0.8 + 0.45 * u(rng);
    s.duration = 8.0;
    specs.push_back(s);
  }
  return specs;
}

TEST(Haptic, DefaultMasterChainIsPassiveOverASeededSweep) {
  const ForceStream stream = record_stream(data_dir() + "/config/scenarios/u_trap_escape.yaml", 8.0);
  ASSERT_GT(stream.F.size(), 7000u);
  const auto specs = seeded_sweep(300, stream);
  int not_passive_without_layer = 0;
  double changed = 0, changed_tdpa = 0;
  for (std::size_t k = 0; k < specs.size(); ++k) {
    const HapticRunResult r = run_haptic(specs[k]);
    changed += r.changed_fraction;
    // Ryu & Hannaford's observer and controller on the same run (alpha up to 2 M_m / dt)
    HapticRunSpec tdpa = specs[k];
    tdpa.layer.damping.passivity_control = PassivityControl::tdpa;
    tdpa.layer.damping.b_base = 0.0;
    tdpa.layer.damping.b_max = 200.0;
    tdpa.layer.lead.share =
        0.0;  // the published TDPA: no lead along the slave's filter (“The master leads the received force”)
    changed_tdpa += run_haptic(tdpa).changed_fraction;
    EXPECT_GE(r.min_energy_j, -1e-9) << "run " << k << " (" << specs[k].env.name << ", RTT " << specs[k].rtt
                                     << ")";
    EXPECT_TRUE(std::isfinite(r.rms_error_n));
    EXPECT_GT(r.hand_energy_j, 0.0) << "run " << k;  // the hand moved the device: not a frozen loop
    HapticRunSpec off = specs[k];
    off.layer.damping.passivity_control = PassivityControl::off;
    if (!run_haptic(off).passive()) ++not_passive_without_layer;
  }
  // rate control with force feedback is active even without delay: without the layer, the same
  // sweep hands energy back to the operator in a large share of the runs (about half), so the
  // sweep does reach the conditions the layer is there for
  EXPECT_GT(not_passive_without_layer, int(specs.size()) / 5);
  // the layer changes what (46)-(47) render in fewer ticks than the published TDPA changes its
  // own on the same runs (the tank acts only when the port would otherwise turn active:
  // EnergyTank.ActsExactlyWhenNeededAndMinimally)
  EXPECT_LT(changed, changed_tdpa);
  RecordProperty("mean_changed_fraction", std::to_string(changed / double(specs.size())));
  RecordProperty("mean_changed_fraction_tdpa", std::to_string(changed_tdpa / double(specs.size())));
  RecordProperty("runs_not_passive_without_the_layer", not_passive_without_layer);
}

// Transparency against Ryu & Hannaford's TDPA, on a seeded sweep no parameter was chosen on
// (random walls, springs, hands, devices and channels, not the benchmark's grids), in its two
// regimes:
// - where the environment pushes back (a force is rendered) and the TDPA keeps the operator port
//   passive, the default's force error is at or below the TDPA's in every quarter of the 0-1 s
//   round-trip range, against the TDPA as published (F* = the received force, no lead along the
//   slave's filter) and with the paper's predictor gains;
// - in free motion (no force anywhere in the run) the TDPA renders nothing, so its error is 0 and
//   the default's is the damping b_base xdot it renders to fill the tank: with the delay term in
//   proportion to the force (“The default's delay term”) that is the same at every round trip (the run at its
//   round trip equals the run at none), while Eq. (47) as printed brakes the hand more the longer the round
//   trip. That b_base xdot is where the default stays above the TDPA (docs/performance.md).
TEST(Haptic, DefaultIsAtOrBelowTdpaUnderForceAndRoundTripFreeInFreeMotion) {
  const ForceStream stream = record_stream(data_dir() + "/config/scenarios/u_trap_escape.yaml", 8.0);
  const auto specs = seeded_sweep(600, stream, 7331);
  const SmithPredictorParams<double> paper = SmithPredictorParams<double>::paper();
  int free_runs = 0, printed_slower = 0, printed_free_runs = 0;
  std::vector<HapticRunResult> defaults;  // the default's runs, the same against both baselines
  for (const HapticRunSpec& spec : specs) defaults.push_back(run_haptic(spec));
  for (const bool paper_gains : {false, true}) {
    double e_def[4] = {}, e_tdpa[4] = {};
    int n[4] = {};
    for (std::size_t k = 0; k < specs.size(); ++k) {
      const HapticRunSpec& spec = specs[k];
      HapticRunSpec tdpa = spec;
      tdpa.layer.damping.passivity_control = PassivityControl::tdpa;
      tdpa.layer.damping.b_base = 0.0;
      tdpa.layer.damping.b_max = 200.0;  // alpha up to 2 M_m / dt, as in imavm_bench_haptic
      tdpa.layer.lead.share =
          0.0;  // as published: F* = the received force (no lead, “The master leads the received force”)
      if (paper_gains) tdpa.layer.smith = paper;
      const HapticRunResult base = run_haptic(tdpa);
      const HapticRunResult& def = defaults[k];
      if (!(base.rms_env_force_n > 0.0)) {
        if (paper_gains) continue;         // (the paper's predictor renders its model's force even here)
        EXPECT_EQ(base.rms_error_n, 0.0);  // the TDPA renders nothing in free motion
        HapticRunSpec no_delay = spec;
        no_delay.rtt = 0.0;
        no_delay.variation = no_delay.jitter = no_delay.loss = 0.0;
        const HapticRunResult def0 = run_haptic(no_delay);
        // free motion at both round trips (without the delay the slave may reach a wall)
        if (!(def.rms_env_force_n == 0.0 && def0.rms_env_force_n == 0.0)) continue;
        ++free_runs;
        EXPECT_EQ(def.rms_error_n, def0.rms_error_n) << "free motion, RTT " << spec.rtt;
        if (spec.rtt < 0.2) continue;
        ++printed_free_runs;
        HapticRunSpec printed = spec, printed_no_delay = no_delay;
        printed.layer.damping.force_scale = printed_no_delay.layer.damping.force_scale = 0.0;
        if (run_haptic(printed).rms_error_n > 1.01 * run_haptic(printed_no_delay).rms_error_n)
          ++printed_slower;
        continue;
      }
      if (!base.passive()) continue;
      const int q = std::min(3, int(4.0 * spec.rtt));
      e_def[q] += def.rms_error_n;
      e_tdpa[q] += base.rms_error_n;
      ++n[q];
    }
    for (int q = 0; q < 4; ++q) {
      ASSERT_GE(n[q], 10) << "round trips " << 0.25 * q << "-" << 0.25 * (q + 1) << " s";
      EXPECT_LE(e_def[q] / n[q], e_tdpa[q] / n[q])
          << (paper_gains ? "TDPA with the paper's predictor" : "TDPA, F* = received force")
          << ", round trips " << 0.25 * q << "-" << 0.25 * (q + 1) << " s, " << n[q]
          << " runs with a force where it is passive";
    }
  }
  ASSERT_GE(free_runs, 50);  // the sweep has free motion in it (the stream's first 8 s, unreached walls)
  EXPECT_EQ(printed_slower, printed_free_runs);  // Eq. (47) as printed: more drag at every such run
  RecordProperty("free_motion_runs", free_runs);
}

// Eq. (45)'s Smith predictor against the force it is meant to anticipate. Where the environment
// is the predictor's own model (it resists the hand as G^ = K / (M_m s + B_m + K) says, F_env =
// -G^ f_h), F* is the present force to round-off, for random hand forces and round trips, and
// the delayed force is far from it: the Smith structure is exact under its model. On force
// streams recorded from the simulator imavm's force is a field of the leader's place among
// obstacles, which the hand does not set within a round trip: the paper's gains move F* away from
// the slave's present force, farther than the delayed force itself (why their defaults are 0,
// docs/equations.md, “The predictor (45)”). The default chain leads the received force along the slave's
// output filter (“The master leads the received force”) and is closer to the slave's present force than the
// delayed force is, by 5 % or more at one-way delays of 0.05-0.25 s and closer at 0.5 s, on streams from
// u_trap and sixteen, which the lead's parameters were not chosen on (imavm_bench_haptic's tuning streams are
// u_trap_escape, corridor, comprehensive and four_robots).
TEST(Haptic, SmithPredictorIsExactUnderItsModelAndTheDefaultLeadsRecordedStreams) {
  const double dt = 1e-3;
  const MasterDeviceParams<double> m;
  std::mt19937_64 rng(4507);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const SmithPredictorParams<double> paper = SmithPredictorParams<double>::paper();
  for (int trial = 0; trial < 40; ++trial) {
    const double rtt = 0.05 + 0.95 * u(rng);
    const auto lag = std::size_t(std::lround(rtt / dt));
    const double w1 = 0.2 + 3.0 * u(rng), w2 = 0.2 + 3.0 * u(rng), a1 = 2.0 * u(rng), a2 = 2.0 * u(rng);
    SmithPredictor<double> smith(paper, m, dt), model(paper, m, dt);  // model: the environment
    std::vector<V2> F_env;
    double e_star = 0, e_recv = 0;
    for (std::size_t k = 0; k < 6000; ++k) {
      const double t = double(k) * dt;
      const V2 f_h(a1 * std::sin(w1 * t), a2 * std::sin(w2 * t + 1.0));
      model.step(f_h, V2::Zero(), Mode::assist, 0.0);
      F_env.push_back(-model.model_output());  // the environment resists the push as G^ says
      const V2 F_recv = k >= lag ? F_env[k - lag] : V2::Zero();
      const V2 F_star = smith.step(f_h, F_recv, Mode::assist, rtt);
      if (k < lag) continue;
      e_star = std::max(e_star, (F_star - F_env[k]).norm());
      e_recv = std::max(e_recv, (F_recv - F_env[k]).norm());
    }
    EXPECT_LT(e_star, 1e-9) << "trial " << trial << ", RTT " << rtt;
    EXPECT_GT(e_recv, 100 * std::max(e_star, 1e-6)) << "trial " << trial;
  }

  SimParams sp;
  sp.finalize();
  const MasterStationParams<double> ms = master_station_params(sp);
  const std::pair<const char*, double> streams[] = {{"u_trap", 20.0}, {"sixteen", 60.0}};  // [s]
  for (const auto& [name, seconds] : streams)
    for (const double Tb : {0.05, 0.15, 0.25, 0.5}) {
      const std::string d = format_number(Tb);
      const ForceStream st = record_stream(data_dir() + "/config/scenarios/" + name + ".yaml", seconds,
                                           {"channel.forward_delay=" + d, "channel.backward_delay=" + d});
      ASSERT_GT(double(st.F.size()) * st.dt, seconds - 0.01);
      const SmithReplay r = replay_smith(st, ms.lead, ms.smith);
      ASSERT_GT(r.recv, 0.01) << name << ", T_b " << Tb;     // the channel delays a force that changes
      EXPECT_GT(r.paper, r.recv) << name << ", T_b " << Tb;  // the paper's gains: farther
      EXPECT_LT(r.predictor, (Tb <= 0.25 ? 0.95 : 1.0) * r.recv) << name << ", T_b " << Tb;
      RecordProperty(std::string(name) + "_" + d + "_ratio", format_number(r.predictor / r.recv));
    }
}

}  // namespace
}  // namespace imavm::sim
