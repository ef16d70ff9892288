#include "core/interrupt.h"

#include <signal.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cstring>

namespace headwarp {
namespace {

constexpr size_t kSlots = 256;
constexpr size_t kPathBytes = 4096;

// A slot is free (0), being written or cleared (1) or holds a live part path (2). The handler
// reads only live slots; the path bytes are complete before a slot turns live.
struct Slot {
  std::atomic<int> state{0};
  char path[kPathBytes];
};
std::array<Slot, kSlots> g_slots;

std::atomic<int> g_signal{0};
std::atomic<bool> g_cooperative{false};

void WriteStderr(const char* s) {
  ssize_t ignored = write(STDERR_FILENO, s, std::strlen(s));
  (void)ignored;
}

// Async-signal-safe: unlink, write and _exit only.
[[noreturn]] void RemovePartsAndExit(int sig) {
  for (Slot& s : g_slots) {
    if (s.state.load() == 2) unlink(s.path);
  }
  WriteStderr(sig == SIGINT ? "headwarp: interrupted (SIGINT); unfinished files removed\n"
                            : "headwarp: terminated (SIGTERM); unfinished files removed\n");
  _exit(128 + sig);
}

extern "C" void OnInterruptSignal(int sig) {
  int expected = 0;
  const bool first = g_signal.compare_exchange_strong(expected, sig);
  if (!first || !g_cooperative.load()) RemovePartsAndExit(first ? sig : expected);
  alarm(kInterruptGraceS);
}

extern "C" void OnWatchdog(int) { RemovePartsAndExit(g_signal.load()); }

}  // namespace

void InstallInterruptHandlers() {
  struct sigaction sa;
  std::memset(&sa, 0, sizeof(sa));
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = SA_RESTART;  // cooperative mode: reads and writes carry on
  sa.sa_handler = OnInterruptSignal;
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  sa.sa_handler = OnWatchdog;
  sigaction(SIGALRM, &sa, nullptr);
}

void SetInterruptCooperative(bool cooperative) { g_cooperative = cooperative; }

bool InterruptRequested() { return g_signal.load() != 0; }
int InterruptSignal() { return g_signal.load(); }
int InterruptExitCode() { return 128 + g_signal.load(); }

void RegisterPartFile(const std::filesystem::path& part) {
  const std::string& p = part.native();
  if (p.size() >= kPathBytes) return;
  for (Slot& s : g_slots) {
    int expected = 0;
    if (!s.state.compare_exchange_strong(expected, 1)) continue;
    std::memcpy(s.path, p.c_str(), p.size() + 1);
    s.state = 2;
    return;
  }
}

void UnregisterPartFile(const std::filesystem::path& part) {
  const std::string& p = part.native();
  for (Slot& s : g_slots) {
    int expected = 2;
    if (s.state.load() != 2 || std::strcmp(s.path, p.c_str()) != 0) continue;
    if (s.state.compare_exchange_strong(expected, 1)) {
      s.path[0] = '\0';
      s.state = 0;
      return;
    }
  }
}

void SimulateInterruptForTesting(int signal) {
  int expected = 0;
  g_signal.compare_exchange_strong(expected, signal);
}

void ResetInterruptForTesting() { g_signal = 0; }

}  // namespace headwarp
