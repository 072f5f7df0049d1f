// lyap_bench: the benchmark (docs/benchmarks.md).
//
//   lyap_bench run SUITE --results FILE [filters] [--shard K/N] [--threads T] [--list]
//   mpirun -n N lyap_bench run SUITE --results FILE ...   (built with MPI)
//   lyap_bench merge --out FILE RESULTS...
//   lyap_bench report RESULTS... [--out FILE] [--figures DIR]
//   lyap_bench timings [--seeds ...] [--out docs/timings.md]
#include <csignal>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>

#include "bench/report.h"
#include "bench/results_file.h"
#include "bench/sweep.h"
#include "bench/timings.h"
#include "core/base/error.h"
#include "core/io/atomic_file.h"
#include "train/loop/trainer_options.h"

namespace {

using namespace lyap;
using namespace lyap::bench;

std::atomic<bool> g_cancel{false};
void OnSignal(int) { g_cancel.store(true); }

struct RunArgs {
  std::string suite, results, shard = "1/1", shaping;
  std::vector<std::string> systems, methods, params, sets;
  std::vector<uint64_t> seeds;
  int threads = 0;
  bool list = false, quiet = false, sound = true;
};

std::vector<std::string> SplitList(const std::string& text, char sep) {
  std::vector<std::string> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, sep)) out.push_back(item);
  return out;
}

std::pair<std::string, std::string> Assignment(const std::string& text, const char* flag) {
  const auto eq = text.find('=');
  if (eq == std::string::npos || eq == 0)
    throw InputError(StrCat(flag, " wants NAME=VALUE, not \"", text, "\""));
  return {text.substr(0, eq), text.substr(eq + 1)};
}

int Run(const RunArgs& a) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  CaseFilter filter;
  filter.systems = a.systems;
  filter.methods = a.methods;
  filter.seeds = a.seeds;
  for (const std::string& p : a.params) {
    const auto [name, values] = Assignment(p, "--param");
    std::vector<double> list;
    for (const std::string& v : SplitList(values, ','))
      list.push_back(ParseFiniteNumber("--param " + name, v));
    filter.parameters.emplace_back(name, list);
  }
  if (!a.shaping.empty()) filter.shaping = a.shaping == "on";
  for (const std::string& s : a.sets) {
    const auto [name, value] = Assignment(s, "--set");
    TrainerOptions probe;
    SetTrainerOption(probe, name, value);  // an unknown option or bad value fails here
    filter.overrides.emplace_back(name, value);
  }
  const std::vector<BenchCase> cases =
      ShardOf(FilterCases(SuiteCases(a.suite, registry), filter, registry), ParseShard(a.shard));
  if (a.list) {
    if (MpiRank() == 0) {
      for (const BenchCase& c : cases) std::cout << CaseLabel(c) << "\n";
      std::cout << cases.size() << " cases\n";
    }
    return 0;
  }
  if (a.results.empty()) throw InputError("lyap_bench run needs --results FILE (or --list)");
  SweepOptions options;
  options.results = a.results;
  options.run.threads = a.threads;
  options.run.sound = a.sound;
  options.quiet = a.quiet;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const SweepSummary s = RunSweep(registry, cases, options, &g_cancel);
  if (MpiRank() == 0)
    std::cerr << "lyap_bench: " << s.cases << " cases: " << s.skipped << " already in " << a.results
              << ", " << s.ran << " run (" << s.errors << " errors)"
              << (s.interrupted ? "; interrupted, rerun to go on" : "") << "\n";
  return s.interrupted ? 130 : 0;
}

int Merge(const std::string& out, const std::vector<std::string>& inputs) {
  std::vector<std::vector<ResultRecord>> files;
  for (const std::string& in : inputs)
    files.push_back(ReadResults(in, false, IncompleteLine::kRefuse));
  const std::vector<ResultRecord> merged = MergeResults(files);
  std::string text;
  for (const ResultRecord& r : merged) text += r.json.dump() + "\n";
  WriteFileAtomically(out, text);
  std::cerr << "lyap_bench: " << merged.size() << " cases from " << inputs.size() << " files into "
            << out << "\n";
  return 0;
}

int ReportCommand(const std::vector<std::string>& inputs, const std::string& out,
                  const std::string& figures) {
  std::vector<std::vector<ResultRecord>> files;
  for (const std::string& in : inputs)
    files.push_back(ReadResults(in, false, IncompleteLine::kRefuse));
  ReportOptions options;
  options.sources = inputs;
  options.figures_dir = figures;
  const Report report = WriteReport(MergeResults(files), options);
  if (out.empty())
    std::cout << report.markdown;
  else
    WriteFileAtomically(out, report.markdown);
  for (const auto& f : report.figures) std::cerr << "wrote " << f.string() << "\n";
  return 0;
}

int Main(int argc, char** argv) {
  CLI::App app{"lyap_bench: the paper's experiments as a resumable benchmark, and timings"};
  app.require_subcommand(1);

  RunArgs run;
  CLI::App* r = app.add_subcommand("run", "Run a suite of cases into a results file (resumable)");
  r->add_option("suite", run.suite, "paper, paper-ours, eta1 or smoke")->required();
  r->add_option("--results", run.results, "Results file (JSON Lines; cases in it are skipped)");
  r->add_option("--systems", run.systems, "Only these systems")->delimiter(',');
  r->add_option("--methods", run.methods, "Only these methods")->delimiter(',');
  r->add_option("--seeds", run.seeds, "Only these seeds")->delimiter(',');
  r->add_option("--param", run.params, "Only these parameter values NAME=V1,V2 (repeatable)");
  r->add_option("--shaping", run.shaping, "Only cases with shaping on|off")
      ->check(CLI::IsMember({"on", "off"}));
  r->add_option("--set", run.sets, "Training option NAME=VALUE for every case (repeatable)");
  r->add_option("--shard", run.shard, "Run part K of N (K/N; every N-th case from the K-th)");
  r->add_option("--threads", run.threads, "OpenMP threads per case (per rank), 0 = all")
      ->check(CLI::Range(0, 4096));
  r->add_flag("--list", run.list, "Print the cases and their number, run nothing");
  r->add_flag("--sound,!--no-sound", run.sound, "Prove each certified level (default on)");
  r->add_flag("--quiet,-q", run.quiet, "No progress lines");

  std::string merge_out;
  std::vector<std::string> merge_in;
  CLI::App* m = app.add_subcommand("merge", "Join results files (shards); refuse conflicts");
  m->add_option("--out", merge_out, "Merged results file")->required();
  m->add_option("results", merge_in, "Results files")->required()->check(CLI::ExistingFile);

  std::string report_out, figures;
  std::vector<std::string> report_in;
  CLI::App* p = app.add_subcommand("report", "Markdown tables shaped like the paper's");
  p->add_option("results", report_in, "Results files")->required()->check(CLI::ExistingFile);
  p->add_option("--out", report_out, "Markdown file (default: standard output)");
  p->add_option("--figures", figures, "Directory for the Fig. 5 PNGs (eta1 suite)");

  TimingsOptions timings;
  CLI::App* t = app.add_subcommand("timings", "Time the default cases (docs/timings.md)");
  t->add_option("--seeds", timings.seeds, "Seeds of ours")->delimiter(',');
  t->add_option("--systems", timings.systems, "Systems")->delimiter(',');
  t->add_option("--grid-repeats", timings.grid_repeats, "Repeats of each timed check")
      ->check(CLI::Range(1, 100));
  t->add_option("--method-seeds", timings.method_seeds, "Seeds of the other methods")
      ->delimiter(',');
  t->add_option("--methods", timings.methods, "Other methods (none for none)")->delimiter(',');
  t->add_option("--out", timings.out, "Markdown file");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  try {
    if (r->parsed()) return Run(run);
    if (m->parsed()) return Merge(merge_out, merge_in);
    if (p->parsed()) return ReportCommand(report_in, report_out, figures);
    if (timings.methods == std::vector<std::string>{"none"}) timings.methods.clear();
    return RunTimings(timings);
  } catch (const std::exception& e) {
    if (MpiRank() == 0) std::cerr << "lyap_bench: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace

int main(int argc, char** argv) {
  InitMpi(&argc, &argv);
  const int status = Main(argc, argv);
  if (status == 1 && MpiSize() > 1) AbortMpi(1);  // the other ranks would wait for ever
  FinalizeMpi();
  return status;
}
