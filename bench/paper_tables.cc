#include "bench/paper_tables.h"

#include <tuple>
#include <vector>

namespace lyap::bench {

namespace {

struct Row {
  const char* system;
  const char* method;
  bool shaping;
  PaperFigures figures;
};

constexpr std::nullopt_t none = std::nullopt;

const std::vector<Row>& Rows() {
  static const std::vector<Row> rows = {
      // Pendulum (Table III; Table II for the times of ours, ulc, nlc, lsnnc).
      {"pendulum", "ours", false, {90.0, 4.22, 2.54, false, 170.84, 523.76}},
      {"pendulum", "ours", true, {98.67, 31.32, 3.47, false, 148.81, 364.58}},
      {"pendulum", "ours-t", false, {90.0, 14.28, 4.06, false, none, none}},
      {"pendulum", "ours-t", true, {99.33, 17.75, 3.13, false, none, none}},
      {"pendulum", "ours-l", false, {none, none, none, true, none, none}},
      {"pendulum", "ours-l", true, {none, none, none, true, none, none}},
      {"pendulum", "ulc", false, {12.0, 1.70, 1.25, false, 190.31, 614.37}},
      {"pendulum", "ulc", true, {36.66, 11.33, 8.01, false, 120.74, 317.04}},
      {"pendulum", "nlc", false, {54.67, 6.84, 2.86, false, 42.80, 142.59}},
      {"pendulum", "nlc", true, {89.33, 15.59, 4.16, false, 15.25, 32.56}},
      {"pendulum", "lsnnc", false, {69.33, 30.78, 8.27, false, 5496.81, 15236.45}},
      {"pendulum", "lqr", false, {none, 6.86, none, false, none, none}},
      // Path following.
      {"path_following", "ours", false, {55.56, 1.36, 0.40, false, 90.87, 252.40}},
      {"path_following", "ours", true, {96.67, 1.35, 0.23, false, 93.91, 227.99}},
      {"path_following", "ours-t", false, {100.0, 0.91, 0.09, false, none, none}},
      {"path_following", "ours-t", true, {97.77, 1.18, 0.20, false, none, none}},
      {"path_following", "ours-l", false, {88.89, 0.76, 0.17, false, none, none}},
      {"path_following", "ours-l", true, {87.78, 0.92, 0.28, false, none, none}},
      {"path_following", "ulc", false, {44.44, 0.79, 0.14, false, 574.88, 642.27}},
      {"path_following", "ulc", true, {43.33, 0.93, 0.33, false, 520.62, 615.35}},
      {"path_following", "nlc", false, {none, none, none, true, none, none}},
      {"path_following", "nlc", true, {none, none, none, true, none, none}},
      {"path_following", "lsnnc", false, {28.89, 0.81, 0.11, false, 10778.37, 21723.58}},
      {"path_following", "lqr", false, {none, none, none, true, none, none}},
  };
  return rows;
}

}  // namespace

std::optional<PaperFigures> PaperFiguresFor(const std::string& system, const std::string& method,
                                            bool shaping) {
  for (const Row& r : Rows())
    if (r.system == system && r.method == method && r.shaping == shaping) return r.figures;
  return std::nullopt;
}

}  // namespace lyap::bench
