#pragma once
/// @file leader_side.hpp
/// The leader_side stage (followers; the paper is silent): a follower turns round an obstacle to
/// the side the leader took (its k_chi of Eq. (19), shared over the formation network) instead of
/// the side its own Eq. (19) gives.
///
/// Why: Eq. (19) on a follower reads the lean of its own formation command, which is nearly
/// straight at the obstacle the leader has just passed; its side then falls by chance, and a
/// follower going round the other way splits the formation across the obstacle
/// (docs/equations.md, “A follower takes the leader's side”). With no side from the leader
/// (k_chi = 0: none published yet) the follower keeps its own.
///
/// What it buys, measured by leaving it out: docs/stages.md (split time, clearance).

namespace imavm {

/// The chirality a follower modulates with: the leader's side when it is known (+1 or -1), else
/// its own (Eq. (19)).
inline int follower_chirality(int own_k_chi, int leader_k_chi) {
  return leader_k_chi == 1 || leader_k_chi == -1 ? leader_k_chi : own_k_chi;
}

}  // namespace imavm
