#include "core/control/controller.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/base/error.h"
#include "core/nn/activation.h"

namespace lyap {

namespace {

void CheckInputVector(const std::string& what, const Vec& v, int m, bool positive) {
  if (v.size() != m) throw InputError(StrCat(what, " must have ", m, " entries, got ", v.size()));
  for (int i = 0; i < m; ++i)
    if (!std::isfinite(v[i]) || (positive && !(v[i] > 0.0)))
      throw InputError(
          StrCat(what, "[", i, "] = ", v[i], " must be finite", positive ? " and positive" : ""));
}

void CheckGain(const Mat& K, int m) {
  if (K.rows() != m) throw InputError(StrCat("gain K must have ", m, " rows, got ", K.rows()));
  if (!K.allFinite()) throw InputError("gain K has non-finite entries");
}

// clip(x, lo, hi) for double or ADScalar; at a kink the branch follows the value.
template <typename T>
T Clip(const T& x, double lo, double hi) {
  if (ValueOf(x) < lo) return ConstantLike(x, lo);
  if (ValueOf(x) > hi) return ConstantLike(x, hi);
  return x;
}

// u_tilde_i = shape_i((K ds)_i); the LQR laws ignore (a, c), so their partials are zero.
template <typename T, typename Shape>
void ComputeGainLaw(const Mat& K, const T* ds, T* u_tilde, ControlPartials* partials, Shape shape) {
  const int m = static_cast<int>(K.rows()), n = static_cast<int>(K.cols());
  for (int i = 0; i < m; ++i) {
    T u = ConstantLike(ds[0], 0.0);
    for (int j = 0; j < n; ++j) u += K(i, j) * ds[j];
    u_tilde[i] = shape(i, u);
  }
  if (partials) {
    partials->du_da.setZero(m);
    partials->du_dc.setZero(m, m);
  }
}

}  // namespace

ClfBoundedController::ClfBoundedController(ClfControllerOptions options, const Box& input_bounds,
                                           const Vec& u_star)
    : q1_(std::move(options.q1)), q2_(std::move(options.q2)), epsilon_(options.epsilon) {
  const int m = input_bounds.dim();
  CheckInputVector("controller q1", q1_, m, true);
  CheckInputVector("controller q2", q2_, m, true);
  if (!std::isfinite(epsilon_) || !(epsilon_ > 0.0))
    throw InputError(StrCat("controller epsilon = ", epsilon_, " must be finite and positive"));
  u1_lo_ = input_bounds.lo - u_star + q1_;
  u1_hi_ = input_bounds.hi - u_star - q1_;
  for (int i = 0; i < m; ++i) {
    if (u1_lo_[i] < 0.0 && 0.0 < u1_hi_[i]) continue;
    // q1 must stay below the room between u* and the nearer bound; half of it is a sound pick.
    const double room = std::min(u_star[i] - input_bounds.lo[i], input_bounds.hi[i] - u_star[i]);
    throw InputError(StrCat(
        "controller: input ", i, " has bounds [", input_bounds.lo[i], ", ", input_bounds.hi[i],
        "] and u* = ", u_star[i], "; with q1 = ", q1_[i], " the cancellation range [",
        u1_lo_[i] + u_star[i], ", ", u1_hi_[i] + u_star[i], "] must contain u* strictly",
        room > 0.0 ? StrCat(": q1 must be below ", room, " (e.g. --set q1=", 0.5 * room, ")")
                   : std::string(": u* must lie strictly inside the bounds")));
  }
}

void ClfBoundedController::CancellationTerm(double a, const double* c, double* u1) const {
  const int m = input_dim();
  double c2 = 0.0;
  for (int i = 0; i < m; ++i) c2 += c[i] * c[i];
  const double D = c2 + epsilon_;
  for (int i = 0; i < m; ++i) u1[i] = -a * c[i] / D;
}

template <typename T>
void ClfBoundedController::Law(const T& a, const T* c, T* u_tilde, int side) const {
  using std::tanh;
  const int m = input_dim();
  if (side != 0 && m == 1) {  // the side law: c held at side * sqrt(eps) inside u1's layer
    const double edge = std::sqrt(epsilon_);
    const T c1 = side * ValueOf(c[0]) >= edge ? c[0] : ConstantLike(a, side * edge);
    u_tilde[0] = Clip(T(-a * c1 / (c1 * c1 + epsilon_)), u1_lo_[0], u1_hi_[0]) -
                 q1_[0] * tanh(q2_[0] * c[0]);
    return;
  }
  T c2 = ConstantLike(a, 0.0);
  for (int i = 0; i < m; ++i) c2 += c[i] * c[i];
  const T D = c2 + epsilon_;
  for (int i = 0; i < m; ++i)
    u_tilde[i] = Clip(T(-a * c[i] / D), u1_lo_[i], u1_hi_[i]) - q1_[i] * tanh(q2_[i] * c[i]);
}

void ClfBoundedController::ComputeOnSide(const double*, double a, const double* c, int side,
                                         double* u_tilde) const {
  Law(a, c, u_tilde, side);
}

void ClfBoundedController::ComputeOnSideAD(const ADScalar*, const ADScalar& a, const ADScalar* c,
                                           int side, ADScalar* u_tilde) const {
  Law(a, c, u_tilde, side);
}

void ClfBoundedController::SwitchingSetLimit(double a, const double* direction,
                                             double* u_tilde) const {
  for (int i = 0; i < input_dim(); ++i) {
    const double push = -a * direction[i];  // the sign of u1_i along the direction
    u_tilde[i] = push > 0.0 ? u1_hi_[i] : push < 0.0 ? u1_lo_[i] : 0.0;
  }
}

void ClfBoundedController::SwitchingSetBox(double* lo, double* hi) const {
  for (int i = 0; i < input_dim(); ++i) {
    lo[i] = u1_lo_[i];
    hi[i] = u1_hi_[i];
  }
}

void ClfBoundedController::ComputeAD(const ADScalar*, const ADScalar& a, const ADScalar* c,
                                     ADScalar* u_tilde) const {
  Law(a, c, u_tilde);
}

void ClfBoundedController::Compute(const double* /*ds*/, double a, const double* c, double* u_tilde,
                                   ControlPartials* partials) const {
  Law(a, c, u_tilde);
  if (!partials) return;
  const int m = input_dim();
  double c2 = 0.0;
  for (int i = 0; i < m; ++i) c2 += c[i] * c[i];
  const double D = c2 + epsilon_;
  partials->du_da.resize(m);
  partials->du_dc.setZero(m, m);
  for (int i = 0; i < m; ++i) {
    const double u1 = -a * c[i] / D;
    const bool free = u1 >= u1_lo_[i] && u1 <= u1_hi_[i];  // Clip's branch
    const double th = std::tanh(q2_[i] * c[i]);
    partials->du_da[i] = free ? -c[i] / D : 0.0;
    if (free)
      for (int j = 0; j < m; ++j)
        partials->du_dc(i, j) = -a * ((i == j ? 1.0 / D : 0.0) - 2.0 * c[i] * c[j] / (D * D));
    partials->du_dc(i, i) += -q1_[i] * q2_[i] * (1.0 - th * th);
  }
}

GainController::GainController(Mat K, int input_dim) : K_(std::move(K)) {
  CheckGain(K_, input_dim);
}

void GainController::set_K(const Mat& K) {
  if (K.rows() != K_.rows() || K.cols() != K_.cols())
    throw InputError(StrCat("gain K must be ", K_.rows(), " x ", K_.cols(), ", got ", K.rows(),
                            " x ", K.cols()));
  CheckGain(K, static_cast<int>(K_.rows()));
  K_ = K;
}

LqrController::LqrController(Mat K, const Box& input_bounds, const Vec& u_star, bool clipped)
    : GainController(std::move(K), input_bounds.dim()),
      lo_(clipped ? Vec(input_bounds.lo - u_star)
                  : Vec::Constant(input_bounds.dim(), -std::numeric_limits<double>::infinity())),
      hi_(clipped ? Vec(input_bounds.hi - u_star)
                  : Vec::Constant(input_bounds.dim(), std::numeric_limits<double>::infinity())),
      clipped_(clipped) {}

void LqrController::Shape(int i, double z, double& u, double& slope) const {
  u = Clip(z, lo_[i], hi_[i]);
  slope = (z < lo_[i] || z > hi_[i]) ? 0.0 : 1.0;
}

void LqrController::Compute(const double* ds, double, const double*, double* u_tilde,
                            ControlPartials* partials) const {
  ComputeGainLaw(K_, ds, u_tilde, partials,
                 [this](int i, double u) { return Clip(u, lo_[i], hi_[i]); });
}

void LqrController::ComputeAD(const ADScalar* ds, const ADScalar&, const ADScalar*,
                              ADScalar* u_tilde) const {
  ComputeGainLaw(K_, ds, u_tilde, nullptr,
                 [this](int i, const ADScalar& u) { return Clip(u, lo_[i], hi_[i]); });
}

TanhLqrController::TanhLqrController(Mat K, Vec u_amp, const Box& input_bounds, const Vec& u_star)
    : GainController(std::move(K), input_bounds.dim()), u_amp_(std::move(u_amp)) {
  const int m = input_bounds.dim();
  const Vec room = (input_bounds.hi - u_star).cwiseMin(u_star - input_bounds.lo);
  if (u_amp_.size() == 0) u_amp_ = room;
  CheckInputVector("tanh-LQR u_amp", u_amp_, m, true);
  for (int i = 0; i < m; ++i)
    if (u_amp_[i] > room[i] * (1.0 + 1e-12))
      throw InputError(StrCat("tanh-LQR u_amp[", i, "] = ", u_amp_[i],
                              " would leave the input bounds; at most ", room[i]));
}

void TanhLqrController::Compute(const double* ds, double, const double*, double* u_tilde,
                                ControlPartials* partials) const {
  ComputeGainLaw(K_, ds, u_tilde, partials,
                 [this](int i, double u) { return u_amp_[i] * std::tanh(u); });
}

void TanhLqrController::Shape(int i, double z, double& u, double& slope) const {
  const double t = std::tanh(z);
  u = u_amp_[i] * t;
  slope = u_amp_[i] * (1.0 - t * t);
}

void TanhLqrController::ComputeAD(const ADScalar* ds, const ADScalar&, const ADScalar*,
                                  ADScalar* u_tilde) const {
  using std::tanh;
  ComputeGainLaw(K_, ds, u_tilde, nullptr,
                 [this](int i, const ADScalar& u) { return ADScalar(u_amp_[i] * tanh(u)); });
}

bool LqrController::ComputeBox(const IntervalJet* ds, IntervalJet* u_tilde) const {
  ComputeGainLaw(K_, ds, u_tilde, nullptr,
                 [this](int i, const IntervalJet& u) { return Clip(u, lo_[i], hi_[i]); });
  return true;
}

bool TanhLqrController::ComputeBox(const IntervalJet* ds, IntervalJet* u_tilde) const {
  ComputeGainLaw(K_, ds, u_tilde, nullptr,
                 [this](int i, const IntervalJet& u) { return u_amp_[i] * tanh(u); });
  return true;
}

void ZeroController::Compute(const double*, double, const double*, double* u_tilde,
                             ControlPartials* partials) const {
  for (int k = 0; k < m_; ++k) u_tilde[k] = 0.0;
  if (partials) {
    partials->du_da.setZero(m_);
    partials->du_dc.setZero(m_, m_);
  }
}

void ZeroController::ComputeAD(const ADScalar* ds, const ADScalar&, const ADScalar*,
                               ADScalar* u_tilde) const {
  for (int k = 0; k < m_; ++k) u_tilde[k] = ConstantLike(ds[0], 0.0);
}

bool ZeroController::ComputeBox(const IntervalJet*, IntervalJet* u_tilde) const {
  for (int k = 0; k < m_; ++k) u_tilde[k] = IntervalJet(0.0);
  return true;
}

}  // namespace lyap
