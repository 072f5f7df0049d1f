#pragma once
// The benchmark's cases and named suites (docs/benchmarks.md, "The paper's experiments").
// A case is everything that decides a run: the system and its parameters, the seed, the
// method, the shaping term and any training-option overrides. Its JSON form is canonical
// (keys sorted), so two runs of the same case have the same key and a sweep can resume.
#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/systems/system_registry.h"

namespace lyap::bench {

struct BenchCase {
  std::string system;
  ParameterValues parameters;  // the paper-grid parameters set; the rest at their defaults
  uint64_t seed = 10;
  std::string method = "ours";
  bool shaping = true;
  // Training options NAME=VALUE applied after the method's (as `lyap train --set`), by name.
  std::vector<std::pair<std::string, std::string>> overrides;
};

nlohmann::json CaseToJson(const BenchCase& c);
// Throws InputError for a malformed case (what a results line must hold).
BenchCase CaseFromJson(const nlohmann::json& j);
// The canonical JSON text: equal for equal cases.
std::string CaseKey(const BenchCase& c);
// "pendulum l=1 m=1.5 seed 12 ours shaping" for progress lines and errors.
std::string CaseLabel(const BenchCase& c);

// The named suites:
//   paper       Table III: every parameter case of the paper's grid x seeds 10-19 x
//               {ours, ours-t, ours-l, nlc, ulc} x shaping on/off (off only for a method
//               without a shaping term), lsnnc without shaping, lqr once per parameter case.
//   paper-ours  ours with shaping over the same 240 cases.
//   eta1        Fig. 5: the paper's method (ours, shaping in both phases: roa_objective =
//               shaping), eta1 in {0.1, 0.5, 1, 2, 3, 5, 7, 9}, the same cases. (lyap's default
//               grows the ROA with the soft-area objective, on which eta1 has no effect.)
//   smoke       a few short cases (coarse grids, capped epochs) for the tests.
const std::vector<std::string>& SuiteNames();
// Throws InputError naming the suites for an unknown name.
std::vector<BenchCase> SuiteCases(const std::string& suite, const SystemRegistry& registry);

// Narrows a suite; an empty list keeps everything.
struct CaseFilter {
  std::vector<std::string> systems;
  std::vector<std::string> methods;
  std::vector<uint64_t> seeds;
  std::vector<std::pair<std::string, std::vector<double>>> parameters;  // name -> values kept
  std::optional<bool> shaping;
  // Added to every case's overrides (replacing a suite's own value of the same name).
  std::vector<std::pair<std::string, std::string>> overrides;
};
// Throws InputError for a system, method or parameter the registry does not know.
std::vector<BenchCase> FilterCases(std::vector<BenchCase> cases, const CaseFilter& filter,
                                   const SystemRegistry& registry);

// "K/N" with 1 <= K <= N: the K-th of N disjoint parts (every N-th case from the (K-1)-th),
// whose union over K is the whole list in order. Throws InputError for anything else.
struct Shard {
  int index = 1, count = 1;
};
Shard ParseShard(const std::string& text);
std::vector<BenchCase> ShardOf(const std::vector<BenchCase>& cases, const Shard& shard);

}  // namespace lyap::bench
