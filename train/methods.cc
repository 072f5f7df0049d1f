#include "train/methods.h"

#include "core/error.h"

namespace lyap {

const std::vector<MethodEntry>& Methods() {
  static const std::vector<MethodEntry> methods = {
      {"ours", "SOS neural CLF + CLF-based bounded controller (the paper's method)", {}},
      {"ours-t", "SOS neural CLF + tanh-LQR controller u* + u_amp tanh(K ds)", {{"controller", "tanh_lqr"}}},
      {"ours-l", "SOS neural CLF + clipped LQR controller clip(u* + K ds)", {{"controller", "lqr"}}},
      {"lqr", "quadratic Riccati CLF (Q = I, R = I) + clipped LQR controller, certified, no training", {}, false},
      {"nlc", "neural Lyapunov control (Chang et al. 2019): tanh MLP V, trained LQR controller", {}, true, false},
      {"ulc", "unknown Lyapunov control (Zhou et al. 2022): as nlc with a tanh-LQR controller", {}, true, false},
      {"lsnnc", "Lyapunov-stable neural network control (Dai et al. 2021): ReLU networks", {}, true, false},
  };
  return methods;
}

const MethodEntry& FindMethod(const std::string& name) {
  std::string known;
  for (const MethodEntry& m : Methods()) {
    if (m.name == name) {
      if (!m.implemented)
        throw InputError("method '" + name + "' (" + m.description +
                         ") is not implemented yet; available: ours, ours-t, ours-l, lqr");
      return m;
    }
    known += (known.empty() ? "" : ", ") + m.name;
  }
  throw InputError("unknown method '" + name + "'; known: " + known);
}

double OverlookedRadius(const SystemEntry& system, const std::string& method) {
  for (const auto& [name, radius] : system.overlooked_radius)
    if (name == method) return radius;
  return 0.0;
}

}  // namespace lyap
