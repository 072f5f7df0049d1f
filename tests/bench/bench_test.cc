// The benchmark as a reviewer runs it: suites of the paper's size, results that survive a kill
// and a rerun, shards whose union is the suite, merges that refuse conflicts, a report whose
// numbers are the file's, and the same results over MPI ranks.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>

#include "bench/report.h"
#include "bench/results_file.h"
#include "bench/run_case.h"
#include "bench/suite.h"
#include "core/base/error.h"
#include "tests/run_command.h"
#include "tests/scratch_directory.h"

namespace lyap::bench {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::CommandResult;
using testing::RunCommand;

class BenchTest : public lyap::testing::ScratchDirectoryTest {
 protected:
  std::string Path(const std::string& name) const { return Scratch(name).string(); }
  static CommandResult Bench(const std::string& args) {
    return RunCommand(std::string(LYAP_BENCH_BINARY) + " " + args);
  }
  // case key -> outcome of every line (a key seen twice fails the test).
  static std::map<std::string, json> Outcomes(const std::string& path) {
    std::map<std::string, json> out;
    std::ifstream in(path);
    std::string line;
    while (std::getline(in, line)) {
      const json r = json::parse(line);
      const std::string key = CaseKey(CaseFromJson(r.at("case")));
      EXPECT_TRUE(out.emplace(key, RecordOutcome(r)).second) << "case run twice: " << key;
    }
    return out;
  }
  static int Lines(const std::string& path) {  // complete lines
    const std::string text = Read(path);
    return static_cast<int>(std::count(text.begin(), text.end(), '\n'));
  }
};

const SystemRegistry& Registry() {
  static const SystemRegistry registry = SystemRegistry::WithBuiltins();
  return registry;
}

TEST_F(BenchTest, SuitesHaveThePapersCases) {
  const auto ours = SuiteCases("paper-ours", Registry());
  ASSERT_EQ(ours.size(), 240u);
  std::map<std::string, int> per_system;
  std::set<std::string> keys;
  for (const BenchCase& c : ours) {
    ++per_system[c.system];
    EXPECT_EQ(c.method, "ours");
    EXPECT_TRUE(c.shaping);
    EXPECT_GE(c.seed, 10u);
    EXPECT_LE(c.seed, 19u);
    keys.insert(CaseKey(c));
  }
  EXPECT_EQ(per_system["pendulum"], 150);  // 5 masses x 3 lengths x 10 seeds
  EXPECT_EQ(per_system["path_following"], 90);
  EXPECT_EQ(keys.size(), 240u);

  // 24 parameter cases x (3 SOS methods, nlc and ulc x 2 shaping + lsnnc) x 10 seeds + 24 lqr.
  const auto paper = SuiteCases("paper", Registry());
  EXPECT_EQ(paper.size(), 24u * 110u + 24u);
  std::map<std::string, int> with_shaping;
  for (const BenchCase& c : paper) {
    with_shaping[c.method] += c.shaping;
    if (c.method == "lsnnc" || c.method == "lqr") {
      EXPECT_FALSE(c.shaping) << CaseLabel(c);
    }
    if (c.method == "lqr") {
      EXPECT_EQ(c.seed, 10u);
    }
  }
  for (const char* method : {"ours", "ours-t", "ours-l", "nlc", "ulc"})
    EXPECT_EQ(with_shaping[method], 240) << method;  // and 240 without
  EXPECT_EQ(SuiteCases("eta1", Registry()).size(), 8u * 240u);
  EXPECT_THROW(SuiteCases("papers", Registry()), InputError);
}

TEST_F(BenchTest, FiltersAndShardsPartitionTheSuite) {
  CaseFilter f;
  f.systems = {"pendulum"};
  f.parameters = {{"m", {0.5, 1.5}}};
  f.seeds = {10, 11};
  f.overrides = {{"max_epochs", "5"}};
  const auto cases = FilterCases(SuiteCases("paper-ours", Registry()), f, Registry());
  ASSERT_EQ(cases.size(), 2u * 3u * 2u);
  for (const BenchCase& c : cases) {
    EXPECT_TRUE(c.parameters.at("m") == 0.5 || c.parameters.at("m") == 1.5);
    ASSERT_EQ(c.overrides.size(), 1u);
  }
  CaseFilter bad;
  bad.methods = {"nlcc"};
  EXPECT_THROW(FilterCases(cases, bad, Registry()), InputError);
  bad = {};
  bad.parameters = {{"mass", {1.0}}};
  EXPECT_THROW(FilterCases(cases, bad, Registry()), InputError);

  const auto all = SuiteCases("paper", Registry());
  std::multiset<std::string> united;
  for (int k = 1; k <= 3; ++k)
    for (const BenchCase& c : ShardOf(all, ParseShard(std::to_string(k) + "/3")))
      united.insert(CaseKey(c));
  std::multiset<std::string> whole;
  for (const BenchCase& c : all) whole.insert(CaseKey(c));
  EXPECT_EQ(united, whole);  // disjoint (no key twice) and complete
  for (const char* text : {"3/2", "0/2", "2", "a/b", "1/0", "1/2x", ""})
    EXPECT_THROW(ParseShard(text), InputError) << text;
}

TEST_F(BenchTest, ResultsFileNamesBadLinesAndDropsOnlyAnIncompleteLast) {
  const BenchCase c = SuiteCases("smoke", Registry()).front();
  const json good = {{"case", CaseToJson(c)}, {"status", "error"}, {"error", "x"}};
  const fs::path file = Scratch("r.jsonl");
  AppendResult(file, good);
  AppendResult(file, good);
  EXPECT_EQ(ReadResults(file, false, IncompleteLine::kRefuse).size(), 2u);

  WriteFile(file, good.dump() + "\n{\"case\": 3}\n" + good.dump() + "\n");
  try {
    ReadResults(file, false, IncompleteLine::kRefuse);
    FAIL() << "a corrupt line was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
  // A killed writer's half line: refused by the report, dropped (and the file cut) by a rerun.
  WriteFile(file, good.dump() + "\n" + good.dump().substr(0, 20));
  EXPECT_THROW(ReadResults(file, false, IncompleteLine::kRefuse), InputError);
  EXPECT_EQ(ReadResults(file, false, IncompleteLine::kDropAndWarn).size(), 1u);
  EXPECT_EQ(Read(file), good.dump() + "\n");
  EXPECT_TRUE(ReadResults(Scratch("missing.jsonl"), true, IncompleteLine::kRefuse).empty());
  EXPECT_THROW(ReadResults(Scratch("missing.jsonl"), false, IncompleteLine::kRefuse), InputError);
}

TEST_F(BenchTest, MergeKeepsAgreeingDuplicatesAndRefusesConflicts) {
  const BenchCase c = SuiteCases("smoke", Registry()).front();
  json a = {{"case", CaseToJson(c)}, {"status", "error"}, {"error", "x"}, {"seconds", 1}};
  json b = a;
  b["seconds"] = 2;  // timings may differ
  const fs::path fa = Scratch("a.jsonl"), fb = Scratch("b.jsonl");
  AppendResult(fa, a);
  AppendResult(fb, b);
  EXPECT_EQ(MergeResults({ReadResults(fa, false, IncompleteLine::kRefuse),
                          ReadResults(fb, false, IncompleteLine::kRefuse)})
                .size(),
            1u);
  b["error"] = "y";  // the outcome may not
  WriteFile(fb, b.dump() + "\n");
  EXPECT_THROW(MergeResults({ReadResults(fa, false, IncompleteLine::kRefuse),
                             ReadResults(fb, false, IncompleteLine::kRefuse)}),
               InputError);
}

TEST_F(BenchTest, ACaseThatThrowsIsRecordedAsAnError) {
  BenchCase c = SuiteCases("smoke", Registry()).front();
  c.overrides.push_back({"hidden", "0"});
  const json r = RunBenchCase(Registry(), c, {});
  EXPECT_EQ(r.at("status"), "error");
  EXPECT_FALSE(r.at("error").get<std::string>().empty());
  EXPECT_EQ(CaseKey(CaseFromJson(r.at("case"))), CaseKey(c));
}

TEST_F(BenchTest, ReportStatesTheFilesNumbers) {
  const BenchCase base = SuiteCases("paper-ours", Registry()).front();  // pendulum, ours
  std::vector<ResultRecord> records;
  const double areas[] = {40.0, 50.0, 0.0};
  for (int i = 0; i < 3; ++i) {
    BenchCase c = base;
    c.seed = 10 + static_cast<uint64_t>(i);
    const bool success = i < 2;
    json outcome = {{"success", success},     {"paper_criterion", success},
                    {"certified", success},   {"claim_area", areas[i]},
                    {"sound_proven", i == 0}, {"proven_area", i == 0 ? json(40.0) : json()},
                    {"roa_verified", success}};
    ResultRecord r;
    r.json = {{"case", CaseToJson(c)},
              {"status", "ok"},
              {"outcome", outcome},
              {"seconds", {{"total", 2.0 + i}}}};
    r.bench_case = c;
    r.key = CaseKey(c);
    records.push_back(r);
  }
  const std::string md = WriteReport(records, {}).markdown;
  // ours, shaping on, the paper's settings: 2 of 3 succeed, areas 40 and 50, one proven.
  EXPECT_NE(md.find("| ours | on | paper's | 3 | 66.67 % | 98.67 % | 45.000 ± 5.000 | 31.32 ± "
                    "3.47 | 33.33 % | 40.000 ± 0.000 | 66.67 % | 0.00 % |"),
            std::string::npos)
      << md;
  // Table II: seconds over the successes (2, 3) and over all (2, 3, 4).
  EXPECT_NE(md.find("| 2.5 / 3.0 | 148.81 / 364.58 |"), std::string::npos) << md;
}

// The smoke suite through the real binary: results written, a rerun skips every case, a run
// killed after its first case resumes and completes, shards unite to the whole, the report
// counts what the file holds.
TEST_F(BenchTest, SmokeSuiteResumesAfterAKillAndShardsUnite) {
  const std::string whole = Path("whole.jsonl");
  const CommandResult first = Bench("run smoke --quiet --results " + whole);
  ASSERT_EQ(first.code, 0) << first.output;
  const auto outcomes = Outcomes(whole);
  ASSERT_EQ(outcomes.size(), 5u);
  for (const auto& [key, o] : outcomes) {
    EXPECT_EQ(o.at("status"), "ok") << key;
    // ours runs two attempts on path following (train/methods/methods.cc), one elsewhere.
    const json c = json::parse(key);  // the case, as CaseKey writes it
    const bool two = c.at("system") == "path_following" && c.at("method") == "ours";
    EXPECT_EQ(o.at("outcome").at("attempts_run").get<int>(), two ? 2 : 1) << key;
    EXPECT_LT(o.at("outcome").at("attempt").get<int>(), two ? 2 : 1) << key;
  }

  const std::string before = Read(whole);
  const CommandResult again = Bench("run smoke --results " + whole);
  ASSERT_EQ(again.code, 0) << again.output;
  EXPECT_NE(again.output.find("5 already in"), std::string::npos) << again.output;
  EXPECT_EQ(Read(whole), before);

  // Killed (SIGKILL) once its first case is on disk.
  const std::string killed = Path("killed.jsonl");
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    execl(LYAP_BENCH_BINARY, LYAP_BENCH_BINARY, "run", "smoke", "--quiet", "--results",
          killed.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (Lines(killed) < 1 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
  const int kept = Lines(killed);
  ASSERT_GE(kept, 1);
  ASSERT_LT(kept, 5) << "the run finished before it was killed";
  const CommandResult resumed = Bench("run smoke --quiet --results " + killed);
  ASSERT_EQ(resumed.code, 0) << resumed.output;
  EXPECT_NE(resumed.output.find(std::to_string(kept) + " already in"), std::string::npos)
      << resumed.output;
  EXPECT_EQ(Outcomes(killed), outcomes);  // complete, nothing twice, the same results

  const std::string s1 = Path("s1.jsonl"), s2 = Path("s2.jsonl"), merged = Path("m.jsonl");
  ASSERT_EQ(Bench("run smoke --quiet --shard 1/2 --results " + s1).code, 0);
  ASSERT_EQ(Bench("run smoke --quiet --shard 2/2 --results " + s2).code, 0);
  EXPECT_EQ(Lines(s1) + Lines(s2), 5);
  const CommandResult m = Bench("merge --out " + merged + " " + s1 + " " + s2);
  ASSERT_EQ(m.code, 0) << m.output;
  EXPECT_EQ(Outcomes(merged), outcomes);

  const CommandResult report = Bench("report " + whole + " --out " + Path("report.md"));
  ASSERT_EQ(report.code, 0) << report.output;
  const std::string md = Read(Path("report.md"));
  EXPECT_NE(md.find("5 cases, 0 ended in an error"), std::string::npos) << md;
  int successes = 0;
  for (const auto& [key, o] : outcomes) successes += o.at("outcome").at("success").get<bool>();
  int rows_at_100 = 0;  // each smoke case is its own row of Table III (distinct settings)
  for (size_t at = md.find("| 1 | 100.00 % |"); at != std::string::npos;
       at = md.find("| 1 | 100.00 % |", at + 1))
    ++rows_at_100;
  EXPECT_EQ(rows_at_100, 2 * successes) << md;  // Table III and the per-case table
}

TEST_F(BenchTest, BadInputIsAnErrorNotACrash) {
  struct Case {
    std::string args, needle;
  } cases[] = {
      {"run papers --list", "unknown suite"},
      {"run paper --methods nlcc --list", "unknown method"},
      {"run paper --systems pendulumm --list", "pendulumm"},
      {"run paper --shard 3/2 --list", "--shard wants K/N"},
      {"run smoke --set hiden=3 --list", "hiden"},
      {"run smoke", "needs --results"},
  };
  for (const Case& c : cases) {
    const CommandResult r = Bench(c.args);
    EXPECT_EQ(r.code, 1) << c.args << "\n" << r.output;
    EXPECT_NE(r.output.find(c.needle), std::string::npos) << c.args << "\n" << r.output;
    EXPECT_EQ(r.output.find("terminate"), std::string::npos) << r.output;
  }
  const std::string corrupt = Path("corrupt.jsonl");
  WriteFile(corrupt, "{\"case\": {}, \"status\": \"ok\"}\n");
  for (const std::string& args :
       {"report " + corrupt, "run smoke --results " + corrupt, "merge --out x " + corrupt}) {
    const CommandResult r = Bench(args);
    EXPECT_EQ(r.code, 1) << args << "\n" << r.output;
    EXPECT_NE(r.output.find("line 1"), std::string::npos) << args << "\n" << r.output;
  }
}

// mpirun -n 3: rank 0 hands the cases to two workers; the results equal the serial run's.
TEST_F(BenchTest, MpiRanksGiveTheSerialResults) {
#ifndef LYAP_HAVE_MPI
  GTEST_SKIP() << "lyap_bench was built without MPI";
#else
  if (RunCommand("command -v mpirun").code != 0) GTEST_SKIP() << "no mpirun";
  const std::string serial = Path("serial.jsonl"), mpi = Path("mpi.jsonl");
  ASSERT_EQ(Bench("run smoke --quiet --results " + serial).code, 0);
  const std::string root = geteuid() == 0 ? " --allow-run-as-root" : "";
  const CommandResult r = RunCommand("mpirun --oversubscribe" + root + " -n 3 " +
                                     LYAP_BENCH_BINARY + " run smoke --threads 1 --results " + mpi);
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_EQ(Outcomes(mpi), Outcomes(serial));
  std::set<int> ranks;
  std::ifstream in(mpi);
  std::string line;
  while (std::getline(in, line)) ranks.insert(json::parse(line).at("rank").get<int>());
  EXPECT_EQ(ranks.count(0), 0u) << "rank 0 only hands out cases";
#endif
}

}  // namespace
}  // namespace lyap::bench
