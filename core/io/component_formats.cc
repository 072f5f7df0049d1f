#include "core/io/component_formats.h"

#include <cmath>
#include <stdexcept>

#include "core/base/error.h"
#include "core/clf/network_clf.h"
#include "core/clf/quadratic_clf.h"
#include "core/clf/sos_clf.h"
#include "core/control/network_controller.h"

namespace lyap {

namespace {

using nlohmann::json;

// The one checked downcast of each entry: the registry found the entry by kind(), so a
// failing cast is a class whose kind() is not unique.
template <typename T, typename Base>
const T& As(const Base& object) {
  const T* typed = dynamic_cast<const T*>(&object);
  if (!typed) throw std::logic_error("component of kind '" + object.kind() + "' has another class");
  return *typed;
}

std::vector<ClfFormat>& MutableClfFormats() {
  static std::vector<ClfFormat> formats = {
      {"sos",
       [](const Clf& clf) {
         const auto& sos = As<SosClf>(clf);
         json out{{"k", sos.k()}, {"layers", LayersToJson(sos.phi())}};
         // Only with a prior, so other models (and their hashes) are unchanged.
         if (sos.prior().size() > 0) out["prior"] = ToJson(sos.prior());
         if (const PowerTerms* w = sos.prior_powers()) {
           json forms = json::array();
           for (const QuadraticClf& form : w->forms()) forms.push_back(ToJson(form.P()));
           out["prior_powers"] = {{"power", w->power()}, {"weight", w->weight()}, {"forms", forms}};
         }
         return out;
       },
       [](const JsonReader& r, const Problem& p) -> std::unique_ptr<Clf> {
         r.only({"kind", "k", "layers", "prior", "prior_powers"});
         const double k = r.at("k").number();
         const Mat prior = r.has("prior") ? r.at("prior").matrix(p.n(), p.n()) : Mat();
         auto clf =
             std::make_unique<SosClf>(ReadLayers(r.at("layers"), p.n()), k, p.s_star, prior);
         if (r.has("prior_powers")) {
           const JsonReader w = r.at("prior_powers");
           w.only({"power", "weight", "forms"});
           const double power = w.at("power").number();
           if (power != std::round(power) || std::abs(power) > 1e6)
             w.at("power").fail("must be an integer");
           const JsonReader forms = w.at("forms");
           if (!forms.raw().is_array() || forms.raw().empty())
             forms.fail("must be a non-empty array of matrices");
           std::vector<Mat> matrices;
           for (size_t i = 0; i < forms.raw().size(); ++i)
             matrices.push_back(
                 JsonReader(forms.raw()[i], StrCat(forms.path(), "[", i, "]")).matrix(p.n(), p.n()));
           clf->SetPriorPowers(PowerTerms(std::move(matrices), static_cast<int>(power),
                                          w.at("weight").number(), p.s_star));
         }
         return clf;
       }},
      {"mlp",
       [](const Clf& clf) {
         const auto& net = As<NetworkClf>(clf);
         json out{{"layers", LayersToJson(net.phi())},
                  {"subtract_at_equilibrium", net.subtract_at_equilibrium()},
                  {"l1_weight", net.l1_weight()}};
         // Only when R is not the identity, so other models (and their hashes) are unchanged.
         if (net.l1_matrix().size() > 0) out["l1_matrix"] = ToJson(net.l1_matrix());
         return out;
       },
       [](const JsonReader& r, const Problem& p) -> std::unique_ptr<Clf> {
         r.only({"kind", "layers", "subtract_at_equilibrium", "l1_weight", "l1_matrix"});
         const JsonReader layers = r.at("layers");
         Mlp phi = ReadLayers(layers, p.n());
         if (phi.output_dim() != 1)
           layers.fail(StrCat("must end in one output, ends in ", phi.output_dim()));
         // Both change V, so neither has a default.
         const bool subtract = r.at("subtract_at_equilibrium").boolean();
         const double lambda = r.at("l1_weight").number();
         if (lambda < 0.0) r.at("l1_weight").fail("must be >= 0");
         const Mat R = r.has("l1_matrix") ? r.at("l1_matrix").matrix(-1, p.n()) : Mat();
         return std::make_unique<NetworkClf>(std::move(phi), subtract, lambda, p.s_star, R);
       }},
      {"quadratic",
       [](const Clf& clf) {
         return json{{"P", ToJson(As<QuadraticClf>(clf).P())}};
       },
       [](const JsonReader& r, const Problem& p) -> std::unique_ptr<Clf> {
         r.only({"kind", "P"});
         return std::make_unique<QuadraticClf>(r.at("P").matrix(p.n(), p.n()), p.s_star);
       }},
  };
  return formats;
}

// The LQR law's form, clipped to the input bounds or not (NLC's): field K.
ControllerFormat LqrFormat(const char* kind, bool clipped) {
  return {kind,
          [](const Controller& c) {
            return json{{"K", ToJson(As<LqrController>(c).K())}};
          },
          [clipped](const JsonReader& r, const Problem& p) -> std::unique_ptr<Controller> {
            r.only({"kind", "K"});
            return std::make_unique<LqrController>(r.at("K").matrix(p.m(), p.n()), p.input_bounds,
                                                   p.u_star, clipped);
          }};
}

std::vector<ControllerFormat>& MutableControllerFormats() {
  static std::vector<ControllerFormat> formats = {
      {"clf_bounded",
       [](const Controller& c) {
         const auto& u = As<ClfBoundedController>(c);
         return json{{"q1", ToJson(u.q1())}, {"q2", ToJson(u.q2())}, {"epsilon", u.epsilon()}};
       },
       [](const JsonReader& r, const Problem& p) -> std::unique_ptr<Controller> {
         r.only({"kind", "q1", "q2", "epsilon"});
         ClfControllerOptions o;
         o.q1 = r.at("q1").vector(p.m());
         o.q2 = r.at("q2").vector(p.m());
         if (r.has("epsilon")) o.epsilon = r.at("epsilon").number();
         return std::make_unique<ClfBoundedController>(o, p.input_bounds, p.u_star);
       }},
      LqrFormat("lqr", /*clipped=*/true),
      LqrFormat("lqr_unbounded", /*clipped=*/false),
      {"tanh_lqr",
       [](const Controller& c) {
         const auto& t = As<TanhLqrController>(c);
         return json{{"K", ToJson(t.K())}, {"u_amp", ToJson(t.u_amp())}};
       },
       [](const JsonReader& r, const Problem& p) -> std::unique_ptr<Controller> {
         r.only({"kind", "K", "u_amp"});
         return std::make_unique<TanhLqrController>(
             r.at("K").matrix(p.m(), p.n()), r.has("u_amp") ? r.at("u_amp").vector(p.m()) : Vec(),
             p.input_bounds, p.u_star);
       }},
      {"network",
       [](const Controller& c) {
         return json{{"layers", LayersToJson(As<NetworkController>(c).psi())}};
       },
       [](const JsonReader& r, const Problem& p) -> std::unique_ptr<Controller> {
         r.only({"kind", "layers"});
         return std::make_unique<NetworkController>(ReadLayers(r.at("layers"), p.n()),
                                                    p.input_bounds, p.s_star, p.u_star);
       }},
  };
  return formats;
}

template <typename Format>
const Format* FindIn(const std::vector<Format>& formats, const std::string& kind) {
  for (const Format& f : formats)
    if (f.kind == kind) return &f;
  return nullptr;
}

template <typename Format>
std::string NamesOf(const std::vector<Format>& formats) {
  std::string names;
  for (size_t i = 0; i < formats.size(); ++i)
    names += StrCat(i == 0                    ? ""
                    : i + 1 == formats.size() ? " or "
                                              : ", ",
                    "\"", formats[i].kind, "\"");
  return names;
}

template <typename Format>
void AddTo(std::vector<Format>& formats, Format format, const char* what) {
  if (format.kind.empty() || !format.write || !format.read)
    throw InputError(StrCat("a ", what, " format needs a kind, a writer and a reader"));
  if (FindIn(formats, format.kind))
    throw InputError(StrCat(what, " kind '", format.kind, "' is already registered"));
  formats.push_back(std::move(format));
}

}  // namespace

const std::vector<ClfFormat>& ClfFormats() { return MutableClfFormats(); }
const std::vector<ControllerFormat>& ControllerFormats() { return MutableControllerFormats(); }
void RegisterClfFormat(ClfFormat format) { AddTo(MutableClfFormats(), std::move(format), "CLF"); }
void RegisterControllerFormat(ControllerFormat format) {
  AddTo(MutableControllerFormats(), std::move(format), "controller");
}
const ClfFormat* FindClfFormat(const std::string& kind) { return FindIn(ClfFormats(), kind); }
const ControllerFormat* FindControllerFormat(const std::string& kind) {
  return FindIn(ControllerFormats(), kind);
}
std::string ClfKindNames() { return NamesOf(ClfFormats()); }
std::string ControllerKindNames() { return NamesOf(ControllerFormats()); }

}  // namespace lyap
