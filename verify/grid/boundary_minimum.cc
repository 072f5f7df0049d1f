#include "verify/grid/boundary_minimum.h"

#include <nlopt.hpp>

#include <algorithm>
#include <exception>
#include <vector>

namespace lyap {

namespace {

// V restricted to a face: the face's fixed coordinate is inserted around the free ones.
struct FaceObjective {
  const ClosedLoop* loop;
  int fixed;
  double value;
  int64_t evaluations = 0;
  Vec Full(const std::vector<double>& x) const {
    Vec s(x.size() + 1);
    for (int i = 0, k = 0; i < s.size(); ++i) s[i] = i == fixed ? value : x[k++];
    return s;
  }
};

double FaceV(const std::vector<double>& x, std::vector<double>& grad, void* data) {
  auto* face = static_cast<FaceObjective*>(data);
  ++face->evaluations;
  const Vec s = face->Full(x);
  Vec g(s.size());
  const double V = face->loop->VWithGradient(s.data(), g.data());
  if (!grad.empty())
    for (int i = 0, k = 0; i < s.size(); ++i)
      if (i != face->fixed) grad[k++] = g[i];
  return V;
}

}  // namespace

int FaceOf(const Box& domain, const double* s) {
  for (int i = 0; i < domain.dim(); ++i) {
    if (s[i] == domain.lo[i]) return 2 * i;
    if (s[i] == domain.hi[i]) return 2 * i + 1;
  }
  return -1;
}

Vec LocalMinimumOnFace(const ClosedLoop& loop, int face, const Vec& start,
                       const FaceSearchOptions& options, int64_t& evaluations) {
  const Box& box = loop.problem().domain;
  const int n = box.dim();
  const int fixed = face / 2;
  FaceObjective objective{&loop, fixed, face % 2 == 0 ? box.lo[fixed] : box.hi[fixed]};
  if (n == 1) return objective.Full({});  // a face of a 1-D box is a point
  nlopt::opt opt(nlopt::LD_SLSQP, n - 1);
  std::vector<double> lo, hi, x;
  for (int d = 0; d < n; ++d)
    if (d != fixed) lo.push_back(box.lo[d]), hi.push_back(box.hi[d]), x.push_back(start[d]);
  opt.set_lower_bounds(lo);
  opt.set_upper_bounds(hi);
  opt.set_min_objective(FaceV, &objective);
  opt.set_xtol_rel(options.xtol_rel);
  opt.set_maxeval(options.max_evaluations);
  double f = 0.0;
  try {
    opt.optimize(x, f);
  } catch (const std::exception&) {
    // roundoff_limited and friends: x holds the best point NLopt reached.
  }
  evaluations += objective.evaluations;
  for (size_t d = 0; d < x.size(); ++d) x[d] = std::clamp(x[d], lo[d], hi[d]);
  return objective.Full(x);
}

}  // namespace lyap
