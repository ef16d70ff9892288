// Helpers shared by the tests: where the third-party data is, fresh temporary directories,
// and where the built CLI is.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <string>

namespace headwarp::testing {

// ../shared/data (or $HEADWARP_DATA_DIR), or empty when it is absent.
std::filesystem::path DataDir();

// Skips the current test with a clear message when ../shared/data or `relative` inside it is
// absent (a user's fresh clone); CI always has it.
#define HW_REQUIRE_DATA(relative)                                                            \
  do {                                                                                       \
    if (!::headwarp::testing::HaveData(relative)) {                                          \
      GTEST_SKIP() << "needs ../shared/data/" << (relative)                                  \
                   << " (set HEADWARP_DATA_DIR); absent here, so this data test is skipped"; \
    }                                                                                        \
  } while (false)
bool HaveData(const std::string& relative);
std::filesystem::path DataPath(const std::string& relative);

// The repository root (HEADWARP_SOURCE_DIR) and the build directory (HEADWARP_BIN_DIR).
std::filesystem::path SourceDir();
std::filesystem::path BinDir();

// A new empty directory under the system temp dir, removed when the object dies (kept when
// HEADWARP_KEEP_TEST_FILES is set, for debugging).
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

// Runs a shell command, returns its exit code and captures stdout+stderr.
struct CommandResult {
  int exit_code = -1;
  std::string output;
};
CommandResult RunCommand(const std::string& command);

// Writes `text` to `path` (creating parents); aborts the test on failure.
void WriteText(const std::filesystem::path& path, const std::string& text);

}  // namespace headwarp::testing
