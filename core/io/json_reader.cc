#include "core/io/json_reader.h"

#include <cmath>
#include <set>
#include <vector>

namespace lyap {

using nlohmann::json;

void JsonReader::only(std::initializer_list<const char*> known) const {
  if (!j_.is_object()) fail("must be an object");
  for (const auto& item : j_.items()) {
    bool found = false;
    for (const char* k : known) found = found || item.key() == k;
    if (found) continue;
    std::string names;
    for (const char* k : known) names += StrCat(names.empty() ? "" : ", ", k);
    throw InputError(StrCat("unknown field '", sub(item.key()), "' (the fields here are ", names,
                            "; docs/model-format.md)"));
  }
}

json ParseJson(const std::string& text, const std::string& source) {
  // One set of keys per open object, and the key path to it for the message.
  std::vector<std::set<std::string>> keys;
  std::vector<std::string> path;
  auto where = [&] {
    std::string p;
    for (const std::string& k : path) p += StrCat(p.empty() ? "" : ".", k);
    return p.empty() ? std::string("the top level") : "'" + p + "'";
  };
  const json::parser_callback_t refuse_duplicates = [&](int, json::parse_event_t event,
                                                        json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
        keys.emplace_back();
        path.emplace_back();
        break;
      case json::parse_event_t::key: {
        const std::string key = parsed.get<std::string>();
        path.back().clear();
        if (!keys.back().insert(key).second) {
          path.pop_back();
          throw InputError(StrCat(source, ": duplicate key '", key, "' in ", where(),
                                  ": JSON readers disagree on which one counts, so lyap refuses"));
        }
        path.back() = key;
        break;
      }
      case json::parse_event_t::object_end:
        keys.pop_back();
        path.pop_back();
        break;
      default:
        break;
    }
    return true;
  };
  try {
    return json::parse(text, refuse_duplicates);
  } catch (const json::parse_error& e) {
    // Line and column of the byte where parsing stopped.
    const size_t at = std::min<size_t>(e.byte > 0 ? e.byte - 1 : 0, text.size());
    size_t line = 1, column = 1;
    for (size_t i = 0; i < at; ++i) {
      if (text[i] == '\n') {
        ++line;
        column = 1;
      } else {
        ++column;
      }
    }
    const bool truncated = e.byte >= text.size();
    throw InputError(StrCat(source, ": not valid JSON at line ", line, ", column ", column,
                            truncated ? " (the text ends early: a truncated file?)"
                                      : " (malformed there; note that JSON has no NaN or "
                                        "Infinity, every number must be finite)"));
  } catch (const json::out_of_range& e) {
    // A number too large for a double (1e400): the parser names it.
    throw InputError(StrCat(source, ": a number is outside the range of a double (", e.what(),
                            "); every number must be finite"));
  } catch (const json::exception& e) {
    throw InputError(StrCat(source, ": not valid JSON (", e.what(), ")"));
  }
}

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

Box ReadBox(const JsonReader& r, int dim) {
  r.only({"lo", "hi"});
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

Mlp ReadLayers(const JsonReader& layers, int n) {
  if (!layers.raw().is_array() || layers.raw().empty()) layers.fail("must be a non-empty array");
  std::vector<DenseLayer> net;
  long in = n;
  for (size_t l = 0; l < layers.raw().size(); ++l) {
    const JsonReader L(layers.raw()[l], StrCat(layers.path(), "[", l, "]"));
    L.only({"weights", "bias", "activation"});
    DenseLayer layer;
    layer.b = L.at("bias").vector();
    layer.W = L.at("weights").matrix(layer.b.size(), in);
    // Required: it changes V, and the output layer's is usually not the hidden layers'.
    const JsonReader activation = L.at("activation");
    try {
      layer.activation = ActivationFromString(activation.string());
    } catch (const InputError& e) {
      activation.fail(e.what());
    }
    in = layer.W.rows();
    net.push_back(std::move(layer));
  }
  return Mlp(std::move(net));
}

}  // namespace lyap
