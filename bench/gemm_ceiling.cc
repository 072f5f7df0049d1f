// The GEMM ceiling of the training passes' shapes on this machine: W (K x K) times a block of
// K x C columns, as one Mlp layer multiplies a block of points and their tangents, in float and
// double, on 1 thread and on every core (one independent block per thread, as the loss runs).
// GFLOP/s count the GEMM's 2 K^2 C flops only. Median of 5 runs of ~0.5 s each.
// Usage: gemm_ceiling [K] [C]   (default 32 and 1536 = 3 x 512: a 2-state block of 512 points)
#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

namespace {

template <typename Scalar>
double GflopsPerSecond(int K, int C, int threads) {
  using M = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  const int reps = std::max(1, static_cast<int>(2e9 / (2.0 * K * K * C)));
  std::vector<double> runs;
  for (int run = 0; run < 5; ++run) {
    const auto start = std::chrono::steady_clock::now();
#pragma omp parallel num_threads(threads)
    {
      const M W = M::Random(K, K), X = M::Random(K, C);
      M Y = M::Zero(K, C);
      for (int r = 0; r < reps; ++r) Y.noalias() += W * X;
      if (Y(0, 0) == Scalar(12345)) std::printf(" ");  // keeps Y alive
    }
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    runs.push_back(2.0 * K * K * C * reps * threads / s / 1e9);
  }
  std::sort(runs.begin(), runs.end());
  return runs[2];
}

}  // namespace

int main(int argc, char** argv) {
  const int K = argc > 1 ? std::atoi(argv[1]) : 32;
  const int C = argc > 2 ? std::atoi(argv[2]) : 1536;
  Eigen::setNbThreads(1);
  const int cores = omp_get_max_threads();
  std::printf("GEMM (%d x %d) x (%d x %d), GFLOP/s, median of 5\n", K, K, K, C);
  std::printf("| threads | float | double |\n|---|---|---|\n");
  for (int t : {1, cores})
    std::printf("| %d | %.1f | %.1f |\n", t, GflopsPerSecond<float>(K, C, t),
                GflopsPerSecond<double>(K, C, t));
  return 0;
}
