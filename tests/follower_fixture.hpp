#pragma once
// One formation step of a follower in a given scene, for the tests of the follower's stages.
#include "imavm/control/follower_controller.hpp"
#include "test_util.hpp"

namespace imavm::test {

/// A follower on the slot of Eq. (16) as printed, no trail in sight (“Following the trail out of
/// sight”): for tests of Eqs. (51)-(53) and of the stages on them.
inline FollowerParams<double> slot_follower() {
  FollowerParams<double> fp;
  fp.strategy.stages = fp.strategy.stages.without(Stage::trail).without(Stage::trail_sight);
  return fp;
}

/// One formation step of a fresh follower with `fp` at the origin and the scan of `w` from there,
/// the leader at `leader` moving at `v_L` (with side `k_chi`, 0: none).
inline FollowerOutput<double> follower_step_near(const FollowerParams<double>& fp, const World& w,
                                                 const Pose2<double>& leader, const V2& v_L, int k_chi = 0) {
  FollowerController<double> f(fp);
  const Pose2<double> me = pose(0.0, 0.0);
  f.reset(me);
  const Scan sc = make_scan(w, me);
  FollowerInput<double> in;
  in.scan = sc.view();
  in.pose = me;
  in.leader.pose = leader;
  in.leader.v_W = v_L;
  in.leader.k_chi = k_chi;
  return f.step_formation(in);
}

}  // namespace imavm::test
