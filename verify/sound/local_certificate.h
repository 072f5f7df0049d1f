#pragma once
// The equilibrium part of the sound certificate (docs/verification.md, sound verification): V' < 0
// on C_R \ {s*}, C_R = {|s - s*|_inf <= R}, with the neural V itself, by a homogeneous
// (sector) argument, and the checks that make s* an asymptotically stable equilibrium.
//
// With grad V(s*) = 0 and f_tilde(s*) = 0 (both shown exactly, or the part is not proven),
// the mean-value theorem on C_R gives grad V(s) = H ds and f_tilde(s) = A ds with H in
// [Hess V](C_R) and A in [D f_tilde](C_R). Write ds = t d, d on the surface of the unit cube,
// t in (0, R]: then a = t^2 alpha, alpha in ([H] d) . ([A] d), and c = t beta, beta in
// [g]^T [H] d. For the CLF controller (any number of inputs) a piece [d] of the surface is
// proven for every t at once when (docs/verification.md, sound verification)
//   alpha_hi < sum over the k with 0 not in [beta_k] of q1_k beta_k,min tanh(q2_k R beta_k,min) / R
// (the damping; with alpha_hi < 0 the sum may be empty);
// for a law with Controller::ComputeBox, u_tilde(s) = U ds with U in [D u_tilde](C_R) and
// V' = t^2 (H d) . (M d), M = A + g U the closed-loop matrix, must be < 0: first for all d at
// once as an interval quadratic form (Gershgorin's discs in the eigenbasis of its midpoint),
// then piece by piece. V - V(s*) = t^2 d^T H~ d / 2 > 0 needs d^T [H] d > 0 likewise. Pieces
// are bisected adaptively; radii are tried largest first.
#include <cstdint>
#include <string>
#include <vector>

#include "core/control/closed_loop.h"

namespace lyap {

struct LocalCertificateOptions {
  // Cube half-widths R tried, largest first; the first that proves is kept.
  std::vector<double> radii = {0.1, 0.03, 0.01, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6};
  int64_t max_pieces = 100'000;   // surface pieces per radius
  double min_piece_width = 1e-4;  // in direction space (the unit cube's surface)
};

struct LocalCertificate {
  bool equilibrium =
      false;  // f_tilde(s*) = 0 exactly and u(s*) = u* (grad V(s*) = 0 by construction)
  std::string equilibrium_note;
  bool proven = false;  // V' < 0 and V > V(s*) on C_R \ {s*}
  double radius = 0.0;  // R proven (0 when not)
  int64_t pieces = 0;   // surface pieces of that proof
  std::string method;   // "sector test, structured (CLF controller)" or "sector test, interval V'"
  std::string reason;   // why not proven
  // Floating-point diagnostics at s* (not part of the proof): Hess V(s*), D f_tilde(s*), and
  // for the CLF controller the second-order (quadratic Sontag) condition: d0^T H A d0 < 0
  // along the null direction d0 of (H g)^T (2-D, one input), and the largest eigenvalue of
  // Sym(H A) - sum_k q1_k q2_k (H g_k)(H g_k)^T (negative: the eps-regime form is negative
  // definite).
  Mat hessian, jacobian;
  double sontag_null_direction = 0.0;
  double eps_form_max_eigenvalue = 0.0;
  bool has_second_order = false;
};

LocalCertificate ProveNearEquilibrium(const ClosedLoop& loop,
                                      const LocalCertificateOptions& options = {});

}  // namespace lyap
