#pragma once
// A quadratic V = ds^T P ds chosen for the volume of a level set on which the closed loop
// with the given controller decreases it, not only for the volume inside Omega.
//
// DesignLqrForVolume (core/math/riccati.h) searches Riccati solutions, a family that can
// neither leave the linearisation's LQR shapes nor see the input bounds: on the cart-pole its
// best tilted ellipsoid fills 7.4 % of Omega, while a free P whose level set the clipped CLF
// law still decreases fills about 10 % (docs/training.md, "The quadratic prior"). Here P is
// free: P = L L^T with L lower triangular, and the objective is the share of Omega of
//   {ds^T P ds <= rho},  rho = min(rho_faces, rho_decrease),
// rho_faces = the largest level inside Omega (min over faces ds_i = h of h^2 / (P^-1)_ii) and
// rho_decrease = the smallest V at a sample point where V' is not below -margin V (below) with the
// controller as implemented (ClosedLoop). The sample starts as Halton points of Omega and of
// a central box where the linearisation decides; NLopt's derivative-free local searches
// (subplex and Nelder-Mead, alternated) maximise the log of the share from P_start's Cholesky
// factor; then a fresh uniform sample tests the result, and its lowest-V violations join the
// sample for the next searches (a counterexample loop: the first Halton-only optimum on the
// cart-pole claimed 10.2 % of Omega, which 4 million uniform points cut to 0.41 %). All of it
// is deterministic. A sampled decrease is evidence only: whatever the training returns from
// this start is checked again by the verifiers.
#include "core/base/types.h"
#include "core/control/controller.h"
#include "core/systems/problem.h"

namespace lyap {

// What "V decreases" means at a sample point: V' < -margin V max(V / rho_faces, floor), with
// `decrease` at the points of Omega and `switching` on the switching set c = g^T grad V = 0.
// The margins leave room for the points and solver starts between the sample's that the
// certificate's checks add, and for a proof, which needs slack wherever V' is bounded over
// boxes: the switching set is where a quadratic's V' is closest to 0 and a proof needs the
// most boxes. The factor max(V / rho_faces, floor) asks a smaller decay rate near s*, where
// a Riccati start may decay slowly (a full rate there cuts every level to nearly 0 and leaves
// the search nowhere to climb), but not none: the prover's shells around s* grow with
// 1 / rate (cart-pole, floor 0: 37 million boxes, not finished).
// The defaults were 1e-2 / 0.1 while the prover needed tens of millions of boxes for less
// slack; with its slices of [c] (verify/sound/structured_sup.h) a cart-pole design at 1e-3 /
// 1e-2 (10.13 % of Omega) is proven in 10 s, and one at 3e-4 / 3e-3 is refuted by it
// (docs/training.md).
struct DecreaseMargins {
  double decrease = 1e-3;
  double switching = 1e-2;
  double floor = 0.5;
};

struct VolumeQuadraticOptions {
  int domain_points = 100000;   // Halton points of Omega
  int central_points = 25000;   // Halton points of the central box below
  double central_scale = 0.15;  // the central box: s* +- central_scale (half-widths of Omega)
  DecreaseMargins margins;
  int rounds = 2;                   // local searches per check, each from the last optimum
  int evaluations_per_round = 500;  // objective evaluations per local search
  // After the searches a fresh uniform sample of check_points points (a new stream each time)
  // is tested at the design's level; its lowest-V violations (at most counterexamples_per_check)
  // join the sample and the searches go on, up to max_checks checks.
  // Points of the switching set c = 0 tested at each evaluation (unit-ball seeds projected
  // onto it inside the level set), where the violations of a quadratic V sit.
  int switching_points = 4096;
  long check_points = 2000000;
  int counterexamples_per_check = 500;
  int max_checks = 8;
  int threads = 0;  // OpenMP threads, 0 = all
};

struct VolumeQuadratic {
  Mat P;                         // the chosen P (symmetric positive definite)
  double volume_fraction = 0;    // the share of Omega of {ds^T P ds <= rho} (sampled)
  double start_fraction = 0;     // the same for P_start
  double level = 0;              // rho
  bool decrease_limits = false;  // rho_decrease < rho_faces: V' and not Omega sets rho
  int evaluations = 0;
  int checks = 0;  // fresh-sample checks run
  // The last check's verdict: the smallest V at a violation it found (rho if none) and the
  // share of Omega below it; equal to level and volume_fraction when it found none, or when
  // the start itself is returned (it did better on the final sample than the search).
  double checked_level = 0, checked_fraction = 0;
};

// Throws InputError unless P_start is n x n symmetric positive definite and the options are
// valid (counts positive, check_points >= 0, margins >= 0, floor in [0, 1], central_scale
// in (0, 1]).
VolumeQuadratic DesignQuadraticForCertifiedVolume(const Problem& problem,
                                                  const Controller& controller, const Mat& P_start,
                                                  const VolumeQuadraticOptions& options = {});

// The objective above for one P: {ds^T P ds <= rho}'s share of Omega and rho, on the points
// S (n x N, with f and g there: ClosedLoop::EvaluateDynamicsBlock's F and G). For the tests.
struct SampledDecreaseLevel {
  double volume_fraction = 0, level = 0, face_level = 0;
};
// `ball` (n x K points of the unit ball) seeds the switching-set test: each maps into the
// level set and is projected onto c = g^T grad V = 0, where V' = a.
SampledDecreaseLevel SampledCertifiedLevel(const Problem& problem, const Controller& controller,
                                           const Mat& P, const Mat& S, const Mat& F, const Mat& G,
                                           const Mat& ball, const DecreaseMargins& margins,
                                           int threads);

}  // namespace lyap
