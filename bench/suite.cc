#include "bench/suite.h"

#include <algorithm>
#include <charconv>

#include "core/base/error.h"
#include "train/methods/methods.h"

namespace lyap::bench {

namespace {

using nlohmann::json;

// The systems whose parameters carry a case grid, with every combination of those values
// (the others at their defaults), in the registry's order.
std::vector<std::pair<std::string, ParameterValues>> ParameterCases(
    const SystemRegistry& registry) {
  std::vector<std::pair<std::string, ParameterValues>> out;
  for (const SystemEntry& e : registry.entries()) {
    std::vector<ParameterValues> grid = {{}};
    for (const ParameterSpec& p : e.parameters) {
      if (p.paper_cases.empty()) continue;
      std::vector<ParameterValues> next;
      for (const ParameterValues& partial : grid)
        for (double v : p.paper_cases) {
          ParameterValues q = partial;
          q[p.name] = v;
          next.push_back(std::move(q));
        }
      grid = std::move(next);
    }
    if (grid.size() == 1 && grid.front().empty()) continue;  // no case grid
    for (ParameterValues& q : grid) out.emplace_back(e.name, std::move(q));
  }
  return out;
}

constexpr uint64_t kFirstSeed = 10, kLastSeed = 19;  // the paper's seeds

void AddSeeded(std::vector<BenchCase>& out, const BenchCase& base) {
  for (uint64_t seed = kFirstSeed; seed <= kLastSeed; ++seed) {
    BenchCase c = base;
    c.seed = seed;
    out.push_back(std::move(c));
  }
}

// Short runs for the tests: coarse grids and capped epochs, the sound proof as usual.
std::vector<BenchCase> SmokeCases() {
  const std::vector<std::pair<std::string, std::string>> pendulum = {
      {"check_spacing", "0.1"}, {"grow_epochs", "20"},     {"learn_spacing", "0.2"},
      {"max_epochs", "60"},     {"random_points", "1000"}, {"verify_spacing", "0.02"}};
  const std::vector<std::pair<std::string, std::string>> path_following = {
      {"check_spacing", "0.02"}, {"grow_epochs", "20"},     {"learn_spacing", "0.04"},
      {"max_epochs", "60"},      {"random_points", "1000"}, {"verify_spacing", "0.01"}};
  std::vector<std::pair<std::string, std::string>> nlc = pendulum;
  nlc.push_back({"baseline_max_epochs", "30"});
  std::sort(nlc.begin(), nlc.end());
  return {
      {"pendulum", {{"l", 1.0}, {"m", 1.0}}, 10, "ours", true, pendulum},
      {"pendulum", {{"l", 1.0}, {"m", 1.5}}, 11, "ours", false, pendulum},
      {"path_following", {{"kappa", 1.0}, {"v", 1.0}}, 10, "ours", true, path_following},
      {"pendulum", {{"l", 1.0}, {"m", 1.0}}, 10, "lqr", false, pendulum},
      {"pendulum", {{"l", 1.0}, {"m", 1.0}}, 10, "nlc", false, nlc},
  };
}

}  // namespace

json CaseToJson(const BenchCase& c) {
  json overrides = json::object();
  for (const auto& [k, v] : c.overrides) overrides[k] = v;
  json parameters = json::object();
  for (const auto& [k, v] : c.parameters) parameters[k] = v;
  return {{"system", c.system}, {"parameters", parameters}, {"seed", c.seed},
          {"method", c.method}, {"shaping", c.shaping},     {"overrides", overrides}};
}

BenchCase CaseFromJson(const json& j) {
  auto need = [&](const char* key, json::value_t type) -> const json& {
    if (!j.is_object() || !j.contains(key)) throw InputError(StrCat("a case needs \"", key, "\""));
    const json& v = j.at(key);
    const bool ok =
        type == json::value_t::number_unsigned ? v.is_number_unsigned() : v.type() == type;
    if (!ok) throw InputError(StrCat("the case's \"", key, "\" has the wrong type"));
    return v;
  };
  BenchCase c;
  c.system = need("system", json::value_t::string).get<std::string>();
  for (const auto& [k, v] : need("parameters", json::value_t::object).items()) {
    if (!v.is_number()) throw InputError(StrCat("the case's parameter ", k, " is not a number"));
    c.parameters[k] = v.get<double>();
  }
  c.seed = need("seed", json::value_t::number_unsigned).get<uint64_t>();
  c.method = need("method", json::value_t::string).get<std::string>();
  c.shaping = need("shaping", json::value_t::boolean).get<bool>();
  for (const auto& [k, v] : need("overrides", json::value_t::object).items()) {
    if (!v.is_string()) throw InputError(StrCat("the case's override ", k, " is not a string"));
    c.overrides.emplace_back(k, v.get<std::string>());
  }
  return c;
}

std::string CaseKey(const BenchCase& c) { return CaseToJson(c).dump(); }

std::string CaseLabel(const BenchCase& c) {
  std::string text = c.system;
  for (const auto& [k, v] : c.parameters) text += StrCat(" ", k, "=", v);
  text += StrCat(" seed ", c.seed, " ", c.method, c.shaping ? " shaping" : " no-shaping");
  for (const auto& [k, v] : c.overrides) text += StrCat(" ", k, "=", v);
  return text;
}

const std::vector<std::string>& SuiteNames() {
  static const std::vector<std::string> names = {"paper", "paper-ours", "eta1", "smoke"};
  return names;
}

std::vector<BenchCase> SuiteCases(const std::string& suite, const SystemRegistry& registry) {
  std::vector<BenchCase> out;
  const auto grid = ParameterCases(registry);
  if (suite == "paper-ours") {
    for (const auto& [system, params] : grid) AddSeeded(out, {system, params, 0, "ours", true, {}});
  } else if (suite == "paper") {
    for (const auto& [system, params] : grid) {
      for (const std::string method : {"ours", "ours-t", "ours-l", "nlc", "ulc"})
        for (const bool shaping : {true, false})
          if (!shaping || FindMethod(method).has_shaping_term)
            AddSeeded(out, {system, params, 0, method, shaping, {}});
      AddSeeded(out, {system, params, 0, "lsnnc", false, {}});
      out.push_back({system, params, kFirstSeed, "lqr", false, {}});
    }
  } else if (suite == "eta1") {
    for (const char* eta1 : {"0.1", "0.5", "1", "2", "3", "5", "7", "9"})
      for (const auto& [system, params] : grid)
        AddSeeded(
            out, {system, params, 0, "ours", true, {{"eta1", eta1}, {"roa_objective", "shaping"}}});
  } else if (suite == "smoke") {
    out = SmokeCases();
  } else {
    std::string known;
    for (const std::string& s : SuiteNames()) known += (known.empty() ? "" : ", ") + s;
    throw InputError(StrCat("unknown suite \"", suite, "\" (known: ", known, ")"));
  }
  return out;
}

std::vector<BenchCase> FilterCases(std::vector<BenchCase> cases, const CaseFilter& filter,
                                   const SystemRegistry& registry) {
  for (const std::string& s : filter.systems) registry.Find(s);  // throws for unknown names
  for (const std::string& m : filter.methods) FindMethod(m);
  for (const auto& [name, values] : filter.parameters) {
    bool known = false;
    for (const SystemEntry& e : registry.entries())
      for (const ParameterSpec& p : e.parameters) known = known || p.name == name;
    if (!known) throw InputError(StrCat("no system has a parameter named \"", name, "\""));
  }
  auto keep = [&](const BenchCase& c) {
    auto in = [](const auto& list, const auto& x) {
      return list.empty() || std::find(list.begin(), list.end(), x) != list.end();
    };
    if (!in(filter.systems, c.system) || !in(filter.methods, c.method) || !in(filter.seeds, c.seed))
      return false;
    if (filter.shaping && *filter.shaping != c.shaping) return false;
    for (const auto& [name, values] : filter.parameters) {
      const auto it = c.parameters.find(name);
      if (it != c.parameters.end() && !in(values, it->second)) return false;
    }
    return true;
  };
  std::vector<BenchCase> out;
  for (BenchCase& c : cases) {
    if (!keep(c)) continue;
    for (const auto& [k, v] : filter.overrides) {
      auto it = std::find_if(c.overrides.begin(), c.overrides.end(),
                             [&](const auto& o) { return o.first == k; });
      if (it != c.overrides.end())
        it->second = v;
      else
        c.overrides.emplace_back(k, v);
    }
    std::sort(c.overrides.begin(), c.overrides.end());
    out.push_back(std::move(c));
  }
  return out;
}

Shard ParseShard(const std::string& text) {
  const auto slash = text.find('/');
  Shard s;
  auto whole = [&](const std::string& part, int& value) {
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), value);
    return ec == std::errc() && end == part.data() + part.size() && !part.empty();
  };
  if (slash == std::string::npos || !whole(text.substr(0, slash), s.index) ||
      !whole(text.substr(slash + 1), s.count) || s.count < 1 || s.index < 1 || s.index > s.count)
    throw InputError(StrCat("--shard wants K/N with 1 <= K <= N (e.g. 2/4), not \"", text, "\""));
  return s;
}

std::vector<BenchCase> ShardOf(const std::vector<BenchCase>& cases, const Shard& shard) {
  std::vector<BenchCase> out;
  for (size_t i = static_cast<size_t>(shard.index - 1); i < cases.size();
       i += static_cast<size_t>(shard.count))
    out.push_back(cases[i]);
  return out;
}

}  // namespace lyap::bench
