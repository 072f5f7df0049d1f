#pragma once
// A prior V0 = q + weight sum_k l_k^p over the blocks of states that the linearisation
// decouples (the planar quadrotor: the horizontal chain x, theta, v_x, w and the vertical one
// y, v_y), q = ds^T P ds its quadratic part and l_k = ds^T P_k ds its power forms. One
// quadratic's level set is an ellipsoid, which fills at most 8.07 % of a six-dimensional
// box; the powers make V0's level sets approach the product of the blocks' sets, each
// filling far more of its own face box. Each block takes one of four shapes, chosen by the
// sampled check of the closed loop with the prior alone (docs/training.md, "Block powers"):
//  - its start: P_start's block, scaled to touch the block's faces;
//  - the largest CLF ellipsoid of its linearisation in its face box with a decay rate
//    (train/losses/clf_ellipsoid.h);
//  - look-ahead slabs on that ellipsoid: rank-one forms (c^T ds)^2 for each state's faces and
//    for each unactuated state's Taylor look-ahead over a horizon h,
//    z_i + h z_i' + ... + h^(r-1) / (r-1)! z_i^(r-1) in box-normalised z (r: the state's
//    relative degree), whose level set is near the polytope where every look-ahead stays in
//    the box: for a double integrator a hexagon holding 1 - h / 4 of its square;
//  - a driven ellipsoid: the block's states the input acts on directly (a nonzero row of B,
//    the quadrotor's w and v_y) are treated as bounded inputs of the others, whose largest
//    ellipsoid under a bounded feedback K (train/losses/clf_ellipsoid.h, the bounded
//    variant) is taken whole along the actuated states: forms for that ellipsoid, with the
//    unactuated states looked ahead by tau_r z_r (tau_r a few actuation times, the time the
//    full input takes to sweep z_r over its face distance), and for the actuated states'
//    faces; the quadratic adds (z_r - K_r z)^2, which keeps z_r near the feedback near s*.
//    Its level set is near the product of the ellipsoid and the actuated states' box, which
//    an ellipsoid of the whole block cannot fill.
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
  // The shapes tried for each block in turn, the others kept (coordinate ascent on the
  // sampled volume from every block's start, the first block first, one pass): CLF
  // ellipsoids with these decay rates [1/s], then look-ahead slabs with these horizons [s]
  // on the best of the block's start and ellipsoids. Not below 0.1: on the quadrotor a
  // decay of 0.05 leaves violations on the switching set, where the thrust serves both
  // blocks, that only a dense sample of that set finds (docs/training.md, "Block powers").
  std::vector<double> decays = {0.1, 0.2, 0.3};
  std::vector<double> horizons = {0.35, 0.5, 0.7, 1.0};
  // Driven ellipsoids: the feedback's bound as a share of each actuated state's face
  // distance (the rest leaves room for the state to move off the feedback), the look-ahead
  // in actuation times, and the decay rate [1/s]; every share with every look-ahead is tried.
  std::vector<double> driven_bound_shares = {0.8};
  std::vector<double> driven_look_aheads = {6.0, 12.0};
  double driven_decay = 0.1;
  int64_t check_points = 1000000;  // uniform points of each sampled check (plus a tenth on faces)
  // Starts projected onto the switching set g^T grad V = 0 for each check
  // (GridVerifierOptions::switching_starts): there the input cannot act on V, and the
  // violations sit in sets thinner than any uniform sample's spacing. On the quadrotor about
  // 2.5 % of the starts reach the set.
  int64_t switching_starts = 1000000;
  uint64_t seed = 0;
  int threads = 0;  // OpenMP threads, 0 = all
};

// One block's shape: its start, a CLF ellipsoid (parameter: the decay), look-ahead slabs
// (parameter: the horizon) on the quadratic `base` (the start, or the ellipsoid of that decay),
// or a driven ellipsoid (parameter: the bound share, base_decay its decay, look_ahead in
// actuation times).
struct BlockShape {
  enum Kind { kStart, kClfEllipsoid, kLookAheadSlabs, kDrivenEllipsoid };
  Kind kind = kStart;
  double parameter = 0.0;
  Kind base = kStart;
  double base_decay = 0.0;
  double look_ahead = 0.0;
  std::string Describe() const;
};

struct BlockPowersDesign {
  std::vector<std::vector<int>> blocks;
  std::vector<BlockShape> shapes;  // per block
  std::vector<Mat> forms;          // the P_k (n x n, each zero outside its block)
  Mat P;                           // V0's quadratic part: the blocks' quadratics summed
  // The sampled check's certified share of Omega of the design and of P_start (the prior
  // without powers) with the same points; `forms` is empty when the design is not larger or
  // there is a single block.
  double volume_fraction = 0.0, start_fraction = 0.0;
  int checks = 0;
  struct Trial {
    std::vector<BlockShape> shapes;
    double fraction;
  };
  std::vector<Trial> trials;  // every design checked, in order
  std::string Describe(const std::vector<std::string>& state_names) const;
};

// The look-ahead rows c (box-normalised: c^T (ds / d)) of a block with linearisation A (b x b),
// B (b x m): e_i for every state, and for each state i whose relative degree r (the first k
// with e_i^T A^(k-1) B != 0) is at least 2, sum_{k < r} h^k / k! e_i^T A^k. A state the input
// never reaches (r > b) gets its face row only.
std::vector<Vec> LookAheadRows(const Mat& A, const Mat& B, double horizon);

// `base`'s network and k with the prior P about s* and, when `forms` is non-empty, the powers
// weight sum_k (ds^T P_k ds)^power: the SOS CLF of a design (the trainer's first model, the
// design's own checks).
SosClf WithBlockPowerPrior(const SosClf& base, const Vec& s_star, const Mat& P,
                           const std::vector<Mat>& forms, int power, double weight);

// `base` gives the network (its output layer is zeroed: the prior alone is checked) and k.
// Throws InputError unless P_start is n x n symmetric positive definite, power in [2, 16],
// weight > 0 and finite, decays >= 0 and horizons > 0 (finite), driven bound shares in
// (0, 1], driven look-aheads >= 0 and driven_decay >= 0 (finite), check_points > 0,
// switching_starts >= 0.
BlockPowersDesign DesignBlockPowers(const Problem& problem, const Controller& controller,
                                    const SosClf& base, const Mat& P_start,
                                    const BlockPowersOptions& options);

}  // namespace lyap
