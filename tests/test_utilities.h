#pragma once
// Shared test systems and helpers (Drake's test_utilities/).
#include <cmath>
#include <cstdlib>
#include <functional>
#include <random>

#include "core/clf/quadratic_clf.h"
#include "core/clf/sos_clf.h"
#include "core/control/controller.h"
#include "core/math/riccati.h"
#include "core/model/model.h"
#include "core/systems/problem.h"
#include "core/systems/system.h"
#include "core/systems/system_registry.h"

namespace lyap::testing {

// Sets LYAP_MEMORY_LIMIT (core/base/memory.h) for the scope, then unsets it.
class ScopedMemoryLimit {
 public:
  explicit ScopedMemoryLimit(const char* bytes) { ::setenv("LYAP_MEMORY_LIMIT", bytes, 1); }
  ~ScopedMemoryLimit() { ::unsetenv("LYAP_MEMORY_LIMIT"); }
  ScopedMemoryLimit(const ScopedMemoryLimit&) = delete;
  ScopedMemoryLimit& operator=(const ScopedMemoryLimit&) = delete;
};

// A test system with n states x0, x1, ... and m inputs, s* = 0, u* = 0,
// Omega = [-box, box]^n, |u_i| <= u_bound: Derived adds name() and Dynamics.
template <typename Derived>
class CubeTestSystem : public ControlAffineSystemT<Derived> {
 public:
  CubeTestSystem(int n, int m, double box, double u_bound)
      : n_(n), m_(m), box_(box), u_bound_(u_bound) {}
  int state_dim() const override { return n_; }
  int input_dim() const override { return m_; }
  std::vector<std::string> state_names() const override {
    std::vector<std::string> names;
    for (int i = 0; i < n_; ++i) names.push_back("x" + std::to_string(i));
    return names;
  }
  ParameterValues parameters() const override { return {}; }
  Vec equilibrium_state() const override { return Vec::Zero(n_); }
  Vec equilibrium_input() const override { return Vec::Zero(m_); }
  Box default_domain() const override {
    return {Vec::Constant(n_, -box_), Vec::Constant(n_, box_)};
  }
  Box default_input_bounds() const override {
    return {Vec::Constant(m_, -u_bound_), Vec::Constant(m_, u_bound_)};
  }

 private:
  int n_, m_;
  double box_, u_bound_;
};

// s' = A s + B u: the linear system whose quadratic CLFs are known exactly.
class LinearSystem final : public CubeTestSystem<LinearSystem> {
 public:
  LinearSystem(Mat A, Mat B, double box = 1.0, double u_bound = 100.0)
      : CubeTestSystem(static_cast<int>(A.rows()), static_cast<int>(B.cols()), box, u_bound),
        A_(std::move(A)),
        B_(std::move(B)) {}
  std::string name() const override { return "linear"; }
  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    for (int i = 0; i < state_dim(); ++i) {
      f[i] = T(0.0);
      for (int j = 0; j < state_dim(); ++j) f[i] += A_(i, j) * s[j];
      for (int k = 0; k < input_dim(); ++k) g[i + k * state_dim()] = T(B_(i, k));
    }
  }

 private:
  Mat A_, B_;
};

// The unstable linear system s' = [0 1; 2 -1] s + [0; 1] u on [-1, 1]^2 with its LQR gain
// (Q = I, R = 1) and the Riccati CLF: V' = -s^T (Q + K^T R K) s < 0, a known-good certificate.
inline Model LinearLqrModel() {
  Mat A(2, 2), B(2, 1);
  A << 0.0, 1.0, 2.0, -1.0;
  B << 0.0, 1.0;
  Problem p = Problem::Default(std::make_shared<LinearSystem>(A, B, 1.0, 1e3));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  return Model(p, std::make_unique<QuadraticClf>(lqr.P, p.s_star),
               std::make_unique<LqrController>(lqr.K, p.input_bounds, p.u_star));
}
// Two decoupled double integrators, s = (x_1, x_2, v_1, v_2), x' = v, v' = u, on [-1, 1]^4
// with |u_i| <= 1000 (never reached), their LQR gain (Q = I, R = I) and Riccati CLF: V' < 0
// everywhere, and the largest level inside the box is min_i 1 / (P^-1)_ii.
inline Model DoubleIntegratorPairLqrModel() {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = 1.0;
  Problem p = Problem::Default(std::make_shared<LinearSystem>(A, B, 1.0, 1e3));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(4, 4), Mat::Identity(2, 2));
  return Model(p, std::make_unique<QuadraticClf>(lqr.P, p.s_star),
               std::make_unique<LqrController>(lqr.K, p.input_bounds, p.u_star));
}
inline const Mat& RiccatiP(const Model& m) { return static_cast<const QuadraticClf&>(*m.clf).P(); }

// Central difference of a scalar function along e_j, step h.
inline double CentralDifference(const std::function<double(const Vec&)>& F, const Vec& x, int j,
                                double h) {
  Vec xp = x, xm = x;
  xp[j] += h;
  xm[j] -= h;
  return (F(xp) - F(xm)) / (2.0 * h);
}

inline Vec RandomPoint(const Box& box, std::mt19937_64& rng) {
  Vec s(box.dim());
  for (int i = 0; i < box.dim(); ++i)
    s[i] = std::uniform_real_distribution<double>(box.lo[i], box.hi[i])(rng);
  return s;
}

// `count` uniform points of a box (columns), reproducible from the seed.
inline Mat RandomPoints(const Box& box, int count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  Mat S(box.dim(), count);
  for (int c = 0; c < count; ++c) S.col(c) = RandomPoint(box, rng);
  return S;
}

// A built-in system at its defaults with a random SOS CLF (tanh, the given widths) and the
// paper's CLF controller (q1 = 2, q2 = 1000 on every input).
struct SosClfCase {
  Problem problem;
  SosClf clf;
  ClfBoundedController controller;
};
// q1: the CLF controller's margin inside the input bounds (the paper's 2; less where the
// bounds are tighter, e.g. hcw's |u_i| <= 1).
inline SosClfCase MakeSosClfCase(const std::string& system, uint64_t seed, std::vector<int> hidden,
                                 int output_dim, double q1 = 2.0) {
  Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create(system, {}));
  SosClfOptions o;
  o.hidden = std::move(hidden);
  o.output_dim = output_dim;
  ClfControllerOptions c;
  c.q1 = Vec::Constant(p.m(), q1);
  c.q2 = Vec::Constant(p.m(), 1000.0);
  SosClf clf = SosClf::Random(o, p.s_star, seed);
  ClfBoundedController u(c, p.input_bounds, p.u_star);
  return {std::move(p), std::move(clf), std::move(u)};
}

// V and grad V of a CLF at one point.
inline double EvaluateV(const Clf& clf, const Vec& s, Vec* grad = nullptr) {
  auto ws = clf.CreateWorkspace(1);
  Vec V(1);
  Mat G(s.size(), 1);
  clf.Evaluate(s, V, G, *ws);
  if (grad) *grad = G.col(0);
  return V[0];
}

}  // namespace lyap::testing

namespace lyap::testing {

// s' = -s + beta exp(-|s - c|^2 / w^2) s + e_n u in n = c.size() dimensions on [-1, 1]^n,
// |u| <= 1: V = |s|^2 decreases everywhere except in a narrow bump of width w around c, where
// beta > 1 makes V' > 0: a planted violation that a coarse grid can miss.
class BumpSystem final : public CubeTestSystem<BumpSystem> {
 public:
  BumpSystem(Vec center, double width, double beta)
      : CubeTestSystem(static_cast<int>(center.size()), 1, 1.0, 1.0),
        c_(std::move(center)),
        w_(width),
        beta_(beta) {}
  std::string name() const override { return "bump"; }
  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    using std::exp;
    const int n = state_dim();
    T r2 = T(0.0);
    for (int i = 0; i < n; ++i) r2 += (s[i] - c_[i]) * (s[i] - c_[i]);
    const T bump = beta_ * exp(-r2 / (w_ * w_));
    for (int i = 0; i < n; ++i) {
      f[i] = -s[i] + bump * s[i];
      g[i] = T(i == n - 1 ? 1.0 : 0.0);
    }
  }

 private:
  Vec c_;
  double w_, beta_;
};

}  // namespace lyap::testing

namespace lyap::testing {

// Parrilo's example (a classic example of SOS programming): x' = -x + y, y' = 0.1 x - 2 y - x^2 -
// 0.1 x^3, autonomous (g = 0). With V = x^2 + y^2 the largest level on which V' < 0 is gamma
// = 2.66673^2.
class ParriloSystem final : public CubeTestSystem<ParriloSystem> {
 public:
  ParriloSystem() : CubeTestSystem(2, 1, 4.0, 1.0) {}
  std::string name() const override { return "parrilo"; }
  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    f[0] = -s[0] + s[1];
    f[1] = 0.1 * s[0] - 2.0 * s[1] - s[0] * s[0] - 0.1 * s[0] * s[0] * s[0];
    g[0] = T(0.0);
    g[1] = T(0.0);
  }
};

}  // namespace lyap::testing
