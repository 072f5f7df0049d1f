#include "core/systems/learned_system.h"

#include "core/base/error.h"
#include "core/math/interval.h"

namespace lyap {

LearnedSystem::LearnedSystem(std::shared_ptr<const ControlAffineSystem> base, Mlp drift_matrix,
                             Mlp input_matrix, Vec s_star, Vec u_star)
    : base_(std::move(base)),
      A_(std::move(drift_matrix)),
      G_(std::move(input_matrix)),
      s_star_(std::move(s_star)),
      u_star_(std::move(u_star)) {
  LYAP_DEMAND(base_ != nullptr);
  const int n = base_->state_dim(), m = base_->input_dim();
  if (A_.input_dim() != n || A_.output_dim() != n * n)
    throw InputError(StrCat("the learned drift network maps ", A_.input_dim(), " -> ",
                            A_.output_dim(), " but ", name(), " needs ", n, " -> ", n * n));
  if (G_.input_dim() != n || G_.output_dim() != n * m)
    throw InputError(StrCat("the learned input network maps ", G_.input_dim(), " -> ",
                            G_.output_dim(), " but ", name(), " needs ", n, " -> ", n * m));
  if (s_star_.size() != n || u_star_.size() != m || !s_star_.allFinite() || !u_star_.allFinite())
    throw InputError(
        StrCat("the learned model's s* and u* need ", n, " and ", m, " finite entries"));
}

namespace {
struct LearnedBlockWorkspace : SystemBlockWorkspace {
  Mlp::Workspace A, G;
};
}  // namespace

std::unique_ptr<SystemBlockWorkspace> LearnedSystem::CreateBlockWorkspace(int max_block) const {
  auto ws = std::make_unique<LearnedBlockWorkspace>();
  ws->A = A_.CreateWorkspace(max_block);
  ws->G = G_.CreateWorkspace(max_block);
  return ws;
}

void LearnedSystem::EvaluateBlock(const Eigen::Ref<const Mat>& S, Eigen::Ref<Mat> F,
                                  Eigen::Ref<Mat> G, SystemBlockWorkspace* ws) const {
  auto* w = dynamic_cast<LearnedBlockWorkspace*>(ws);
  LYAP_DEMAND(w != nullptr);
  A_.Forward(S, w->A, /*with_jacobian=*/false);
  G_.Forward(S, w->G, /*with_jacobian=*/false);
  const auto A = A_.output(w->A);
  G = G_.output(w->G);
  for (long c = 0; c < S.cols(); ++c)
    DriftFrom(S.col(c).data(), A.col(c).data(), G.col(c).data(), F.col(c).data());
}

void LearnedSystem::EncloseDriftWithInput(const Interval* s, const double* u, Interval* out) const {
  const int n = state_dim(), m = input_dim();
  bool at_u_star = true;
  for (int k = 0; k < m; ++k) at_u_star = at_u_star && u[k] == u_star_[k];
  if (!at_u_star) {
    ControlAffineSystem::EncloseDriftWithInput(s, u, out);
    return;
  }
  Interval A[kMaxStateDim * kMaxStateDim];
  A_.PointValue(s, A);
  for (int i = 0; i < n; ++i) {
    Interval sum(0.0);
    for (int j = 0; j < n; ++j) {
      // At s*_j the factor is exactly 0 (outward rounding would widen it to +-denormals).
      if (s[j].lo == s_star_[j] && s[j].hi == s_star_[j]) continue;
      sum += A[i + j * n] * (s[j] - Interval(s_star_[j]));
    }
    out[i] = sum;
  }
}

std::shared_ptr<const ControlAffineSystem> TrueSystem(
    const std::shared_ptr<const ControlAffineSystem>& system) {
  const auto* learned = dynamic_cast<const LearnedSystem*>(system.get());
  return learned ? learned->base() : system;
}

}  // namespace lyap
