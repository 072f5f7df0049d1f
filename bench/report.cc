#include "bench/report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "bench/paper_tables.h"
#include "cli/gnuplot.h"
#include "core/base/error.h"
#include "train/methods/methods.h"

namespace lyap::bench {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

std::string Fixed(double x, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, x);
  return buf;
}

struct Stats {
  int64_t cases = 0, success = 0, proven = 0, whole = 0, domain = 0;
  // Learned dynamics: the successes among those cases, and those whose claim also holds on
  // the true system (its dense check at the claimed level).
  int64_t learned_successes = 0, true_holds = 0;
  bool learned = false;
  std::vector<double> areas, proven_areas, seconds_success, seconds_all;
};

double Mean(const std::vector<double>& v) {
  double s = 0.0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

// The population standard deviation (the tables' ± and the figure's error bars).
double StandardDeviation(const std::vector<double>& v) {
  const double mean = Mean(v);
  double var = 0.0;
  for (double x : v) var += (x - mean) * (x - mean);
  return v.empty() ? 0.0 : std::sqrt(var / static_cast<double>(v.size()));
}

std::string MeanStd(const std::vector<double>& v, int digits) {
  if (v.empty()) return "-";
  return Fixed(Mean(v), digits) + " ± " + Fixed(StandardDeviation(v), digits);
}

std::string Percent(int64_t k, int64_t n) {
  return n == 0 ? "-" : Fixed(100.0 * static_cast<double>(k) / static_cast<double>(n), 2) + " %";
}

void Add(Stats& s, const json& record) {
  ++s.cases;
  const double seconds = record.at("seconds").value("total", 0.0);
  s.seconds_all.push_back(seconds);
  if (record.at("status") != "ok") return;
  const json& o = record.at("outcome");
  if (o.at("success").get<bool>()) {
    ++s.success;
    // The area in the method's own terms (older records: the claim's).
    s.areas.push_back(o.value("own_area", o.at("claim_area").get<double>()));
    s.seconds_success.push_back(seconds);
  }
  if (o.at("sound_proven").get<bool>() && !o.at("proven_area").is_null()) {
    ++s.proven;
    s.proven_areas.push_back(o.at("proven_area").get<double>());
  }
  s.whole += o.at("roa_verified").get<bool>();
  if (o.contains("dynamics") && o.at("dynamics").at("kind") == "learned") {
    s.learned = true;
    if (o.at("success").get<bool>()) {
      ++s.learned_successes;
      // The success's own terms: the disc criterion for nlc/ulc, the Euler step for lsnnc,
      // the ROA claim otherwise.
      const bool own = o.at("own_criterion") != "domain";
      s.true_holds +=
          o.at("dynamics").at(own ? "true_own_verified" : "true_claim_holds").get<bool>();
    }
  }
  s.domain += o.value("domain_verified", false);
}

std::string OverrideOf(const BenchCase& c, const std::string& name) {
  for (const auto& [k, v] : c.overrides)
    if (k == name) return v;
  return "";
}

// Rows in the order of lyap's method table, shaping on first.
int MethodOrder(const std::string& method) {
  const auto& methods = Methods();
  for (size_t i = 0; i < methods.size(); ++i)
    if (methods[i].name == method) return static_cast<int>(i);
  return static_cast<int>(methods.size());
}

struct GroupKey {
  std::string system;
  int order;
  std::string method;
  bool shaping;
  std::string settings;  // the overrides, "" for the paper's
  bool operator<(const GroupKey& o) const {
    return std::tie(system, order, method, o.shaping, settings) <
           std::tie(o.system, o.order, o.method, shaping, o.settings);
  }
};

std::string Settings(const BenchCase& c) {
  std::string text;
  for (const auto& [k, v] : c.overrides) text += (text.empty() ? "" : " ") + k + "=" + v;
  return text;
}

std::string PaperArea(const std::optional<PaperFigures>& p) {
  if (!p) return "-";
  if (p->failed) return "failed";
  if (!p->area_mean) return "-";
  return Fixed(*p->area_mean, 2) + (p->area_std ? " ± " + Fixed(*p->area_std, 2) : "");
}

std::string PaperSuccess(const std::optional<PaperFigures>& p) {
  if (!p) return "-";
  if (p->failed) return "failed";
  return p->success_percent ? Fixed(*p->success_percent, 2) + " %" : "-";
}

void Fig5(const std::map<std::string, std::map<double, Stats>>& eta, const ReportOptions& options,
          std::ostringstream& md, Report& report) {
  if (eta.empty()) return;
  md << "\n## Fig. 5: ROA area and success against eta1 (ours, shaping)\n\nThe records with "
        "an eta1 override (the eta1 suite: shaping in both phases, roa_objective = shaping).\n\n";
  std::vector<std::string> pngs;
  const ScratchDirectory scratch;
  std::ostringstream gp;
  gp << "set terminal pngcairo size 900,560\nset logscale x\nset xlabel 'eta1'\n"
     << "set ylabel 'ROA area (mean ± std over successes)'\nset y2label 'success (%)'\n"
     << "set y2range [0:105]\nset ytics nomirror\nset y2tics\nset key bottom right\nset grid\n";
  for (const auto& [system, by_eta] : eta) {
    md << "### " << system
       << "\n\n| eta1 | cases | success | area | proven |\n|---|---|---|---|---|\n";
    const fs::path data = scratch.path() / (system + ".dat");
    std::ofstream f(data);
    for (const auto& [value, s] : by_eta) {
      md << "| " << value << " | " << s.cases << " | " << Percent(s.success, s.cases) << " | "
         << MeanStd(s.areas, 3) << " | " << Percent(s.proven, s.cases) << " |\n";
      f << value << ' ' << Mean(s.areas) << ' ' << StandardDeviation(s.areas) << ' '
        << 100.0 * static_cast<double>(s.success) / static_cast<double>(s.cases) << '\n';
    }
    const std::string png = "fig5_" + system + ".png";
    pngs.push_back(png);
    gp << "set output " << GnuplotQuote((scratch.path() / png).string()) << "\n"
       << "set title " << GnuplotQuote("Fig. 5, " + system + ": ROA area and success vs eta1")
       << "\nplot " << GnuplotQuote(data.string())
       << " using 1:2:3 with yerrorlines lw 2 title 'ROA area', '' using 1:4 axes x1y2 with "
          "linespoints lw 2 title 'success %'\n";
    md << "\n";
    if (!options.figures_dir.empty()) md << "![Fig. 5, " << system << "](" << png << ")\n\n";
  }
  if (options.figures_dir.empty()) return;
  {
    std::ofstream script(scratch.path() / "fig5.gp");
    script << gp.str();
  }
  const std::string error = RunGnuplot(scratch.path() / "fig5.gp", scratch.path() / "gnuplot.err");
  if (!error.empty()) throw InputError(error);
  fs::create_directories(options.figures_dir);
  report.figures = CopyGnuplotOutputs(scratch.path(), pngs, options.figures_dir);
}

// The records grouped for the tables: by method and settings, by parameter case, by eta1
// (Fig. 5), with the revisions, machines and thread counts they ran on and the errors.
struct Grouped {
  std::map<GroupKey, Stats> groups;
  std::map<std::string, Stats> per_case;  // "system | parameters | method | shaping"
  std::map<std::string, std::map<double, Stats>> eta;
  std::set<std::string> revisions, machines, threads;
  std::vector<const ResultRecord*> errors;
};

Grouped GroupRecords(const std::vector<ResultRecord>& records) {
  Grouped g;
  for (const ResultRecord& r : records) {
    const BenchCase& c = r.bench_case;
    g.revisions.insert(r.json.value("git_revision", std::string("?")));
    if (r.json.contains("machine"))
      g.machines.insert(StrCat(r.json["machine"].value("cpu", std::string("?")), ", ",
                               r.json["machine"].value("cores", 0), " cores"));
    if (r.json.contains("threads")) g.threads.insert(StrCat(r.json["threads"].get<int>()));
    if (r.json.at("status") == "error") g.errors.push_back(&r);
    const std::string eta1 = OverrideOf(c, "eta1");
    if (!eta1.empty() && c.method == "ours" && c.shaping) {
      Add(g.eta[c.system][ParseFiniteNumber("eta1", eta1)], r.json);
      continue;
    }
    Add(g.groups[{c.system, MethodOrder(c.method), c.method, c.shaping, Settings(c)}], r.json);
    std::string params;
    for (const auto& [k, v] : c.parameters) params += StrCat(params.empty() ? "" : " ", k, "=", v);
    Add(g.per_case[StrCat(c.system, " | ", params, " | ", c.method, " | ", c.shaping ? "on" : "off",
                          " | ", Settings(c).empty() ? "paper's" : Settings(c))],
        r.json);
  }
  return g;
}

// Table III: success, area, proven and whole-domain columns beside the paper's, per system.
void WriteTableIII(std::ostringstream& md, const std::map<GroupKey, Stats>& groups) {
  md << "\n## Table III: success rate and ROA area\n";
  std::string system;
  for (const auto& [key, s] : groups) {
    if (key.system != system) {
      system = key.system;
      md << "\n### " << system
         << "\n\n| method | shaping | settings | cases | success | paper | "
            "area | paper | proven | proven area | whole | domain | true system |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|\n";
    }
    const auto paper =
        key.settings.empty() ? PaperFiguresFor(key.system, key.method, key.shaping) : std::nullopt;
    md << "| " << key.method << " | " << (key.shaping ? "on" : "off") << " | "
       << (key.settings.empty() ? "paper's" : key.settings) << " | " << s.cases << " | "
       << Percent(s.success, s.cases) << " | " << PaperSuccess(paper) << " | "
       << MeanStd(s.areas, 3) << " | " << PaperArea(paper) << " | " << Percent(s.proven, s.cases)
       << " | " << MeanStd(s.proven_areas, 3) << " | " << Percent(s.whole, s.cases) << " | "
       << Percent(s.domain, s.cases) << " | "
       << (s.learned ? StrCat(s.true_holds, " of ", s.learned_successes) : std::string("-"))
       << " |\n";
  }
}

}  // namespace

Report WriteReport(const std::vector<ResultRecord>& records, const ReportOptions& options) {
  Report report;
  const Grouped g = GroupRecords(records);
  const auto& groups = g.groups;
  const auto& per_case = g.per_case;
  const auto& errors = g.errors;
  auto joined = [](const std::set<std::string>& s) {
    std::string out;
    for (const std::string& x : s) out += (out.empty() ? "" : "; ") + x;
    return out.empty() ? std::string("-") : out;
  };
  std::ostringstream md;
  md << "# lyap benchmark report\n\nWritten by `lyap_bench report` from";
  for (const std::string& s : options.sources) md << " `" << s << "`";
  md << ": " << records.size() << " cases, " << errors.size() << " ended in an error. "
     << "lyap revision(s): " << joined(g.revisions) << ". Machine(s): " << joined(g.machines)
     << ". Threads per case: " << joined(g.threads) << ".\n\n"
     << "**success** is the paper's criterion for each method: training met the method's own "
        "stop rule (ours, ours-t, ours-l, lsnnc: no violation at any checked point of the "
        "whole domain, outside the overlooked ball where the method leaves one; nlc, ulc: "
        "V >= 0 and V' <= 0 on the disc between the ball and the largest disc inside the "
        "domain, as their code checks), confirmed on the dense grid for the returned model; "
        "for ours, whose loop goes on to grow the ROA, the returned model's ROA claim held on "
        "the dense grid and the sound verifier proved its level (lyap returns only a proven "
        "model). lqr trains nothing: its success is its ROA claim on the dense grid. **area**: the "
        "claimed ROA's area (outside the ball), mean ± std over the "
        "successes. **proven**: the sound verifier proved asymptotic stability on the claimed "
        "{V <= rho} (within 1 % of rho); **proven area** over those. **whole**: the ROA "
        "verified on the dense grid with the ball checked too; **domain**: no violation "
        "anywhere in the box, ball included (lyap's strict criterion). **true system**: for "
        "methods trained on learned dynamics (ulc by default), how many of the successes "
        "(claimed on the learned model) also hold on the true system's dense grid (the disc "
        "criterion for nlc/ulc, the ROA claim at its level otherwise); '-' for methods trained on "
        "the system itself. A grid check is not a proof "
        "between grid points; the proven column is. The paper's columns are its Tables II and "
        "III (its cases, its hardware).\n";

  WriteTableIII(md, groups);

  md << "\n## Table II: seconds per case (successful / all)\n\n"
     << "Wall clock per case, train + dense grid + sound proof, on the machine above; the "
        "paper's on its hardware (a GPU for ours, ULC and NLC; LSNNC on a CPU).\n\n"
     << "| system | method | shaping | settings | lyap s | paper s |\n|---|---|---|---|---|---|\n";
  for (const auto& [key, s] : groups) {
    const auto paper =
        key.settings.empty() ? PaperFiguresFor(key.system, key.method, key.shaping) : std::nullopt;
    md << "| " << key.system << " | " << key.method << " | " << (key.shaping ? "on" : "off")
       << " | " << (key.settings.empty() ? "paper's" : key.settings) << " | "
       << (s.seconds_success.empty() ? "-" : Fixed(Mean(s.seconds_success), 1)) << " / "
       << Fixed(Mean(s.seconds_all), 1) << " | "
       << (paper && paper->seconds_all
               ? Fixed(*paper->seconds_success, 2) + " / " + Fixed(*paper->seconds_all, 2)
               : "-")
       << " |\n";
  }

  md << "\n## Per parameter case\n\n| system | parameters | method | shaping | settings | cases "
        "| success | area | proven | proven area |\n|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& [label, s] : per_case)
    md << "| " << label << " | " << s.cases << " | " << Percent(s.success, s.cases) << " | "
       << MeanStd(s.areas, 3) << " | " << Percent(s.proven, s.cases) << " | "
       << MeanStd(s.proven_areas, 3) << " |\n";

  Fig5(g.eta, options, md, report);

  if (!errors.empty()) {
    md << "\n## Cases that ended in an error\n\n";
    for (const ResultRecord* r : errors)
      md << "- " << CaseLabel(r->bench_case) << " (" << r->source
         << "): " << r->json.value("error", std::string()) << "\n";
  }
  report.markdown = md.str();
  return report;
}

}  // namespace lyap::bench
