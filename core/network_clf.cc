#include "core/network_clf.h"

#include "core/error.h"

namespace lyap {

NetworkClf::NetworkClf(Mlp phi) : phi_(std::move(phi)) {
  if (phi_.layers().empty() || phi_.output_dim() != 1)
    throw InputError(StrCat("a network CLF needs one output, this network has ",
                            phi_.layers().empty() ? 0 : phi_.output_dim()));
}

std::unique_ptr<ClfWorkspace> NetworkClf::CreateWorkspace(int max_block) const {
  auto ws = std::make_unique<Workspace>();
  ws->net = phi_.CreateWorkspace(max_block);
  ws->A_bar.resize(1, (state_dim() + 1) * max_block);
  return ws;
}

void NetworkClf::Evaluate(const Eigen::Ref<const Mat>& S, Eigen::Ref<Vec> V, Eigen::Ref<Mat> grad_V,
                          ClfWorkspace& ws_base) const {
  auto& ws = static_cast<Workspace&>(ws_base);
  const int n = state_dim(), B = static_cast<int>(S.cols());
  phi_.Forward(S, ws.net);
  const auto out = phi_.output(ws.net);
  V = out.leftCols(B).transpose();
  for (int j = 0; j < n; ++j) grad_V.row(j) = out.middleCols((j + 1) * B, B);
}

void NetworkClf::EvaluatePointAD(const ADScalar* s, ADScalar& V, ADScalar* grad_V) const {
  phi_.PointForward(s, &V, grad_V);  // J is 1 x n: the gradient
}

void NetworkClf::Backward(const Eigen::Ref<const Vec>& V_bar, const Eigen::Ref<const Mat>& grad_V_bar,
                          ClfWorkspace& ws_base, Eigen::Ref<Vec> grad) const {
  auto& ws = static_cast<Workspace&>(ws_base);
  const int n = state_dim(), B = ws.net.block;
  auto A_bar = ws.A_bar.leftCols((n + 1) * B);
  A_bar.leftCols(B) = V_bar.transpose();
  for (int j = 0; j < n; ++j) A_bar.middleCols((j + 1) * B, B) = grad_V_bar.row(j);
  phi_.Backward(A_bar, ws.net, grad);
}

}  // namespace lyap
