#include "verify/sound/sound_certificate.h"

#include <chrono>
#include <cmath>
#include <limits>

#include "core/base/error.h"

namespace lyap {

const char* SoundVerdictName(SoundVerdict verdict) {
  switch (verdict) {
    case SoundVerdict::kAsymptoticStability:
      return "asymptotic stability";
    case SoundVerdict::kUltimateBound:
      return "ultimate bound";
    case SoundVerdict::kNotProven:
      return "not proven";
    case SoundVerdict::kInvalid:
      return "invalid";
  }
  return "?";
}

namespace {

// A rigorous upper bound of V over C_R.
double MaxOfVOnCube(const ClosedLoop& loop, double R) {
  const Problem& p = loop.problem();
  Interval box[kMaxStateDim];
  for (int j = 0; j < p.n(); ++j) box[j] = Interval(p.s_star[j]) + Interval(-R, R);
  ClosedLoop::BoxTerms t;
  loop.EncloseBox(box, t);
  return t.V.hi;
}

// The boundary level runs on the decrease proof's threads, within half of what is left of its
// time limit: a bound that cannot close its gap (in six dimensions) would otherwise leave no
// time for the decrease proof, and stopping early only lowers the level.
BoundaryLevelOptions BoundaryOptions(const SoundCertificateOptions& o,
                                     std::chrono::steady_clock::time_point start) {
  BoundaryLevelOptions b = o.boundary;
  b.threads = o.boxes.threads;
  const double spent =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  b.max_seconds = std::min(b.max_seconds, std::max(0.5 * (o.boxes.max_seconds - spent), 1e-9));
  b.cancel = o.boxes.cancel;
  if (o.boxes.progress)
    b.progress = [progress = o.boxes.progress, spent](int64_t boxes, double bound, double seconds) {
      SoundProgress p;
      p.phase = SoundProgress::Phase::kBoundary;
      p.boxes = boxes;
      p.boundary_bound = bound;
      p.seconds = spent + seconds;
      progress(p);
    };
  return b;
}

// The verdict and the statement that says what was proven (with `refuted`, the refutation
// and limit notes, in front).
void State(SoundCertificate& out, double rho, double floor, double R, const std::string& refuted,
           double max_seconds) {
  const bool decrease = out.decrease.proven && rho > floor;
  if (decrease && out.local.proven) {
    out.verdict = SoundVerdict::kAsymptoticStability;
    out.proven = true;
    out.statement = StrCat(
        refuted, "Proven with outward-rounded interval arithmetic: V > ", FormatShort(rho),
        " on the boundary of Omega; V' <= -", FormatShort(out.decrease.delta),
        " on {V <= rho} outside the cube |s - s*|_inf <= ", FormatShort(R), " (",
        out.decrease.proven_leaves, " proven boxes, ", out.decrease.vdot_bound,
        "); V' < 0 and V > V(s*) on that cube "
        "minus s* (",
        out.local.method, ", ", out.local.pieces,
        " direction pieces); s* an equilibrium with u(s*) = u*. "
        "So {V <= rho} ∩ Omega is forward invariant and lies in the region of attraction of s*.");
  } else if (decrease) {
    out.verdict = SoundVerdict::kUltimateBound;
    out.statement =
        StrCat(refuted, "Proven with outward-rounded interval arithmetic: V > ", FormatShort(rho),
               " on the boundary of Omega and V' <= -", FormatShort(out.decrease.delta),
               " on {V <= rho} outside the cube |s - s*|_inf <= ", FormatShort(R),
               ". The part near s* is NOT proven (", out.local.reason,
               "), so only this holds: trajectories starting in {V <= rho} ∩ Omega "
               "stay there and reach {V <= ",
               FormatShort(out.v_max_on_ball),
               "} (V's bound over the cube) in finite time; "
               "not asymptotic stability.");
  } else {
    out.verdict = SoundVerdict::kNotProven;
    out.statement =
        StrCat(refuted, "No level could be proven: ",
               out.decrease.box_limit_reached ? "the box limit was reached. "
               : out.decrease.memory_limit_reached
                   ? "the next level of boxes would not fit in the memory left. "
               : out.decrease.time_limit_reached
                   ? StrCat("the time limit of ", FormatShort(max_seconds), " s was reached. ")
               : rho > floor
                   ? StrCat(out.decrease.failed.size(), " boxes failed at rho = ", FormatShort(rho),
                            " (", out.decrease.counterexamples,
                            " with V' >= 0 at their centre: true counterexamples). ")
                   : StrCat("the provable level does not exceed V's bound ",
                            FormatShort(out.v_max_on_ball), " over the cube around s*. "),
               out.local.proven ? "" : StrCat("Near s*: ", out.local.reason, "."));
  }
}

// "rho = X is refuted: V' = Y >= 0 at (...)." for the first true counterexample among the
// failed boxes ("" when none is one).
std::string RefutationText(const std::vector<FailedBox>& failed, double rho) {
  for (const FailedBox& f : failed)
    if (f.counterexample)
      return StrCat("rho = ", FormatShort(rho), " is refuted: V' = ", FormatShort(f.vdot_centre),
                    " >= 0 at (", FormatShort(f.centre[0]),
                    f.centre.size() > 1 ? StrCat(", ", FormatShort(f.centre[1])) : "",
                    f.centre.size() > 2 ? ", ..." : "", "). ");
  return "";
}

}  // namespace

SoundCertificate CertifySound(const ClosedLoop& loop, const SoundCertificateOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  if (!(o.rho >= 0.0) || !std::isfinite(o.rho) || o.level_rounds < 0)
    throw InputError(
        StrCat("sound certificate: rho = ", o.rho, " must be finite and >= 0, level_rounds >= 0"));
  o.boxes.Validate();
  SoundCertificate out;
  out.local = ProveNearEquilibrium(loop, o.local);
  SoundVerifierOptions boxes = o.boxes;
  if (out.local.proven) boxes.ball_radius = out.local.radius;
  out.v_max_on_ball = MaxOfVOnCube(loop, boxes.ball_radius);
  out.boundary = ProveBoundaryLevel(loop, o.rho, BoundaryOptions(o, start));
  double rho = out.boundary.rho;
  std::string refuted;
  // Levels must exceed V over the cube unless the cube itself is proven (then V(s*) suffices).
  const double floor = out.local.proven ? loop.VAtEquilibrium() : out.v_max_on_ball;
  if (rho > floor) {
    for (out.rounds = 1;; ++out.rounds) {
      // The rounds share the time limit.
      const double spent =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      boxes.max_seconds = std::max(o.boxes.max_seconds - spent, 1e-9);
      out.decrease = ProveDecrease(loop, rho, boxes);
      if (out.decrease.proven || out.decrease.box_limit_reached ||
          out.decrease.time_limit_reached || out.decrease.memory_limit_reached ||
          out.rounds > o.level_rounds)
        break;
      // Exclude every failed box: the next level lies below V on all of them.
      double lowest = std::numeric_limits<double>::infinity();
      for (const FailedBox& f : out.decrease.failed) lowest = std::min(lowest, f.v_lo);
      if (out.decrease.counterexamples > 0 && refuted.empty())
        refuted = RefutationText(out.decrease.failed, rho);
      const double next = std::nextafter(lowest, -std::numeric_limits<double>::infinity());
      if (!(next > floor) || !(next < rho)) break;
      rho = next;
    }
  }
  out.rho = std::max(rho, 0.0);  // no level at all reads as 0, not as -1e-323
  if (out.boundary.time_limit_reached || out.boundary.box_limit_reached)
    refuted += StrCat("The boundary bound stopped at its ",
                      out.boundary.time_limit_reached ? "time" : "box",
                      " limit: rho is below what V on the boundary allows. ");
  State(out, rho, floor, boxes.ball_radius, refuted, o.boxes.max_seconds);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

CertificateReplay ReplayCertificate(const ClosedLoop& loop, double rho,
                                    const SoundVerifierOptions& boxes,
                                    const std::vector<ProofLeaf>& leaves,
                                    const SoundCertificateOptions& o) {
  const auto start = std::chrono::steady_clock::now();
  CertificateReplay out;
  out.boxes = ReplayProof(loop, rho, boxes, leaves);
  out.boundary = ProveBoundaryLevel(loop, rho, BoundaryOptions(o, start));
  out.boundary_holds = out.boundary.lower_bound > rho;
  out.local = ProveNearEquilibrium(loop, o.local);
  out.cube_covered = out.local.proven && out.local.radius >= boxes.ball_radius;
  out.verdict = !out.boxes.valid || !out.boundary_holds ? SoundVerdict::kInvalid
                : out.cube_covered                      ? SoundVerdict::kAsymptoticStability
                                                        : SoundVerdict::kUltimateBound;
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace lyap
