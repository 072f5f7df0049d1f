#pragma once
// The complete sound certificate: the local part near s*, rho proven on the
// boundary, and the box proof of V' < 0 on {V <= rho} ∩ Omega \ C_R, put together.
//
//   1. ProveNearEquilibrium: s* an equilibrium, V' < 0 and V > V(s*) on C_R \ {s*}.
//   2. ProveBoundaryLevel: V > rho on the boundary of Omega (rho at most the wanted level).
//   3. ProveDecrease at rho outside C_R (R from 1, or options.ball_radius when 1 fails).
//      Failed boxes that are not true counterexamples and lie where V is above V's maximum
//      over C_R lower rho below them and the proof is rerun (at most level_rounds times).
// Verdicts: "asymptotic stability" (1-3 hold: {V <= rho} ∩ Omega is forward invariant and in
// the region of attraction of s*), "ultimate bound" (2-3 hold outside C_R but 1 does not:
// trajectories from {V <= rho} reach {V <= max over C_R of V}), or "not proven".
#include <string>

#include "verify/sound/boundary_level.h"
#include "verify/sound/local_certificate.h"
#include "verify/sound/sound_verifier.h"

namespace lyap {

// What a sound certificate (or its replay) established; SoundVerdictName gives the words the
// certificate files and the terminal use.
enum class SoundVerdict {
  kAsymptoticStability,  // "asymptotic stability"
  kUltimateBound,        // "ultimate bound"
  kNotProven,            // "not proven"
  kInvalid,              // "invalid" (a replayed list that does not hold)
};
const char* SoundVerdictName(SoundVerdict verdict);

struct SoundCertificateOptions {
  double rho = 0.0;  // wanted level; <= 0: as high as the boundary allows
  SoundVerifierOptions boxes;
  BoundaryLevelOptions boundary;
  LocalCertificateOptions local;
  int level_rounds = 6;
};

struct SoundCertificate {
  SoundVerdict verdict = SoundVerdict::kNotProven;  // never kInvalid
  bool proven = false;                              // verdict == kAsymptoticStability
  double rho = 0.0;                                 // the level the statements are about
  double v_max_on_ball = 0.0;  // rigorous upper bound of V over C_R (the ultimate bound)
  LocalCertificate local;
  BoundaryLevel boundary;
  SoundVerificationSummary decrease;
  int rounds = 0;
  std::string statement;  // what was proven, in words
  double seconds = 0.0;
};

SoundCertificate CertifySound(const ClosedLoop& loop, const SoundCertificateOptions& options);

// A recorded proof checked again as a whole: the box list (ReplayProof), V > rho on the
// boundary, and the cube left to the local certificate, proven again at least as large as
// the list's ball_radius. A list with a larger cube than can be proven gives at most
// "ultimate bound".
struct CertificateReplay {
  ReplaySummary boxes;
  BoundaryLevel boundary;
  LocalCertificate local;
  bool boundary_holds = false;                    // V > rho on the boundary
  bool cube_covered = false;                      // the local certificate covers the list's cube
  SoundVerdict verdict = SoundVerdict::kInvalid;  // never kNotProven
  double seconds = 0.0;
};
CertificateReplay ReplayCertificate(const ClosedLoop& loop, double rho,
                                    const SoundVerifierOptions& boxes,
                                    const std::vector<ProofLeaf>& leaves,
                                    const SoundCertificateOptions& options = {});

}  // namespace lyap
