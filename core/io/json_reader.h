#pragma once
// The JSON vocabulary of lyap's files: typed, path-reporting reads (JsonReader), and the forms
// of vectors, matrices, boxes and MLP layers (docs/model-format.md) shared by model.json and
// the component formats (core/io/component_formats.h).
#include <cmath>
#include <initializer_list>
#include <string>

#include <nlohmann/json.hpp>

#include "core/base/error.h"
#include "core/base/types.h"
#include "core/math/box.h"
#include "core/nn/mlp.h"

namespace lyap {

// Typed access to a JSON tree that reports the dotted path of whatever is wrong.
class JsonReader {
 public:
  JsonReader(const nlohmann::json& j, std::string path) : j_(j), path_(std::move(path)) {}

  bool has(const std::string& key) const { return j_.is_object() && j_.contains(key); }
  JsonReader at(const std::string& key) const {
    if (!j_.is_object()) fail("must be an object");
    if (!j_.contains(key)) throw InputError(StrCat("missing field '", sub(key), "'"));
    return JsonReader(j_.at(key), sub(key));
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
      v[i] = JsonReader(j_[i], StrCat(path_, "[", i, "]")).number();
    return v;
  }
  Mat matrix(long rows = -1, long cols = -1) const {
    if (!j_.is_array() || j_.empty()) fail("must be a non-empty array of rows");
    if (rows >= 0 && static_cast<long>(j_.size()) != rows)
      fail(StrCat("must have ", rows, " rows, has ", j_.size()));
    const long c = cols >= 0 ? cols : (j_[0].is_array() ? static_cast<long>(j_[0].size()) : 0);
    Mat M(j_.size(), c);
    for (size_t i = 0; i < j_.size(); ++i)
      M.row(i) = JsonReader(j_[i], StrCat(path_, "[", i, "]")).vector(c).transpose();
    return M;
  }
  const nlohmann::json& raw() const { return j_; }
  // Refuses (InputError) any key of this object outside `known`: a misspelt field must not
  // fall back to a default silently.
  void only(std::initializer_list<const char*> known) const;
  [[noreturn]] void fail(const std::string& why) const {
    throw InputError(StrCat("field '", path_, "' ", why));
  }

 private:
  std::string sub(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }
  const nlohmann::json& j_;
  std::string path_;
};

// Parses `text` as JSON, refusing duplicate keys (the last would otherwise win silently) and
// saying where malformed text breaks; `source` names the file in messages.
nlohmann::json ParseJson(const std::string& text, const std::string& source);

nlohmann::json ToJson(const Vec& v);
nlohmann::json ToJson(const Mat& M);  // rows of numbers
nlohmann::json BoxToJson(const Box& b);
Box ReadBox(const JsonReader& r, int dim);
nlohmann::json LayersToJson(const Mlp& phi);
// An MLP taking `n` inputs, from a non-empty array of {weights, bias, activation}.
Mlp ReadLayers(const JsonReader& layers, int n);

}  // namespace lyap
