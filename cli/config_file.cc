#include "cli/config_file.h"

#include <toml++/toml.h>

#include "core/base/error.h"
#include "core/io/text_file.h"

namespace lyap {

namespace {

std::string Where(const toml::node& node) {
  const auto& src = node.source();
  return StrCat(" (line ", src.begin.line, ")");
}

double Number(const toml::node& node, const std::string& key) {
  if (auto v = node.value<double>()) return *v;
  throw InputError("config: '" + key + "' must be a number" + Where(node));
}

Vec Numbers(const toml::node& node, const std::string& key) {
  const toml::array* arr = node.as_array();
  if (!arr) throw InputError("config: '" + key + "' must be an array of numbers" + Where(node));
  Vec v(arr->size());
  for (size_t i = 0; i < arr->size(); ++i) v[i] = Number(*arr->get(i), StrCat(key, "[", i, "]"));
  return v;
}

Box ReadBox(const toml::node& node, const std::string& key) {
  const toml::table* t = node.as_table();
  if (!t || !t->contains("lo") || !t->contains("hi"))
    throw InputError("config: '" + key + "' must be a table { lo = [...], hi = [...] }" +
                     Where(node));
  return Box{Numbers(*t->get("lo"), key + ".lo"), Numbers(*t->get("hi"), key + ".hi")};
}

// A [train] value as the text SetTrainerOption reads.
std::string AsText(const toml::node& node, const std::string& key) {
  if (auto s = node.value_exact<std::string>()) return *s;
  if (auto b = node.value_exact<bool>()) return *b ? "true" : "false";
  if (auto i = node.value_exact<int64_t>()) return std::to_string(*i);
  if (auto d = node.value_exact<double>()) return StrCat(*d);
  if (const toml::array* arr = node.as_array()) {
    std::string out;
    for (size_t i = 0; i < arr->size(); ++i)
      out += (i ? "," : "") + AsText(*arr->get(i), StrCat(key, "[", i, "]"));
    return out;
  }
  throw InputError("config: [train] '" + key + "' has an unsupported type" + Where(node));
}

}  // namespace

RunConfig LoadRunConfig(const std::filesystem::path& path) {
  return ParseRunConfig(ReadTextFile(path, kMaxConfigFileBytes, "config"), path.string());
}

RunConfig ParseRunConfig(const std::string& text, const std::string& name) {
  const std::filesystem::path path(name);  // for the messages below
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    throw InputError(StrCat("config '", path.string(), "': ", e.description(), " at line ",
                            e.source().begin.line, ", column ", e.source().begin.column));
  }
  RunConfig config;
  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (k != "system" && k != "train")
      throw InputError("config '" + path.string() + "': unknown table '" + k +
                       "' (expected [system] and [train])");
    if (!node.is_table()) throw InputError("config: '" + k + "' must be a table");
  }
  if (const toml::table* sys = root["system"].as_table()) {
    for (const auto& [key, node] : *sys) {
      const std::string k(key.str());
      if (k == "name") {
        auto name = node.value_exact<std::string>();
        if (!name) throw InputError("config: system.name must be a string" + Where(node));
        config.system = *name;
      } else if (k == "parameters") {
        const toml::table* params = node.as_table();
        if (!params) throw InputError("config: system.parameters must be a table" + Where(node));
        for (const auto& [pk, pv] : *params)
          config.parameters[std::string(pk.str())] =
              Number(pv, "system.parameters." + std::string(pk.str()));
      } else if (k == "domain") {
        config.domain = ReadBox(node, "system.domain");
      } else if (k == "input_bounds") {
        config.input_bounds = ReadBox(node, "system.input_bounds");
      } else {
        throw InputError("config: unknown key system." + k +
                         " (expected name, parameters, domain, input_bounds)" + Where(node));
      }
    }
  }
  if (const toml::table* train = root["train"].as_table())
    for (const auto& [key, node] : *train)
      config.train.emplace_back(std::string(key.str()), AsText(node, std::string(key.str())));
  return config;
}

}  // namespace lyap
