// The passivity_layer stage's energy tank (energy_tank.hpp).
#include "imavm/haptics/energy_tank.hpp"

#include <random>

#include "imavm/haptics/damping_injection.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

// The energy tank changes the rendering of (46)-(47) exactly when that rendering would empty a
// tank, and then minimally: the raised damping leaves the tank at zero, and the force is scaled
// only at b_max. Checked per axis over 2 x 10^4 random steps of a device driven by random hand and
// environment forces, round trips and tank states (the tank's level is whatever the past left).
TEST(EnergyTank, ActsExactlyWhenNeededAndMinimally) {
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> u(-1.0, 1.0), rtt_d(0.0, 1.0);
  const double dt = 1e-3;
  const MasterDeviceParams<double> mp;
  for (int seq = 0; seq < 20; ++seq) {
    DampingInjectionParams<double> dp;
    dp.force_scale = 0.0;             // Eq. (47) as printed
    dp.b_base = seq % 2 ? 1.0 : 0.0;  // with and without Eq. (47)
    DampingInjection<double> inj(dp, mp);
    MasterDevice<double> dev(mp);
    int changed = 0, kept = 0;
    for (int k = 0; k < 1000; ++k) {
      const V2 F_star(3 * u(rng), 3 * u(rng)), f_h(5 * u(rng), 5 * u(rng));
      const double rtt = rtt_d(rng);
      const V2 E0 = inj.tank(), v = dev.xdot();
      const double b_inj = std::min(injected_damping(dp, rtt), dp.b_max);
      const auto c = inj.step(F_star, v, f_h, rtt, dt);
      for (int i = 0; i < 2; ++i) {
        // the tank after the unchanged step, from the device's own one-step model
        const V2 v_nom = dev.next_velocity(v, f_h + F_star, V2::Constant(b_inj), dt);
        const double E_nom = E0(i) + dt * (b_inj * v_nom(i) * v_nom(i) - F_star(i) * v_nom(i));
        const bool did_change = c.b(i) > b_inj + 1e-12 || std::abs(c.F(i) - F_star(i)) > 1e-12;
        EXPECT_EQ(did_change, E_nom < 0) << "seq " << seq << " step " << k << " axis " << i;
        EXPECT_GE(inj.tank()(i), -1e-12);
        if (did_change && c.b(i) < dp.b_max - 1e-9) {
          EXPECT_NEAR(inj.tank()(i), 0.0, 1e-9);  // the smallest b that keeps E >= 0
          EXPECT_NEAR(c.F(i), F_star(i), 1e-12);  // and the force untouched
        }
        if (std::abs(c.F(i)) < std::abs(F_star(i)) - 1e-12) {
          EXPECT_NEAR(c.b(i), dp.b_max, 1e-9);  // the force is scaled only beyond b_max
        }
        (did_change ? changed : kept)++;
      }
      dev.step(f_h, c.F, c.b, dt);
    }
    EXPECT_GT(changed, 0);  // the sweep reaches both branches
    EXPECT_GT(kept, 0);
  }
}

// Without the layer (passivity_control: off) the same books go negative on the same random
// steps: what the tank prevents happens.
TEST(EnergyTank, WithoutTheLayerTheBooksGoNegative) {
  std::mt19937_64 rng(20261215);
  std::uniform_real_distribution<double> u(-1.0, 1.0), rtt_d(0.0, 1.0);
  const MasterDeviceParams<double> mp;
  DampingInjectionParams<double> dp;
  dp.force_scale = 0.0;
  dp.passivity_control = PassivityControl::off;
  DampingInjection<double> inj(dp, mp);
  MasterDevice<double> dev(mp);
  double lowest = 0;
  for (int k = 0; k < 20000; ++k) {
    const V2 F_star(3 * u(rng), 3 * u(rng)), f_h(5 * u(rng), 5 * u(rng));
    const auto c = inj.step(F_star, dev.xdot(), f_h, rtt_d(rng), 1e-3);
    EXPECT_EQ(c.F, F_star);  // rendered as Eqs. (46)-(47) give it
    dev.step(f_h, c.F, c.b, 1e-3);
    lowest = std::min(lowest, inj.tank().minCoeff());
  }
  EXPECT_LT(lowest, -1e-3);
}

}  // namespace
}  // namespace imavm::test
