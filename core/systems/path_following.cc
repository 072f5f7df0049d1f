#include "core/systems/path_following.h"

#include <algorithm>

#include "core/base/error.h"

namespace lyap {

SystemEntry PathFollowing::Entry() {
  SystemEntry e;
  e.name = "path_following";
  e.description =
      "unicycle path following, s = (d_e, theta_e), Omega = [-0.8,0.8]^2, |u| <= 5, u* = v";
  e.parameters = {
      {"kappa", 1.0, -1e6, 1e6, "path curvature [1/m]", {0.8, 1.0, 1.2}},
      {"v", 1.0, 1e-6, 1e6, "forward speed [m/s]", {1.0, 1.5, 2.0}},
  };
  // The paper's PF settings except the training and check grids, four times as coarse as its
  // delta_learn = 0.005, and k = 1 instead of its 6: the untrained log term k log(1 + (d_e +
  // theta_e)^2) shapes less of V; the proven area over the paper's 90 cases rose from 2.147 to
  // 2.185 (docs/training.md).
  e.training_defaults = {{"learn_spacing", "0.02"},
                         {"verify_spacing", "0.001"},
                         {"check_spacing", "0.008"},
                         {"k", "1"},
                         {"q1", "2"},
                         {"q2", "1000"},
                         {"lambda1", "1"},
                         {"lambda2", "1"},
                         {"margin_b", "0.1"},
                         {"eta1", "2"},
                         {"eta2", "0.2"},
                         {"lr", "0.01"},
                         {"verify_every", "2"}};
  // The LQR-type controllers do not stabilise path following right up to s* (the paper, so
  // its ours-t and ours-l runs leave a ball too).
  e.make = [](const ParameterValues& p) { return std::make_unique<PathFollowing>(p); };
  return e;
}

std::string PathFollowing::DomainProblem(const Box& domain) const {
  // 1 - kappa d_e must stay positive on the whole domain (the model divides by it).
  const double worst = 1.0 - std::max(kappa_ * domain.lo[0], kappa_ * domain.hi[0]);
  if (worst <= 1e-6)
    return StrCat("1 - kappa*d_e reaches ", worst, " on the domain (d_e in [", domain.lo[0], ", ",
                  domain.hi[0], "], kappa = ", kappa_, "): the model is singular at d_e = 1/kappa");
  return "";
}

}  // namespace lyap
