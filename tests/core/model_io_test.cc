#include <gtest/gtest.h>

#include "core/base/error.h"
#include "core/clf/quadratic_clf.h"
#include "core/clf/sos_clf.h"
#include "core/io/component_formats.h"
#include "core/io/model_io.h"
#include "core/io/text_file.h"
#include "core/math/riccati.h"
#include "core/systems/learned_system.h"
#include "tests/test_utilities.h"
#include "train/loop/initial_controller.h"
#include "train/loop/trainer.h"
#include "train/losses/clf_loss.h"

namespace lyap {
namespace {

using nlohmann::json;

const SystemRegistry& Registry() {
  static const SystemRegistry r = SystemRegistry::WithBuiltins();
  return r;
}

Model SosModel(const std::string& system, const ParameterValues& params = {}) {
  TrainerOptions o;
  o.sos.network.hidden = {8, 8};
  o.sos.network.output_dim = 4;
  return Trainer(o).InitialModel(Problem::Default(Registry().Create(system, params)));
}

void ExpectSameClosedLoop(const Model& a, const Model& b) {
  std::mt19937_64 rng(3);
  const ClosedLoop la = a.closed_loop(), lb = b.closed_loop();
  auto wa = la.CreateWorkspace(50), wb = lb.CreateWorkspace(50);
  Mat S(a.problem.n(), 50);
  for (int c = 0; c < 50; ++c) S.col(c) = testing::RandomPoint(a.problem.domain, rng);
  Vec Va(50), Vb(50), Da(50), Db(50);
  la.EvaluateBlock(S, Va, Da, wa);
  lb.EvaluateBlock(S, Vb, Db, wb);
  EXPECT_EQ((Va - Vb).norm(), 0.0);
  EXPECT_EQ((Da - Db).norm(), 0.0);
}

TEST(ModelIoTest, RoundTripIsBitExact) {
  const Model sos = SosModel("path_following", {{"v", 1.5}, {"kappa", 0.8}});
  const Model back = ParseModel(ModelToJson(sos).dump(), Registry(), "test");
  EXPECT_EQ(back.problem.system->parameters().at("v"), 1.5);
  EXPECT_EQ(back.problem.u_star[0], 1.5);
  ExpectSameClosedLoop(sos, back);

  const Problem p = Problem::Default(Registry().Create("pendulum", {}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  const Model quad(p, std::make_unique<QuadraticClf>(lqr.P, p.s_star),
                   std::make_unique<LqrController>(lqr.K, p.input_bounds, p.u_star));
  ExpectSameClosedLoop(quad, ParseModel(ModelToJson(quad).dump(), Registry(), "test"));
  const Model tanh_model(
      p, std::make_unique<QuadraticClf>(lqr.P, p.s_star),
      std::make_unique<TanhLqrController>(lqr.K, Vec(), p.input_bounds, p.u_star));
  ExpectSameClosedLoop(tanh_model, ParseModel(ModelToJson(tanh_model).dump(), Registry(), "test"));
}

// Parsing `doc` fails with an InputError whose message contains `needle`.
void ExpectModelError(const std::string& doc, const std::string& needle);

std::string Edited(json j, const std::function<void(json&)>& edit) {
  edit(j);
  return j.dump();
}

// The SOS CLF's quadratic prior (hcw's default V starts from it) is stored as clf.prior and
// read back bit-exactly; a model without one has no such field (its hash is unchanged); a
// prior that is not symmetric positive semidefinite is refused.
TEST(ModelIoTest, QuadraticPriorRoundTrips) {
  TrainerOptions o;
  o.sos.network.hidden = {8, 8};
  o.sos.network.output_dim = 4;
  o.sos.loss.shape_target = "lqr";
  o.sos.prior_weight = 2.0;
  o.sos.loss.eta2 = 0.5;
  o.sos.q1 = 0.5;  // inside hcw's |u_i| <= 1
  const Problem p = Problem::Default(Registry().Create("hcw", {}));
  const Model model = Trainer(o).InitialModel(p);
  const auto& clf = dynamic_cast<const SosClf&>(*model.clf);
  const Mat H = ShapeTargetFactor("lqr", p);
  EXPECT_LT((clf.prior() - 4.0 * H.transpose() * H).norm(), 1e-12 * clf.prior().norm());
  const json doc = ModelToJson(model);
  ASSERT_TRUE(doc["clf"].contains("prior"));
  ExpectSameClosedLoop(model, ParseModel(doc.dump(), Registry(), "test"));
  EXPECT_FALSE(ModelToJson(SosModel("pendulum"))["clf"].contains("prior"));
  ExpectModelError(Edited(doc, [](json& j) { j["clf"]["prior"][0][1] = 5.0; }), "symmetric");
  ExpectModelError(
      Edited(doc,
             [](json& j) {
               j["clf"]["prior"] = {{-1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
             }),
      "semidefinite");
  ExpectModelError(Edited(doc, [](json& j) { j["clf"]["prior"] = {{1, 0}, {0, 1}}; }), "prior");
}

// Parsing `doc` fails with an InputError whose message contains `needle`.
void ExpectModelError(const std::string& doc, const std::string& needle) {
  try {
    ParseModel(doc, Registry(), "model.json");
    ADD_FAILURE() << "accepted a bad model; expected an error mentioning '" << needle << "'";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

// Each broken document gives an InputError whose message names the problem.
// The prior's power terms (core/clf/power_terms.h) are stored as clf.prior_powers and read
// back bit-exactly; malformed ones are refused with the field named.
TEST(ModelIoTest, PriorPowersRoundTrip) {
  TrainerOptions o;
  o.sos.network.hidden = {8, 8};
  o.sos.network.output_dim = 4;
  o.sos.loss.shape_target = "lqr";
  o.sos.prior_weight = 1.0;
  o.sos.q1 = 0.5;
  const Problem p = Problem::Default(Registry().Create("quadrotor2d", {}));
  Model model = Trainer(o).InitialModel(p);
  auto& clf = dynamic_cast<SosClf&>(*model.clf);
  Mat y = Mat::Zero(6, 6), x = Mat::Zero(6, 6);
  y(1, 1) = y(4, 4) = 4.0;
  y(1, 4) = y(4, 1) = 0.5;
  for (int i : {0, 2, 3, 5}) x(i, i) = 2.0 + i;
  clf.SetPriorPowers(PowerTerms({y, x}, 4, 10.0, p.s_star));
  const json doc = ModelToJson(model);
  ASSERT_TRUE(doc["clf"].contains("prior_powers"));
  EXPECT_EQ(doc["clf"]["prior_powers"]["power"], 4);
  const Model back = ParseModel(doc.dump(), Registry(), "test");
  ASSERT_NE(dynamic_cast<const SosClf&>(*back.clf).prior_powers(), nullptr);
  ExpectSameClosedLoop(model, back);
  EXPECT_FALSE(ModelToJson(SosModel("quadrotor2d"))["clf"].contains("prior_powers"));
  ExpectModelError(Edited(doc, [](json& j) { j["clf"]["prior_powers"]["power"] = 2.5; }),
                   "clf.prior_powers.power");
  ExpectModelError(Edited(doc, [](json& j) { j["clf"]["prior_powers"]["power"] = 1; }), "power 1");
  ExpectModelError(Edited(doc, [](json& j) { j["clf"]["prior_powers"]["weight"] = -1; }), "weight");
  ExpectModelError(Edited(doc, [](json& j) { j["clf"]["prior_powers"]["forms"] = json::array(); }),
                   "clf.prior_powers.forms");
  ExpectModelError(
      Edited(doc, [](json& j) { j["clf"]["prior_powers"]["forms"][1] = {{1, 0}, {0, 1}}; }),
      "clf.prior_powers.forms[1]");
  ExpectModelError(Edited(doc, [](json& j) { j["clf"]["prior_powers"]["forms"][0][1][1] = -9; }),
                   "semidefinite");
  ExpectModelError(Edited(doc, [](json& j) { j["clf"]["prior_powers"]["p"] = 4; }), "p");
  ExpectModelError(Edited(doc, [](json& j) { j["clf"].erase("prior"); }), "quadratic prior");
}

TEST(ModelIoTest, BadModelsGiveClearErrors) {
  const json good = ModelToJson(SosModel("pendulum"));
  const std::string text = good.dump();
  auto edited = [&](const std::function<void(json&)>& edit) { return Edited(good, edit); };
  ExpectModelError(text.substr(0, text.size() / 2), "not valid JSON");
  ExpectModelError("", "not valid JSON");
  // A number beyond a double's range (found by tests/fuzz/fuzz_model: it escaped as the
  // parser's own exception) is an InputError that says so.
  ExpectModelError(R"({"clf": {"k": 1e400}})", "outside the range of a double");
  ExpectModelError("[1, 2]", "must be a JSON object");
  ExpectModelError(edited([](json& j) { j.erase("clf"); }), "missing field 'clf'");
  ExpectModelError(edited([](json& j) { j["system"]["name"] = "acrobot"; }), "unknown system");
  ExpectModelError(edited([](json& j) { j["system"]["parameters"]["mass"] = 1; }),
                   "unknown parameter");
  ExpectModelError(edited([](json& j) { j["system"]["parameters"]["m"] = "heavy"; }),
                   "must be a number");
  ExpectModelError(edited([](json& j) { j["clf"]["layers"][0]["weights"][0][0] = nullptr; }),
                   "clf.layers[0].weights[0][0]");  // NaN is written as null
  ExpectModelError(edited([](json& j) { j["clf"]["layers"][1]["bias"].push_back(0.5); }),
                   "layers[1]");
  ExpectModelError(edited([](json& j) { j["clf"]["layers"][0]["activation"] = "swish"; }),
                   "unknown activation");
  ExpectModelError(edited([](json& j) { j["clf"]["k"] = -1; }), "k = -1");
  ExpectModelError(edited([](json& j) { j["clf"]["kind"] = "icnn"; }), "clf.kind");
  ExpectModelError(edited([](json& j) {
                     j["overlooked_radius"] = 0.2;
                     j["disc_outer_radius"] = 0.1;
                   }),
                   "disc_outer_radius");
  {  // a disc radius round-trips; none is written for a model without one
    Model m = SosModel("pendulum");
    EXPECT_FALSE(ModelToJson(m).contains("disc_outer_radius"));
    m.overlooked_radius = 0.2;
    m.disc_outer_radius = 4.0;
    EXPECT_EQ(ModelFromJson(ModelToJson(m), Registry()).disc_outer_radius, 4.0);
  }
  ExpectModelError(edited([](json& j) {
                     j["controller"]["q1"] = json::array({2, 2});
                   }),
                   "controller.q1");
  ExpectModelError(edited([](json& j) {
                     j["system"]["domain"]["lo"] = json::array({1, -4});
                   }),
                   "does not contain the equilibrium");
  ExpectModelError(edited([](json& j) { j["system"]["input_bounds"]["lo"] = json::array({1}); }),
                   "exclude the equilibrium input");
  ExpectModelError(edited([](json& j) {
                     j["system"]["s_star"] = json::array({1, 0});
                   }),
                   "not an equilibrium");
}

// A model of learned dynamics round-trips its networks; bad networks are named.
TEST(ModelIoTest, LearnedDynamicsRoundTripAndBadNetworksAreNamed) {
  Model m = SosModel("path_following");
  const int n = 2, m_in = 1;
  m.problem.system = std::make_shared<LearnedSystem>(
      m.problem.system, Mlp::Random(n, {5}, n * n, Activation::kTanh, Activation::kIdentity, 1),
      Mlp::Random(n, {5}, n * m_in, Activation::kTanh, Activation::kIdentity, 2), m.problem.s_star,
      m.problem.u_star);
  const json j = ModelToJson(m);
  ASSERT_TRUE(j["system"].contains("learned_dynamics"));
  const Model back = ModelFromJson(j, Registry());
  EXPECT_EQ(ModelToJson(back).dump(), j.dump());
  ASSERT_NE(dynamic_cast<const LearnedSystem*>(back.problem.system.get()), nullptr);
  // The true system is the named one; a model without learned dynamics is its own.
  EXPECT_EQ(TrueSystem(back.problem.system)->name(), "path_following");
  EXPECT_EQ(dynamic_cast<const LearnedSystem*>(TrueSystem(back.problem.system).get()), nullptr);
  auto edited = [&](const std::function<void(json&)>& edit) { return Edited(j, edit); };
  // G must give n x m outputs, A n x n.
  ExpectModelError(edited([](json& x) {
                     json& out = x["system"]["learned_dynamics"]["input_matrix"][1];
                     out["weights"].push_back(out["weights"][0]);
                     out["bias"].push_back(0.0);
                   }),
                   "learned input network");
  ExpectModelError(edited([](json& x) { x["system"]["learned_dynamics"].erase("drift_matrix"); }),
                   "drift_matrix");
  ExpectModelError(edited([](json& x) { x["system"]["learned_dynamics"]["extra"] = 1; }), "extra");
}

// Strict reading: duplicate and unknown keys are errors naming them, fields that change V have
// no default, and a malformed file says where it breaks.
TEST(ModelIoTest, StrictReadingRefusesDuplicatesUnknownKeysAndMissingActivations) {
  const json good = ModelToJson(SosModel("pendulum"));
  std::string text = good.dump();
  // "k": 6 then "k": 0: the last would win silently in a lenient reader.
  const size_t k_at = text.find("\"k\":");
  ASSERT_NE(k_at, std::string::npos);
  ExpectModelError(text.substr(0, k_at) + "\"k\":0," + text.substr(k_at),
                   "duplicate key 'k' in 'clf'");
  ExpectModelError("{\"format\": \"lyap-model\", \"format\": \"lyap-model\"}",
                   "duplicate key 'format' in the top level");
  // The same key in two different objects is fine (the layers all have "bias").
  EXPECT_NO_THROW(ParseModel(text, Registry(), "model.json"));
  auto edited = [&](const std::function<void(json&)>& edit) { return Edited(good, edit); };
  ExpectModelError(edited([](json& j) { j["clf"]["kk"] = 6; }), "unknown field 'clf.kk'");
  ExpectModelError(edited([](json& j) { j["notes"] = "mine"; }), "unknown field 'notes'");
  ExpectModelError(edited([](json& j) { j["system"]["domian"] = j["system"]["domain"]; }),
                   "unknown field 'system.domian'");
  ExpectModelError(edited([](json& j) {
                     j["system"]["domain"]["mid"] = json::array({0, 0});
                   }),
                   "unknown field 'system.domain.mid'");
  ExpectModelError(edited([](json& j) { j["clf"]["layers"][2]["act"] = "tanh"; }),
                   "unknown field 'clf.layers[2].act'");
  ExpectModelError(edited([](json& j) { j["controller"]["gain"] = 1; }),
                   "unknown field 'controller.gain'");
  ExpectModelError(edited([](json& j) { j["clf"]["layers"][2].erase("activation"); }),
                   "missing field 'clf.layers[2].activation'");
  // A NaN written by a non-JSON writer: where it is and why.
  const size_t bias_at = text.find("\"bias\":[") + 8;
  ExpectModelError(text.substr(0, bias_at) + "NaN," + text.substr(bias_at), "line 1, column");
  ExpectModelError(text.substr(0, bias_at) + "NaN," + text.substr(bias_at), "no NaN or Infinity");
  ExpectModelError(text.substr(0, text.size() - 3), "truncated");
}

// A network CLF's fields change V, so none of them has a default.
TEST(ModelIoTest, NetworkClfFieldsAreRequired) {
  const Problem p = Problem::Default(Registry().Create("pendulum", {}));
  json j = ModelToJson(SosModel("pendulum"));
  json layers = j["clf"]["layers"];
  layers.back()["weights"] = json::array({layers.back()["weights"][0]});
  layers.back()["bias"] = json::array({0.0});
  j["clf"] = {
      {"kind", "mlp"}, {"layers", layers}, {"subtract_at_equilibrium", true}, {"l1_weight", 0.1}};
  EXPECT_NO_THROW(ParseModel(j.dump(), Registry(), "m.json"));
  for (const char* field : {"subtract_at_equilibrium", "l1_weight"}) {
    json broken = j;
    broken["clf"].erase(field);
    try {
      ParseModel(broken.dump(), Registry(), "m.json");
      ADD_FAILURE() << "accepted an mlp CLF without " << field;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(StrCat("missing field 'clf.", field, "'")),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(ModelIoTest, MissingFile) {
  EXPECT_THROW(LoadModel("/nonexistent/model.json", Registry()), InputError);
  // A directory, and a file with no end (read in bounded chunks, refused past the cap).
  try {
    LoadModel("/tmp", Registry());
    ADD_FAILURE() << "read a directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("is a directory"), std::string::npos) << e.what();
  }
  try {
    ReadTextFile("/dev/zero", 1 << 20, "model file");
    ADD_FAILURE() << "read /dev/zero";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("larger than 1 MiB"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lyap

namespace lyap {
namespace {

// The kinds model.json knows come from one registry: each name is unique, unknown kinds are
// refused with the registered names, and a front end can add a kind of its own that then
// round-trips like a built-in (here the autonomous `none` controller, which has no built-in
// JSON form).
TEST(ComponentFormatsTest, RegistryNamesKindsAndTakesNewOnes) {
  EXPECT_EQ(ClfKindNames(), "\"sos\", \"mlp\" or \"quadratic\"");
  EXPECT_EQ(ControllerKindNames(),
            "\"clf_bounded\", \"lqr\", \"lqr_unbounded\", \"tanh_lqr\" or \"network\"");
  EXPECT_THROW(RegisterClfFormat(ClfFormats().front()), InputError);  // name taken
  EXPECT_THROW(RegisterControllerFormat({"half_made", nullptr, nullptr}), InputError);

  const Problem p = Problem::Default(Registry().Create("pendulum", {}));
  const LqrDesign lqr = DesignLqr(p, Mat::Identity(2, 2), Mat::Identity(1, 1));
  const Model unforeseen(p, std::make_unique<QuadraticClf>(lqr.P, p.s_star),
                         std::make_unique<ZeroController>(1));
  try {
    ModelToJson(unforeseen);
    ADD_FAILURE() << "a kind without a format was written";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'none'"), std::string::npos) << e.what();
  }
  json doc = ModelToJson(SosModel("pendulum"));
  doc["controller"]["kind"] = "none";
  try {
    ParseModel(doc.dump(), Registry(), "m.json");
    ADD_FAILURE() << "an unregistered kind was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("\"network\""), std::string::npos) << e.what();
  }

  RegisterControllerFormat(
      {"none", [](const Controller&) { return json::object(); },
       [](const JsonReader&, const Problem& problem) -> std::unique_ptr<Controller> {
         return std::make_unique<ZeroController>(problem.m());
       }});
  const Model back = ParseModel(ModelToJson(unforeseen).dump(), Registry(), "test");
  EXPECT_EQ(back.controller->kind(), "none");
  ExpectSameClosedLoop(unforeseen, back);
}

// Every registered kind writes the kind() of its class and reads back the same closed loop.
TEST(ComponentFormatsTest, EveryBuiltinControllerRoundTrips) {
  const Problem p = Problem::Default(Registry().Create("path_following", {{"v", 1.5}}));
  TrainerOptions o;
  for (const InitialControllerKind& kind : InitialControllerKinds()) {
    const std::unique_ptr<Controller> c = kind.make(p, o);
    EXPECT_EQ(c->kind(), kind.name);
    EXPECT_NE(FindControllerFormat(kind.name), nullptr) << kind.name;
    if (kind.make_gain) {
      EXPECT_EQ(kind.make_gain(p)->kind(), kind.name);
    }
    const Model model(p, std::make_unique<QuadraticClf>(Mat::Identity(2, 2), p.s_star),
                      kind.make(p, o));
    ExpectSameClosedLoop(model, ParseModel(ModelToJson(model).dump(), Registry(), "test"));
  }
  EXPECT_THROW(FindInitialControllerKind("network"), InputError);
}

}  // namespace
}  // namespace lyap
