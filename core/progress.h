// ProgressReporter: "rendering: 750/1500 frames  41.3 fps  ETA 0:18" on stderr, redrawn in
// place at most a few times a second, only when stderr is a terminal (quiet in CI, in
// pipes and in tests). Thread-safe: workers may call Add() concurrently.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace headwarp {

class ProgressReporter {
 public:
  // `total` items of `unit` ("frames", "videos"); total 0 means unknown (no ETA).
  ProgressReporter(std::string label, int64_t total, std::string unit);
  ~ProgressReporter();  // calls Finish()
  ProgressReporter(const ProgressReporter&) = delete;
  ProgressReporter& operator=(const ProgressReporter&) = delete;

  void Add(int64_t n = 1);
  void Finish();  // final line with the elapsed time and mean rate (terminal only)

  int64_t done() const { return done_; }
  double elapsed_s() const;
  // Forces terminal behaviour on or off (tests; `--progress` flags).
  void set_enabled(bool enabled) { enabled_ = enabled; }

  // The line that would be shown now, e.g. for tests and log files.
  std::string Line() const;

 private:
  void MaybeDraw(bool force);

  std::string label_;
  int64_t total_;
  std::string unit_;
  std::atomic<int64_t> done_{0};
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  std::mutex draw_mutex_;
  bool enabled_;
  bool finished_ = false;
};

// "1:02:03" or "2:03" for a duration in seconds.
std::string FormatDuration(double seconds);

}  // namespace headwarp
