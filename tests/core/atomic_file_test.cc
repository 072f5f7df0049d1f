// The output commit: one complete result at every moment, the user's files kept, one writer
// at a time, and the strays of killed runs recovered.
#include "core/io/atomic_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include "core/base/error.h"

namespace lyap {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kOutputs = {"model.json", "history.csv", "figure_*.png"};

class AtomicDirectoryTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("lyap_atomic_" + std::to_string(::getpid()) + "_" +
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }
  fs::path Path(const std::string& p) const { return root_ / p; }
  static void Write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }
  static std::string Read(const fs::path& p) {
    std::ifstream in(p);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  // A run that writes model.json (and optionally a figure) and commits.
  void Run(const std::string& model, bool figure) {
    AtomicDirectory out(Path("run"), "model.json", kOutputs);
    Write(out.staging() / "model.json", model);
    if (figure) Write(out.staging() / "figure_v.png", "png");
    out.Commit();
  }
  fs::path root_;
};

TEST_F(AtomicDirectoryTest, ReplacesOnlyLyapsFilesAndKeepsTheUsers) {
  Run("first", true);
  EXPECT_EQ(Read(Path("run/model.json")), "first");
  Write(Path("run/NOTES.md"), "mine");
  fs::create_directories(Path("run/sim"));
  Write(Path("run/sim/simulation.json"), "{}");
  Run("second", false);
  EXPECT_EQ(Read(Path("run/model.json")), "second");
  EXPECT_FALSE(fs::exists(Path("run/figure_v.png")));  // lyap's, not written this time
  EXPECT_EQ(Read(Path("run/NOTES.md")), "mine");
  EXPECT_EQ(Read(Path("run/sim/simulation.json")), "{}");
  // Nothing left beside it but the lock file.
  for (const auto& e : fs::directory_iterator(root_))
    EXPECT_TRUE(e.path().filename() == "run" || e.path().filename() == ".run.lyap-lock")
        << e.path();
}

TEST_F(AtomicDirectoryTest, AFailedRunLeavesTheResultAsItWas) {
  Run("good", true);
  Write(Path("run/NOTES.md"), "mine");
  {
    AtomicDirectory out(Path("run"), "model.json", kOutputs);
    Write(out.staging() / "model.json", "half");
  }  // no Commit: an error or an interruption
  EXPECT_EQ(Read(Path("run/model.json")), "good");
  EXPECT_EQ(Read(Path("run/NOTES.md")), "mine");
  EXPECT_TRUE(fs::exists(Path("run/figure_v.png")));
}

TEST_F(AtomicDirectoryTest, ASecondWriterIsRefused) {
  AtomicDirectory first(Path("run"), "model.json", kOutputs);
  try {
    AtomicDirectory second(Path("run"), "model.json", kOutputs);
    ADD_FAILURE() << "two writers of one directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("another lyap run is writing"), std::string::npos)
        << e.what();
  }
  Write(first.staging() / "model.json", "mine");
  first.Commit();
  EXPECT_EQ(Read(Path("run/model.json")), "mine");
}

TEST_F(AtomicDirectoryTest, ADirectoryLyapDidNotWriteIsRefused) {
  fs::create_directories(Path("run"));
  Write(Path("run/thesis.tex"), "precious");
  EXPECT_THROW(AtomicDirectory(Path("run"), "model.json", kOutputs), InputError);
  EXPECT_EQ(Read(Path("run/thesis.tex")), "precious");
  Write(Path("file"), "x");
  EXPECT_THROW(AtomicDirectory(Path("file"), "model.json", kOutputs), InputError);
}

// What a kill at each point of an older or interrupted commit leaves is recovered by the
// next writer: the result moved aside comes back when the target is missing, and the user's
// files in a stray staging directory go back into the target.
TEST_F(AtomicDirectoryTest, StraysOfKilledRunsAreRecovered) {
  fs::create_directories(Path("run.old.tmp-999999"));
  Write(Path("run.old.tmp-999999/model.json"), "previous");
  {
    AtomicDirectory out(Path("run"), "model.json", kOutputs);  // recovers, then fails
  }
  EXPECT_EQ(Read(Path("run/model.json")), "previous");
  EXPECT_FALSE(fs::exists(Path("run.old.tmp-999999")));

  fs::create_directories(Path("run.tmp-999998"));
  Write(Path("run.tmp-999998/model.json"), "half-written");
  Write(Path("run.tmp-999998/NOTES.md"), "mine");
  Run("next", false);
  EXPECT_EQ(Read(Path("run/model.json")), "next");
  EXPECT_EQ(Read(Path("run/NOTES.md")), "mine");
  EXPECT_FALSE(fs::exists(Path("run.tmp-999998")));
}

// A single file: written whole or not at all, and a directory in its place is named.
TEST_F(AtomicDirectoryTest, AFileIsWrittenWholeAndADirectoryIsNoFile) {
  WriteFileAtomically(Path("cert.json"), "{}");
  EXPECT_EQ(Read(Path("cert.json")), "{}");
  fs::create_directories(Path("dir"));
  try {
    WriteFileAtomically(Path("dir"), "{}");
    ADD_FAILURE() << "wrote over a directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("it is a directory"), std::string::npos) << e.what();
  }
  try {
    WriteFileAtomically(Path("missing/cert.json"), "{}");
    ADD_FAILURE() << "wrote into a missing directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lyap
