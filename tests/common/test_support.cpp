#include "tests/common/test_support.h"

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <random>

namespace headwarp::testing {

namespace fs = std::filesystem;

namespace {
// The environment variable when set, else the directory this build was configured with.
fs::path EnvPath(const char* name, const char* configured) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? fs::path(v) : fs::path(configured);
}
}  // namespace

fs::path DataDir() {
  fs::path p = EnvPath("HEADWARP_DATA_DIR", HEADWARP_DEFAULT_DATA_DIR);
  if (!p.empty() && fs::is_directory(p)) return p;
  return {};
}

bool HaveData(const std::string& relative) {
  const fs::path d = DataDir();
  return !d.empty() && fs::exists(d / relative);
}

fs::path DataPath(const std::string& relative) { return DataDir() / relative; }

fs::path SourceDir() { return EnvPath("HEADWARP_SOURCE_DIR", HEADWARP_DEFAULT_SOURCE_DIR); }
fs::path BinDir() { return EnvPath("HEADWARP_BIN_DIR", HEADWARP_DEFAULT_BIN_DIR); }

TempDir::TempDir() {
  static std::atomic<int> counter{0};
  std::random_device rd;
  for (int attempt = 0; attempt < 100; ++attempt) {
    path_ = fs::temp_directory_path() /
            ("headwarp-test-" + std::to_string(getpid()) + "-" + std::to_string(counter++) + "-" +
             std::to_string(rd() % 100000));
    std::error_code ec;
    if (fs::create_directories(path_, ec)) return;
  }
  ADD_FAILURE() << "cannot create a temporary directory";
}

TempDir::~TempDir() {
  if (std::getenv("HEADWARP_KEEP_TEST_FILES") != nullptr) return;
  std::error_code ec;
  fs::remove_all(path_, ec);
}

CommandResult RunCommand(const std::string& command) {
  CommandResult r;
  const std::string full = command + " 2>&1";
  FILE* p = popen(full.c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

void WriteText(const fs::path& path, const std::string& text) {
  if (path.has_parent_path()) fs::create_directories(path.parent_path());
  std::ofstream f(path, std::ios::binary);
  f << text;
  ASSERT_TRUE(f.good()) << "cannot write " << path;
}

}  // namespace headwarp::testing
