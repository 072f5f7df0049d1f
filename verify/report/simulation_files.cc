#include "verify/report/simulation_files.h"

#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <sstream>

#include "core/base/error.h"
#include "core/io/model_io.h"
#include "verify/report/certificate_json.h"

namespace lyap {

Mat ReadStatesFile(const std::filesystem::path& path, int n) {
  std::ifstream f(path);
  if (!f) throw InputError("cannot read initial states from '" + path.string() + "'");
  std::vector<Vec> states;
  std::string line;
  for (int number = 1; std::getline(f, line); ++number) {
    std::replace(line.begin(), line.end(), ',', ' ');
    std::istringstream fields(line);
    std::vector<std::string> tokens;
    for (std::string t; fields >> t;) tokens.push_back(t);
    if (tokens.empty() || tokens[0][0] == '#') continue;
    const std::string where = StrCat(path.string(), ":", number);
    // A header: the first content line when its first field is not a number.
    char* end = nullptr;
    std::strtod(tokens[0].c_str(), &end);
    if (states.empty() && end == tokens[0].c_str()) continue;
    if (static_cast<int>(tokens.size()) != n)
      throw InputError(
          StrCat(where, ": ", tokens.size(), " numbers, the system has ", n, " states"));
    Vec s(n);
    for (int i = 0; i < n; ++i)
      s[i] = ParseFiniteNumber(StrCat(where, " entry ", i + 1), tokens[i]);
    states.push_back(s);
  }
  if (states.empty()) throw InputError("'" + path.string() + "' holds no initial state");
  Mat S(n, static_cast<long>(states.size()));
  for (size_t j = 0; j < states.size(); ++j) S.col(static_cast<long>(j)) = states[j];
  return S;
}

TrajectoriesCsvWriter::TrajectoriesCsvWriter(std::filesystem::path path, const Problem& problem)
    : path_(std::move(path)) {
  temp_ = path_;
  temp_ += StrCat(".tmp-", ::getpid());
  file_ = std::fopen(temp_.c_str(), "w");
  if (!file_) throw InputError("cannot write " + temp_.string());
  buffer_ = "trajectory,t";
  for (const auto& name : problem.system->state_names()) buffer_ += "," + name;
  for (int k = 0; k < problem.m(); ++k) buffer_ += StrCat(",u", k);
  buffer_ += ",V,V_dot\n";
}

TrajectoriesCsvWriter::~TrajectoriesCsvWriter() {
  if (!file_) return;
  std::fclose(file_);
  std::error_code ec;
  std::filesystem::remove(temp_, ec);
}

void TrajectoriesCsvWriter::Append(int64_t index, const Trajectory& trajectory) {
  for (const TrajectorySample& s : trajectory.samples) {
    buffer_ += StrCat(index, ",", s.t);
    for (double x : s.s) buffer_ += StrCat(",", x);
    for (double u : s.u) buffer_ += StrCat(",", u);
    buffer_ += StrCat(",", s.V, ",", s.V_dot, "\n");
  }
  if (buffer_.size() < (size_t(1) << 20)) return;
  if (std::fwrite(buffer_.data(), 1, buffer_.size(), file_) != buffer_.size())
    throw InputError("cannot write " + temp_.string() + " (disk full?)");
  buffer_.clear();
}

void TrajectoriesCsvWriter::Commit() {
  const bool written = std::fwrite(buffer_.data(), 1, buffer_.size(), file_) == buffer_.size();
  const bool closed = std::fclose(file_) == 0;
  file_ = nullptr;
  std::error_code ec;
  if (!written || !closed) {
    std::filesystem::remove(temp_, ec);
    throw InputError("cannot write " + temp_.string() + " (disk full?)");
  }
  std::filesystem::rename(temp_, path_, ec);
  if (ec) throw InputError("cannot rename " + temp_.string() + " to " + path_.string());
}

SimulationReport Summarise(const std::vector<Trajectory>& trajectories, const Vec& start_V,
                           double rho, double seconds) {
  SimulationReport r;
  r.total = static_cast<int>(trajectories.size());
  r.seconds = seconds;
  std::vector<double> times;
  for (int j = 0; j < r.total; ++j) {
    const Trajectory& t = trajectories[j];
    const bool inside = rho > 0 && start_V[j] <= rho;
    r.converged += t.converged();
    r.started_in_roa += inside;
    r.converged_in_roa += inside && t.converged();
    r.v_decreasing += t.v_decreasing;
    // Evidence against the certificate from a start inside it: the trajectory leaves Omega, or
    // V rises along it (not judged on a failed integration, whose samples prove nothing).
    // Not converging by the time limit, an integrator failure or the wall clock is no
    // evidence either way: inconclusive.
    const bool unfinished = t.outcome == TrajectoryOutcome::kWallClockLimit;
    const bool failed = t.outcome == TrajectoryOutcome::kSolverFailure;
    r.unfinished += unfinished;
    const bool contradicts =
        inside && (t.outcome == TrajectoryOutcome::kLeftDomain || (!t.v_decreasing && !failed));
    if (contradicts)
      r.contradictions.push_back(j);
    else if (inside && !t.converged())
      r.inconclusive.push_back(j);
    if (t.converged()) times.push_back(t.time_to_converge);
    r.max_abs_u = std::max(r.max_abs_u, t.max_abs_u);
  }
  if (!times.empty()) {
    std::sort(times.begin(), times.end());
    r.median_time_to_converge = times[times.size() / 2];
    r.max_time_to_converge = times.back();
  }
  return r;
}

nlohmann::json SimulationJson(const std::vector<Trajectory>& trajectories, const Vec& start_V,
                              const SimulationReport& r, const SimulatorOptions& o,
                              const nlohmann::json& context) {
  using nlohmann::json;
  json list = json::array();
  for (size_t j = 0; j < trajectories.size(); ++j) {
    const Trajectory& t = trajectories[j];
    list.push_back({{"index", j},
                    {"start", ToJson(t.start)},
                    {"start_V", JsonNumber(start_V[j])},
                    {"outcome", ToString(t.outcome)},
                    {"converged", t.converged()},
                    {"end_time", t.end_time},
                    {"final_distance", JsonNumber(t.final_distance)},
                    {"time_to_converge", t.converged() ? json(t.time_to_converge) : json(nullptr)},
                    {"v_decreasing", t.v_decreasing},
                    {"max_v_increase", JsonNumber(t.max_v_increase)},
                    {"max_abs_u", JsonNumber(t.max_abs_u)},
                    {"steps", t.steps},
                    {"rhs_evaluations", t.rhs_evaluations},
                    {"tighter_tolerance_retries", t.retries},
                    {"samples", t.sample_count},
                    {"message", t.message}});
  }
  json out = context;
  out["format"] = "lyap-simulation";
  out["integrator"] = "SUNDIALS CVODE, BDF, Newton with a dense solver and the exact (AD) Jacobian";
  out["options"] = {{"relative_tolerance", o.relative_tolerance},
                    {"absolute_tolerance", o.absolute_tolerance},
                    {"solver_failure_retries", o.solver_failure_retries},
                    {"time_limit", o.time_limit},
                    {"convergence_radius", o.convergence_radius},
                    {"output_interval", o.output_interval},
                    {"max_steps", o.max_steps},
                    {"v_increase_tolerance", o.v_increase_tolerance}};
  out["v_decreasing_means"] =
      "V(t_k+1) <= V(t_k) + v_increase_tolerance * max(V(s0), 1e-12) at every output sample";
  out["summary"] = {
      {"trajectories", r.total},
      {"converged", r.converged},
      {"fraction_converged", r.total ? static_cast<double>(r.converged) / r.total : 0.0},
      {"started_in_roa", r.started_in_roa},
      {"converged_in_roa", r.converged_in_roa},
      {"v_decreasing", r.v_decreasing},
      {"contradictions", r.contradictions},
      {"inconclusive", r.inconclusive},
      {"unfinished", r.unfinished},
      {"median_time_to_converge",
       r.median_time_to_converge >= 0 ? json(r.median_time_to_converge) : json(nullptr)},
      {"max_time_to_converge",
       r.max_time_to_converge >= 0 ? json(r.max_time_to_converge) : json(nullptr)},
      {"max_abs_u", r.max_abs_u},
      {"seconds", r.seconds}};
  out["trajectories"] = list;
  return out;
}

}  // namespace lyap
