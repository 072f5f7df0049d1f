// The output commit: one complete result at every moment, the user's files kept, one writer
// at a time, and the strays of killed runs recovered.
#include "core/io/atomic_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>

#include "core/base/error.h"
#include "tests/scratch_directory.h"

namespace lyap {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kOutputs = {"model.json", "history.csv", "figure_*.png"};

class AtomicDirectoryTest : public testing::ScratchDirectoryTest {
 protected:
  // A run that writes model.json (and optionally a figure) and commits.
  void Run(const std::string& model, bool figure) {
    AtomicDirectory out(Scratch("run"), "model.json", kOutputs);
    WriteFile(out.staging() / "model.json", model);
    if (figure) WriteFile(out.staging() / "figure_v.png", "png");
    out.Commit();
  }
};

TEST_F(AtomicDirectoryTest, ReplacesOnlyLyapsFilesAndKeepsTheUsers) {
  Run("first", true);
  EXPECT_EQ(Read(Scratch("run/model.json")), "first");
  WriteFile(Scratch("run/NOTES.md"), "mine");
  fs::create_directories(Scratch("run/sim"));
  WriteFile(Scratch("run/sim/simulation.json"), "{}");
  Run("second", false);
  EXPECT_EQ(Read(Scratch("run/model.json")), "second");
  EXPECT_FALSE(fs::exists(Scratch("run/figure_v.png")));  // lyap's, not written this time
  EXPECT_EQ(Read(Scratch("run/NOTES.md")), "mine");
  EXPECT_EQ(Read(Scratch("run/sim/simulation.json")), "{}");
  // Nothing left beside it but the lock file.
  for (const auto& e : fs::directory_iterator(dir_))
    EXPECT_TRUE(e.path().filename() == "run" || e.path().filename() == ".run.lyap-lock")
        << e.path();
}

TEST_F(AtomicDirectoryTest, AFailedRunLeavesTheResultAsItWas) {
  Run("good", true);
  WriteFile(Scratch("run/NOTES.md"), "mine");
  {
    AtomicDirectory out(Scratch("run"), "model.json", kOutputs);
    WriteFile(out.staging() / "model.json", "half");
  }  // no Commit: an error or an interruption
  EXPECT_EQ(Read(Scratch("run/model.json")), "good");
  EXPECT_EQ(Read(Scratch("run/NOTES.md")), "mine");
  EXPECT_TRUE(fs::exists(Scratch("run/figure_v.png")));
}

TEST_F(AtomicDirectoryTest, ASecondWriterIsRefused) {
  AtomicDirectory first(Scratch("run"), "model.json", kOutputs);
  try {
    AtomicDirectory second(Scratch("run"), "model.json", kOutputs);
    ADD_FAILURE() << "two writers of one directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("another lyap run is writing"), std::string::npos)
        << e.what();
  }
  WriteFile(first.staging() / "model.json", "mine");
  first.Commit();
  EXPECT_EQ(Read(Scratch("run/model.json")), "mine");
}

TEST_F(AtomicDirectoryTest, ADirectoryLyapDidNotWriteIsRefused) {
  fs::create_directories(Scratch("run"));
  WriteFile(Scratch("run/thesis.tex"), "precious");
  EXPECT_THROW(AtomicDirectory(Scratch("run"), "model.json", kOutputs), InputError);
  EXPECT_EQ(Read(Scratch("run/thesis.tex")), "precious");
  WriteFile(Scratch("file"), "x");
  EXPECT_THROW(AtomicDirectory(Scratch("file"), "model.json", kOutputs), InputError);
}

// What a kill at each point of an older or interrupted commit leaves is recovered by the
// next writer: the result moved aside comes back when the target is missing, and the user's
// files in a stray staging directory go back into the target.
TEST_F(AtomicDirectoryTest, StraysOfKilledRunsAreRecovered) {
  fs::create_directories(Scratch("run.old.tmp-999999"));
  WriteFile(Scratch("run.old.tmp-999999/model.json"), "previous");
  {
    AtomicDirectory out(Scratch("run"), "model.json", kOutputs);  // recovers, then fails
  }
  EXPECT_EQ(Read(Scratch("run/model.json")), "previous");
  EXPECT_FALSE(fs::exists(Scratch("run.old.tmp-999999")));

  fs::create_directories(Scratch("run.tmp-999998"));
  WriteFile(Scratch("run.tmp-999998/model.json"), "half-written");
  WriteFile(Scratch("run.tmp-999998/NOTES.md"), "mine");
  Run("next", false);
  EXPECT_EQ(Read(Scratch("run/model.json")), "next");
  EXPECT_EQ(Read(Scratch("run/NOTES.md")), "mine");
  EXPECT_FALSE(fs::exists(Scratch("run.tmp-999998")));

  // Another target's staging is not this one's stray: "run.old" and "run.tmp-x" are names of
  // their own, and a result moved aside is left alone while the target exists.
  for (const char* other : {"run.old.tmp-5", "run.tmp-x", "run.tmp-5.tmp-6"}) {
    fs::create_directories(Scratch(other));
    WriteFile(Scratch(other) / "model.json", other);
  }
  Run("again", false);
  for (const char* other : {"run.old.tmp-5", "run.tmp-x", "run.tmp-5.tmp-6"})
    EXPECT_EQ(Read(Scratch(other) / "model.json"), other);
}

// A single file: written whole or not at all, and a directory in its place is named.
TEST_F(AtomicDirectoryTest, AFileIsWrittenWholeAndADirectoryIsNoFile) {
  WriteFileAtomically(Scratch("cert.json"), "{}");
  EXPECT_EQ(Read(Scratch("cert.json")), "{}");
  fs::create_directories(Scratch("dir"));
  try {
    WriteFileAtomically(Scratch("dir"), "{}");
    ADD_FAILURE() << "wrote over a directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("it is a directory"), std::string::npos) << e.what();
  }
  try {
    WriteFileAtomically(Scratch("missing/cert.json"), "{}");
    ADD_FAILURE() << "wrote into a missing directory";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
}

// A finished result that its own directory could not take goes to the first place that
// takes it ($TMPDIR first), under a name of its own.
TEST_F(AtomicDirectoryTest, ARescueCopyGoesWhereThereIsRoom) {
  const char* old_tmpdir = std::getenv("TMPDIR");
  const std::string saved = old_tmpdir ? old_tmpdir : "";
  fs::create_directories(Scratch("tmp"));
  ::setenv("TMPDIR", Scratch("tmp").c_str(), 1);
  const fs::path kept = WriteRescueCopy({{"model.json", "{\"k\": 6}"}, {"history.csv", "a\n"}});
  // A second copy takes the next name rather than overwriting the first.
  const fs::path second = WriteRescueCopy({{"model.json", "two"}});
  if (old_tmpdir)
    ::setenv("TMPDIR", saved.c_str(), 1);
  else
    ::unsetenv("TMPDIR");
  ASSERT_FALSE(kept.empty());
  EXPECT_EQ(kept.parent_path(), Scratch("tmp"));
  EXPECT_EQ(kept.filename().string().rfind("lyap-rescued-", 0), 0u) << kept;
  EXPECT_EQ(Read(kept / "model.json"), "{\"k\": 6}");
  EXPECT_EQ(Read(kept / "history.csv"), "a\n");
  EXPECT_EQ(second.parent_path(), Scratch("tmp"));
  EXPECT_NE(second, kept);
  EXPECT_EQ(Read(second / "model.json"), "two");
}

}  // namespace
}  // namespace lyap
