#include "verify/sound/local_certificate.h"

#include <Eigen/Eigenvalues>
#include <cmath>
#include <vector>

#include "core/base/error.h"
#include "core/math/definite_form.h"
#include "verify/sound/structured_sup.h"

namespace lyap {

namespace {

// Hess V(s*), D f_tilde(s*) and g(s*) by automatic differentiation (diagnostics only).
void SecondOrderTerms(const ClosedLoop& loop, LocalCertificate& out) {
  const Problem& p = loop.problem();
  const int n = p.n(), m = p.m();
  ADScalar x[kMaxStateDim], V, grad_V[kMaxStateDim], f[kMaxStateDim],
      g[kMaxStateDim * kMaxInputDim];
  for (int j = 0; j < n; ++j) x[j] = Independent(p.s_star[j], n, j);
  loop.clf().EvaluatePointAD(x, V, grad_V);
  p.system->EvaluateAD(x, f, g);
  out.hessian.resize(n, n);
  out.jacobian.resize(n, n);
  Mat G(n, m);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < m; ++k) {
      f[i] += g[i + k * n] * p.u_star[k];
      G(i, k) = g[i + k * n].value();
    }
    for (int j = 0; j < n; ++j) {
      out.hessian(i, j) = Derivative(grad_V[i], j);
      out.jacobian(i, j) = Derivative(f[i], j);
    }
  }
  const ClfBoundedController* u = ClfLaw(loop.controller());
  if (!u) return;
  const Mat HG = out.hessian * G;
  const Mat HA = out.hessian * out.jacobian;
  if (n == 2 && m == 1 && HG.norm() > 0.0) {
    const Vec d0 = Vec((Vec(2) << -HG(1, 0), HG(0, 0)).finished()).normalized();
    out.sontag_null_direction = d0.dot(HA * d0);
  }
  // Near s*, V' ~ ds^T (Sym(H A) - sum_k q1_k q2_k (H g_k)(H g_k)^T) ds where eps is negligible.
  Mat form = 0.5 * (HA + HA.transpose());
  for (int k = 0; k < m; ++k) form -= u->q1()[k] * u->q2()[k] * HG.col(k) * HG.col(k).transpose();
  out.eps_form_max_eigenvalue = Eigen::SelfAdjointEigenSolver<Mat>(form).eigenvalues().maxCoeff();
  out.has_second_order = true;
}

// f_tilde(s*) = 0 exactly (its point enclosure is [0, 0]), and u_tilde(s*) = 0: every lyap
// law is written about u* and gives u_tilde = 0 at ds = 0, a = 0, c = 0
// (core/control/controller.h).
bool CheckEquilibrium(const ClosedLoop& loop, std::string& note) {
  const Problem& p = loop.problem();
  const int n = p.n();
  if (!loop.clf().GradientVanishesAtEquilibrium()) {
    note = StrCat("grad V(s*) = 0 is not known for the '", loop.clf().kind(), "' CLF");
    return false;
  }
  Interval s[kMaxStateDim], f[kMaxStateDim];
  for (int j = 0; j < n; ++j) s[j] = Interval(p.s_star[j]);
  p.system->EncloseDriftWithInput(s, p.u_star.data(), f);
  for (int i = 0; i < n; ++i) {
    if (!(f[i].lo == 0.0 && f[i].hi == 0.0)) {
      note = StrCat("f(s*) + g(s*) u* is not shown to be 0: component ", i, " encloses [", f[i].lo,
                    ", ", f[i].hi, "]; s* may not be an equilibrium of the closed loop");
      return false;
    }
  }
  note =
      "f(s*) + g(s*) u* = 0 exactly (interval evaluation at s*), u(s*) = u* (grad V(s*) = 0 and "
      "the law's form)";
  return true;
}

struct Piece {
  Interval d[kMaxStateDim];
};

// [H]^T [M]: V' / t^2 = (H d) . (M d) = d^T H^T M d on the cube.
IntervalMatrix ClosedLoopForm(const IntervalMatrix& H, const IntervalMatrix& M, int n) {
  IntervalMatrix N;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      N.e[i][j] = Interval(0.0);
      for (int l = 0; l < n; ++l) N.e[i][j] += H.e[l][i] * M.e[l][j];
    }
  return N;
}

}  // namespace

namespace {

// The enclosures over the cube C_R = s* + [-R, R]^n of V, grad V (with their Jacobians: the
// Hessian of V), f + g u* and g (with the Jacobian of f) and, for a law with ComputeBox, u.
struct CubeJets {
  IntervalJet x[kMaxStateDim], ds[kMaxStateDim], V, grad_V[kMaxStateDim], f[kMaxStateDim],
      g[kMaxStateDim * kMaxInputDim], u[kMaxInputDim];
};

// The cube C_R for `loop`; false (and nothing else) when it does not lie inside Omega.
bool CubeInsideDomain(const Problem& p, double R, CubeJets& j) {
  bool inside = true;
  for (int i = 0; i < p.n(); ++i) {
    const Interval side = Interval(p.s_star[i]) + Interval(-R, R);
    inside = inside && side.lo >= p.domain.lo[i] && side.hi <= p.domain.hi[i];
    j.x[i] = IntervalJet::Variable(side, p.n(), i);
    j.ds[i] = j.x[i] - p.s_star[i];
  }
  return inside;
}

// The closed-loop Jacobian entry M_ij = df_i/ds_j + sum_k g_ik du_k/ds_j over the cube.
Interval ClosedLoopEntry(const CubeJets& j, int n, int m, int row, int col) {
  Interval M = j.f[row].d[col];
  for (int k = 0; k < m; ++k) M += j.g[row + k * n].v * j.u[k].Derivative(col);
  return M;
}

// A law with ComputeBox, all directions at once: H positive definite and the closed-loop
// form H M + M^T H negative definite on the cube.
bool QuadraticFormsProve(const CubeJets& j, int n, int m) {
  IntervalMatrix H, M;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      H.e[r][c] = j.grad_V[r].d[c];
      M.e[r][c] = ClosedLoopEntry(j, n, m, r, c);
    }
  return FormIsDefinite(H, n, +1) && FormIsDefinite(ClosedLoopForm(H, M, n), n, -1);
}

// The CLF controller, all directions at once. V' <= a - D where a >= 0 and V' < 0 where a < 0
// (D = sum_k q1_k |c_k| tanh(q2_k |c_k|), the damping; verify/sound/structured_sup.h), so
// a - D < 0 on the cube minus s* proves it. Along s* + t d (0 < t <= R): a = t^2 d^T H^T A d
// and c_k = t (H^T g_k) . d with H, A, g_k matrices of the cube's enclosures, and since
// tanh(x) / x falls with x, D >= sum_k q1_k q2_k kappa_k c_k^2, kappa_k = tanh(q2_k C_k) /
// (q2_k C_k) for C_k >= |c_k| on the cube. So (a - D) / t^2 <= d^T S d with
// S = H^T A - sum_k q1_k q2_k kappa_k b_k b_k^T, b_k = H^T g_k: negative definite S (and
// positive definite H, for V > V(s*)) proves the cube.
bool StructuredFormProves(const CubeJets& j, int n, int m, const ClfBoundedController& u) {
  IntervalMatrix H, A;
  for (int r = 0; r < n; ++r)
    for (int c = 0; c < n; ++c) {
      H.e[r][c] = j.grad_V[r].d[c];
      A.e[r][c] = j.f[r].d[c];
    }
  if (!FormIsDefinite(H, n, +1)) return false;
  // Two bounds of S: with b_k b_k^T as intervals, and with b_k = b0_k + delta_k split at its
  // midpoint b0_k, where for any 0 < e <= 1
  //   -b b^T <= -(1 - e) b0 b0^T + (1/e - 1) |delta|^2 I   (e = 1/2 here).
  // The damping weight grows like 1/R as the cube shrinks and the width of b like R, so the
  // first bound's width (weight |b| |delta|) stays put, while the second's (weight |delta|^2)
  // shrinks with R: a stiff damping needs the second (the default quadrotor2d model's form has
  // eigenvalues down to -1.5e8 at R = 1e-6 against a margin of 0.49).
  IntervalMatrix S = ClosedLoopForm(H, A, n), split = S;
  for (int k = 0; k < m; ++k) {
    Interval b[kMaxStateDim], c(0.0), delta2(0.0);
    double b0[kMaxStateDim];
    for (int col = 0; col < n; ++col) {
      b[col] = Interval(0.0);
      for (int i = 0; i < n; ++i) b[col] += H.e[i][col] * j.g[i + k * n].v;
      b0[col] = b[col].mid();
      const Interval d((b[col] - Interval(b0[col])).mag());
      delta2 += d * d;
    }
    for (int i = 0; i < n; ++i) c += j.g[i + k * n].v * j.grad_V[i].v;
    const Interval q2(u.q2()[k]);
    const Interval q2_c = q2 * Interval(c.mag());
    const double kappa = q2_c.hi > 0.0 ? (tanh(q2_c) / q2_c).lo : 1.0;
    if (!(kappa > 0.0)) return false;
    const Interval weight = Interval(u.q1()[k]) * q2 * Interval(kappa);
    const Interval w(weight.lo);  // one value below the damping's coefficient, for the split
    for (int r = 0; r < n; ++r) {
      for (int col = 0; col < n; ++col) {
        S.e[r][col] -= weight * b[r] * b[col];
        split.e[r][col] -= Interval(0.5) * w * Interval(b0[r]) * Interval(b0[col]);
      }
      split.e[r][r] += w * delta2;
    }
  }
  return FormIsDefinite(S, n, -1) || FormIsDefinite(split, n, -1);
}

// The piece test over the directions [d]: d^T H d > 0, and V' / t^2 < 0 along s* + t d for
// 0 < t <= R, by alpha, beta for the CLF controller (`structured`) or the closed-loop matrix.
bool PieceProves(const CubeJets& j, const Piece& piece, int n, int m, double R,
                 const ClfBoundedController* structured) {
  Interval Hd[kMaxStateDim], Ad[kMaxStateDim], alpha(0.0), definite(0.0);
  for (int i = 0; i < n; ++i) {
    Hd[i] = Interval(0.0);
    Ad[i] = Interval(0.0);
    for (int c = 0; c < n; ++c) {
      Hd[i] += j.grad_V[i].d[c] * piece.d[c];
      Ad[i] += j.f[i].d[c] * piece.d[c];
    }
  }
  for (int i = 0; i < n; ++i) {
    alpha += Hd[i] * Ad[i];
    definite += piece.d[i] * Hd[i];
  }
  if (!(definite.lo > 0.0)) return false;
  if (!structured) {
    // V' / t^2 = (H d) . ((A + g U) d): the closed-loop matrix first, so that the large
    // terms of A d and g U d that cancel (a gain that stabilises a fast unstable mode)
    // cancel inside one interval instead of widening two.
    Interval vdot(0.0);
    for (int i = 0; i < n; ++i) {
      Interval Md(0.0);
      for (int c = 0; c < n; ++c) Md += ClosedLoopEntry(j, n, m, i, c) * piece.d[c];
      vdot += Hd[i] * Md;
    }
    return vdot.hi < 0.0;
  }
  // V' <= a - sum_k q1_k |c_k| tanh(q2_k |c_k|) where a >= 0 (each cancellation c_k u1_k
  // is <= 0 there) and V' < 0 where a < 0 (Sontag's case), for any number of inputs. With
  // c_k = t beta_k, the damping over t^2 is at least q1_k beta_min tanh(q2_k R beta_min) / R
  // (tanh(x t) / t falls with t): V' / t^2 <= alpha_hi - that sum < 0 proves the piece.
  Interval damping(0.0);
  for (int k = 0; k < m; ++k) {
    Interval beta(0.0);
    for (int i = 0; i < n; ++i) beta += j.g[i + k * n].v * Hd[i];
    if (beta.contains(0.0)) continue;
    const Interval bm(beta.lo > 0.0 ? beta.lo : -beta.hi);
    const Interval r(R);
    damping += structured->q1()[k] * bm * tanh(Interval(structured->q2()[k]) * r * bm) / r;
  }
  return alpha.hi < damping.lo;
}

// Covers the directions (the 2n faces of [-1, 1]^n) by pieces that PieceProves, halving the
// widest side of a piece that fails; false past max_pieces or below min_piece_width.
bool DirectionsProven(const CubeJets& j, int n, int m, double R,
                      const ClfBoundedController* structured, const LocalCertificateOptions& o,
                      int64_t& pieces) {
  std::vector<Piece> work;
  for (int face = 0; face < 2 * n; ++face) {
    Piece piece;
    for (int c = 0; c < n; ++c) piece.d[c] = Interval(-1.0, 1.0);
    piece.d[face / 2] = Interval(face % 2 == 0 ? -1.0 : 1.0);
    work.push_back(piece);
  }
  pieces = 0;
  while (!work.empty()) {
    const Piece piece = work.back();
    work.pop_back();
    if (++pieces > o.max_pieces) return false;
    if (PieceProves(j, piece, n, m, R, structured)) continue;
    int widest = 0;
    for (int c = 1; c < n; ++c)
      if (piece.d[c].width() > piece.d[widest].width()) widest = c;
    if (piece.d[widest].width() <= o.min_piece_width) return false;
    const double mid = piece.d[widest].mid();
    Piece lo = piece, hi = piece;
    lo.d[widest].hi = mid;
    hi.d[widest].lo = mid;
    work.push_back(lo);
    work.push_back(hi);
  }
  return true;
}

}  // namespace

LocalCertificate ProveNearEquilibrium(const ClosedLoop& loop, const LocalCertificateOptions& o) {
  const Problem& p = loop.problem();
  const int n = p.n(), m = p.m();
  LocalCertificate out;
  SecondOrderTerms(loop, out);
  out.equilibrium = CheckEquilibrium(loop, out.equilibrium_note);
  if (!out.equilibrium) {
    out.reason = out.equilibrium_note;
    return out;
  }
  if (n > kJetMaxDim) {
    out.reason =
        StrCat("the sector test needs the Hessian enclosure, available for n <= ", kJetMaxDim);
    return out;
  }
  const ClfBoundedController* structured = ClfLaw(loop.controller());
  out.method = structured ? "sector test, structured (CLF controller)" : "sector test, interval V'";
  for (double R : o.radii) {
    CubeJets j;
    if (!CubeInsideDomain(p, R, j)) continue;
    if (!loop.clf().EvaluateBoxJet(j.x, j.V, j.grad_V)) {
      out.reason = "V is not twice differentiable (no Hessian enclosure)";
      return out;
    }
    p.system->EvaluateIntervalJet(j.x, j.f, j.g);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < m; ++k) j.f[i] += j.g[i + k * n] * p.u_star[k];
    if (!structured && !loop.controller().ComputeBox(j.ds, j.u)) {
      out.reason = StrCat("no enclosure of the '", loop.controller().kind(), "' law");
      return out;
    }
    // First all directions at once, as quadratic forms.
    if (structured ? StructuredFormProves(j, n, m, *structured) : QuadraticFormsProve(j, n, m)) {
      out.proven = true;
      out.radius = R;
      out.pieces = 0;
      out.method = StrCat("quadratic-form test", structured ? ", structured (CLF controller)" : "",
                          " (interval matrices, Gershgorin in the eigenbasis)");
      out.reason.clear();
      return out;
    }
    int64_t pieces = 0;
    if (DirectionsProven(j, n, m, R, structured, o, pieces)) {
      out.proven = true;
      out.radius = R;
      out.pieces = pieces;
      out.reason.clear();
      return out;
    }
    out.reason = StrCat("the sector test fails at every radius tried (down to R = ", R, ")");
  }
  if (out.reason.empty()) out.reason = "no radius tried fits inside Omega";
  return out;
}

}  // namespace lyap
