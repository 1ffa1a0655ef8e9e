// The master chain closed over a delayed channel (haptic_loop.hpp): Theorem 1's passivity of the
// operator port with the default parameters, over a seeded sweep of environments, hands, devices
// and channels; and the same sweep without the passivity layer, to show that it is the layer, not
// the sweep, that holds the property.
#include <gtest/gtest.h>

#include <random>

#include "imavm_sim/haptic_loop.hpp"
#include "imavm_sim/scenario.hpp"

namespace imavm::sim {
namespace {

std::vector<HapticRunSpec> seeded_sweep(int n, const ForceStream& stream) {
  std::mt19937_64 rng(1215);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto log_u = [&](double lo, double hi) { return lo * std::pow(hi / lo, u(rng)); };
  const SimParams defaults;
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
    s.layer = {"default", defaults.damping, defaults.smith};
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
  for (std::size_t k = 0; k < specs.size(); ++k) {
    const HapticRunResult r = run_haptic(specs[k]);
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
  RecordProperty("runs_not_passive_without_the_layer", not_passive_without_layer);
}

}  // namespace
}  // namespace imavm::sim
