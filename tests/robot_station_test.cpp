// teleop/robot_station.hpp: the robot side over any FormationRobots. The robots here are
// kinematic bases in an empty world (no obstacle in range), so the pipeline's output is known:
// the leader follows the command, a missing reading stops every robot at once, the stamp is
// echoed, and the station runs in the library's tick loop.
#include <gtest/gtest.h>

#include <vector>

#include "imavm/imavm.hpp"

namespace imavm {
namespace {

class OpenFloor final : public FormationRobots<double> {
 public:
  explicit OpenFloor(std::size_t n) : n_(n), ranges_(360, 5.0), poses_(n), v_(n, Vec2<double>::Zero()) {
    for (std::size_t i = 1; i < n; ++i) poses_[i].p_W = Vec2<double>(-1.0, i % 2 ? 0.8 : -0.8);
  }
  std::size_t size() const override { return n_; }
  bool sense(double t, ScanView<double>* scans, Pose2<double>* poses, Vec3<double>* velocities) override {
    for (std::size_t i = 0; i < n_; ++i) {
      poses_[i].p_W += v_[i] * (t - t_);
      scans[i] = {ranges_.data(), ranges_.size(), -pi<double>(), 2.0 * pi<double>() / 360.0, 5.0};
      poses[i] = poses_[i];
      velocities[i] << v_[i], 0.0;
    }
    t_ = t;
    return readable;
  }
  void apply_velocity(std::size_t i, const Vec2<double>& v_W) override {
    v_[i] = v_W;
    ++applied;
  }
  bool readable = true;
  int applied = 0;
  std::vector<Vec2<double>> v() const { return v_; }

 private:
  std::size_t n_;
  std::vector<double> ranges_;
  std::vector<Pose2<double>> poses_;
  std::vector<Vec2<double>> v_;
  double t_ = 0.0;
};

RobotStationParams<double> two_followers() {
  RobotStationParams<double> p;
  p.formation.offsets = {{-1.0, 0.8}, {-1.0, -0.8}};
  return p;
}

TEST(RobotStation, FollowsTheCommandStopsOnAMissingReadingAndEchoesTheStamp) {
  OpenFloor floor(3);
  RobotStation<double> st(two_followers(), floor);
  const MasterTelemetry<double> tel{};
  // no command yet: nothing moves
  MasterFeedback<double> fb = st.control(0.0, Vec2<double>(0.5, 0.0), -1.0, tel);
  EXPECT_EQ(fb.echo_stamp, -1.0);
  EXPECT_EQ(st.reference(0).norm(), 0.0);
  // a forward command on an open floor: the leader's reference is forward, within max_speed
  double t = 0.0;
  for (int k = 1; k <= 40; ++k) {
    t = 0.05 * k;
    fb = st.control(t, Vec2<double>(0.5, 0.0), t - 0.1, tel);
  }
  EXPECT_TRUE(is_ok(st.status()));
  EXPECT_GT(st.reference(0).x(), 0.3);
  EXPECT_NEAR(st.reference(0).y(), 0.0, 1e-6);
  EXPECT_EQ(fb.echo_stamp, t - 0.1);
  EXPECT_EQ(fb.mode, Mode::assist);
  EXPECT_EQ(fb.F.norm(), 0.0);  // no obstacle, no force
  EXPECT_GT(fb.leader.p_W.x(), 0.3);
  for (std::size_t i = 1; i < 3; ++i) EXPECT_GT(st.reference(i).x(), 0.2) << i;  // the followers keep up
  EXPECT_EQ(floor.applied, 41 * 3);
  // a missing reading: every robot is stopped at once, the master feels nothing
  floor.readable = false;
  t += 0.05;
  fb = st.control(t, Vec2<double>(0.5, 0.0), t, tel);
  EXPECT_EQ(st.status(), Status::invalid_input);
  EXPECT_TRUE(st.stopped());
  for (const Vec2<double>& v : floor.v()) EXPECT_EQ(v.norm(), 0.0);
  EXPECT_EQ(fb.F.norm(), 0.0);
  // the readings return: the formation moves again
  floor.readable = true;
  for (int k = 0; k < 20; ++k) {
    t += 0.05;
    st.control(t, Vec2<double>(0.5, 0.0), t, tel);
  }
  EXPECT_FALSE(st.stopped());
  EXPECT_GT(st.reference(0).x(), 0.3);
}

TEST(RobotStation, RefusesAFormationOfAnotherSizeAndBadParams) {
  OpenFloor two(2);
  EXPECT_THROW(RobotStation<double>(two_followers(), two), Error);
  OpenFloor three(3);
  RobotStationParams<double> p = two_followers();
  p.control_ratio = 0;
  EXPECT_THROW(RobotStation<double>(p, three), Error);
  p = two_followers();
  p.duration = -1.0;
  EXPECT_THROW(RobotStation<double>(p, three), Error);
}

}  // namespace
}  // namespace imavm
