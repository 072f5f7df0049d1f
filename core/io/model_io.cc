#include "core/io/model_io.h"

#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "core/io/component_formats.h"
#include "core/io/json_reader.h"
#include "core/io/text_file.h"
#include "core/systems/learned_system.h"

namespace lyap {

using nlohmann::json;

json ModelToJson(const Model& model) {
  const Problem& p = model.problem;
  json system = {{"name", p.system->name()},
                 {"parameters", p.system->parameters()},
                 {"state_names", p.system->state_names()},
                 {"domain", BoxToJson(p.domain)},
                 {"input_bounds", BoxToJson(p.input_bounds)},
                 {"s_star", ToJson(p.s_star)},
                 {"u_star", ToJson(p.u_star)}};
  // A learned model of the named system (docs/model-format.md): its two networks.
  if (const auto* learned = dynamic_cast<const LearnedSystem*>(p.system.get()))
    system["learned_dynamics"] = {{"drift_matrix", LayersToJson(learned->drift_matrix())},
                                  {"input_matrix", LayersToJson(learned->input_matrix())}};
  const ClfFormat* clf_format = FindClfFormat(model.clf->kind());
  const ControllerFormat* controller_format = FindControllerFormat(model.controller->kind());
  if (!clf_format)
    throw InputError("model.json has no form for the CLF kind '" + model.clf->kind() + "'");
  if (!controller_format)
    throw InputError("model.json has no form for the controller kind '" + model.controller->kind() +
                     "'");
  json clf = clf_format->write(*model.clf);
  clf["kind"] = clf_format->kind;
  json controller = controller_format->write(*model.controller);
  controller["kind"] = controller_format->kind;
  json out = {{"format", "lyap-model"},  {"format_version", kModelFormatVersion},
              {"method", model.method},  {"overlooked_radius", model.overlooked_radius},
              {"system", system},        {"clf", clf},
              {"controller", controller}};
  // Only for a method with a disc criterion, so other models (and their hashes) are unchanged.
  if (model.disc_outer_radius > 0.0) out["disc_outer_radius"] = model.disc_outer_radius;
  // Likewise only for a method with a discrete-time criterion.
  if (model.step_dt > 0.0) out["euler_step"] = {{"dt", model.step_dt}, {"rate", model.step_rate}};
  return out;
}

Model ModelFromJson(const json& j, const SystemRegistry& registry) {
  const JsonReader root(j, "");
  if (!j.is_object()) root.fail("(the document) must be a JSON object");
  root.only({"format", "format_version", "method", "overlooked_radius", "disc_outer_radius",
             "euler_step", "system", "clf", "controller"});
  if (root.has("format") && root.at("format").string() != "lyap-model")
    root.at("format").fail("must be \"lyap-model\"");
  if (root.has("format_version") && root.at("format_version").number() != kModelFormatVersion)
    root.at("format_version").fail(StrCat("must be ", kModelFormatVersion));

  const JsonReader sys = root.at("system");
  sys.only({"name", "parameters", "state_names", "domain", "input_bounds", "s_star", "u_star",
            "learned_dynamics"});
  ParameterValues params;
  if (sys.has("parameters")) {
    const JsonReader pr = sys.at("parameters");
    if (!pr.raw().is_object()) pr.fail("must be an object of name: number");
    for (const auto& [key, value] : pr.raw().items()) params[key] = pr.at(key).number();
  }
  std::shared_ptr<const ControlAffineSystem> system =
      registry.Create(sys.at("name").string(), params);
  const int n = system->state_dim(), m = system->input_dim();
  Problem problem;
  problem.domain = sys.has("domain") ? ReadBox(sys.at("domain"), n) : system->default_domain();
  problem.input_bounds =
      sys.has("input_bounds") ? ReadBox(sys.at("input_bounds"), m) : system->default_input_bounds();
  problem.s_star = sys.has("s_star") ? sys.at("s_star").vector(n) : system->equilibrium_state();
  problem.u_star = sys.has("u_star") ? sys.at("u_star").vector(m) : system->equilibrium_input();
  problem.system = system;
  if (sys.has("learned_dynamics")) {
    const JsonReader learned = sys.at("learned_dynamics");
    learned.only({"drift_matrix", "input_matrix"});
    try {
      problem.system = std::make_shared<LearnedSystem>(
          system, ReadLayers(learned.at("drift_matrix"), n),
          ReadLayers(learned.at("input_matrix"), n), problem.s_star, problem.u_star);
    } catch (const InputError& e) {
      learned.fail(e.what());
    }
  }
  problem.Validate();

  Model model;
  const JsonReader clf = root.at("clf");
  const std::string clf_kind = clf.at("kind").string();
  const ClfFormat* clf_format = FindClfFormat(clf_kind);
  if (!clf_format) clf.at("kind").fail("must be " + ClfKindNames() + ", is \"" + clf_kind + "\"");
  model.clf = clf_format->read(clf, problem);

  const JsonReader ctl = root.at("controller");
  const std::string ctl_kind = ctl.at("kind").string();
  const ControllerFormat* ctl_format = FindControllerFormat(ctl_kind);
  if (!ctl_format)
    ctl.at("kind").fail("must be " + ControllerKindNames() + ", is \"" + ctl_kind + "\"");
  model.controller = ctl_format->read(ctl, problem);
  model.problem = std::move(problem);
  if (root.has("method")) model.method = root.at("method").string();
  if (root.has("overlooked_radius")) {
    model.overlooked_radius = root.at("overlooked_radius").number();
    if (model.overlooked_radius < 0.0) root.at("overlooked_radius").fail("must be >= 0");
  }
  if (root.has("disc_outer_radius")) {
    model.disc_outer_radius = root.at("disc_outer_radius").number();
    if (!(model.disc_outer_radius >= model.overlooked_radius))
      root.at("disc_outer_radius").fail("must be at least overlooked_radius");
  }
  if (root.has("euler_step")) {
    const JsonReader step = root.at("euler_step");
    step.only({"dt", "rate"});
    model.step_dt = step.at("dt").number();
    model.step_rate = step.at("rate").number();
    if (!(model.step_dt > 0.0)) step.at("dt").fail("must be > 0");
    if (!(model.step_rate >= 0.0 && model.step_rate < 1.0))
      step.at("rate").fail("must be in [0, 1)");
  }
  return model;
}

Model ParseModel(const std::string& text, const SystemRegistry& registry,
                 const std::string& source) {
  const json j = ParseJson(text, source);
  try {
    return ModelFromJson(j, registry);
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

Model LoadModel(const std::filesystem::path& path, const SystemRegistry& registry) {
  return ParseModel(ReadTextFile(path, kMaxModelFileBytes, "model file"), registry, path.string());
}

std::string ModelHash(const Model& model) {
  const std::string text = ModelToJson(model).dump();
  uint64_t h = 14695981039346656037ull;
  for (unsigned char c : text) {
    h ^= c;
    h *= 1099511628211ull;
  }
  char buffer[17];
  std::snprintf(buffer, sizeof buffer, "%016" PRIx64, h);
  return buffer;
}

void SaveModel(const Model& model, const std::filesystem::path& path) {
  WriteFileAtomically(path, ModelToJson(model).dump(1) + "\n");
}

}  // namespace lyap
