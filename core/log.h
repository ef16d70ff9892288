// Logging: one line per message on stderr, "headwarp: warning: ...". Libraries log
// usable-but-odd input as warnings and go on; they never print errors (those are Status
// values). Tests capture messages with ScopedLogCapture to assert that a warning was given.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace headwarp {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kSilent = 4 };

void SetLogLevel(LogLevel level);  // messages below `level` are dropped; default kInfo
LogLevel GetLogLevel();

void Log(LogLevel level, std::string_view message);
inline void LogDebug(std::string_view m) { Log(LogLevel::kDebug, m); }
inline void LogInfo(std::string_view m) { Log(LogLevel::kInfo, m); }
inline void LogWarning(std::string_view m) { Log(LogLevel::kWarning, m); }
inline void LogError(std::string_view m) { Log(LogLevel::kError, m); }

// While alive, every message (at any level) is recorded here instead of printed.
class ScopedLogCapture {
 public:
  ScopedLogCapture();
  ~ScopedLogCapture();
  ScopedLogCapture(const ScopedLogCapture&) = delete;
  ScopedLogCapture& operator=(const ScopedLogCapture&) = delete;

  struct Entry {
    LogLevel level;
    std::string message;
  };
  std::vector<Entry> entries() const;
  // True when some message at `level` contains `needle`.
  bool Contains(LogLevel level, std::string_view needle) const;
};

}  // namespace headwarp
