#pragma once
// The benchmark's results file: JSON Lines, one finished case per line (bench/run_case.h
// writes the record). Lines are appended whole and fsync'ed, so a killed sweep loses at most
// the cases in flight, and a rerun skips every case already in the file.
#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench/suite.h"

namespace lyap::bench {

struct ResultRecord {
  nlohmann::json json;
  BenchCase bench_case;  // parsed from json["case"]
  std::string key;       // CaseKey(bench_case)
  std::string source;    // "FILE line N", for messages
};

// What to do with a last line that has no newline: the trace of a run killed while writing.
enum class IncompleteLine {
  kRefuse,       // InputError naming the line (report, merge)
  kDropAndWarn,  // dropped from the file with a warning on stderr, so the case runs again
};

// The records of `path` in file order; a missing file is empty when `missing_ok`. A line that
// is not a JSON object with a valid "case" and a "status" of "ok" or "error" is an InputError
// naming the file and line: nothing is dropped silently.
std::vector<ResultRecord> ReadResults(const std::filesystem::path& path, bool missing_ok,
                                      IncompleteLine incomplete);

// Appends `record` as one line with a single write, then fsyncs the file (and, when it was
// created, its directory). Throws InputError when the file cannot be written.
void AppendResult(const std::filesystem::path& path, const nlohmann::json& record);

// The part of a record that a rerun of the same case must reproduce: its status, verdicts,
// levels, areas and epochs (not its timings, machine or revision).
nlohmann::json RecordOutcome(const nlohmann::json& record);

// The records of several files joined by case: a case present twice must have the same
// outcome (else InputError naming both lines); the first copy is kept.
std::vector<ResultRecord> MergeResults(const std::vector<std::vector<ResultRecord>>& files);

}  // namespace lyap::bench
