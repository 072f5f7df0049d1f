#pragma once
// Feedback laws u(s), all written about the equilibrium input: u = u* + u_tilde, with
// u_tilde in the shifted box [u_min - u*, u_max - u*]. The drift the CLF controller cancels
// is f_tilde = f + g u*, which vanishes at s*, so u(s*) = u* holds exactly (docs/training.md, the
// PF trap: a naive regularised u1 gives u(s*) = 0 != u* = v).
//
// Every controller sees a = grad V . f_tilde and c = g^T grad V; the CLF controller uses them,
// the LQR laws ignore them. Partials with respect to (a, c) feed the training gradient.
#include <memory>
#include <string>

#include "core/base/types.h"
#include "core/math/autodiff.h"
#include "core/math/box.h"
#include "core/math/interval_jet.h"

namespace lyap {

// d u_tilde / d a (m) and d u_tilde / d c (m x m), for the training gradient.
struct ControlPartials {
  InputBuffer du_da;
  InputSquareBuffer du_dc;
};

class Controller {
 public:
  virtual ~Controller() = default;
  virtual std::string kind() const = 0;
  virtual int input_dim() const = 0;
  // Whether u stays inside the problem's input bounds everywhere (every law here but NLC's
  // unclipped u* + K ds); a certificate states it.
  virtual bool respects_input_bounds() const { return true; }
  // u_tilde = u - u* at ds = s - s*, given a and c (m entries). Writes m entries; fills
  // `partials` when non-null. Must not allocate.
  virtual void Compute(const double* ds, double a, const double* c, double* u_tilde,
                       ControlPartials* partials) const = 0;
  // The same law in automatic-differentiation scalars (the clip's kinks take the branch of
  // the value, as Compute's partials do).
  virtual void ComputeAD(const ADScalar* ds, const ADScalar& a, const ADScalar* c,
                         ADScalar* u_tilde) const = 0;
  virtual std::unique_ptr<Controller> Clone() const = 0;
  // u_tilde over a box of ds as interval jets (value: an enclosure over the box; derivatives:
  // of d u_tilde / d s, Clarke's at kinks), for the sound verifier's generic V' bound and its
  // local certificate. Laws that ignore (a, c) provide it. False for the CLF controller,
  // whose division by |c|^2 + eps is handled by its exact structure instead
  // (verify/sound/structured_sup.h); the default.
  virtual bool ComputeBox(const IntervalJet* /*ds*/, IntervalJet* /*u_tilde*/) const {
    return false;
  }

  // A law that jumps across a surface makes the closed loop a discontinuous ODE, which the
  // simulator integrates side by side with Filippov sliding on the surface
  // (verify/simulate/simulator.h). The surface is c = 0 (one input). True only for such laws.
  virtual bool HasSwitchingSurface() const { return false; }
  // The law on one side of the surface (side = +1: c > 0, -1: c < 0), extended smoothly
  // across it; equal to Compute away from the thin layer where the jump happens.
  virtual void ComputeOnSide(const double* ds, double a, const double* c, int /*side*/,
                             double* u_tilde) const {
    Compute(ds, a, c, u_tilde, nullptr);
  }
  virtual void ComputeOnSideAD(const ADScalar* ds, const ADScalar& a, const ADScalar* c,
                               int /*side*/, ADScalar* u_tilde) const {
    ComputeAD(ds, a, c, u_tilde);
  }

  // Several inputs: a law that is continuous except on the set c = 0 (codimension m), where
  // its limit depends on the direction c comes from, lets a trajectory slide on that set; the
  // simulator finds such sliding with the equivalent control (verify/simulate/simulator.h).
  // True only for such laws.
  virtual bool HasSwitchingSet() const { return false; }
  // The limit of u_tilde as c = r d -> 0 (r -> 0+) with a fixed, and the box of u_tilde those
  // limits span: the convex set Filippov's definition allows on c = 0. Only called when
  // HasSwitchingSet().
  virtual void SwitchingSetLimit(double /*a*/, const double* /*direction*/,
                                 double* /*u_tilde*/) const {}
  virtual void SwitchingSetBox(double* /*lo*/, double* /*hi*/) const {}
};

struct ClfControllerOptions {
  // Amplitude of the damping term u2 = -q1 tanh(q2 c); also the margin kept from the input
  // bounds by the clipped cancellation term. Paper: 2 (IP, PF). One value per input.
  Vec q1;
  // Gain inside the tanh of u2. Paper: 1000.
  Vec q2;
  // Regularisation of u1 = -a c / (|c|^2 + epsilon): bounds u1 where c = 0 (at s* and on the
  // curve g^T grad V = 0). Where |c| >> sqrt(epsilon) the cancellation is exact to
  // epsilon/|c|^2; inside |c| <~ sqrt(epsilon) only part of a is cancelled, so there
  // V' < 0 needs a < 0 (Sontag's condition), which the verifiers check.
  double epsilon = 1e-12;
};

// The paper's CLF-based bounded controller (docs/training.md), in shifted coordinates:
//   u1 = -a c / (|c|^2 + epsilon),  u1_bar = clip(u1, lo + q1, hi - q1),
//   u2 = -q1 .* tanh(q2 .* c),      u_tilde = u1_bar + u2,
// with [lo, hi] = [u_min - u*, u_max - u*], so u stays inside [u_min, u_max] and u(s*) = u*.
// Where u1 is not clipped, V' = a eps/(|c|^2+eps) - c . (q1 .* tanh(q2 .* c)).
class ClfBoundedController final : public Controller {
 public:
  // Throws InputError unless q1, q2 have m positive finite entries, epsilon > 0, and
  // lo + q1 < 0 < hi - q1 (the cancellation range must contain 0, i.e. u*).
  ClfBoundedController(ClfControllerOptions options, const Box& input_bounds, const Vec& u_star);
  std::string kind() const override { return "clf_bounded"; }
  int input_dim() const override { return static_cast<int>(q1_.size()); }
  void Compute(const double* ds, double a, const double* c, double* u_tilde,
               ControlPartials* partials) const override;
  void ComputeAD(const ADScalar* ds, const ADScalar& a, const ADScalar* c,
                 ADScalar* u_tilde) const override;
  std::unique_ptr<Controller> Clone() const override {
    return std::make_unique<ClfBoundedController>(*this);
  }
  // One input: where c -> 0 with a != 0, u1 = -a c/(c^2 + eps) rises to |a|/(2 sqrt(eps)) at
  // |c| = sqrt(eps) (clipped when that exceeds the range) and falls back through 0 across
  // c = 0: a jump of up to the whole range inside |c| < sqrt(eps) (1e-6 by default). The side
  // laws hold c at +-sqrt(eps) inside u1 there, and are exact elsewhere.
  bool HasSwitchingSurface() const override { return input_dim() == 1; }
  void ComputeOnSide(const double* ds, double a, const double* c, int side,
                     double* u_tilde) const override;
  void ComputeOnSideAD(const ADScalar* ds, const ADScalar& a, const ADScalar* c, int side,
                       ADScalar* u_tilde) const override;
  // Several inputs: u1 = -a c/(|c|^2 + eps) has the size |a| / |c| as c -> 0, so each
  // component i with a d_i != 0 saturates at a bound of the cancellation range, and the
  // damping term vanishes: the limits span [u1_lo, u1_hi].
  bool HasSwitchingSet() const override { return input_dim() >= 2; }
  void SwitchingSetLimit(double a, const double* direction, double* u_tilde) const override;
  void SwitchingSetBox(double* lo, double* hi) const override;
  const Vec& q1() const { return q1_; }
  const Vec& q2() const { return q2_; }
  double epsilon() const { return epsilon_; }
  // The range of the cancellation term u1_bar (shifted): [lo + q1, hi - q1].
  const Vec& u1_lo() const { return u1_lo_; }
  const Vec& u1_hi() const { return u1_hi_; }
  // Unclipped u1 for the paper's clipping loss.
  void CancellationTerm(double a, const double* c, double* u1) const;

 private:
  // side = 0: the law as implemented; +-1: a side law (one input).
  template <typename T>
  void Law(const T& a, const T* c, T* u_tilde, int side = 0) const;
  Vec q1_, q2_, u1_lo_, u1_hi_;
  double epsilon_;
};

// u_tilde_i = shape_i((K (s - s*))_i): the LQR-type laws, whose gain K the NLC and ULC
// baselines train.
class GainController : public Controller {
 public:
  int input_dim() const override { return static_cast<int>(K_.rows()); }
  const Mat& K() const { return K_; }
  // Throws InputError unless K has the same size and is finite.
  void set_K(const Mat& K);
  // shape_i(z) and its slope d shape_i / dz (at a kink, the branch of the value).
  virtual void Shape(int i, double z, double& u, double& slope) const = 0;

 protected:
  GainController(Mat K, int input_dim);
  Mat K_;
};

// u = clip(u* + K (s - s*), u_min, u_max): the LQR law (ours-l, LQR baseline, NLC).
class LqrController final : public GainController {
 public:
  // clipped = false: u = u* + K (s - s*) as NLC's code has it, ignoring the input bounds (kind
  // "lqr_unbounded"); a certificate for it says so (verify/report/certificate_json.h).
  LqrController(Mat K, const Box& input_bounds, const Vec& u_star, bool clipped = true);
  std::string kind() const override { return clipped_ ? "lqr" : "lqr_unbounded"; }
  bool respects_input_bounds() const override { return clipped_; }
  void Compute(const double* ds, double a, const double* c, double* u_tilde,
               ControlPartials* partials) const override;
  void ComputeAD(const ADScalar* ds, const ADScalar& a, const ADScalar* c,
                 ADScalar* u_tilde) const override;
  std::unique_ptr<Controller> Clone() const override {
    return std::make_unique<LqrController>(*this);
  }
  bool ComputeBox(const IntervalJet* ds, IntervalJet* u_tilde) const override;
  void Shape(int i, double z, double& u, double& slope) const override;

 private:
  Vec lo_, hi_;  // +-infinity when not clipped
  bool clipped_;
};

// The paper's ours-t law:
// u = u* + u_amp .* tanh(K (s - s*)), u_amp <= min(u_max - u*, u* - u_min) so u stays inside.
class TanhLqrController final : public GainController {
 public:
  // u_amp empty: the largest symmetric amplitude that fits, min(u_max - u*, u* - u_min).
  TanhLqrController(Mat K, Vec u_amp, const Box& input_bounds, const Vec& u_star);
  std::string kind() const override { return "tanh_lqr"; }
  void Compute(const double* ds, double a, const double* c, double* u_tilde,
               ControlPartials* partials) const override;
  void ComputeAD(const ADScalar* ds, const ADScalar& a, const ADScalar* c,
                 ADScalar* u_tilde) const override;
  std::unique_ptr<Controller> Clone() const override {
    return std::make_unique<TanhLqrController>(*this);
  }
  bool ComputeBox(const IntervalJet* ds, IntervalJet* u_tilde) const override;
  const Vec& u_amp() const { return u_amp_; }
  void Shape(int i, double z, double& u, double& slope) const override;

 private:
  Vec u_amp_;
};

// u = u*: no feedback, for autonomous systems (g = 0) or open-loop checks; kind "none".
class ZeroController final : public Controller {
 public:
  explicit ZeroController(int input_dim) : m_(input_dim) {}
  std::string kind() const override { return "none"; }
  int input_dim() const override { return m_; }
  void Compute(const double*, double, const double*, double* u_tilde,
               ControlPartials* partials) const override;
  void ComputeAD(const ADScalar* ds, const ADScalar&, const ADScalar*,
                 ADScalar* u_tilde) const override;
  bool ComputeBox(const IntervalJet*, IntervalJet* u_tilde) const override;
  std::unique_ptr<Controller> Clone() const override {
    return std::make_unique<ZeroController>(*this);
  }

 private:
  int m_;
};

}  // namespace lyap
