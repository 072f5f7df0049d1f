#include "train/methods/lqr_baseline.h"

#include <chrono>

#include "core/clf/quadratic_clf.h"
#include "core/math/riccati.h"
#include "verify/grid/grid_verifier.h"

namespace lyap {

TrainResult CertifyLqrBaseline(const Problem& problem, const TrainerOptions& options, const Mat& Q,
                               const Mat& R) {
  const auto start = std::chrono::steady_clock::now();
  const LqrDesign lqr = DesignLqr(problem, Q, R);
  TrainResult result;
  result.model =
      Model(problem, std::make_unique<QuadraticClf>(lqr.P, problem.s_star),
            std::make_unique<LqrController>(lqr.K, problem.input_bounds, problem.u_star));
  const GridVerifierOptions g = CheckOptions(options, problem.n(), CheckLevel::kDense);
  result.certificate = GridVerifier(g).Verify(result.model.closed_loop());
  result.certified = result.certificate.verified_outside_ball;
  result.certified_epoch = result.certified ? 0 : -1;
  result.paper_criterion_epoch = result.certificate.domain_verified_outside_ball ? 0 : -1;
  result.stop_reason = "no training (Riccati solution)";
  result.verify_seconds = result.certificate.seconds;
  result.train_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() -
      result.verify_seconds;
  return result;
}

}  // namespace lyap
