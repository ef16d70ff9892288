#include "study/subprocess.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>

#include "core/file_util.h"

extern char** environ;

namespace headwarp::study {

namespace fs = std::filesystem;

namespace {
std::string Tail(const std::string& text, size_t lines) {
  size_t pos = text.size();
  while (pos > 0 && (text[pos - 1] == '\n')) --pos;
  size_t found = 0;
  size_t start = pos;
  while (start > 0) {
    if (text[start - 1] == '\n' && ++found == lines) break;
    --start;
  }
  return text.substr(start, pos - start);
}
}  // namespace

Status RunProgram(const std::vector<std::string>& argv, const fs::path& log_in) {
  if (argv.empty()) return Internal("RunProgram without a program");
  static std::atomic<int> counter{0};
  const bool temp_log = log_in.empty();
  const fs::path log = temp_log
                           ? fs::temp_directory_path() / ("headwarp-" + std::to_string(getpid()) +
                                                          "-" + std::to_string(counter++) + ".log")
                           : log_in;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(),
                                   O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
  std::vector<char*> args;
  for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0].c_str(), &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    std::error_code ec;
    if (temp_log) fs::remove(log, ec);
    if (rc == ENOENT) {
      return NotFound(argv[0], "program not found on PATH", "install it (scripts/install-deps.sh)");
    }
    return IoError(argv[0], std::string("cannot start: ") + std::strerror(rc));
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
  std::string output;
  if (!ok) {
    auto text = ReadFile(log);
    if (text.ok()) output = Tail(*text, 8);
  }
  std::error_code ec;
  if (temp_log) fs::remove(log, ec);
  if (ok) return Status::Ok();
  if (WIFEXITED(status) && WEXITSTATUS(status) == 127) {
    return NotFound(argv[0], "program not found on PATH", "install it (scripts/install-deps.sh)");
  }
  const std::string how = WIFEXITED(status)
                              ? "exited with status " + std::to_string(WEXITSTATUS(status))
                              : "was killed by a signal";
  return IoError(argv[0], how + (output.empty() ? "" : ":\n" + output));
}

}  // namespace headwarp::study
