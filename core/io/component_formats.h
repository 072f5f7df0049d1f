#pragma once
// The CLF and controller kinds model.json knows, registered by name like systems are: each
// entry writes its component's JSON and reads it back (docs/model-format.md lists the fields).
// model_io.cc looks kinds up here, so a new CLF or controller adds one entry and no branch.
// A front end may register kinds of its own before it reads or writes models.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/clf/clf.h"
#include "core/control/controller.h"
#include "core/io/json_reader.h"
#include "core/systems/problem.h"

namespace lyap {

struct ClfFormat {
  std::string kind;  // Clf::kind() of the class it writes, and the "kind" field
  // The "clf" object without its "kind" (added by the caller).
  std::function<nlohmann::json(const Clf&)> write;
  // From the "clf" object; InputError naming the field on bad input.
  std::function<std::unique_ptr<Clf>(const JsonReader&, const Problem&)> read;
};

struct ControllerFormat {
  std::string kind;  // Controller::kind() and the "kind" field
  std::function<nlohmann::json(const Controller&)> write;
  std::function<std::unique_ptr<Controller>(const JsonReader&, const Problem&)> read;
};

// The registered kinds, built-ins first (sos, mlp, quadratic; clf_bounded, lqr,
// lqr_unbounded, tanh_lqr, network).
const std::vector<ClfFormat>& ClfFormats();
const std::vector<ControllerFormat>& ControllerFormats();
// Adds a kind; throws InputError when the name is taken. Not thread-safe: register at start-up.
void RegisterClfFormat(ClfFormat format);
void RegisterControllerFormat(ControllerFormat format);
// The entry for `kind`, or nullptr.
const ClfFormat* FindClfFormat(const std::string& kind);
const ControllerFormat* FindControllerFormat(const std::string& kind);
// "\"a\", \"b\" or \"c\"": the registered names, for error messages.
std::string ClfKindNames();
std::string ControllerKindNames();

}  // namespace lyap
