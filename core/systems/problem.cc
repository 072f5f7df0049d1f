#include "core/systems/problem.h"

#include <cmath>

#include "core/base/error.h"

namespace lyap {

Problem Problem::Default(std::shared_ptr<const ControlAffineSystem> system) {
  Problem p;
  p.domain = system->default_domain();
  p.input_bounds = system->default_input_bounds();
  p.s_star = system->equilibrium_state();
  p.u_star = system->equilibrium_input();
  p.system = std::move(system);
  p.Validate();
  return p;
}

namespace {

std::string Format(const Vec& v) {
  std::string out = "(";
  for (int i = 0; i < v.size(); ++i) out += (i ? ", " : "") + StrCat(v[i]);
  return out + ")";
}

}  // namespace

void Problem::Validate() const {
  if (!system) throw InputError("problem has no system");
  const int n = system->state_dim(), m = system->input_dim();
  if (n < 1 || n > kMaxStateDim || m < 1 || m > kMaxInputDim)
    throw InputError(StrCat("system '", system->name(), "' has state dimension ", n,
                            " and input dimension ", m, "; lyap supports 1..", kMaxStateDim,
                            " and 1..", kMaxInputDim));
  domain.Validate("domain", n);
  input_bounds.Validate("input bounds", m);
  if (s_star.size() != n || !s_star.allFinite())
    throw InputError(StrCat("s* must have ", n, " finite entries"));
  if (u_star.size() != m || !u_star.allFinite())
    throw InputError(StrCat("u* must have ", m, " finite entries"));
  if (!domain.ContainsInInterior(s_star))
    throw InputError(StrCat("the domain [", Format(domain.lo), ", ", Format(domain.hi),
                            "] does not contain the equilibrium s* = ", Format(s_star),
                            " in its interior"));
  if (!input_bounds.ContainsInInterior(u_star))
    throw InputError(StrCat("the input bounds [", Format(input_bounds.lo), ", ",
                            Format(input_bounds.hi),
                            "] exclude the equilibrium input u* = ", Format(u_star)));
  if (const std::string why = system->DomainProblem(domain); !why.empty())
    throw InputError("invalid domain for '" + system->name() + "': " + why);
  Vec f(n), xdot(n);
  Mat g(n, m);
  system->Evaluate(s_star.data(), f.data(), g.data());
  xdot = f + g * u_star;
  if (!xdot.allFinite() || xdot.norm() > 1e-9 * (1.0 + f.norm()))
    throw InputError(StrCat("s* = ", Format(s_star), " with u* = ", Format(u_star),
                            " is not an equilibrium: f + g u* = ", Format(xdot)));
  // Sample Omega on a grid of up to 21 points a side and at most ~2e4 points in all (a model
  // is read often: by every command and, under instrumentation, by the fuzzer).
  const int per_side = std::max(2, std::min(21, static_cast<int>(std::pow(2e4, 1.0 / n))));
  long total = 1;
  for (int i = 0; i < n; ++i) total *= per_side;
  Vec s(n);
  for (long idx = 0; idx < total; ++idx) {
    long rest = idx;
    for (int i = 0; i < n; ++i) {
      const int k = static_cast<int>(rest % per_side);
      rest /= per_side;
      s[i] = domain.lo[i] + (domain.hi[i] - domain.lo[i]) * k / (per_side - 1);
    }
    system->Evaluate(s.data(), f.data(), g.data());
    if (!f.allFinite() || !g.allFinite() || f.cwiseAbs().maxCoeff() > 1e12)
      throw InputError(StrCat("the dynamics of '", system->name(), "' are not finite at s = ",
                              Format(s), " inside the domain (a singularity of the model?)"));
  }
}

}  // namespace lyap
