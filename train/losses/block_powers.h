#pragma once
// A prior V0 = sum_k (q_k + weight q_k^p), q_k = ds^T P_k ds, for a system whose linearisation
// splits into decoupled blocks of states (the planar quadrotor: the horizontal chain x, theta,
// v_x, w and the vertical one y, v_y). One quadratic's level set is an ellipsoid, which fills
// at most 8.07 % of a six-dimensional box; the powers make V0's level sets approach the
// product of the blocks' sets, each filling far more of its own face box. Each P_k is a blend
// (1 - t) S_k + t diag(1 / d^2), d the distances from s* to Omega's nearer faces and S_k
// P_start's block or that block with its diagonal made 1 in coordinates ds / d (its
// correlations), scaled so that {q_k <= 1} touches its block's faces; the blends are chosen by the
// sampled check of the closed loop with the prior alone (docs/training.md, "Block powers").
#include <string>
#include <vector>

#include "core/clf/sos_clf.h"
#include "core/control/controller.h"
#include "core/systems/problem.h"

namespace lyap {

// The connected components of the graph with an edge i - j where A(i, j) or A(j, i) is
// nonzero (exact zeros: the linearisation's structural ones), each ascending, ordered by
// their first state.
std::vector<std::vector<int>> DecoupledBlocks(const Mat& A);

struct BlockPowersOptions {
  int power = 4;         // p: the larger, the closer the level set to the product of the blocks
  double weight = 10.0;  // the weight of the powers against the quadratic part
  // The blends tried on both paths for each block, in turn, the others kept: coordinate
  // ascent on the sampled volume, the first block first, one pass. Not 1: the box's diagonal
  // has no cross terms, and on a chain of integrators V' = 0 wherever the velocities vanish
  // (the CLF law stalls there; docs/training.md).
  std::vector<double> blends = {0.0, 0.2, 0.4, 0.6, 0.8};
  int64_t check_points = 1000000;  // uniform points of each sampled check (plus a tenth on faces)
  // Points of the switching set g^T grad V = 0 added to each check (Gauss-Newton from as many
  // uniform starts, train/loop/switching_points.h): there the input cannot act on V, and
  // the violations sit in slabs thinner than the uniform points' spacing.
  int switching_points = 20000;
  uint64_t seed = 0;
  int threads = 0;  // OpenMP threads, 0 = all
};

struct BlockPowersDesign {
  std::vector<std::vector<int>> blocks;
  std::vector<double> blends;  // t per block
  std::vector<int> paths;      // per block: 0 from the start's block, 1 from its correlations
  std::vector<Mat> forms;      // the P_k (n x n, zero outside their block)
  Mat P;                       // sum_k P_k: V0's quadratic part
  // The sampled check's certified share of Omega of the design and of P_start (the prior
  // without powers) with the same points; `forms` is empty when the design is not larger or
  // there is a single block.
  double volume_fraction = 0.0, start_fraction = 0.0;
  int checks = 0;
  struct Trial {
    std::vector<double> blends;
    std::vector<int> paths;
    double fraction;
  };
  std::vector<Trial> trials;  // every design checked, in order
  std::string Describe(const std::vector<std::string>& state_names) const;
};

// `base` gives the network (its output layer is zeroed: the prior alone is checked) and k.
// Throws InputError unless P_start is n x n symmetric positive definite, power in [2, 16],
// weight > 0 and finite, blends in [0, 1] and non-empty, check_points > 0, switching_points
// >= 0.
BlockPowersDesign DesignBlockPowers(const Problem& problem, const Controller& controller,
                                    const SosClf& base, const Mat& P_start,
                                    const BlockPowersOptions& options);

}  // namespace lyap
