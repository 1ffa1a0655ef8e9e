#include "imavm/haptics/teleop_mapping.hpp"

#include "imavm/haptics/master_device.hpp"
#include "test_util.hpp"

namespace imavm::test {
namespace {

TEST(DeadZone, Equation7) {
  EXPECT_EQ(dead_zone(0.01, 0.02), 0.0);
  EXPECT_EQ(dead_zone(-0.02, 0.02), 0.0);
  EXPECT_NEAR(dead_zone(0.05, 0.02), 0.03, 1e-15);
  EXPECT_NEAR(dead_zone(-0.05, 0.02), -0.03, 1e-15);
}

TEST(TeleopMapping, ShoulderCommandsLongitudinalWaistLateral) {
  TeleopMapping<double> m;
  const auto& p = m.params();
  const V2 v_sh = m.map_joints(V2(0.0, 0.3));  // shoulder only
  EXPECT_NEAR(v_sh.x(), p.gamma_x * p.l_2 * (0.3 - p.dead_zone_shoulder), 1e-12);
  EXPECT_EQ(v_sh.y(), 0.0);
  const V2 v_w = m.map_joints(V2(-0.3, 0.0));  // waist only
  EXPECT_EQ(v_w.x(), 0.0);
  EXPECT_NEAR(v_w.y(), -p.gamma_y * p.l_1 * (0.3 - p.dead_zone_waist), 1e-12);
}

TEST(TeleopMapping, DisplacementForInvertsTheMapping) {
  TeleopMapping<double> m;
  for (const V2& v : {V2(0.5, 0.0), V2(0.5, 0.25), V2(-0.2, -0.3), V2(0.0, 0.1)}) {
    EXPECT_EIGEN_NEAR(m.map_task(m.displacement_for(v)), v, 1e-12);
  }
}

TEST(TeleopMapping, SaturatesKeepingDirectionAndRejectsNaN) {
  TeleopMapping<double> m;
  const V2 v = m.map_joints(V2(2.0, 2.0));
  EXPECT_NEAR(v.norm(), m.params().max_speed, 1e-12);
  EXPECT_NEAR(v.x(), v.y(), 1e-12);
  Status st = Status::ok;
  const V2 z = m.map_joints(V2(std::nan(""), 0.1), &st);
  EXPECT_EQ(st, Status::non_finite_input);
  EXPECT_EQ(z, V2::Zero());
}

TEST(MasterDevice, ImpedanceModelReachesTerminalVelocity) {
  MasterDevice<double> dev;
  for (int k = 0; k < 5000; ++k) dev.step(V2(0.5, 0.0), V2::Zero(), 1e-3);
  // M xddot + B xdot = f -> terminal xdot = f / B, unless the workspace edge stopped it
  EXPECT_NEAR(dev.x().x(), dev.params().max_displacement, 1e-12);
  MasterDevice<double> dev2;
  for (int k = 0; k < 3000; ++k) dev2.step(V2(0.0, 0.01), V2::Zero(), 1e-3);
  EXPECT_NEAR(dev2.xdot().y(), 0.01 / dev2.params().b_y, 1e-4);
}

}  // namespace
}  // namespace imavm::test
