#include "imavm/tracking/mecanum.hpp"

#include "test_util.hpp"

namespace imavm::test {
namespace {

using V3 = Vec3<double>;
using V4 = Vec4<double>;

TEST(Mecanum, ForwardMapInvertsInverseKinematics) {
  MecanumParams<double> p;
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    const V3 v(n(rng), n(rng), n(rng));
    EXPECT_EIGEN_NEAR(body_velocity(p, wheel_speeds(p, v)), v, 1e-12);
  }
}

TEST(Mecanum, WheelSpeedsMatchEquation4ForPureMotions) {
  MecanumParams<double> p;
  const double r = p.wheel_radius, L = p.l_x + p.l_y;
  EXPECT_EIGEN_NEAR(wheel_speeds(p, V3(1, 0, 0)), V4(1, 1, 1, 1) / r, 1e-12);
  EXPECT_EIGEN_NEAR(wheel_speeds(p, V3(0, 1, 0)), V4(-1, 1, 1, -1) / r, 1e-12);
  EXPECT_EIGEN_NEAR(wheel_speeds(p, V3(0, 0, 1)), V4(-L, L, -L, L) / r, 1e-12);
}

TEST(Mecanum, TorqueMapsAreConsistentAndConservePower) {
  MecanumParams<double> p;
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    const V3 F(n(rng), n(rng), n(rng));
    const V4 tw = wheel_torques(p, F);
    EXPECT_EIGEN_NEAR(body_force(p, tw), F, 1e-12);
    const V3 v(n(rng), n(rng), n(rng));
    EXPECT_NEAR(tw.dot(wheel_speeds(p, v)), F.dot(v), 1e-9);  // virtual power
  }
}

TEST(Mecanum, WheelSaturationKeepsTheDirection) {
  MecanumParams<double> p;
  const V3 v(2.0, 1.0, 0.5);
  V4 w = wheel_speeds(p, v);
  const double k = saturate_wheels(w, p.max_wheel_speed);
  EXPECT_LT(k, 1.0);
  EXPECT_LE(w.cwiseAbs().maxCoeff(), p.max_wheel_speed + 1e-12);
  EXPECT_EIGEN_NEAR(body_velocity(p, w), (k * v), 1e-12);
  V4 small = wheel_speeds(p, V3(0.1, 0, 0));
  EXPECT_EQ(saturate_wheels(small, p.max_wheel_speed), 1.0);
}

TEST(Mecanum, RotationIsOrthonormal) {
  for (double th : {-3.0, -1.0, 0.0, 0.7, 2.5}) {
    const Mat3<double> R = rotation3(th);
    EXPECT_EIGEN_NEAR((R * R.transpose()), Mat3<double>::Identity(), 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  }
}

// The world-frame model (C = 0, D_W = R D_b R^T) equals the body-frame model with its Coriolis term
// C(omega) = m omega S, mapped by qddot = R vdot + omega R S v.
TEST(Mecanum, WorldModelEqualsBodyModelWithCoriolis) {
  MecanumParams<double> p;
  MecanumDynamics<double> dyn(p);
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (int i = 0; i < 200; ++i) {
    const double th = n(rng);
    const V3 v_B(n(rng), n(rng), n(rng));
    const V3 tau_B(n(rng), n(rng), n(rng));
    const Mat3<double> R = rotation3(th);
    // body model: M vdot + C(omega) v + D_b v = tau_B
    const double w = v_B(2);
    const V3 Cv(-p.mass * w * v_B(1), p.mass * w * v_B(0), 0.0);
    const V3 Dv(p.damping_lin * v_B(0), p.damping_lin * v_B(1), p.damping_yaw * v_B(2));
    const V3 rhs = tau_B - Cv - Dv;
    const V3 vdot(rhs(0) / p.mass, rhs(1) / p.mass, rhs(2) / p.inertia_z);
    const V3 Sv(-v_B(1), v_B(0), 0.0);
    const V3 qddot_body = R * vdot + w * (R * Sv);
    const V3 qddot_world = dyn.acceleration(V3(0, 0, th), R * v_B, R * tau_B, V3::Zero());
    EXPECT_EIGEN_NEAR(qddot_world, qddot_body, 1e-9);
  }
}

TEST(Mecanum, ValidateNamesTheField) {
  MecanumParams<double> p;
  p.wheel_radius = -0.05;
  try {
    p.validate();
    FAIL() << "no throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("MecanumParams.wheel_radius = -0.05"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("(0, inf)"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace imavm::test
