#include "train/loop/initial_controller.h"

#include "core/base/error.h"
#include "core/math/riccati.h"
#include "train/loop/trainer_options.h"

namespace lyap {

namespace {

LqrDesign IdentityLqr(const Problem& p) {
  return DesignLqr(p, Mat::Identity(p.n(), p.n()), Mat::Identity(p.m(), p.m()));
}

InitialControllerKind GainKind(
    std::string name, std::string description,
    std::function<std::unique_ptr<GainController>(const Problem&)> make) {
  InitialControllerKind kind{std::move(name), std::move(description), std::move(make), {}};
  kind.make = [gain = kind.make_gain](const Problem& p, const TrainerOptions&) {
    return std::unique_ptr<Controller>(gain(p));
  };
  return kind;
}

}  // namespace

const std::vector<InitialControllerKind>& InitialControllerKinds() {
  static const std::vector<InitialControllerKind> kinds = {
      {"clf_bounded",
       "the paper's CLF-based bounded controller (q1, q2, epsilon)",
       {},
       [](const Problem& p, const TrainerOptions& o) -> std::unique_ptr<Controller> {
         ClfControllerOptions c;
         c.q1 = Vec::Constant(p.m(), o.sos.q1);
         c.q2 = Vec::Constant(p.m(), o.sos.q2);
         c.epsilon = o.sos.epsilon;
         return std::make_unique<ClfBoundedController>(c, p.input_bounds, p.u_star);
       }},
      GainKind("tanh_lqr", "u* + u_amp tanh(K ds), K from LQR (Q = I, R = I)",
               [](const Problem& p) {
                 return std::make_unique<TanhLqrController>(IdentityLqr(p).K, Vec(), p.input_bounds,
                                                            p.u_star);
               }),
      GainKind("lqr", "clip(u* + K ds), K from LQR (Q = I, R = I)",
               [](const Problem& p) {
                 return std::make_unique<LqrController>(IdentityLqr(p).K, p.input_bounds, p.u_star);
               }),
      GainKind("lqr_unbounded",
               "u* + K ds, K from LQR (Q = I, R = I), not clipped: ignores the input bounds "
               "(NLC's law)",
               [](const Problem& p) {
                 return std::make_unique<LqrController>(IdentityLqr(p).K, p.input_bounds, p.u_star,
                                                        /*clipped=*/false);
               }),
  };
  return kinds;
}

std::string InitialControllerNames(bool gain_laws_only) {
  std::string names;
  for (const InitialControllerKind& k : InitialControllerKinds())
    if (!gain_laws_only || k.make_gain) names += (names.empty() ? "" : ", ") + k.name;
  return names;
}

const InitialControllerKind& FindInitialControllerKind(const std::string& name) {
  for (const InitialControllerKind& k : InitialControllerKinds())
    if (k.name == name) return k;
  throw InputError("option controller = '" + name + "': valid: " + InitialControllerNames());
}

}  // namespace lyap
