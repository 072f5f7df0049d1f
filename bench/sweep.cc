#include "bench/sweep.h"

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <set>
#include <thread>

#include "bench/results_file.h"
#include "core/base/error.h"

#ifdef LYAP_HAVE_MPI
#include <mpi.h>
#endif

namespace lyap::bench {

using nlohmann::json;

namespace {

// One line per finished case: done / total, the case, its verdict, seconds, time left.
class Progress {
 public:
  Progress(int64_t total, int64_t done, bool quiet) : total_(total), done_(done), quiet_(quiet) {}

  void Finished(const json& record) {
    ++done_;
    ++ran_;
    if (quiet_) return;
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double left = elapsed / static_cast<double>(ran_) * static_cast<double>(total_ - done_);
    std::string verdict;
    if (record.at("status") == "error") {
      verdict = "ERROR " + record.value("error", std::string());
    } else {
      const json& o = record.at("outcome");
      verdict = StrCat(o.at("success").get<bool>() ? "success" : "no success",
                       o.at("sound_proven").get<bool>() ? ", proven" : "", ", area ",
                       FormatShort(o.at("claim_area").get<double>()));
    }
    std::fprintf(stderr, "[%*lld/%lld] %s: %s, %.1f s | about %.0f s left\n",
                 static_cast<int>(std::to_string(total_).size()), static_cast<long long>(done_),
                 static_cast<long long>(total_), CaseLabel(CaseFromJson(record.at("case"))).c_str(),
                 verdict.c_str(), record.at("seconds").value("total", 0.0), left);
  }

 private:
  int64_t total_, done_, ran_ = 0;
  bool quiet_;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

// The indices of the cases not yet in the results file (whose incomplete last line, if any,
// is dropped so that its case runs again).
std::deque<size_t> CasesToRun(const std::vector<BenchCase>& cases, const SweepOptions& options,
                              SweepSummary& summary) {
  std::set<std::string> listed;
  for (const BenchCase& c : cases)
    if (!listed.insert(CaseKey(c)).second)
      throw InputError("the case list holds " + CaseLabel(c) + " twice");
  std::set<std::string> done;
  for (const ResultRecord& r :
       MergeResults({ReadResults(options.results, true, IncompleteLine::kDropAndWarn)}))
    done.insert(r.key);
  std::deque<size_t> todo;
  for (size_t i = 0; i < cases.size(); ++i)
    if (done.count(CaseKey(cases[i])))
      ++summary.skipped;
    else
      todo.push_back(i);
  summary.cases = static_cast<int64_t>(cases.size());
  return todo;
}

void Record(const json& record, const SweepOptions& options, SweepSummary& summary,
            Progress& progress) {
  AppendResult(options.results, record);
  ++summary.ran;
  summary.errors += record.at("status") == "error";
  progress.Finished(record);
}

SweepSummary SerialSweep(const SystemRegistry& registry, const std::vector<BenchCase>& cases,
                         const SweepOptions& options, const std::atomic<bool>* cancel) {
  SweepSummary summary;
  const std::deque<size_t> todo = CasesToRun(cases, options, summary);
  Progress progress(summary.cases, summary.skipped, options.quiet);
  for (const size_t i : todo) {
    try {
      Record(RunBenchCase(registry, cases[i], options.run, cancel), options, summary, progress);
    } catch (const Cancelled&) {
      summary.interrupted = true;
      break;
    }
  }
  return summary;
}

#ifdef LYAP_HAVE_MPI
constexpr int kTagResult = 1;  // worker -> rank 0: "" (ready), a record, or kCancelled
constexpr int kTagWork = 2;    // rank 0 -> worker: a case index, or -1 (stop)
const std::string kCancelled = "cancelled";

SweepSummary MpiSweep(const SystemRegistry& registry, const std::vector<BenchCase>& cases,
                      const SweepOptions& options, const std::atomic<bool>* cancel) {
  SweepSummary summary;
  if (MpiRank() != 0) {
    std::string message;  // the first message only asks for work
    for (;;) {
      MPI_Send(message.data(), static_cast<int>(message.size()), MPI_CHAR, 0, kTagResult,
               MPI_COMM_WORLD);
      int next = -1;
      MPI_Recv(&next, 1, MPI_INT, 0, kTagWork, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
      if (next < 0) break;
      RunCaseOptions run = options.run;
      run.rank = MpiRank();
      try {
        message = RunBenchCase(registry, cases[static_cast<size_t>(next)], run, cancel).dump();
        ++summary.ran;
      } catch (const Cancelled&) {
        message = kCancelled;
        summary.interrupted = true;
      }
    }
    return summary;
  }
  std::deque<size_t> todo = CasesToRun(cases, options, summary);
  Progress progress(summary.cases, summary.skipped, options.quiet);
  int active = MpiSize() - 1;
  while (active > 0) {
    int ready = 0;
    MPI_Status status;
    MPI_Iprobe(MPI_ANY_SOURCE, kTagResult, MPI_COMM_WORLD, &ready, &status);
    if (!ready) {
      // Polling with a sleep keeps rank 0 off the CPU that the workers need.
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    int length = 0;
    MPI_Get_count(&status, MPI_CHAR, &length);
    std::string message(static_cast<size_t>(length), '\0');
    MPI_Recv(message.data(), length, MPI_CHAR, status.MPI_SOURCE, kTagResult, MPI_COMM_WORLD,
             MPI_STATUS_IGNORE);
    if (message == kCancelled)
      summary.interrupted = true;
    else if (!message.empty())
      Record(json::parse(message), options, summary, progress);
    if (cancel && cancel->load()) summary.interrupted = true;
    int next = -1;
    if (!summary.interrupted && !todo.empty()) {
      next = static_cast<int>(todo.front());
      todo.pop_front();
    }
    MPI_Send(&next, 1, MPI_INT, status.MPI_SOURCE, kTagWork, MPI_COMM_WORLD);
    active -= next < 0;
  }
  return summary;
}
#endif

}  // namespace

SweepSummary RunSweep(const SystemRegistry& registry, const std::vector<BenchCase>& cases,
                      const SweepOptions& options, const std::atomic<bool>* cancel) {
#ifdef LYAP_HAVE_MPI
  if (MpiAvailable() && MpiSize() > 1) return MpiSweep(registry, cases, options, cancel);
#endif
  return SerialSweep(registry, cases, options, cancel);
}

bool MpiAvailable() {
#ifdef LYAP_HAVE_MPI
  // Only under mpirun: a plain start never initialises MPI (a singleton start would need
  // OpenMPI's runtime for nothing).
  return std::getenv("OMPI_COMM_WORLD_SIZE") != nullptr || std::getenv("PMI_SIZE") != nullptr;
#else
  return false;
#endif
}

void InitMpi(int* argc, char*** argv) {
#ifdef LYAP_HAVE_MPI
  if (MpiAvailable()) MPI_Init(argc, argv);
#else
  (void)argc;
  (void)argv;
#endif
}

void FinalizeMpi() {
#ifdef LYAP_HAVE_MPI
  if (MpiAvailable()) MPI_Finalize();
#endif
}

void AbortMpi(int status) {
#ifdef LYAP_HAVE_MPI
  if (MpiAvailable()) MPI_Abort(MPI_COMM_WORLD, status);
#endif
  std::exit(status);
}

int MpiRank() {
  int rank = 0;
#ifdef LYAP_HAVE_MPI
  if (MpiAvailable()) MPI_Comm_rank(MPI_COMM_WORLD, &rank);
#endif
  return rank;
}

int MpiSize() {
  int size = 1;
#ifdef LYAP_HAVE_MPI
  if (MpiAvailable()) MPI_Comm_size(MPI_COMM_WORLD, &size);
#endif
  return size;
}

}  // namespace lyap::bench
