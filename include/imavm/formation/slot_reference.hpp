#pragma once
/// @file slot_reference.hpp
/// Where a follower steers this step, and why: the slot and feedforward of Eqs. (16)-(17), as the
/// trail stages (trail_steering.hpp, trail_sight.hpp, give_way.hpp) may have changed them. The
/// reference then goes through Eqs. (51)-(53) and the safety filter.

#include "imavm/common.hpp"

namespace imavm {

template <typename S = double>
struct SlotReference {
  Vec2<S> p_d_W = Vec2<S>::Zero();    ///< The slot: Eq. (16), or laid along the trail.
  Vec2<S> p_ref_W = Vec2<S>::Zero();  ///< Where it steers: p_d, or a trail point in sight.
  Vec2<S> v_ff_W = Vec2<S>::Zero();   ///< Eq. (17), or the leader's speed along the trail.
  Vec2<S> e_p_W = Vec2<S>::Zero();    ///< p_ref - p_i (give way drops its part towards the leader).
  S column = S(0);                    ///< 0 in formation, 1 in single file.
  bool on_trail = false;              ///< Steering for a trail point in sight.
  bool giving_way = false;            ///< In the leader's way, moving on ahead of it.
  S give_way = S(0);                  ///< The give-way rule's weight, in [0, 1].
};

}  // namespace imavm
