#include "core/log.h"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace headwarp {
namespace {

std::atomic<LogLevel> g_level{LogLevel::kInfo};
std::mutex g_mutex;
int g_capture_depth = 0;                          // guarded by g_mutex
std::vector<ScopedLogCapture::Entry> g_captured;  // guarded by g_mutex

const char* LevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "debug: ";
    case LogLevel::kInfo:
      return "";
    case LogLevel::kWarning:
      return "warning: ";
    case LogLevel::kError:
      return "error: ";
    case LogLevel::kSilent:
      break;
  }
  return "";
}

}  // namespace

void SetLogLevel(LogLevel level) { g_level = level; }
LogLevel GetLogLevel() { return g_level; }

void Log(LogLevel level, std::string_view message) {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_capture_depth > 0) {
    g_captured.push_back({level, std::string(message)});
    return;
  }
  if (level < g_level.load()) return;
  std::fprintf(stderr, "headwarp: %s%.*s\n", LevelName(level), static_cast<int>(message.size()),
               message.data());
}

ScopedLogCapture::ScopedLogCapture() {
  std::lock_guard<std::mutex> lock(g_mutex);
  if (g_capture_depth++ == 0) g_captured.clear();
}

ScopedLogCapture::~ScopedLogCapture() {
  std::lock_guard<std::mutex> lock(g_mutex);
  --g_capture_depth;
}

std::vector<ScopedLogCapture::Entry> ScopedLogCapture::entries() const {
  std::lock_guard<std::mutex> lock(g_mutex);
  return g_captured;
}

bool ScopedLogCapture::Contains(LogLevel level, std::string_view needle) const {
  std::lock_guard<std::mutex> lock(g_mutex);
  for (const auto& e : g_captured) {
    if (e.level == level && e.message.find(needle) != std::string::npos) return true;
  }
  return false;
}

}  // namespace headwarp
