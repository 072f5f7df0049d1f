#include "bench/run_case.h"

#include <omp.h>
#include <unistd.h>

#include <chrono>
#include <ctime>
#include <fstream>
#include <thread>

#include "core/base/error.h"
#include "core/base/version.h"
#include "train/loop/trainer_options.h"
#include "train/methods/methods.h"
#include "train/train_and_certify.h"
#include "verify/grid/grid_verifier.h"

namespace lyap::bench {

using nlohmann::json;

namespace {

std::string UtcNow() {
  const std::time_t now = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

// What was established, in the terms of the report (docs/benchmarks.md): the paper's success
// is its stop rule met in training and the returned model's claim holding on the dense grid;
// a method that trains nothing (lqr) has no stop rule, so its claim alone decides. A proof
// counts when it covers the claimed level (within the 1 % that train accepts).
json OutcomeJson(const TrainAndCertifyResult& r, bool trains, double proven_area_below_grid) {
  const TrainResult& t = r.training;
  const GridVerificationSummary& c = t.certificate;
  const bool paper_criterion = t.paper_criterion_epoch >= 0;
  std::string sound = "not run";
  bool sound_proven = false;
  json proven_rho = nullptr, proven_area = nullptr;
  if (r.sound) {
    sound = SoundVerdictName(r.sound->verdict);
    proven_rho = r.sound->rho;
    sound_proven = r.sound->proven && r.sound->rho >= 0.99 * r.sound_options.rho;
    // The proven region's area: the grid's where the proof reaches its level (train lowers
    // the SOS trainer's level to the proven one), else the dense grid's count at the proven
    // level (a baseline proven a little below its grid level).
    if (r.sound->proven && r.sound->rho >= c.rho * (1.0 - 1e-12))
      proven_area = c.roa_area;
    else if (sound_proven)
      proven_area = proven_area_below_grid;
  } else if (!r.sound_not_applicable.empty()) {
    sound = "not applicable: " + r.sound_not_applicable;
  }
  json dynamics = {{"kind", "true"}};
  if (r.dynamics_fit && r.true_system) {
    const json& tj = r.certificate.at("dynamics").at("true_system");
    dynamics = {{"kind", "learned"},
                {"fit_rms_error", r.dynamics_fit->test_rms_error},
                {"fit_max_error", r.dynamics_fit->test_max_error},
                {"fit_seconds", r.dynamics_fit->seconds},
                {"true_claim_holds", tj.at("whole_claim_holds")},
                {"true_own_verified", OwnCriterion(*r.true_system).met},
                {"true_rho", r.true_system->rho_outside_ball},
                {"true_sound_proven",
                 r.true_system_sound && r.true_system_sound->proven &&
                     r.true_system_sound->rho >= 0.99 * r.true_system->rho_outside_ball}};
  }
  return {{"dynamics", dynamics},
          {"success", (paper_criterion || !trains) && t.certified},
          {"paper_criterion", paper_criterion},
          {"certified", t.certified},
          {"claim_verified", c.verified_outside_ball},
          {"roa_verified", c.verified},
          {"domain_verified", c.domain_verified},
          {"domain_verified_outside_ball", c.domain_verified_outside_ball},
          // The method's own criterion on the dense grid (verify/grid/grid_verifier.h).
          {"own_criterion", OwnCriterion(c).name},
          {"own_verified", OwnCriterion(c).met},
          {"own_area", OwnCriterion(c).area},  // the ROA of the own criterion (success's area)
          {"sound", sound},
          {"sound_proven", sound_proven},
          {"rho", c.rho},
          {"rho_outside_ball", c.rho_outside_ball},
          {"proven_rho", proven_rho},
          {"claim_area", c.roa_area_outside_ball},
          {"roa_area", c.roa_area},
          {"proven_area", proven_area},
          {"domain_area", r.certificate.value("domain_area", 0.0)},
          {"epochs", t.epochs},
          {"certified_epoch", t.certified_epoch},
          {"paper_criterion_epoch", t.paper_criterion_epoch},
          {"attempts_run", t.attempts_run},
          {"attempt", t.attempt},
          {"stop_reason", t.stop_reason}};
}

}  // namespace

std::string CpuModel() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return "unknown CPU";
}

json MachineJson() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0) host[0] = '\0';
  return {{"cpu", CpuModel()},
          {"cores", std::thread::hardware_concurrency()},
          {"host", std::string(host)}};
}

json RunBenchCase(const SystemRegistry& registry, const BenchCase& c, const RunCaseOptions& o,
                  const std::atomic<bool>* cancel) {
  json record = {{"case", CaseToJson(c)},
                 {"lyap_version", LyapVersion()},
                 {"git_revision", LyapGitRevision()},
                 {"machine", MachineJson()},
                 {"rank", o.rank}};
  const auto start = std::chrono::steady_clock::now();
  try {
    const SystemEntry& entry = registry.Find(c.system);
    const Problem problem = Problem::Default(registry.Create(c.system, c.parameters));
    const MethodEntry& method = FindMethod(c.method);
    TrainerOptions options = MethodTrainerOptions(entry, method, problem);
    options.seed = c.seed;
    options.shaping = c.shaping;
    for (const auto& [k, v] : c.overrides) SetTrainerOption(options, k, v);
    options.threads = o.threads;
    options.quiet = true;
    TrainAndCertifyOptions certify;
    certify.sound = o.sound;
    const TrainAndCertifyResult r =
        TrainAndCertify(problem, method, options, certify, nullptr, cancel);
    double proven_area_below_grid = 0.0;
    if (r.sound && r.sound->proven && r.sound->rho < r.training.certificate.rho) {
      GridVerifierOptions dense = CheckOptions(options, problem.n(), CheckLevel::kDense);
      dense.max_rho = r.sound->rho;
      proven_area_below_grid = GridVerifier(dense).Verify(r.training.model.closed_loop()).roa_area;
    }
    const double total =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    record["status"] = "ok";
    record["outcome"] = OutcomeJson(r, method.trains, proven_area_below_grid);
    record["seconds"] = {{"train", r.training.train_seconds},
                         {"verify", r.training.verify_seconds},
                         {"sound", r.sound ? r.sound->seconds : 0.0},
                         {"total", total}};
    record["threads"] = options.threads > 0 ? options.threads : omp_get_max_threads();
  } catch (const Cancelled&) {
    throw;
  } catch (const std::exception& e) {
    record["status"] = "error";
    record["error"] = e.what();
    record["seconds"] = {
        {"total", std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()}};
  }
  record["finished"] = UtcNow();
  return record;
}

}  // namespace lyap::bench
