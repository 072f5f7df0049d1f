// The sound verifier's box prover: a known-good certificate is proven,
// a planted violation comes back as failed boxes whose centres violate, and Parrilo's level
// gamma is proven from below and refuted from above.
#include "verify/sound/sound_verifier.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>

#include "core/base/error.h"
#include "core/clf/quadratic_clf.h"
#include "core/clf/sos_clf.h"
#include "core/math/riccati.h"
#include "core/systems/system_registry.h"
#include "tests/test_utilities.h"
#include "verify/sound/sound_certificate.h"
#include "verify/sound/structured_sup.h"

namespace lyap {
namespace {

// s' = A s + B u on [-1, 1]^n, |u_i| <= u_bound, with its Riccati CLF (Q = I, R = I) and
// the CLF controller (q1 on every input, q2 = 100).
struct RiccatiClfCase {
  RiccatiClfCase(const Mat& A, const Mat& B, double u_bound, double q1)
      : p(Problem::Default(std::make_shared<testing::LinearSystem>(A, B, 1.0, u_bound))),
        lqr(DesignLqr(p, Mat::Identity(A.rows(), A.rows()), Mat::Identity(B.cols(), B.cols()))),
        clf(lqr.P, p.s_star),
        u(Options(q1, static_cast<int>(B.cols())), p.input_bounds, p.u_star) {}
  static ClfControllerOptions Options(double q1, int m) {
    ClfControllerOptions o;
    o.q1 = Vec::Constant(m, q1);
    o.q2 = Vec::Constant(m, 100.0);
    return o;
  }
  ClosedLoop loop() const { return ClosedLoop(p, clf, u); }
  Problem p;
  LqrDesign lqr;
  QuadraticClf clf;
  ClfBoundedController u;
};

ClfBoundedController ClfController(const Problem& p, double q1) {
  ClfControllerOptions o;
  o.q1 = Vec::Constant(1, q1);
  o.q2 = Vec::Constant(1, 1000.0);
  return ClfBoundedController(o, p.input_bounds, p.u_star);
}

TEST(SoundVerifierTest, ProvesTheRiccatiClfOfThePendulum) {
  const Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("pendulum", {}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  const QuadraticClf clf(lqr.P, p.s_star);
  const ClfBoundedController u = ClfController(p, 2.0);
  const ClosedLoop loop(p, clf, u);
  SoundVerifierOptions o;
  o.ball_radius = 0.05;
  const SoundVerificationSummary s = ProveDecrease(loop, 2.0, o);
  EXPECT_TRUE(s.proven) << s.failed.size() << " failed, " << s.boxes << " boxes";
  EXPECT_GT(s.delta, 0.0);
  EXPECT_GT(s.proven_leaves, 0);
  EXPECT_GT(s.outside_leaves, 0);
  EXPECT_EQ(s.counterexamples, 0);
  EXPECT_THROW(ProveDecrease(loop, 0.0, o), InputError);
  // A raised cancel flag stops the proof (SIGINT during `lyap train`'s quick check).
  const std::atomic<bool> cancelled{true};
  SoundVerifierOptions stopped = o;
  stopped.cancel = &cancelled;
  EXPECT_THROW(ProveDecrease(loop, 2.0, stopped), Cancelled);
  // Progress comes after every depth; a time limit stops the proof, unproven, and says so.
  std::vector<SoundProgress> reports;
  SoundVerifierOptions watched = o;
  watched.progress = [&](const SoundProgress& r) { reports.push_back(r); };
  watched.open_boxes = 5;
  const SoundVerificationSummary w = ProveDecrease(loop, 2.0, watched);
  ASSERT_FALSE(reports.empty());
  EXPECT_EQ(reports.back().boxes, w.boxes);
  for (size_t i = 0; i < reports.size(); ++i) EXPECT_EQ(reports[i].depth, static_cast<int>(i));
  // Every completed depth's boxes are kept, in order; they add up to the boxes evaluated.
  ASSERT_EQ(w.level_boxes.size(), reports.size());
  int64_t summed = 0;
  for (size_t i = 0; i < reports.size(); ++i) {
    EXPECT_EQ(w.level_boxes[i], reports[i].level_boxes);
    summed += w.level_boxes[i];
  }
  EXPECT_EQ(summed, w.boxes);
  EXPECT_EQ(LevelGrowthText(w), "");  // it ran to its end: no growth to report
  // Stopped by the box limit before a depth: the depths before it are reported, with the
  // growth of the last one.
  ASSERT_GE(w.level_boxes.size(), 4u);
  SoundVerifierOptions capped = o;
  capped.max_boxes = w.level_boxes[0] + w.level_boxes[1] + w.level_boxes[2];
  capped.open_boxes = 5;
  const SoundVerificationSummary b = ProveDecrease(loop, 2.0, capped);
  EXPECT_TRUE(b.box_limit_reached);
  // A sample of the boxes of depth 3, all still open: at most 5, spread over them, each inside
  // Omega with V and V' at its centre; a proof that ran to its end has none.
  const size_t open = static_cast<size_t>(w.level_boxes[3]);
  const size_t stride = (open + 4) / 5;
  EXPECT_EQ(b.open.size(), (open + stride - 1) / stride);
  EXPECT_LE(b.open.size(), 5u);
  for (const OpenBox& box : b.open) {
    EXPECT_TRUE((box.lo.array() < box.hi.array()).all());
    EXPECT_TRUE(p.domain.Contains(box.lo) && p.domain.Contains(box.hi));
    const Vec centre = 0.5 * (box.lo + box.hi);
    EXPECT_DOUBLE_EQ(box.v_centre, testing::EvaluateV(clf, centre));
  }
  EXPECT_TRUE(w.open.empty());
  EXPECT_EQ(b.level_boxes, std::vector<int64_t>(w.level_boxes.begin(), w.level_boxes.begin() + 3));
  const double percent = std::round(100.0 * w.level_boxes[2] / w.level_boxes[1]);
  EXPECT_EQ(LevelGrowthText(b),
            StrCat("boxes per depth at the stop: ", w.level_boxes[1], " at depth 1, then ",
                   w.level_boxes[2], " (x", FormatShort(percent / 100.0), ")"));
  capped.max_boxes = w.level_boxes[0];
  EXPECT_EQ(LevelGrowthText(ProveDecrease(loop, 2.0, capped)), "");
  SoundVerifierOptions hurried = o;
  hurried.max_seconds = 1e-9;
  const SoundVerificationSummary t = ProveDecrease(loop, 2.0, hurried);
  EXPECT_TRUE(t.time_limit_reached);
  EXPECT_FALSE(t.proven);
  SoundCertificateOptions co;
  co.rho = 2.0;
  co.boxes = hurried;
  const SoundCertificate c = CertifySound(loop, co);
  EXPECT_FALSE(c.proven);
  EXPECT_NE(c.statement.find("time limit"), std::string::npos) << c.statement;
  hurried.max_seconds = std::nan("");
  EXPECT_THROW(ProveDecrease(loop, 2.0, hurried), InputError);
  // With too little memory for its next level the proof stops there, unproven, and says so.
  {
    const testing::ScopedMemoryLimit small("1000");
    const SoundVerificationSummary m = ProveDecrease(loop, 2.0, o);
    EXPECT_TRUE(m.memory_limit_reached);
    EXPECT_FALSE(m.proven);
    EXPECT_LT(m.boxes, s.boxes);
    co.boxes = o;
    const SoundCertificate mc = CertifySound(loop, co);
    EXPECT_FALSE(mc.proven);
    EXPECT_NE(mc.statement.find("memory"), std::string::npos) << mc.statement;
  }
  // Without recording the leaves the proof is the same, and keeps none.
  SoundVerifierOptions unrecorded = o;
  unrecorded.record_leaves = false;
  const SoundVerificationSummary bare = ProveDecrease(loop, 2.0, unrecorded);
  EXPECT_TRUE(bare.proven);
  EXPECT_EQ(bare.boxes, s.boxes);
  EXPECT_EQ(bare.proven_leaves, s.proven_leaves);
  EXPECT_TRUE(bare.leaves.empty());
  EXPECT_EQ(static_cast<int64_t>(s.leaves.size()),
            s.proven_leaves + s.outside_leaves + s.ball_leaves);
  // The replayed leaves show the same; a leaf dropped or a verdict changed is caught.
  EXPECT_TRUE(ReplayProof(loop, 2.0, o, s.leaves).valid);
  std::vector<ProofLeaf> missing = s.leaves;
  missing.pop_back();
  EXPECT_FALSE(ReplayProof(loop, 2.0, o, missing).valid);
  std::vector<ProofLeaf> forged = s.leaves;
  for (ProofLeaf& leaf : forged)
    if (leaf.verdict == ProofLeaf::Verdict::kOutside) {
      leaf.verdict = ProofLeaf::Verdict::kProven;
      break;
    }
  EXPECT_FALSE(ReplayProof(loop, 2.0, o, forged).valid);
  // An outside leaf records V >= bound > 2 on its box; at a level above that bound the
  // replay must refuse it.
  double lowest_outside = std::numeric_limits<double>::infinity();
  for (const ProofLeaf& leaf : s.leaves)
    if (leaf.verdict == ProofLeaf::Verdict::kOutside)
      lowest_outside = std::min(lowest_outside, leaf.bound);
  ASSERT_GT(lowest_outside, 2.0);
  EXPECT_FALSE(ReplayProof(loop, lowest_outside * 1.001, o, s.leaves).valid)
      << "an outside leaf at rho = 2 is not outside at " << lowest_outside * 1.001;

  // The clipped LQR law with the same V: the generic enclosure of V'.
  const LqrController lqr_u(lqr.K, p.input_bounds, p.u_star);
  const SoundVerificationSummary l = ProveDecrease(ClosedLoop(p, clf, lqr_u), 0.5, o);
  EXPECT_TRUE(l.proven) << l.failed.size() << " failed";
  EXPECT_EQ(l.vdot_bound, "interval enclosure of V'");
}

// The m-input bound of V' (verify/sound/structured_sup.h) encloses the law as implemented at
// random points of random boxes [a] x [c_1] x [c_2], boxes across c_i = 0 and a = 0 included,
// on an asymmetric input box with u* != 0.
TEST(SoundVerifierTest, TwoInputBoundEnclosesTheLaw) {
  ClfControllerOptions o;
  o.q1 = (Vec(2) << 0.5, 0.3).finished();
  o.q2 = (Vec(2) << 1000.0, 50.0).finished();
  const Box bounds{(Vec(2) << -1.0, -2.0).finished(), (Vec(2) << 1.0, 1.5).finished()};
  const ClfBoundedController u(o, bounds, (Vec(2) << 0.1, -0.2).finished());
  std::mt19937_64 rng(17);
  std::uniform_real_distribution<double> centre(-1.0, 1.0), unit(0.0, 1.0);
  int negative_bounds = 0, negative_samples = 0;
  for (int box = 0; box < 3000; ++box) {
    const double scale = std::pow(10.0, -4.0 * unit(rng));  // widths from 1 down to 1e-4
    Interval a, c[2];
    const double a_mid = centre(rng) * scale;
    a = Interval(a_mid - scale * unit(rng), a_mid + scale * unit(rng));
    for (Interval& ci : c) {
      const double mid = centre(rng) * scale;
      ci = Interval(mid - scale * unit(rng), mid + scale * unit(rng));
    }
    const double bound = ClfVdotUpperBound(a, c, u);
    negative_bounds += bound < 0.0;
    double worst = -1e300;
    for (int k = 0; k < 50; ++k) {
      const double ap = a.lo + (a.hi - a.lo) * unit(rng);
      const double cp[2] = {c[0].lo + (c[0].hi - c[0].lo) * unit(rng),
                            c[1].lo + (c[1].hi - c[1].lo) * unit(rng)};
      double u_tilde[2];
      u.Compute(nullptr, ap, cp, u_tilde, nullptr);
      const double vdot = ap + cp[0] * u_tilde[0] + cp[1] * u_tilde[1];
      worst = std::max(worst, vdot);
      ASSERT_LE(vdot, bound) << "a in [" << a.lo << ", " << a.hi << "], c0 in [" << c[0].lo << ", "
                             << c[0].hi << "], c1 in [" << c[1].lo << ", " << c[1].hi << "]";
    }
    negative_samples += worst < 0.0;
  }
  // Not a vacuous bound: it decides more than half the boxes whose samples all decrease (991
  // of 1730 with this seed; 863 with a component-by-component bound; the rest are mostly
  // boxes across c = 0, where the prover splits).
  EXPECT_GT(negative_bounds, 0.55 * negative_samples)
      << negative_bounds << " of " << negative_samples;
  // a > 0 and no component can clip (a |c_i| / D <= 3 against a range of 4.5): the whole
  // cancellation, a |c|^2 / D, is removed at once, so V' = a eps / D - damping < 0 is decided;
  // component by component (a beta_i^2 / D_max each) a bound gives 0.6 - 0.15 - 0.2 > 0.
  {
    ClfControllerOptions wide;
    wide.q1 = Vec::Constant(2, 0.5);
    wide.q2 = Vec::Constant(2, 1000.0);
    const Box five{Vec::Constant(2, -5.0), Vec::Constant(2, 5.0)};
    const ClfBoundedController law(wide, five, Vec::Zero(2));
    const Interval a_box(0.5, 0.6), c_box[2] = {Interval(0.2, 0.4), Interval(0.2, 0.4)};
    const double bound = ClfVdotUpperBound(a_box, c_box, law);
    EXPECT_LT(bound, 0.0);
    for (int k = 0; k < 200; ++k) {
      const double ap = 0.5 + 0.1 * unit(rng),
                   cp[2] = {0.2 + 0.2 * unit(rng), 0.2 + 0.2 * unit(rng)};
      double u_tilde[2];
      law.Compute(nullptr, ap, cp, u_tilde, nullptr);
      EXPECT_LE(ap + cp[0] * u_tilde[0] + cp[1] * u_tilde[1], bound);
    }
  }
  // a < 0 everywhere: Sontag's condition makes V' negative whatever c is.
  const Interval wide_c[2] = {Interval(-1.0, 1.0), Interval(-1.0, 1.0)};
  EXPECT_LT(ClfVdotUpperBound(Interval(-2.0, -1.0), wide_c, u), 0.0);
  // The bound from a lower bound of |c| alone: at random points with a <= a_hi and |c| >=
  // norm_lo (any direction, each component of either sign) V' stays below it, and it decides
  // where every component of c may be 0 but c as a whole may not.
  int decided_by_norm = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    const Interval a(-1.0, std::pow(10.0, -3.0 * unit(rng)));
    const double norm_lo = std::pow(10.0, -4.0 + 4.0 * unit(rng));
    const double bound = ClfVdotUpperBoundByNorm(a, norm_lo, u);
    decided_by_norm += bound < 0.0;
    for (int k = 0; k < 20; ++k) {
      const double angle = 6.283185307179586 * unit(rng), r = norm_lo * (1.0 + 3.0 * unit(rng));
      const double ap = k == 0 ? a.hi : a.lo + (a.hi - a.lo) * unit(rng);
      const double cp[2] = {r * std::cos(angle), r * std::sin(angle)};
      double u_tilde[2];
      u.Compute(nullptr, ap, cp, u_tilde, nullptr);
      ASSERT_LE(ap + cp[0] * u_tilde[0] + cp[1] * u_tilde[1], bound)
          << "a_hi " << a.hi << ", |c| >= " << norm_lo;
    }
  }
  EXPECT_GT(decided_by_norm, 500);
  EXPECT_GE(ClfVdotUpperBoundByNorm(Interval(0.0, 0.5), 0.0, u), 0.0);  // no norm: undecided
}

// The slice bound (ClfVdotUpperBoundOnBox) on boxes of a real closed loop: the cart-pole (one
// input) and a 4-state, 2-input linear system, each with its Riccati CLF and the CLF law. At
// random points of random boxes, half of them centred on the switching set c = 0 where the
// rectangle [a] x [c] mixes a's values from both sides, V' of the law as implemented is below
// the bound; the bound is never above the rectangle's, and it decides boxes the rectangle
// cannot.
void ExpectSliceBoundEncloses(const ClosedLoop& loop, const ClfBoundedController& law,
                              double scale_exponent) {
  const Problem& p = loop.problem();
  const int n = p.n(), m = p.m();
  std::mt19937_64 rng(23);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int decided_by_slices = 0, decided_by_rectangle = 0;
  PointTerms t;
  StateBuffer grad(n);
  for (int box = 0; box < 1500; ++box) {
    StateBuffer centre(n);
    const double reach = std::pow(10.0, -2.0 * unit(rng));
    for (int j = 0; j < n; ++j)
      centre[j] = p.s_star[j] + reach * (unit(rng) - 0.5) * (p.domain.hi[j] - p.domain.lo[j]);
    if (box % 2 == 0)  // Newton steps onto c = 0 along the columns of g
      for (int it = 0; it < 3; ++it) {
        loop.VWithGradient(centre.data(), grad.data());
        loop.EvaluatePoint(centre.data(), grad.data(), t);
        for (int k = 0; k < m; ++k) {
          double gg = 0.0, dc = 0.0;
          for (int j = 0; j < n; ++j) gg += t.g(j, k) * t.g(j, k);
          const double h = 1e-7;
          StateBuffer e = centre;
          for (int j = 0; j < n; ++j) e[j] += h * t.g(j, k) / std::sqrt(gg);
          PointTerms te;
          StateBuffer ge(n);
          loop.VWithGradient(e.data(), ge.data());
          loop.EvaluatePoint(e.data(), ge.data(), te);
          dc = (te.c[k] - t.c[k]) / h;
          if (dc != 0.0)
            for (int j = 0; j < n; ++j) centre[j] -= t.c[k] / dc * t.g(j, k) / std::sqrt(gg);
        }
      }
    const double width = reach * std::pow(10.0, -scale_exponent * unit(rng));
    Interval b[kMaxStateDim];
    for (int j = 0; j < n; ++j) {
      const double h = 0.5 * width * (p.domain.hi[j] - p.domain.lo[j]) * (0.2 + unit(rng));
      b[j] = Interval(centre[j] - h, centre[j] + h);
    }
    ClosedLoop::BoxTerms terms;
    loop.EncloseBox(b, terms);
    const double rectangle = ClfVdotUpperBound(terms.a, terms.c, law);
    const double sliced = ClfVdotUpperBoundOnBox(terms, n, law);
    ASSERT_LE(sliced, rectangle);
    decided_by_rectangle += rectangle < 0.0;
    decided_by_slices += sliced < 0.0;
    for (int k = 0; k < 100; ++k) {
      StateBuffer s(n);
      for (int j = 0; j < n; ++j) s[j] = b[j].lo + (b[j].hi - b[j].lo) * unit(rng);
      if (k == 0) s = centre;
      loop.VWithGradient(s.data(), grad.data());
      loop.EvaluatePoint(s.data(), grad.data(), t);
      ASSERT_LE(t.V_dot, sliced) << "box " << box << ", point " << k;
    }
  }
  // Strictly more (the slice bound is never above the rectangle's, asserted per box above):
  // 1074 against 1065 boxes on the cart-pole and 1165 against 1145 on the linear system.
  EXPECT_GT(decided_by_slices, decided_by_rectangle);
}

// The planar quadrotor (6 states, 2 rotors) with its LQR CLF (Q = I, R = I) and the CLF law.
struct QuadrotorLqrCase {
  Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("quadrotor2d", {}));
  LqrDesign lqr = DesignLqr(p, Mat::Identity(6, 6), Mat::Identity(2, 2));
  QuadraticClf clf{lqr.P, p.s_star};
  ClfBoundedController u{Options(), p.input_bounds, p.u_star};
  static ClfControllerOptions Options() {
    ClfControllerOptions o;
    o.q1 = Vec::Constant(2, 0.5);
    o.q2 = Vec::Constant(2, 1000.0);
    return o;
  }
  ClosedLoop loop() const { return ClosedLoop(p, clf, u); }
  // The largest level whose ellipsoid fits Omega: min_j h_j^2 / (P^-1)_jj, h_j the half-widths.
  double InscribedLevel() const {
    const Mat P_inv = lqr.P.inverse();
    double level = std::numeric_limits<double>::infinity();
    for (int j = 0; j < p.n(); ++j)
      level = std::min(level, std::pow(0.5 * (p.domain.hi[j] - p.domain.lo[j]), 2) / P_inv(j, j));
    return level;
  }
};

// Two inputs through a lever, as on the planar quadrotor: x' = v, theta' = w, v' = theta / 2 +
// u_1 + u_2 (thrust), w' = 20 (u_1 - u_2) (torque). c_1 and c_2 each sweep a wide range
// through the lever on a small box, while c_1 + c_2 moves little.
RiccatiClfCase LeverCase() {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  A(2, 1) = 0.5;
  B << 0, 0, 0, 0, 1, 1, 20, -20;
  return RiccatiClfCase(A, B, 1.0, 0.3);
}

TEST(SoundVerifierTest, SliceBoundEnclosesTheLawOnOneAndTwoInputs) {
  const Problem cartpole = Problem::Default(SystemRegistry::WithBuiltins().Create("cartpole", {}));
  const LqrDesign lqr = DesignLqr(cartpole, Mat::Identity(4, 4), Mat::Identity(1, 1));
  const QuadraticClf clf(lqr.P, cartpole.s_star);
  const ClfBoundedController u = ClfController(cartpole, 1.0);
  ExpectSliceBoundEncloses(ClosedLoop(cartpole, clf, u), u, 3.0);

  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A << 0, 1, 0, 0, 1.5, -0.2, 0.3, 0, 0, 0, 0, 1, 0.2, 0, 2.0, -0.1;
  B << 0, 0, 1, 0.3, 0, 0, -0.2, 1;
  const RiccatiClfCase k(A, B, 5.0, 0.5);
  ExpectSliceBoundEncloses(k.loop(), k.u, 3.0);

  const RiccatiClfCase lever = LeverCase();
  ExpectSliceBoundEncloses(lever.loop(), lever.u, 3.0);
  const QuadrotorLqrCase quadrotor;
  ExpectSliceBoundEncloses(quadrotor.loop(), quadrotor.u, 3.0);
}

// On the quadrotor, c_1 and c_2 each sweep a wide range over a small box through the torque
// lever l / I, while c_1 + c_2 does not: the bound from |c|'s lower bound and the split along a
// - lambda . c where a box holds the switching set prove 0.9 of the inscribed level in 465 658
// boxes (6.3 s here); without them the prover took 965 748 (12.2 s), beyond this limit.
TEST(SoundVerifierTest, QuadrotorLqrLevelProvenAcrossTheSwitchingSet) {
  const QuadrotorLqrCase k;
  const ClosedLoop loop = k.loop();
  SoundVerifierOptions o;
  o.ball_radius = 0.01;
  o.max_boxes = 700'000;
  o.record_leaves = false;
  const SoundVerificationSummary s = ProveDecrease(loop, 0.9 * k.InscribedLevel(), o);
  EXPECT_TRUE(s.proven) << s.boxes << " boxes";
  EXPECT_EQ(s.counterexamples, 0);
  EXPECT_TRUE(s.failed.empty());
}

// The cart-pole with a quadratic prior its design chose (below) and the CLF controller.
Mat CartPolePrior() {
  Mat P(4, 4);
  P << 1.1248349763929177, 1.9992752122830064, 0.45097031525661063, 0.611844873544722,
      1.9992752122830064, 35.368699758774845, 6.190871828783486, 9.432319301034335,
      0.45097031525661063, 6.190871828783486, 2.178078517829425, 1.9613091398466884,
      0.611844873544722, 9.432319301034335, 1.9613091398466884, 3.605934533476911;
  return P;
}
struct CartPolePriorCase {
  Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("cartpole", {}));
  QuadraticClf clf{CartPolePrior(), p.s_star};
  ClfBoundedController u = ClfController(p, 1.0);
  ClosedLoop loop() const { return ClosedLoop(p, clf, u); }
};

// The prover with and without slices on a quadratic designed for the cart-pole's CLF law
// (`shape_target = clf_volume` with the earlier margins 1e-2 / 0.1 / 0.5: its prior, 9.9 % of
// Omega at level 1): its V' = a
// sits close to 0 along the switching set, where the rectangle [a] x [c] mixes a's values
// from both sides of c = 0. With slices the level is proven; without, twice the boxes
// do not prove it.
TEST(SoundVerifierTest, SlicesProveWithFewerBoxes) {
  const CartPolePriorCase k;
  const ClosedLoop loop = k.loop();
  SoundVerifierOptions o;
  o.ball_radius = 0.05;
  const double rho = 0.9;
  const SoundVerificationSummary sliced = ProveDecrease(loop, rho, o);
  EXPECT_TRUE(sliced.proven) << sliced.boxes << " boxes, " << sliced.failed.size() << " failed";
  EXPECT_EQ(sliced.counterexamples, 0);
  EXPECT_NE(sliced.vdot_bound.find("slices"), std::string::npos);
  o.slices = false;
  o.max_boxes = 2 * sliced.boxes;
  const SoundVerificationSummary rectangle = ProveDecrease(loop, rho, o);
  EXPECT_FALSE(rectangle.proven) << rectangle.boxes << " boxes against " << sliced.boxes;
  // A replay decides with slices too.
  o.slices = true;
  EXPECT_TRUE(ReplayProof(loop, rho, o, sliced.leaves).valid);
}

// The second-order forms (tried where the mean-value ones leave a box undecided) prove the
// same cart-pole level with fewer boxes, say so in the bound's description, and the proof
// replays with them; the leaves they proved are not all provable without them.
TEST(SoundVerifierTest, SecondOrderFormProvesWithFewerBoxes) {
  const CartPolePriorCase k;
  const ClosedLoop loop = k.loop();
  SoundVerifierOptions o;
  o.ball_radius = 0.05;
  const double rho = 0.9;
  const SoundVerificationSummary first = ProveDecrease(loop, rho, o);
  o.second_order = true;
  const SoundVerificationSummary second = ProveDecrease(loop, rho, o);
  ASSERT_TRUE(first.proven);
  EXPECT_TRUE(second.proven) << second.boxes << " boxes, " << second.failed.size() << " failed";
  EXPECT_EQ(second.counterexamples, 0);
  EXPECT_LT(second.boxes, first.boxes);
  EXPECT_NE(second.vdot_bound.find("second-order"), std::string::npos) << second.vdot_bound;
  EXPECT_EQ(first.vdot_bound.find("second-order"), std::string::npos) << first.vdot_bound;
  EXPECT_TRUE(ReplayProof(loop, rho, o, second.leaves).valid);
  o.second_order = false;
  EXPECT_FALSE(ReplayProof(loop, rho, o, second.leaves).valid);
}

// Two inputs through the prover: a 2-state, 2-input linear system with its Riccati CLF and the
// CLF controller: V' < 0 outside a small ball is proven on a level inside the box.
TEST(SoundVerifierTest, ProvesATwoInputClfController) {
  Mat A(2, 2);
  A << 0.0, 1.0, 2.0, -1.0;
  const RiccatiClfCase k(A, Mat::Identity(2, 2), 5.0, 0.5);
  const LqrDesign& lqr = k.lqr;
  const ClosedLoop loop = k.loop();
  SoundVerifierOptions o;
  o.ball_radius = 0.01;
  const double rho = 0.5 / lqr.P.inverse().diagonal().maxCoeff();  // well inside the box
  const SoundVerificationSummary s = ProveDecrease(loop, rho, o);
  EXPECT_TRUE(s.proven) << s.failed.size() << " failed, " << s.boxes << " boxes";
  EXPECT_EQ(s.counterexamples, 0);
  EXPECT_NE(s.vdot_bound.find("m inputs"), std::string::npos) << s.vdot_bound;
  EXPECT_TRUE(ReplayProof(loop, rho, o, s.leaves).valid);
}

// V = |s|^2 rises in a bump of the given width around `centre` (tests/test_utilities.h),
// which the controller cannot cancel within its bounds: the proof fails there, with true
// counterexamples (violating centres), every failed box within `near` of the bump.
void ExpectPlantedBumpRefuted(const Vec& centre, double width, double near,
                              bool second_order = false) {
  const int n = static_cast<int>(centre.size());
  const Problem p = Problem::Default(std::make_shared<testing::BumpSystem>(centre, width, 3.0));
  const QuadraticClf clf(Mat::Identity(n, n), p.s_star);
  const ClfBoundedController u = ClfController(p, 0.2);
  const ClosedLoop loop(p, clf, u);
  SoundVerifierOptions o;
  o.ball_radius = 0.05;
  o.min_half_width = 1e-3;
  o.second_order = second_order;
  const SoundVerificationSummary s = ProveDecrease(loop, 0.99, o);
  EXPECT_FALSE(s.proven);
  ASSERT_FALSE(s.failed.empty());
  EXPECT_GT(s.counterexamples, 0);
  for (const FailedBox& f : s.failed) EXPECT_LT((f.centre - centre).norm(), near);
}

// Two states: a bump of width 0.05 at (0.62, 0.37).
TEST(SoundVerifierTest, PlantedViolationComesBackAsFailedBoxes) {
  ExpectPlantedBumpRefuted((Vec(2) << 0.62, 0.37).finished(), 0.05, 0.2);
}

// Four states, two inputs: the double-integrator pair with its Riccati CLF and the CLF
// controller (|u_i| <= 1, so the bounds bind). The whole certificate holds: the two-input
// sector test covers a cube around s*, the boundary level is the known min_i 1 / (P^-1)_ii
// (V = s^T P s on the box's faces), V' < 0 is proven below it with halvings of one dimension
// at a time, and the proof replays. A list whose siblings halve different dimensions does
// not tile and is refused.
TEST(SoundCertificateTest, FourStateTwoInputClfControllerCertified) {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = 1.0;
  const RiccatiClfCase k(A, B, 1.0, 0.3);
  const LqrDesign& lqr = k.lqr;
  const ClosedLoop loop = k.loop();
  SoundCertificateOptions o;
  o.rho = 0.3 / lqr.P.inverse().diagonal().maxCoeff();
  const SoundCertificate c = CertifySound(loop, o);
  EXPECT_TRUE(c.local.proven) << c.local.reason;
  EXPECT_GT(c.local.radius, 0.0);
  EXPECT_NE(c.local.method.find("structured"), std::string::npos);
  EXPECT_EQ(c.verdict, SoundVerdict::kAsymptoticStability) << c.statement;
  EXPECT_EQ(c.rho, o.rho);
  EXPECT_EQ(c.decrease.initial_cells, 4);  // 4^4 = 256 cells in 4-D
  // The boundary bound: min V on the faces of [-1, 1]^4 is min_i 1 / (P^-1)_ii.
  const double exact = 1.0 / lqr.P.inverse().diagonal().maxCoeff();
  SoundCertificateOptions full;
  full.boundary.relative_gap = 1e-6;
  const BoundaryLevel b = ProveBoundaryLevel(loop, 0.0, full.boundary);
  EXPECT_LE(b.lower_bound, exact);
  EXPECT_GT(b.lower_bound, exact * (1.0 - 1e-5));
  // The thread count does not change the bound.
  BoundaryLevelOptions one = full.boundary;
  one.threads = 1;
  EXPECT_EQ(ProveBoundaryLevel(loop, 0.0, one).lower_bound, b.lower_bound);
  // Replay, and a forged list: the first leaf's sibling halves another dimension.
  SoundVerifierOptions boxes = o.boxes;
  boxes.ball_radius = c.decrease.ball_radius;
  boxes.initial_cells = c.decrease.initial_cells;
  EXPECT_TRUE(ReplayProof(loop, c.rho, boxes, c.decrease.leaves).valid);
  std::vector<ProofLeaf> forged = c.decrease.leaves;
  for (ProofLeaf& leaf : forged)
    if (!leaf.path.empty() && leaf.path.back() % 2 == 1) {
      leaf.path.back() = static_cast<char>((leaf.path.back() + 2) % 8);
      break;
    }
  const ReplaySummary r = ReplayProof(loop, c.rho, boxes, forged);
  EXPECT_FALSE(r.valid);
  EXPECT_NE(r.problem.find("tile"), std::string::npos) << r.problem;
}

// The SOS CLF with the Riccati quadratic as its prior (train/loop/trainer.cc starts V so on
// hcw): with a zero output layer V is the quadratic itself and is proven at the same level; a
// small network on top (phi's output layer at 1e-3 of its random scale) is proven there too.
TEST(SoundCertificateTest, SosClfWithQuadraticPriorCertified) {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = 1.0;
  const RiccatiClfCase k(A, B, 1.0, 0.3);
  SosClfOptions small;
  small.hidden = {4};
  small.output_dim = 2;
  for (double scale : {0.0, 1e-3}) {
    SosClf clf(SosClf::Random(small, k.p.s_star, 5).phi(), 0.0, k.p.s_star, k.lqr.P);
    clf.ScaleOutputLayer(scale);
    SoundCertificateOptions o;
    o.rho = 0.3 / k.lqr.P.inverse().diagonal().maxCoeff();
    const SoundCertificate c = CertifySound(ClosedLoop(k.p, clf, k.u), o);
    EXPECT_EQ(c.verdict, SoundVerdict::kAsymptoticStability)
        << "scale " << scale << ": " << c.statement;
    EXPECT_EQ(c.rho, o.rho);
  }
}

// The boundary level of an SOS CLF with a prior in 6-D: the prior's bound along each face's
// normal lifts every face box to at least the prior's face minimum min_i h_i^2 / (P^-1)_ii, so
// that level is proven from the first cut (3 cells a side), where the
// enclosures alone of boxes that wide are far below it.
TEST(SoundCertificateTest, BoundaryLevelStartsFromThePriorsBound) {
  Mat A = -0.5 * Mat::Identity(6, 6), B = Mat::Zero(6, 2);
  for (int i = 0; i < 3; ++i) {
    A(i, 3 + i) = 1.0;
    A(3 + i, i) = -1.0;
  }
  B(3, 0) = B(4, 1) = 1.0;
  const RiccatiClfCase k(A, B, 1.0, 0.3);
  SosClfOptions small;
  small.hidden = {8};
  small.output_dim = 3;
  SosClf clf(SosClf::Random(small, k.p.s_star, 5).phi(), 0.0, k.p.s_star, k.lqr.P);
  clf.ScaleOutputLayer(0.1);
  const ClosedLoop loop(k.p, clf, k.u);
  const double prior_level = 1.0 / k.lqr.P.inverse().diagonal().maxCoeff();  // Omega = [-1, 1]^6
  BoundaryLevelOptions o;
  o.max_boxes = 20000;
  o.relative_gap = 0.5;  // settle every box the prior's bound already lifts above the level
  const BoundaryLevel b = ProveBoundaryLevel(loop, prior_level, o);
  EXPECT_GE(b.lower_bound, prior_level * (1 - 1e-9));
  EXPECT_LE(b.lower_bound, b.upper_bound);
  EXPECT_EQ(b.boxes, 2916);  // the first cut: 12 faces of 3^5 cells
  EXPECT_FALSE(b.box_limit_reached);
}

// Six states, two inputs (the mean-value form and the local test go up to kJetMaxDim = 6):
// three damped oscillators (x_i, v_i), the first two driven by u_1 and u_2 and the third
// through x_1, with their Riccati CLF and the CLF controller (|u_i| <= 1). The whole
// certificate holds at half the known boundary level, the cube around s* by the structured
// quadratic-form test, from 2^6 cells, and the proof replays.
TEST(SoundCertificateTest, SixStateTwoInputClfControllerCertified) {
  Mat A = -0.5 * Mat::Identity(6, 6), B = Mat::Zero(6, 2);
  for (int i = 0; i < 3; ++i) {
    A(i, 3 + i) = 1.0;
    A(3 + i, i) = -1.0;
  }
  A(5, 0) = 1.0;
  B(3, 0) = B(4, 1) = 1.0;
  const RiccatiClfCase k(A, B, 1.0, 0.3);
  const ClosedLoop loop = k.loop();
  SoundCertificateOptions o;
  o.rho = 0.5 / k.lqr.P.inverse().diagonal().maxCoeff();
  const SoundCertificate c = CertifySound(loop, o);
  EXPECT_TRUE(c.local.proven) << c.local.reason;
  EXPECT_NE(c.local.method.find("structured"), std::string::npos) << c.local.method;
  EXPECT_EQ(c.verdict, SoundVerdict::kAsymptoticStability) << c.statement;
  EXPECT_EQ(c.rho, o.rho);
  EXPECT_EQ(c.decrease.initial_cells, 2);  // 2^6 = 64 cells in 6-D
  SoundVerifierOptions boxes = o.boxes;
  boxes.ball_radius = c.decrease.ball_radius;
  boxes.initial_cells = c.decrease.initial_cells;
  EXPECT_TRUE(ReplayProof(loop, c.rho, boxes, c.decrease.leaves).valid);
}

// The structured quadratic-form test cannot be fooled by a V that is no CLF: for the
// double-integrator pair, V = |s|^2 has a = 2 x . v and c = 2 v, so a > 0 = c on x . v > 0
// near v = 0, where no input helps; the Riccati CLF of the same loop is proven on a cube.
TEST(SoundCertificateTest, StructuredLocalTestRefusesANonClf) {
  Mat A = Mat::Zero(4, 4), B = Mat::Zero(4, 2);
  A(0, 2) = A(1, 3) = 1.0;
  B(2, 0) = B(3, 1) = 1.0;
  const RiccatiClfCase k(A, B, 1.0, 0.3);
  const LocalCertificate good = ProveNearEquilibrium(k.loop());
  EXPECT_TRUE(good.proven) << good.reason;
  const QuadraticClf identity(Mat::Identity(4, 4), k.p.s_star);
  const LocalCertificate bad = ProveNearEquilibrium(ClosedLoop(k.p, identity, k.u));
  EXPECT_FALSE(bad.proven);
}

// The local certificate of a law with ComputeBox in four states: the LQR law of the
// double-integrator pair with its Riccati CLF is proven on the largest cube tried by the
// quadratic-form test (no direction pieces), and with the gain zeroed (V' = 2 x . v + ...
// indefinite) it is not.
// The boundary level reports its refinement batch by batch, with bounds that only rise, and
// stops when its cancel flag is raised; the sound certificate passes both through.
TEST(SoundCertificateTest, BoundaryLevelReportsProgressAndStopsOnCancel) {
  const RiccatiClfCase c(Mat::Identity(2, 2) * -1.0, Mat::Identity(2, 2), 1.0, 0.5);
  BoundaryLevelOptions o;
  o.relative_gap = 1e-12;
  std::vector<std::pair<int64_t, double>> seen;
  o.progress = [&](int64_t boxes, double bound, double seconds) {
    EXPECT_GE(seconds, 0.0);
    seen.emplace_back(boxes, bound);
  };
  const BoundaryLevel b = ProveBoundaryLevel(c.loop(), 0.0, o);
  ASSERT_GE(seen.size(), 2u);
  for (size_t i = 1; i < seen.size(); ++i) {
    EXPECT_GT(seen[i].first, seen[i - 1].first);
    EXPECT_GE(seen[i].second, seen[i - 1].second);
  }
  EXPECT_LE(seen.back().second, b.lower_bound);
  std::atomic<bool> cancel{true};
  o.cancel = &cancel;
  EXPECT_THROW(ProveBoundaryLevel(c.loop(), 0.0, o), Cancelled);
  SoundCertificateOptions certify;
  certify.boxes.cancel = &cancel;
  EXPECT_THROW(CertifySound(c.loop(), certify), Cancelled);
}

TEST(SoundCertificateTest, QuadraticFormTestProvesTheLqrCube) {
  const Model good = testing::DoubleIntegratorPairLqrModel();
  const LocalCertificate c = ProveNearEquilibrium(good.closed_loop());
  EXPECT_TRUE(c.proven) << c.reason;
  EXPECT_EQ(c.radius, 0.1);
  EXPECT_EQ(c.pieces, 0);
  EXPECT_NE(c.method.find("quadratic-form"), std::string::npos) << c.method;
  const LqrController zero(Mat::Zero(2, 4), good.problem.input_bounds, good.problem.u_star);
  const ClosedLoop broken(good.problem, *good.clf, zero);
  const LocalCertificate b = ProveNearEquilibrium(broken);
  EXPECT_FALSE(b.proven);
}

// The quadrotor's rotation input (|g| = l / I ~ 65) with q2 = 1000 makes the structured form's
// damping weight huge on a small cube: its interval products b b^T are then wider than the
// form's margin, and the cube is proven at a useful radius only through the split of b at its
// midpoint. V: the SOS CLF with a Riccati prior and a small network on top (so that b varies
// over the cube), k = 0.
TEST(SoundCertificateTest, StiffDampingCubeProvenThroughTheMidpointSplit) {
  const Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("quadrotor2d", {}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(6, 6), Mat::Identity(2, 2));
  SosClfOptions small;
  small.hidden = {8};
  small.output_dim = 4;
  SosClf clf(SosClf::Random(small, p.s_star, 3).phi(), 0.0, p.s_star, lqr.P);
  clf.ScaleOutputLayer(0.1);
  ClfControllerOptions o;
  o.q1 = Vec::Constant(2, 0.5);
  o.q2 = Vec::Constant(2, 1000.0);
  const ClfBoundedController u(o, p.input_bounds, p.u_star);
  const LocalCertificate c = ProveNearEquilibrium(ClosedLoop(p, clf, u));
  EXPECT_TRUE(c.proven) << c.reason;
  EXPECT_NE(c.method.find("structured"), std::string::npos) << c.method;
  // The interval products alone prove this cube only down at R = 3e-6; the split at 0.03.
  EXPECT_GE(c.radius, 0.01);
}

// Four states: a bump of width 0.1 around (0.5, -0.3, 0.4, 0.2), 1e-4 of the volume.
TEST(SoundVerifierTest, PlantedViolationFoundInFourStates) {
  ExpectPlantedBumpRefuted((Vec(4) << 0.5, -0.3, 0.4, 0.2).finished(), 0.1, 0.4);
  // The second-order forms find it too (they only narrow enclosures of the same quantities).
  ExpectPlantedBumpRefuted((Vec(4) << 0.5, -0.3, 0.4, 0.2).finished(), 0.1, 0.4, true);
}

// Six states: a bump of width 0.2 around (0.5, -0.3, 0.4, 0.2, -0.4, 0.3).
TEST(SoundVerifierTest, PlantedViolationFoundInSixStates) {
  ExpectPlantedBumpRefuted((Vec(6) << 0.5, -0.3, 0.4, 0.2, -0.4, 0.3).finished(), 0.2, 0.6);
}

// Parrilo's example (autonomous, g = 0, so b = 0 and the test is a_hi < 0): V = x^2 + y^2
// decreases on {V <= gamma}, gamma = 2.66673^2, and not beyond.
TEST(SoundVerifierTest, ParriloLevelProvenBelowAndRefutedAbove) {
  const Problem p = Problem::Default(std::make_shared<testing::ParriloSystem>());
  const QuadraticClf clf(Mat::Identity(2, 2), p.s_star);
  const ClfBoundedController u = ClfController(p, 0.5);
  const ClosedLoop loop(p, clf, u);
  const double gamma = 2.66673 * 2.66673;
  SoundVerifierOptions o;
  o.ball_radius = 0.05;
  o.min_half_width = 1e-3;
  EXPECT_TRUE(ProveDecrease(loop, 0.95 * gamma, o).proven);
  const SoundVerificationSummary above = ProveDecrease(loop, 1.05 * gamma, o);
  EXPECT_FALSE(above.proven);
  EXPECT_GT(above.counterexamples, 0);
}

// x' = -x + x^3 (autonomous: g = 0, no controller), V = x^2: V' = -2 x^2 (1 - x^2) < 0
// exactly on 0 < x^2 < 1, so {x^2 <= rho} is certified for rho < 1 and refuted above.
class CubicSystem final : public testing::CubeTestSystem<CubicSystem> {
 public:
  CubicSystem() : CubeTestSystem(1, 1, 1.5, 1.0) {}
  std::string name() const override { return "cubic"; }
  template <typename T>
  void Dynamics(const T* s, T* f, T* g) const {
    f[0] = -s[0] + s[0] * s[0] * s[0];
    g[0] = T(0.0);
  }
};

TEST(SoundCertificateTest, CubicCertifiedBelowOneRefutedAbove) {
  const Problem p = Problem::Default(std::make_shared<CubicSystem>());
  const QuadraticClf clf(Mat::Identity(1, 1), p.s_star);
  const ZeroController none(1);
  const ClosedLoop loop(p, clf, none);
  SoundCertificateOptions o;
  o.rho = 0.95;
  const SoundCertificate below = CertifySound(loop, o);
  EXPECT_TRUE(below.proven) << below.statement;
  EXPECT_EQ(below.verdict, SoundVerdict::kAsymptoticStability);
  EXPECT_EQ(below.rho, 0.95);
  EXPECT_TRUE(below.local.proven);
  // Above 1: the box prover finds true counterexamples, and the certificate lowers rho below
  // them, to a level under 1, saying that the wanted level is refuted.
  SoundVerifierOptions b;
  b.min_half_width = 1e-6;
  const SoundVerificationSummary above = ProveDecrease(loop, 1.2, b);
  EXPECT_FALSE(above.proven);
  EXPECT_GT(above.counterexamples, 0);
  for (const FailedBox& f : above.failed)
    if (f.counterexample) {
      EXPECT_GE(f.centre[0] * f.centre[0], 1.0);
    }
  o.rho = 1.2;
  const SoundCertificate lowered = CertifySound(loop, o);
  EXPECT_LT(lowered.rho, 1.0);
  EXPECT_NE(lowered.statement.find("rho = 1.2 is refuted"), std::string::npos) << lowered.statement;
}

// Path following with the Riccati CLF and the CLF controller: written about u* = v it is
// certified right up to s*; the literal controller (built on the unshifted drift, u(s*) = 0)
// leaves s* off the closed loop's equilibria, and the prover finds V' > 0 next to s* on the
// strip |g^T grad V| ~ sqrt(eps), which no grid sees.
TEST(SoundCertificateTest, PathFollowingLiteralControllerRefutedNearEquilibrium) {
  const Problem p = Problem::Default(SystemRegistry::WithBuiltins().Create("path_following", {}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  const QuadraticClf clf(lqr.P, p.s_star);
  const ClfBoundedController shifted = ClfController(p, 2.0);
  SoundCertificateOptions o;
  o.rho = 0.05;
  const SoundCertificate good = CertifySound(ClosedLoop(p, clf, shifted), o);
  EXPECT_TRUE(good.proven) << good.statement;

  Problem literal = p;
  literal.u_star = Vec::Zero(1);  // the paper's regularised u1 on f itself: u(s*) = 0 != v
  const ClfBoundedController naive = ClfController(literal, 2.0);
  const ClosedLoop loop(literal, clf, naive);
  const LocalCertificate local = ProveNearEquilibrium(loop);
  EXPECT_FALSE(local.equilibrium);
  EXPECT_NE(local.reason.find("not shown to be 0"), std::string::npos) << local.reason;
  SoundVerifierOptions b;
  b.ball_radius = 1e-5;
  const SoundVerificationSummary near = ProveDecrease(loop, 0.05, b);
  EXPECT_FALSE(near.proven);
  ASSERT_GT(near.counterexamples, 0);
  for (const FailedBox& f : near.failed)
    if (f.counterexample) {
      EXPECT_LT(f.centre.norm(), 1e-2) << f.centre.transpose();
    }
}

}  // namespace
}  // namespace lyap
