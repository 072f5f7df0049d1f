#include "bench/timings.h"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>

#include "bench/run_case.h"
#include "core/base/error.h"
#include "core/base/version.h"
#include "core/io/atomic_file.h"
#include "core/systems/system_registry.h"
#include "train/loop/trainer.h"
#include "train/methods/methods.h"
#include "train/train_and_certify.h"
#include "verify/grid/grid_verifier.h"
#include "verify/grid/initial_states.h"
#include "verify/search/ipopt_verifier.h"
#include "verify/search/level_set.h"
#include "verify/simulate/horizon.h"
#include "verify/simulate/simulator.h"
#include "verify/sound/sound_certificate.h"

namespace {

using namespace lyap;
using lyap::bench::CpuModel;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string Fixed(double x, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

struct Run {
  std::string system;
  uint64_t seed;
  TrainResult result;
  double wall;
};

}  // namespace

namespace lyap::bench {
namespace {

// The trained runs of the paper's method, and what every section reads.
struct TimingsRun {
  const TimingsOptions& options;
  const SystemRegistry& registry;
  std::vector<Run> runs;
  std::map<std::string, Model> first_model;  // each system's first run's model
};

// The runs of the paper's method: one row each, then per system.
void WriteTrainSection(std::ostringstream& md, const TimingsRun& timing) {
  md << "## Train + certify\n\n"
     << "certified: the returned model's ROA passed the dense grid (and its random points); "
        "domain: no violation anywhere in Omega either (the paper's success criterion).\n\n"
     << "| system | seed | certified | domain | ROA area | % of Omega | rho | epochs | certified "
        "epoch | "
        "train s | dense verify s | total s |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const Run& r : timing.runs) {
    const auto& c = r.result.certificate;
    md << "| " << r.system << " | " << r.seed << " | " << (r.result.certified ? "yes" : "**no**")
       << " | " << (c.domain_verified ? "yes" : "no") << " | " << Fixed(c.roa_area, 3) << " | "
       << Fixed(100 * c.roa_fraction, 1) << " | " << Fixed(c.rho, 4) << " | " << r.result.epochs
       << " | " << r.result.certified_epoch << " | " << Fixed(r.result.train_seconds, 1) << " | "
       << Fixed(r.result.verify_seconds, 2) << " | " << Fixed(r.wall, 1) << " |\n";
  }
  md << "\n| system | certified | domain | ROA area median [min, max] | total s median [min, max] "
        "|\n|---|---|---|---|---|\n";
  for (const std::string& name : timing.options.systems) {
    std::vector<double> areas, times;
    int ok = 0, all = 0, domain = 0;
    for (const Run& r : timing.runs)
      if (r.system == name) {
        ++all;
        ok += r.result.certified;
        domain += r.result.certified && r.result.certificate.domain_verified;
        if (r.result.certified) areas.push_back(r.result.certificate.roa_area);
        times.push_back(r.wall);
      }
    md << "| " << name << " | " << ok << " / " << all << " | " << domain << " / " << all << " | "
       << (areas.empty() ? "-"
                         : Fixed(Median(areas), 3) + " [" +
                               Fixed(*std::min_element(areas.begin(), areas.end()), 3) + ", " +
                               Fixed(*std::max_element(areas.begin(), areas.end()), 3) + "]")
       << " | " << Fixed(Median(times), 1) << " ["
       << Fixed(*std::min_element(times.begin(), times.end()), 1) << ", "
       << Fixed(*std::max_element(times.begin(), times.end()), 1) << "] |\n";
  }
}

// One dense-grid verdict of each system's first model, repeated.
void WriteGridSection(std::ostringstream& md, const TimingsRun& timing) {
  md << "\n## One dense-grid verdict\n\n"
     << "The first seed's certified model, verified " << timing.options.grid_repeats
     << " times; median [min, max]. "
        "`random` is the number of uniform random points checked besides the grid (0 = the paper's "
        "grid-only check; 250 000 is lyap's default).\n\n"
     << "| system | spacing | grid points | random | threads | seconds | M points/s "
        "|\n|---|---|---|---|---|---|---|\n";
  for (const std::string& name : timing.options.systems)
    for (const int64_t random : {int64_t(0), int64_t(250000)}) {
      const Model& model = timing.first_model.at(name);
      GridVerifierOptions o;
      o.random_points = random;
      o.spacing = timing.registry.Find(name).TrainingDefault("verify_spacing", o.spacing);
      std::vector<double> secs;
      int64_t points = 0;
      for (int i = 0; i < timing.options.grid_repeats; ++i) {
        const GridVerificationSummary s = GridVerifier(o).Verify(model.closed_loop());
        secs.push_back(s.seconds);
        points = s.points_checked + s.random_points_checked;
      }
      const double med = Median(secs);
      md << "| " << name << " | " << o.spacing << " | " << points - random << " | " << random
         << " | " << omp_get_max_threads() << " | " << Fixed(med, 2) << " ["
         << Fixed(*std::min_element(secs.begin(), secs.end()), 2) << ", "
         << Fixed(*std::max_element(secs.begin(), secs.end()), 2) << "] | "
         << Fixed(points / med / 1e6, 2) << " |\n";
    }
}

// The Ipopt verifier and NLopt's level on the same models.
void WriteSolverSection(std::ostringstream& md, const TimingsRun& timing) {
  md << "\n## Solver verifier and level set\n\n"
     << "The same models. Ipopt: 64 solves in all (16 seed-grid + 16 Halton starts for each of the "
        "V' and V searches), over the grid's ROA, "
     << timing.options.grid_repeats
     << " runs, median [min, max] "
        "seconds. NLopt: min V on the domain's boundary against the grid's rho.\n\n"
     << "| system | Ipopt s | solves (failed) | best max V' | grid's worst V' | NLopt min V on "
        "boundary | grid rho | relative difference |\n"
     << "|---|---|---|---|---|---|---|---|\n";
  for (const std::string& name : timing.options.systems) {
    const Model& model = timing.first_model.at(name);
    const ClosedLoop loop = model.closed_loop();
    GridVerifierOptions g;
    g.spacing = timing.registry.Find(name).TrainingDefault("verify_spacing", g.spacing);
    const GridVerificationSummary grid = GridVerifier(g).Verify(loop);
    IpoptVerifierOptions o;
    o.grid_starts = 16;
    o.random_starts = 16;
    std::vector<double> secs;
    IpoptVerificationSummary solver;
    for (int i = 0; i < timing.options.grid_repeats; ++i) {
      solver = IpoptVerifier(o).Verify(loop, grid.rho);
      secs.push_back(solver.seconds);
    }
    LevelSetOptions level;
    const double boundary = MinimumOfVOnBoundary(loop, level, nullptr);
    const double rho_nlopt = boundary * (1.0 - level.relative_margin);
    md << "| " << name << " | " << Fixed(Median(secs), 2) << " ["
       << Fixed(*std::min_element(secs.begin(), secs.end()), 2) << ", "
       << Fixed(*std::max_element(secs.begin(), secs.end()), 2) << "] | " << solver.solves << " ("
       << solver.failed_solves << ") | " << solver.max_vdot << " | " << grid.max_vdot << " | "
       << boundary << " | " << grid.rho << " | " << std::abs(rho_nlopt - grid.rho) / grid.rho
       << " |\n";
  }
}

// 100 closed-loop trajectories from each certified ROA.
void WriteSimulationSection(std::ostringstream& md, const TimingsRun& timing) {
  md << "\n## Closed-loop simulation\n\n"
     << "100 initial states uniform in each certified ROA {V <= rho} (seed 1), simulated with "
        "CVODE "
        "(BDF, exact Jacobian, rtol 1e-8, atol 1e-10) until |s - s*| < 1e-3, leaving Omega, or "
        "the horizon that `lyap simulate` chooses (verify/simulate/horizon.h: 3 times what the "
        "slowest linear mode at s* takes from the farthest start, within [30, 3000] s). Seconds "
        "for the 100 in all (both cores), one run per model; sliding: trajectories that slid "
        "along the CLF controller's switching surface c = 0.\n\n"
     << "| system | seed | horizon s | converged | V decreasing | sliding | median time to "
        "converge s | median steps | seconds |\n"
     << "|---|---|---|---|---|---|---|---|---|\n";
  std::map<std::string, std::vector<double>> sim_seconds;
  for (const Run& r : timing.runs) {
    if (!r.result.certified) continue;
    const Model& model = r.result.model;
    const Mat starts = SampleSublevelSet(*model.clf, model.problem.domain, model.problem.s_star,
                                         r.result.certificate.rho, 100, 1);
    SimulatorOptions options;
    const SimulationHorizon horizon =
        ChooseSimulationHorizon(model.closed_loop(), starts, options.convergence_radius);
    horizon.ApplyTo(options);
    const auto t0 = std::chrono::steady_clock::now();
    const auto trajectories = Simulator(options).SimulateMany(model.closed_loop(), starts);
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    sim_seconds[r.system].push_back(secs);
    int converged = 0, decreasing = 0, sliding = 0;
    std::vector<double> times, steps;
    for (const Trajectory& t : trajectories) {
      converged += t.converged();
      decreasing += t.v_decreasing;
      sliding += t.sliding_entries > 0;
      if (t.converged()) times.push_back(t.time_to_converge);
      steps.push_back(static_cast<double>(t.steps));
    }
    md << "| " << r.system << " | " << r.seed << " | " << Fixed(horizon.time_limit, 0) << " | "
       << converged << " / 100 | " << decreasing << " / 100 | " << sliding << " | "
       << (times.empty() ? "-" : Fixed(Median(times), 2)) << " | " << Fixed(Median(steps), 0)
       << " | " << Fixed(secs, 2) << " |\n";
  }
  for (const auto& [name, secs] : sim_seconds)
    md << "\n"
       << name << ": 100 trajectories in " << Fixed(Median(secs), 2) << " s median over the "
       << secs.size() << " models [" << Fixed(*std::min_element(secs.begin(), secs.end()), 2)
       << ", " << Fixed(*std::max_element(secs.begin(), secs.end()), 2) << "].\n";
}

// The sound certificate of every certified model at the grid's level.
void WriteSoundSection(std::ostringstream& md, const TimingsRun& timing) {
  // ---- sound verification: every certified model, at the grid's rho ----
  md << "\n## Sound verification (`lyap verify --verifier sound`)\n\n"
     << "Every certified model above, the wanted level being the grid's rho (its claim); "
        "verify/sound/sound_certificate.h: rho proven on the boundary, V' < 0 by interval boxes "
        "outside the "
        "cube |s - s*|_inf <= R, the cube by the sector test. "
     << timing.options.grid_repeats
     << " runs, median [min, max] "
        "seconds; the dense grid's seconds are the training's final verdict of the same model. "
        "The last two columns: the same proof with the second-order forms where the mean-value "
        "ones leave a box undecided (`--second-order`, docs/verification.md).\n\n"
     << "| system | seed | verdict | grid rho | proven rho | cube R | boxes | proven | failed "
        "(counterexamples) | delta | "
        "seconds | dense grid s | second-order: boxes | second-order: seconds |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  std::map<std::string, std::vector<double>> sound_seconds;
  for (const Run& r : timing.runs) {
    if (!r.result.certified) continue;
    const ClosedLoop loop = r.result.model.closed_loop();
    SoundCertificateOptions so;
    so.rho = r.result.certificate.rho;
    std::vector<double> secs, second_secs;
    SoundCertificate c, second;
    SoundCertificateOptions second_options = so;
    second_options.boxes.second_order = true;
    for (int i = 0; i < timing.options.grid_repeats; ++i) {
      c = CertifySound(loop, so);
      secs.push_back(c.seconds);
      second = CertifySound(loop, second_options);
      second_secs.push_back(second.seconds);
    }
    if (c.proven) sound_seconds[r.system].push_back(Median(secs));
    md << "| " << r.system << " | " << r.seed << " | " << SoundVerdictName(c.verdict) << " | "
       << Fixed(so.rho, 6) << " | " << Fixed(c.rho, 6) << " | "
       << (c.local.proven ? Fixed(c.local.radius, 4) : "-") << " | " << c.decrease.boxes << " | "
       << c.decrease.proven_leaves << " | " << c.decrease.failed.size() << " ("
       << c.decrease.counterexamples << ") | " << c.decrease.delta << " | "
       << Fixed(Median(secs), 2) << " [" << Fixed(*std::min_element(secs.begin(), secs.end()), 2)
       << ", " << Fixed(*std::max_element(secs.begin(), secs.end()), 2) << "] | "
       << Fixed(r.result.verify_seconds, 2) << " | " << second.decrease.boxes << " ("
       << SoundVerdictName(second.verdict) << ") | " << Fixed(Median(second_secs), 2) << " |\n";
  }
  for (const auto& [name, secs] : sound_seconds)
    md << "\n"
       << name << ": complete sound certificate in " << Fixed(Median(secs), 2)
       << " s median over the " << secs.size() << " proven models ["
       << Fixed(*std::min_element(secs.begin(), secs.end()), 2) << ", "
       << Fixed(*std::max_element(secs.begin(), secs.end()), 2) << "].\n";
}

struct MethodRun {
  std::string system, method;
  uint64_t seed;
  TrainResult result;
  double wall;
};

// Every method of the options on each system and method seed (lqr once: it has no seed),
// and ours from the first section's runs of those seeds.
std::vector<MethodRun> RunMethods(const TimingsRun& timing) {
  std::vector<MethodRun> method_runs;
  const std::vector<std::string>& seeds = timing.options.method_seeds;
  for (const std::string& name : timing.options.systems) {
    const Problem problem = Problem::Default(timing.registry.Create(name, {}));
    for (const std::string& method : timing.options.methods)
      for (const std::string& seed : seeds) {
        const MethodEntry& entry = FindMethod(method);
        if (!entry.trains && seed != seeds.front()) continue;  // no seed
        TrainerOptions o = MethodTrainerOptions(timing.registry.Find(name), entry);
        o.seed = std::stoull(seed);
        const auto t0 = std::chrono::steady_clock::now();
        TrainAndCertifyOptions certify;
        certify.sound = false;
        TrainResult r = TrainAndCertify(problem, entry, o, certify).training;
        const double wall =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::cerr << name << " " << method << " seed " << seed << ": claim "
                  << (r.certificate.domain_verified_outside_ball ? "met" : "not met")
                  << ", whole domain ROA " << (r.certificate.verified ? "verified" : "not verified")
                  << ", " << wall << " s\n";
        method_runs.push_back({name, method, o.seed, std::move(r), wall});
      }
    for (const Run& r : timing.runs)  // ours, from the first section
      if (r.system == name &&
          std::find(seeds.begin(), seeds.end(), std::to_string(r.seed)) != seeds.end())
        method_runs.push_back({name, "ours", r.seed, r.result, r.wall});
  }
  return method_runs;
}

// mean ± std of v, "-" when empty.
std::string MeanStd(const std::vector<double>& v) {
  if (v.empty()) return "-";
  double mean = 0, var = 0;
  for (double x : v) mean += x / v.size();
  for (double x : v) var += (x - mean) * (x - mean) / v.size();
  return Fixed(mean, 3) + " ± " + Fixed(std::sqrt(var), 3);
}

// One row of the methods table: `method` on `name` over its runs (none: no row).
void WriteMethodRow(std::ostringstream& md, const std::vector<MethodRun>& method_runs,
                    const std::string& name, const std::string& method) {
  int runs_n = 0, success = 0, whole = 0;
  std::vector<double> claimed, honest, secs;
  for (const MethodRun& r : method_runs) {
    if (r.system != name || r.method != method) continue;
    const auto& c = r.result.certificate;
    ++runs_n;
    secs.push_back(r.wall);
    if (c.domain_verified_outside_ball) ++success, claimed.push_back(c.roa_area_outside_ball);
    if (c.verified) ++whole, honest.push_back(c.roa_area);
  }
  if (runs_n == 0) return;
  md << "| " << name << " | " << method << " | " << success << " / " << runs_n << " | " << whole
     << " / " << runs_n << " | " << MeanStd(claimed) << " | " << MeanStd(honest) << " | "
     << Fixed(Median(secs), 1) << " |\n";
}

// Every method on the same systems, seeds and verifier.
void WriteMethodsSection(std::ostringstream& md, const TimingsRun& timing) {
  const std::vector<MethodRun> method_runs = RunMethods(timing);
  if (!method_runs.empty()) {
    md << "\n## Methods (`lyap train --method`)\n\n"
       << "Each system's default case, seeds " << timing.options.method_seeds.front() << "-"
       << timing.options.method_seeds.back()
       << " (lqr has no seed), every method checked by the same dense grid (+ 250 000 random "
          "points). "
          "success: the method's own criterion, the paper's: no violation anywhere in Omega "
          "outside "
          "its overlooked ball (r0: nlc/ulc 0.2 IP, 0.1 PF; ours-t/ours-l 0.1 on PF). whole: the "
          "ROA "
          "{V <= rho} verified with the ball checked too (what is really shown). Areas: the "
          "claimed "
          "ROA outside the ball, mean ± std over the successes; whole ROA area: over the "
          "runs "
          "whose whole-domain ROA is verified. Seconds per run are medians, measured while other "
          "jobs shared the two cores. "
          "docs/methods.md describes each method.\n\n"
       << "| system | method | success | whole | claimed ROA area | whole ROA area | s per run |\n"
       << "|---|---|---|---|---|---|---|\n";
    std::vector<std::string> all = {"ours"};
    all.insert(all.end(), timing.options.methods.begin(), timing.options.methods.end());
    for (const std::string& name : timing.options.systems)
      for (const std::string& method : all) WriteMethodRow(md, method_runs, name, method);
    md << "\nThe paper's Table III for comparison (all 150 / 90 cases, shaping on): IP success "
          "ours 98.67 %, "
          "ours-t 99.33 %, ours-l failed, ULC 36.66 %, NLC 89.33 %, LSNNC (no shaping) 69.33 %; "
          "areas 31.32, 17.75, -, 11.33, 15.59, LSNNC 30.78 (no shaping), "
          "LQR 6.86. PF: ours 96.67 %, ours-t 97.77 %, ours-l 87.78 %, ULC 43.33 %, NLC failed; "
          "areas "
          "1.35, 1.18, 0.92, 0.93, -, LQR failed.\n";
  }
}

// The settings that shape these timings, read from the options (not restated by hand).
std::string DefaultSettingsLine(const TrainerOptions& o) {
  std::string line;
  for (const char* name : {"hidden", "output_dim", "activation", "k", "q1", "q2", "attempts",
                           "learn_spacing", "check_spacing", "verify_spacing", "random_points"}) {
    for (const TrainerOptionInfo& info : TrainerOptionTable())
      if (info.name == name) line += (line.empty() ? "" : ", ") + info.name + " = " + info.get(o);
  }
  return line;
}

}  // namespace

int RunTimings(const TimingsOptions& options) {
  const SystemRegistry registry = SystemRegistry::WithBuiltins();
  std::vector<Run> runs;
  const std::vector<std::string>& seeds = options.seeds;
  const std::vector<std::string>& systems = options.systems;
  std::map<std::string, Model> first_model;
  for (const std::string& name : systems) {
    const Problem problem = Problem::Default(registry.Create(name, {}));
    for (const std::string& seed : seeds) {
      TrainerOptions o = MethodTrainerOptions(registry.Find(name), FindMethod("ours"));
      o.seed = std::stoull(seed);
      const auto t0 = std::chrono::steady_clock::now();
      // The sound check is timed on its own below, with repeats.
      TrainAndCertifyOptions certify;
      certify.sound = false;
      TrainResult r = TrainAndCertify(problem, FindMethod("ours"), o, certify).training;
      const double wall =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::cerr << name << " seed " << seed << ": " << (r.certified ? "certified" : "NOT certified")
                << ", area " << r.certificate.roa_area << ", " << wall << " s\n";
      if (!first_model.count(name)) first_model.emplace(name, r.model);
      runs.push_back({name, o.seed, std::move(r), wall});
    }
  }

  std::ostringstream md;
  md << "# Timings\n\n"
     << "Written by `lyap_bench timings` (bench/timings.cc), built with `cmake --preset native` "
        "(`-march=native`; the default build is portable and somewhat slower); rerun it to "
        "refresh. Timings are wall clock on a shared VM that varies by about ±20 % between "
        "runs.\n\n"
     << "- machine: " << CpuModel() << ", " << omp_get_max_threads() << " OpenMP threads\n"
     << "- build: lyap " << LyapVersion() << " (" << LyapGitRevision() << "), g++ " << __VERSION__
     << ", " << LYAP_BUILD_DESCRIPTION << "\n"
     << "- configuration: each system's default settings for ours (`lyap systems`), as run:\n";
  for (const std::string& name : systems)
    md << "  - " << name << ": "
       << DefaultSettingsLine(MethodTrainerOptions(registry.Find(name), FindMethod("ours")))
       << "\n";
  md << "\n";

  const TimingsRun timing{options, registry, std::move(runs), std::move(first_model)};
  for (const auto& write : {WriteTrainSection, WriteGridSection, WriteSolverSection,
                            WriteSimulationSection, WriteSoundSection, WriteMethodsSection})
    write(md, timing);
  md << "\nReference points (a PyTorch re-implementation of the paper, measured on this kind of "
        "machine; docs/training.md): a PyTorch float32 dense IP "
        "check takes 31-35 s, float64 74 s; the paper reports ~149 s per IP case on a GPU and "
        "areas 31.32 ± 3.47 (IP) and 1.35 ± 0.23 (PF).\n";
  try {
    WriteFileAtomically(options.out, md.str());
  } catch (const std::exception& e) {
    std::cerr << e.what() << "\n";
    return 1;
  }
  std::cout << md.str();
  return 0;
}

}  // namespace lyap::bench
