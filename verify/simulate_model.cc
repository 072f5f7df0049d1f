#include "verify/simulate_model.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "core/base/error.h"
#include "core/base/memory.h"
#include "core/base/version.h"
#include "core/io/atomic_file.h"
#include "verify/grid/initial_states.h"
#include "verify/report/certificate_json.h"

namespace lyap {

namespace {

bool Certifies(const CertifiedRegion& region) { return region.verified && region.rho > 0; }

// printf into a string of whatever length (a file of starts can have a long path).
std::string Printf(const char* format, auto... args) {
  const int length = std::snprintf(nullptr, 0, format, args...);
  std::string text(static_cast<size_t>(std::max(length, 0)) + 1, '\0');
  std::snprintf(text.data(), text.size(), format, args...);
  text.pop_back();
  return text;
}

// What a run holds at its peak: the starts, a chunk of trajectories with every sample (a
// sample every output_interval up to the time limit, at most), the first keep_samples with
// every sample, two samples of each of the others, and simulation.json's entry for each
// (about 3 kB as a JSON tree and its text).
void RequireSimulationMemory(const Problem& p, const SimulatorOptions& options, int64_t total,
                             int64_t chunk, int64_t keep_samples) {
  const double sample_bytes = static_cast<double>(sizeof(TrajectorySample));
  const double samples = std::floor(options.time_limit / options.output_interval) + 2.0;
  const double full =
      static_cast<double>(std::min(total, chunk + std::max<int64_t>(keep_samples, 0)));
  const double bytes = 8.0 * p.n() * static_cast<double>(total) + full * samples * sample_bytes +
                       static_cast<double>(total) * (sizeof(Trajectory) + 2.0 * sample_bytes + 3e3);
  RequireMemory(bytes, StrCat("simulating ", total, " trajectories of up to ", samples, " samples"),
                "give fewer starts (--n), a shorter --time-limit or a longer --output-interval");
}

}  // namespace

Mat SimulationStarts(const Model& model, const std::string& from, int count, uint64_t seed,
                     const CertifiedRegion& region) {
  const Problem& p = model.problem;
  if (from == "roa") {
    if (!Certifies(region))
      throw InputError(
          "the certificate certifies no region (verified: false or rho = 0); start from the "
          "box (--from box), a file of states, or a given level (--rho)");
    return SampleSublevelSet(*model.clf, p.domain, p.s_star, region.rho, count, seed);
  }
  if (from == "box") return SampleBox(p.domain, count, seed);
  return ReadStatesFile(from, p.n());
}

ModelSimulation SimulateModel(const Model& model, const Mat& starts,
                              const SimulatorOptions& options, const CertifiedRegion& region,
                              const std::string& starts_description, nlohmann::json context,
                              const SimulationStream& stream) {
  const Problem& p = model.problem;
  const Simulator simulator(options);
  const bool certified = Certifies(region);
  ModelSimulation out;
  const auto clock = std::chrono::steady_clock::now();
  auto elapsed = [&] {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - clock).count();
  };
  Simulator::CheckStarts(p, starts);  // all of them before the first chunk
  const ClosedLoop loop = model.closed_loop();
  const int64_t total = starts.cols(), chunk = std::max<int64_t>(1, stream.chunk_size);
  RequireSimulationMemory(p, options, total, chunk, stream.keep_samples);
  out.trajectories.reserve(static_cast<size_t>(total));
  SimulationBatch batch;
  batch.deadline = clock + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                               std::chrono::duration<double>(options.max_run_seconds));
  int64_t done = 0;
  double last_report = 0.0;
  batch.trajectory_done = [&] {
    ++done;
    if (stream.progress && elapsed() - last_report >= stream.progress_interval) {
      last_report = elapsed();
      stream.progress(done, total, last_report);
    }
  };
  for (int64_t first = 0; first < total; first += chunk) {
    if (std::chrono::steady_clock::now() >= batch.deadline) break;
    std::vector<Trajectory> part = simulator.SimulateMany(
        loop, starts.middleCols(first, std::min(chunk, total - first)), batch);
    if (stream.chunk_done) stream.chunk_done(first, part);
    for (size_t j = 0; j < part.size(); ++j) {
      Trajectory& t = part[j];
      // A new vector of two: erase would keep the capacity of every sample.
      if (first + static_cast<int64_t>(j) >= stream.keep_samples && t.samples.size() > 2)
        t.samples = std::vector<TrajectorySample>{t.samples.front(), t.samples.back()};
      out.trajectories.push_back(std::move(t));
    }
  }
  out.not_simulated = total - static_cast<int64_t>(out.trajectories.size());
  const double seconds = elapsed();
  out.start_V.resize(static_cast<long>(out.trajectories.size()));
  for (size_t j = 0; j < out.trajectories.size(); ++j)
    out.start_V[static_cast<long>(j)] = out.trajectories[j].samples.front().V;
  out.report = Summarise(out.trajectories, out.start_V, certified ? region.rho : 0.0, seconds);
  const SimulationReport& r = out.report;

  if (!context.is_object()) context = nlohmann::json::object();
  context["lyap_version"] = LyapVersion();
  context["rho"] = certified ? JsonNumber(region.rho) : nlohmann::json(nullptr);
  context["rho_source"] = region.description;
  context["system"] = {{"name", p.system->name()}, {"parameters", p.system->parameters()}};
  out.json = SimulationJson(out.trajectories, out.start_V, r, simulator.options(), context);
  out.json["requested"] = total;
  out.json["not_simulated"] = out.not_simulated;

  out.text = Printf(
      "%d trajectories (%s): %d converged (%.1f %%) to |s - s*| < %g within %g s; V decreasing "
      "along %d\n",
      r.total, starts_description.c_str(), r.converged, 100.0 * r.converged / std::max(r.total, 1),
      options.convergence_radius, options.time_limit, r.v_decreasing);
  if (certified)
    out.text += Printf("  %d started inside {V <= %g}, %d of them converged\n", r.started_in_roa,
                       region.rho, r.converged_in_roa);
  if (r.median_time_to_converge >= 0)
    out.text +=
        Printf("  time to converge: median %.3g s, max %.3g s; max |u| %.4g; %.3f s in all\n",
               r.median_time_to_converge, r.max_time_to_converge, r.max_abs_u, seconds);
  for (int j : r.contradictions) {
    const Trajectory& t = out.trajectories[j];
    out.contradictions.push_back(StrCat(
        "CONTRADICTION: trajectory ", j, " starts inside the certified ROA (V = ", out.start_V[j],
        " <= ", region.rho, ") and ",
        t.outcome == TrajectoryOutcome::kLeftDomain
            ? StrCat("left the domain at t = ", t.end_time)
            : StrCat("V rose by ", t.max_v_increase, " along it"),
        ": the certificate (", region.description, ") is contradicted"));
  }
  if (out.not_simulated > 0)
    out.inconclusive = StrCat("STOPPED: the run's time limit of ", options.max_run_seconds,
                              " s was reached after ", out.trajectories.size(), " of ", total,
                              " trajectories; the other ", out.not_simulated,
                              " were not simulated (--max-seconds raises the limit)");
  const bool run_limit = std::chrono::steady_clock::now() >= batch.deadline;
  if (!r.inconclusive.empty()) {
    int limit = 0, failed = 0, wall = 0;
    for (int j : r.inconclusive) {
      const TrajectoryOutcome o = out.trajectories[j].outcome;
      limit += o == TrajectoryOutcome::kTimeLimit;
      failed += o == TrajectoryOutcome::kSolverFailure;
      wall += o == TrajectoryOutcome::kWallClockLimit;
    }
    out.inconclusive +=
        StrCat(out.inconclusive.empty() ? "" : "\n", "INCONCLUSIVE: ", r.inconclusive.size(),
               " trajectories from inside the certified ROA neither converged nor contradict it (",
               limit, " reached the time limit of ", options.time_limit, " s with V decreasing, ",
               failed, " integrator failures, ", wall, " stopped by the wall clock",
               run_limit ? StrCat(", the run's limit of ", options.max_run_seconds,
                                  " s (--max-seconds) included")
                         : "",
               ")");
  }
  return out;
}

ModelSimulation SimulateModelInto(const Model& model, const Mat& starts,
                                  const SimulatorOptions& options, const CertifiedRegion& region,
                                  const std::string& starts_description, nlohmann::json context,
                                  const std::filesystem::path& dir, SimulationStream stream) {
  TrajectoriesCsvWriter csv(dir / "trajectories.csv", model.problem);
  stream.chunk_done = [&](int64_t first, const std::vector<Trajectory>& chunk) {
    for (size_t j = 0; j < chunk.size(); ++j) csv.Append(first + static_cast<int64_t>(j), chunk[j]);
  };
  ModelSimulation out =
      SimulateModel(model, starts, options, region, starts_description, std::move(context), stream);
  csv.Commit();
  WriteFileAtomically(dir / "simulation.json", out.json.dump(2) + "\n");
  return out;
}

}  // namespace lyap
