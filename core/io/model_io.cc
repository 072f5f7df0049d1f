#include "core/io/model_io.h"

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/base/error.h"
#include "core/clf/network_clf.h"
#include "core/clf/quadratic_clf.h"
#include "core/clf/sos_clf.h"
#include "core/control/network_controller.h"
#include "core/io/atomic_file.h"

namespace lyap {

using nlohmann::json;

json ToJson(const Vec& v) {
  json out = json::array();
  for (double x : v) out.push_back(x);
  return out;
}

json ToJson(const Mat& M) {
  json out = json::array();
  for (long i = 0; i < M.rows(); ++i) out.push_back(ToJson(Vec(M.row(i).transpose())));
  return out;
}

namespace {

// Typed access to a JSON tree that reports the dotted path of whatever is wrong.
class Reader {
 public:
  Reader(const json& j, std::string path) : j_(j), path_(std::move(path)) {}

  bool has(const std::string& key) const { return j_.is_object() && j_.contains(key); }
  Reader at(const std::string& key) const {
    if (!j_.is_object()) fail("must be an object");
    if (!j_.contains(key)) throw InputError(StrCat("missing field '", sub(key), "'"));
    return Reader(j_.at(key), sub(key));
  }
  double number() const {
    if (!j_.is_number()) fail("must be a number");
    const double x = j_.get<double>();
    if (!std::isfinite(x)) fail("must be finite");
    return x;
  }
  std::string string() const {
    if (!j_.is_string()) fail("must be a string");
    return j_.get<std::string>();
  }
  const std::string& path() const { return path_; }
  bool boolean() const {
    if (!j_.is_boolean()) fail("must be true or false");
    return j_.get<bool>();
  }
  Vec vector(long expected = -1) const {
    if (!j_.is_array()) fail("must be an array of numbers");
    if (expected >= 0 && static_cast<long>(j_.size()) != expected)
      fail(StrCat("must have ", expected, " entries, has ", j_.size()));
    Vec v(j_.size());
    for (size_t i = 0; i < j_.size(); ++i)
      v[i] = Reader(j_[i], StrCat(path_, "[", i, "]")).number();
    return v;
  }
  Mat matrix(long rows = -1, long cols = -1) const {
    if (!j_.is_array() || j_.empty()) fail("must be a non-empty array of rows");
    if (rows >= 0 && static_cast<long>(j_.size()) != rows)
      fail(StrCat("must have ", rows, " rows, has ", j_.size()));
    const long c = cols >= 0 ? cols : (j_[0].is_array() ? static_cast<long>(j_[0].size()) : 0);
    Mat M(j_.size(), c);
    for (size_t i = 0; i < j_.size(); ++i)
      M.row(i) = Reader(j_[i], StrCat(path_, "[", i, "]")).vector(c).transpose();
    return M;
  }
  const json& raw() const { return j_; }
  [[noreturn]] void fail(const std::string& why) const {
    throw InputError(StrCat("field '", path_, "' ", why));
  }

 private:
  std::string sub(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const json& j_;
  std::string path_;
};

Box ReadBox(const Reader& r, int dim) {
  Box b{r.at("lo").vector(dim), r.at("hi").vector(dim)};
  return b;
}

json BoxToJson(const Box& b) { return {{"lo", ToJson(b.lo)}, {"hi", ToJson(b.hi)}}; }

json LayersToJson(const Mlp& phi) {
  json layers = json::array();
  for (const auto& L : phi.layers())
    layers.push_back(
        {{"weights", ToJson(L.W)}, {"bias", ToJson(L.b)}, {"activation", ToString(L.activation)}});
  return layers;
}

// An MLP taking `n` inputs, from a non-empty array of {weights, bias, activation}.
Mlp ReadLayers(const Reader& layers, int n) {
  if (!layers.raw().is_array() || layers.raw().empty()) layers.fail("must be a non-empty array");
  std::vector<DenseLayer> net;
  long in = n;
  for (size_t l = 0; l < layers.raw().size(); ++l) {
    const Reader L(layers.raw()[l], StrCat(layers.path(), "[", l, "]"));
    DenseLayer layer;
    layer.b = L.at("bias").vector();
    layer.W = L.at("weights").matrix(layer.b.size(), in);
    layer.activation =
        L.has("activation") ? ActivationFromString(L.at("activation").string()) : Activation::kTanh;
    in = layer.W.rows();
    net.push_back(std::move(layer));
  }
  return Mlp(std::move(net));
}

}  // namespace

json ModelToJson(const Model& model) {
  const Problem& p = model.problem;
  json system = {{"name", p.system->name()},
                 {"parameters", p.system->parameters()},
                 {"state_names", p.system->state_names()},
                 {"domain", BoxToJson(p.domain)},
                 {"input_bounds", BoxToJson(p.input_bounds)},
                 {"s_star", ToJson(p.s_star)},
                 {"u_star", ToJson(p.u_star)}};
  json clf;
  if (const auto* sos = dynamic_cast<const SosClf*>(model.clf.get())) {
    clf = {{"kind", "sos"}, {"k", sos->k()}, {"layers", LayersToJson(sos->phi())}};
  } else if (const auto* net = dynamic_cast<const NetworkClf*>(model.clf.get())) {
    clf = {{"kind", "mlp"},
           {"layers", LayersToJson(net->phi())},
           {"subtract_at_equilibrium", net->subtract_at_equilibrium()},
           {"l1_weight", net->l1_weight()}};
  } else if (const auto* quad = dynamic_cast<const QuadraticClf*>(model.clf.get())) {
    clf = {{"kind", "quadratic"}, {"P", ToJson(quad->P())}};
  } else {
    throw std::logic_error("ModelToJson: unknown CLF kind " + model.clf->kind());
  }
  json controller;
  if (const auto* u = dynamic_cast<const ClfBoundedController*>(model.controller.get())) {
    controller = {{"kind", u->kind()},
                  {"q1", ToJson(u->q1())},
                  {"q2", ToJson(u->q2())},
                  {"epsilon", u->epsilon()}};
  } else if (const auto* lqr = dynamic_cast<const LqrController*>(model.controller.get())) {
    controller = {{"kind", lqr->kind()}, {"K", ToJson(lqr->K())}};
  } else if (const auto* net = dynamic_cast<const NetworkController*>(model.controller.get())) {
    controller = {{"kind", net->kind()}, {"layers", LayersToJson(net->psi())}};
  } else if (const auto* t = dynamic_cast<const TanhLqrController*>(model.controller.get())) {
    controller = {{"kind", t->kind()}, {"K", ToJson(t->K())}, {"u_amp", ToJson(t->u_amp())}};
  } else {
    throw std::logic_error("ModelToJson: unknown controller kind " + model.controller->kind());
  }
  return {{"format", "lyap-model"},  {"format_version", kModelFormatVersion},
          {"method", model.method},  {"overlooked_radius", model.overlooked_radius},
          {"system", system},        {"clf", clf},
          {"controller", controller}};
}

Model ModelFromJson(const json& j, const SystemRegistry& registry) {
  const Reader root(j, "");
  if (!j.is_object()) root.fail("(the document) must be a JSON object");
  if (root.has("format") && root.at("format").string() != "lyap-model")
    root.at("format").fail("must be \"lyap-model\"");
  if (root.has("format_version") && root.at("format_version").number() != kModelFormatVersion)
    root.at("format_version").fail(StrCat("must be ", kModelFormatVersion));

  const Reader sys = root.at("system");
  ParameterValues params;
  if (sys.has("parameters")) {
    const Reader pr = sys.at("parameters");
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
  problem.Validate();

  Model model;
  const Reader clf = root.at("clf");
  const std::string clf_kind = clf.at("kind").string();
  if (clf_kind == "sos") {
    const double k = clf.at("k").number();
    model.clf = std::make_unique<SosClf>(ReadLayers(clf.at("layers"), n), k, problem.s_star);
  } else if (clf_kind == "mlp") {
    const Reader layers = clf.at("layers");
    Mlp phi = ReadLayers(layers, n);
    if (phi.output_dim() != 1)
      layers.fail(StrCat("must end in one output, ends in ", phi.output_dim()));
    const bool subtract =
        clf.has("subtract_at_equilibrium") && clf.at("subtract_at_equilibrium").boolean();
    const double lambda = clf.has("l1_weight") ? clf.at("l1_weight").number() : 0.0;
    if (lambda < 0.0) clf.at("l1_weight").fail("must be >= 0");
    model.clf = std::make_unique<NetworkClf>(std::move(phi), subtract, lambda, problem.s_star);
  } else if (clf_kind == "quadratic") {
    model.clf = std::make_unique<QuadraticClf>(clf.at("P").matrix(n, n), problem.s_star);
  } else {
    clf.at("kind").fail("must be \"sos\", \"mlp\" or \"quadratic\", is \"" + clf_kind + "\"");
  }

  const Reader ctl = root.at("controller");
  const std::string ctl_kind = ctl.at("kind").string();
  if (ctl_kind == "clf_bounded") {
    ClfControllerOptions o;
    o.q1 = ctl.at("q1").vector(m);
    o.q2 = ctl.at("q2").vector(m);
    if (ctl.has("epsilon")) o.epsilon = ctl.at("epsilon").number();
    model.controller =
        std::make_unique<ClfBoundedController>(o, problem.input_bounds, problem.u_star);
  } else if (ctl_kind == "lqr") {
    model.controller = std::make_unique<LqrController>(ctl.at("K").matrix(m, n),
                                                       problem.input_bounds, problem.u_star);
  } else if (ctl_kind == "tanh_lqr") {
    model.controller = std::make_unique<TanhLqrController>(
        ctl.at("K").matrix(m, n), ctl.has("u_amp") ? ctl.at("u_amp").vector(m) : Vec(),
        problem.input_bounds, problem.u_star);
  } else if (ctl_kind == "network") {
    model.controller = std::make_unique<NetworkController>(
        ReadLayers(ctl.at("layers"), n), problem.input_bounds, problem.s_star, problem.u_star);
  } else {
    ctl.at("kind").fail("must be \"clf_bounded\", \"lqr\", \"tanh_lqr\" or \"network\", is \"" +
                        ctl_kind + "\"");
  }
  model.problem = std::move(problem);
  if (root.has("method")) model.method = root.at("method").string();
  if (root.has("overlooked_radius")) {
    model.overlooked_radius = root.at("overlooked_radius").number();
    if (model.overlooked_radius < 0.0) root.at("overlooked_radius").fail("must be >= 0");
  }
  return model;
}

Model ParseModel(const std::string& text, const SystemRegistry& registry,
                 const std::string& source) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::parse_error& e) {
    throw InputError(source + ": not valid JSON (truncated or malformed): " + e.what());
  }
  try {
    return ModelFromJson(j, registry);
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

Model LoadModel(const std::filesystem::path& path, const SystemRegistry& registry) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot read model file '" + path.string() + "'");
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseModel(buffer.str(), registry, path.string());
}

void SaveModel(const Model& model, const std::filesystem::path& path) {
  WriteFileAtomically(path, ModelToJson(model).dump(1) + "\n");
}

}  // namespace lyap
