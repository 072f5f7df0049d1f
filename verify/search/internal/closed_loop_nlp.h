#pragma once
// Internal: the Ipopt TNLP behind IpoptVerifier (kept out of public headers; here so it can
// be tested). One local problem over a box:
//   maximise V'(s)  or  minimise V(s)  or  maximise V(s + dt s') - V(s) + rate (V(s) - V(s*))
//   subject to  lo <= s <= hi,  ||s - s*||^2 >= r0^2,  [V(s) <= rho]
// or (kLowestViolation) minimise V(s) subject to the box, the ball and V'(s) >= 0: the bottom
// of a region where the decrease fails.
// with exact first derivatives (ClosedLoop::VdotWithGradient) and Ipopt's limited-memory
// Hessian approximation.
#include <IpTNLP.hpp>

#include <string>

#include "core/control/closed_loop.h"

namespace lyap::internal {

enum class NlpObjective { kMaxVdot, kMinV, kMaxStepChange, kLowestViolation };

// kLowestViolation asks V' >= this: Ipopt meets constraints to about its tolerance (1e-8), and
// the solution must have V' >= 0 exactly.
inline constexpr double kViolationMargin = 1e-6;

// The Euler step and rate of the kMaxStepChange objective (LSNNC's discrete-time criterion).
struct EulerStep {
  double dt = 0.0, rate = 0.0;
};

class ClosedLoopNlp final : public Ipopt::TNLP {
 public:
  ClosedLoopNlp(const ClosedLoop& loop, NlpObjective objective, Vec lo, Vec hi, Vec start,
                double exclusion_radius, double rho, EulerStep step = {});

  bool get_nlp_info(Ipopt::Index& n, Ipopt::Index& m, Ipopt::Index& nnz_jac_g,
                    Ipopt::Index& nnz_h_lag, IndexStyleEnum& index_style) override;
  bool get_bounds_info(Ipopt::Index n, Ipopt::Number* x_l, Ipopt::Number* x_u, Ipopt::Index m,
                       Ipopt::Number* g_l, Ipopt::Number* g_u) override;
  bool get_starting_point(Ipopt::Index n, bool init_x, Ipopt::Number* x, bool init_z,
                          Ipopt::Number* z_L, Ipopt::Number* z_U, Ipopt::Index m, bool init_lambda,
                          Ipopt::Number* lambda) override;
  bool eval_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x,
              Ipopt::Number& obj_value) override;
  bool eval_grad_f(Ipopt::Index n, const Ipopt::Number* x, bool new_x,
                   Ipopt::Number* grad_f) override;
  bool eval_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m,
              Ipopt::Number* g) override;
  bool eval_jac_g(Ipopt::Index n, const Ipopt::Number* x, bool new_x, Ipopt::Index m,
                  Ipopt::Index nele_jac, Ipopt::Index* iRow, Ipopt::Index* jCol,
                  Ipopt::Number* values) override;
  void finalize_solution(Ipopt::SolverReturn status, Ipopt::Index n, const Ipopt::Number* x,
                         const Ipopt::Number* z_L, const Ipopt::Number* z_U, Ipopt::Index m,
                         const Ipopt::Number* g, const Ipopt::Number* lambda,
                         Ipopt::Number obj_value, const Ipopt::IpoptData* ip_data,
                         Ipopt::IpoptCalculatedQuantities* ip_cq) override;

  // After the solve: the point found and the objective there (unnegated).
  const Vec& solution() const { return solution_; }
  double value() const { return value_; }
  bool feasible() const { return feasible_; }
  int64_t evaluations() const { return evaluations_; }

 private:
  int constraint_count() const {
    return rho_ > 0.0 || objective_ == NlpObjective::kLowestViolation ? 2 : 1;
  }
  // The objective's value (as maximised or minimised: not negated) and gradient at x.
  double Objective(const double* x, double* gradient) const;
  double inv_r0_squared() const { return r0_ > 0.0 ? 1.0 / (r0_ * r0_) : 1.0; }
  // The second constraint, when there is one: V'(s) (kLowestViolation) or V(s) / rho, with
  // its gradient.
  double SecondConstraint(const double* x, double* gradient) const;
  // Moves s, a point with V(s) at most 1e-4 of rho above rho, into {V <= rho} within the
  // box; false for a point farther out or one it cannot move in.
  bool MoveIntoSublevelSet(Vec& s) const;
  bool minimised() const {
    return objective_ == NlpObjective::kMinV || objective_ == NlpObjective::kLowestViolation;
  }

  const ClosedLoop& loop_;
  NlpObjective objective_;
  Vec lo_, hi_, start_;
  double r0_, rho_;
  EulerStep step_;
  Vec solution_;
  double value_ = 0.0;
  bool feasible_ = false;
  int64_t evaluations_ = 0;
};

}  // namespace lyap::internal
