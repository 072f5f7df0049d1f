#include "core/base/memory.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "core/base/error.h"
#include "tests/test_utilities.h"

namespace lyap {
namespace {

TEST(MemoryTest, TheLimitVariableCapsWhatIsAvailable) {
  const int64_t machine = AvailableMemoryBytes();
  EXPECT_GT(machine, 0);
  {
    testing::ScopedMemoryLimit limit("123456789");
    EXPECT_EQ(AvailableMemoryBytes(), std::min<int64_t>(machine, 123456789));
    EXPECT_NO_THROW(RequireMemory(1e8, "a small table", "no fix needed"));
    try {
      RequireMemory(2e9, "the table of 2e9 bytes", "use a smaller table");
      ADD_FAILURE() << "2 GB fitted into 123 MB";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("the table of 2e9 bytes needs about 2 GB, more than the 123 MB"),
                std::string::npos)
          << what;
      EXPECT_NE(what.find("use a smaller table"), std::string::npos) << what;
    }
  }
  EXPECT_EQ(std::getenv("LYAP_MEMORY_LIMIT"), nullptr);
  testing::ScopedMemoryLimit bad("lots");
  EXPECT_THROW(AvailableMemoryBytes(), InputError);
}

TEST(MemoryTest, BytesAreWrittenForPeople) {
  EXPECT_EQ(FormatBytes(512), "512 bytes");
  EXPECT_EQ(FormatBytes(1500), "1.5 kB");
  EXPECT_EQ(FormatBytes(2.34e9), "2.34 GB");
  EXPECT_EQ(FormatBytes(6.4e12), "6.4 TB");
}

}  // namespace
}  // namespace lyap
