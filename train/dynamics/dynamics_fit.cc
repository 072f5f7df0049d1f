#include "train/dynamics/dynamics_fit.h"

#include <omp.h>

#include <chrono>
#include <cmath>
#include <random>

#include "core/base/error.h"
#include "core/base/threads.h"
#include "core/io/json_reader.h"
#include "core/math/random_points.h"
#include "train/optim/adam.h"

namespace lyap {

void DynamicsFitOptions::Validate() const {
  if (hidden.empty()) throw InputError("dynamics_hidden needs at least one width");
  for (int w : hidden)
    if (w < 1) throw InputError(StrCat("dynamics_hidden: width ", w, " must be >= 1"));
  if (samples < 16) throw InputError(StrCat("dynamics_samples = ", samples, " must be >= 16"));
  if (test_samples < 1)
    throw InputError(StrCat("dynamics_test_samples = ", test_samples, " must be >= 1"));
  if (iterations < 1)
    throw InputError(StrCat("dynamics_iterations = ", iterations, " must be >= 1"));
  if (!(lr > 0.0) || !std::isfinite(lr))
    throw InputError(StrCat("dynamics_lr = ", lr, " must be positive"));
  if (fine_iterations < 0)
    throw InputError(StrCat("dynamics_fine_iterations = ", fine_iterations, " must be >= 0"));
  if (!(fine_lr > 0.0) || !std::isfinite(fine_lr))
    throw InputError(StrCat("dynamics_fine_lr = ", fine_lr, " must be positive"));
  if (!(margin >= 0.0) || !std::isfinite(margin))
    throw InputError(StrCat("dynamics_margin = ", margin, " must be >= 0"));
  if (!(noise >= 0.0) || !std::isfinite(noise))
    throw InputError(StrCat("dynamics_noise = ", noise, " must be >= 0"));
}

nlohmann::json ToJson(const DynamicsFitReport& r) {
  return {{"samples", r.samples},
          {"test_samples", r.test_samples},
          {"iterations", r.iterations},
          {"sample_domain", BoxToJson(r.sample_domain)},
          {"sample_inputs", BoxToJson(r.sample_inputs)},
          {"final_loss", r.final_loss},
          {"test_rms_error", r.test_rms_error},
          {"test_max_error", r.test_max_error},
          {"test_max_drift_error", r.test_max_drift_error},
          {"test_max_input_error", r.test_max_input_error},
          {"seconds", r.seconds}};
}

namespace {

constexpr int kBlock = 512;

Box Widened(const Box& box, double margin) {
  Box out = box;
  for (int i = 0; i < box.dim(); ++i) {
    const double half = 0.5 * (box.hi[i] - box.lo[i]);
    out.lo[i] -= margin * half;
    out.hi[i] += margin * half;
  }
  return out;
}

// The system's s' = f(s) + g(s) u at every column.
Mat Derivatives(const ControlAffineSystem& sys, const Mat& S, const Mat& U, int threads) {
  const int n = sys.state_dim(), m = sys.input_dim();
  Mat Sdot(n, S.cols());
#pragma omp parallel for schedule(static) num_threads(threads)
  for (long i = 0; i < S.cols(); ++i) {
    double f[kMaxStateDim], g[kMaxStateDim * kMaxInputDim];
    sys.Evaluate(S.col(i).data(), f, g);
    for (int r = 0; r < n; ++r) {
      double v = f[r];
      for (int k = 0; k < m; ++k) v += g[r + k * n] * U(k, i);
      Sdot(r, i) = v;
    }
  }
  return Sdot;
}

template <typename Scalar>
double BlockLoss(const Mlp& A, const Mlp& G, const Vec& s_star, const Vec& u_star, const Mat& S,
                 const Mat& U, const Mat& Sdot, double scale, Vec* gradient, int threads) {
  const int n = static_cast<int>(S.rows()), m = static_cast<int>(U.rows());
  const long N = S.cols(), num_blocks = (N + kBlock - 1) / kBlock;
  const int PA = A.num_parameters(), PG = G.num_parameters();
  Vec block_loss = Vec::Zero(num_blocks);
  Mat block_gradient(gradient ? PA + PG : 0, gradient ? num_blocks : 0);
#pragma omp parallel num_threads(threads)
  {
    auto wsA = A.CreateWorkspace<Scalar>(kBlock);
    auto wsG = G.CreateWorkspace<Scalar>(kBlock);
    using MatS = typename Mlp::BlockWorkspace<Scalar>::MatS;
    MatS A_bar(n * n, kBlock), G_bar(n * m, kBlock);
#pragma omp for schedule(dynamic, 1)
    for (long blk = 0; blk < num_blocks; ++blk) {
      const long first = blk * kBlock;
      const int B = static_cast<int>(std::min<long>(kBlock, N - first));
      A.Forward(S.middleCols(first, B), wsA, /*with_jacobian=*/false);
      G.Forward(S.middleCols(first, B), wsG, /*with_jacobian=*/false);
      const auto outA = A.output(wsA);
      const auto outG = G.output(wsG);
      double loss = 0.0;
      for (int c = 0; c < B; ++c) {
        const long p = first + c;
        for (int i = 0; i < n; ++i) {
          // s'_hat = f_hat + g_hat u = A (s - s*) + G (u - u*).
          double y = 0.0;
          for (int j = 0; j < n; ++j) y += double(outA(i + j * n, c)) * (S(j, p) - s_star[j]);
          for (int k = 0; k < m; ++k) y += double(outG(i + k * n, c)) * (U(k, p) - u_star[k]);
          const double r = y - Sdot(i, p);
          loss += r * r;
          if (gradient) {
            for (int j = 0; j < n; ++j)
              A_bar(i + j * n, c) = static_cast<Scalar>(2.0 * scale * r * (S(j, p) - s_star[j]));
            for (int k = 0; k < m; ++k)
              G_bar(i + k * n, c) = static_cast<Scalar>(2.0 * scale * r * (U(k, p) - u_star[k]));
          }
        }
      }
      block_loss[blk] = loss;
      if (gradient) {
        block_gradient.col(blk).setZero();
        A.Backward(A_bar.leftCols(B), wsA, block_gradient.col(blk).head(PA));
        G.Backward(G_bar.leftCols(B), wsG, block_gradient.col(blk).tail(PG));
      }
    }
  }
  double loss = 0.0;
  if (gradient) gradient->setZero(PA + PG);
  for (long blk = 0; blk < num_blocks; ++blk) {
    loss += block_loss[blk];
    if (gradient) *gradient += block_gradient.col(blk);
  }
  return scale * loss;
}

}  // namespace

double DynamicsFitLoss(const Mlp& A, const Mlp& G, const Vec& s_star, const Vec& u_star,
                       const Mat& S, const Mat& U, const Mat& Sdot, BlockPrecision precision,
                       Vec* gradient, int threads) {
  LYAP_DEMAND(S.cols() == U.cols() && S.cols() == Sdot.cols() && S.cols() > 0);
  const double scale = 1.0 / static_cast<double>(S.cols());
  const int t = ResolveThreads(threads);
  return precision == BlockPrecision::kFloat
             ? BlockLoss<float>(A, G, s_star, u_star, S, U, Sdot, scale, gradient, t)
             : BlockLoss<double>(A, G, s_star, u_star, S, U, Sdot, scale, gradient, t);
}

LearnedDynamics FitDynamics(const Problem& problem, const DynamicsFitOptions& options,
                            uint64_t seed, int threads, const std::atomic<bool>* cancel) {
  options.Validate();
  const auto start = std::chrono::steady_clock::now();
  const ControlAffineSystem& sys = *problem.system;
  const int n = problem.n(), m = problem.m();
  LearnedDynamics out;
  DynamicsFitReport& report = out.report;
  report.samples = options.samples;
  report.test_samples = options.test_samples;
  report.iterations = options.iterations + options.fine_iterations;
  report.sample_domain = Widened(problem.domain, options.margin);
  if (!sys.DomainProblem(report.sample_domain).empty()) report.sample_domain = problem.domain;
  report.sample_inputs = Widened(problem.input_bounds, options.margin);

  // Training samples: one Halton sequence over states and inputs together, so the pairs
  // (s, u) are spread evenly in the joint box.
  Box joint{Vec(n + m), Vec(n + m)};
  joint.lo << report.sample_domain.lo, report.sample_inputs.lo;
  joint.hi << report.sample_domain.hi, report.sample_inputs.hi;
  Mat S(n, options.samples), U(m, options.samples);
  for (int64_t i = 0; i < options.samples; ++i) {
    double x[kMaxStateDim + kMaxInputDim];
    HaltonPointInBox(joint, i, x);
    for (int j = 0; j < n; ++j) S(j, i) = x[j];
    for (int k = 0; k < m; ++k) U(k, i) = x[n + k];
  }
  Mat Sdot = Derivatives(sys, S, U, ResolveThreads(threads));
  if (options.noise > 0.0) {
    std::mt19937_64 rng(seed ^ 0x5eed'd1a9ull);
    std::normal_distribution<double> N01(0.0, options.noise);
    for (long i = 0; i < Sdot.size(); ++i) Sdot.data()[i] += N01(rng);
  }

  Mlp A = Mlp::Random(n, options.hidden, n * n, Activation::kTanh, Activation::kIdentity, seed);
  Mlp G = Mlp::Random(n, options.hidden, n * m, Activation::kTanh, Activation::kIdentity,
                      seed + 0x9e37'79b9ull);
  const int PA = A.num_parameters(), PG = G.num_parameters();
  Vec theta(PA + PG);
  theta << A.parameters(), G.parameters();
  AdamOptions adam_options;
  adam_options.learning_rate = options.lr;
  Adam adam(adam_options, PA + PG);
  Vec gradient;
  for (int it = 0; it < options.iterations + options.fine_iterations; ++it) {
    if (it == options.iterations) adam.set_learning_rate(options.fine_lr);
    if (cancel && cancel->load()) throw Cancelled();
    report.final_loss = DynamicsFitLoss(A, G, problem.s_star, problem.u_star, S, U, Sdot,
                                        options.precision, &gradient, threads);
    if (!std::isfinite(report.final_loss))
      throw InputError(StrCat("the dynamics fit diverged at step ", it, " (loss ",
                              report.final_loss, "); lower dynamics_lr"));
    adam.Step(gradient, theta);
    A.set_parameters(theta.head(PA));
    G.set_parameters(theta.tail(PG));
  }
  report.final_loss = DynamicsFitLoss(A, G, problem.s_star, problem.u_star, S, U, Sdot,
                                      BlockPrecision::kDouble, nullptr, threads);
  out.system = std::make_shared<LearnedSystem>(problem.system, std::move(A), std::move(G),
                                               problem.s_star, problem.u_star);

  // Held-out errors, in double, on Omega x the input box (the region the certificate is about).
  const LearnedSystem& learned = *out.system;
  double sum_sq = 0.0, max_err = 0.0, max_drift = 0.0, max_input = 0.0;
  const uint64_t test_seed = seed ^ 0x7e57'0000'0000ull;
#pragma omp parallel for schedule(static) num_threads(ResolveThreads(threads)) \
    reduction(+ : sum_sq) reduction(max : max_err, max_drift, max_input)
  for (int64_t i = 0; i < options.test_samples; ++i) {
    double s[kMaxStateDim], u[kMaxInputDim];
    UniformPointInBox(problem.domain, test_seed, i, s);
    UniformPointInBox(problem.input_bounds, test_seed + 1, i, u);
    double f[kMaxStateDim], g[kMaxStateDim * kMaxInputDim];
    double fh[kMaxStateDim], gh[kMaxStateDim * kMaxInputDim];
    sys.Evaluate(s, f, g);
    learned.Evaluate(s, fh, gh);
    double e2 = 0.0, d2 = 0.0;
    for (int r = 0; r < n; ++r) {
      double e = fh[r] - f[r];
      d2 += e * e;
      for (int k = 0; k < m; ++k) e += (gh[r + k * n] - g[r + k * n]) * u[k];
      e2 += e * e;
    }
    for (int k = 0; k < m; ++k) {
      double c2 = 0.0;
      for (int r = 0; r < n; ++r) c2 += std::pow(gh[r + k * n] - g[r + k * n], 2);
      max_input = std::max(max_input, std::sqrt(c2));
    }
    sum_sq += e2;
    max_err = std::max(max_err, std::sqrt(e2));
    max_drift = std::max(max_drift, std::sqrt(d2));
  }
  report.test_rms_error = std::sqrt(sum_sq / static_cast<double>(options.test_samples));
  report.test_max_error = max_err;
  report.test_max_drift_error = max_drift;
  report.test_max_input_error = max_input;
  report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace lyap
