#include "core/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace headwarp {

std::string FormatDuration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto total = static_cast<int64_t>(std::llround(seconds));
  const int64_t h = total / 3600, m = (total / 60) % 60, s = total % 60;
  char buf[32];
  if (h > 0) {
    std::snprintf(buf, sizeof buf, "%lld:%02lld:%02lld", static_cast<long long>(h),
                  static_cast<long long>(m), static_cast<long long>(s));
  } else {
    std::snprintf(buf, sizeof buf, "%lld:%02lld", static_cast<long long>(m),
                  static_cast<long long>(s));
  }
  return buf;
}

ProgressReporter::ProgressReporter(std::string label, int64_t total, std::string unit)
    : label_(std::move(label)),
      total_(total),
      unit_(std::move(unit)),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_),
      enabled_(isatty(STDERR_FILENO) == 1) {}

ProgressReporter::~ProgressReporter() { Finish(); }

double ProgressReporter::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string ProgressReporter::Line() const {
  const int64_t done = done_;
  const double t = elapsed_s();
  const double rate = t > 0 ? done / t : 0.0;
  char buf[256];
  if (total_ > 0) {
    const double eta = rate > 0 ? (total_ - done) / rate : NAN;
    std::snprintf(buf, sizeof buf, "%s: %lld/%lld %s  %.1f %s/s  ETA %s", label_.c_str(),
                  static_cast<long long>(done), static_cast<long long>(total_), unit_.c_str(), rate,
                  unit_.c_str(), FormatDuration(eta).c_str());
  } else {
    std::snprintf(buf, sizeof buf, "%s: %lld %s  %.1f %s/s", label_.c_str(),
                  static_cast<long long>(done), unit_.c_str(), rate, unit_.c_str());
  }
  return buf;
}

void ProgressReporter::Add(int64_t n) {
  done_ += n;
  if (enabled_) MaybeDraw(false);
}

void ProgressReporter::MaybeDraw(bool force) {
  std::lock_guard<std::mutex> lock(draw_mutex_);
  const auto now = std::chrono::steady_clock::now();
  if (!force && now - last_draw_ < std::chrono::milliseconds(250)) return;
  last_draw_ = now;
  std::fprintf(stderr, "\r%s\033[K", Line().c_str());
  std::fflush(stderr);
}

void ProgressReporter::Finish() {
  if (finished_) return;
  finished_ = true;
  if (!enabled_) return;
  MaybeDraw(true);
  std::fprintf(stderr, "  (%s)\n", FormatDuration(elapsed_s()).c_str());
}

}  // namespace headwarp
