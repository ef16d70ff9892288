#include "synth/features/f0_scoring.h"

#include <cmath>
#include <sstream>
#include <string>

#include "core/file_util.h"

namespace headwarp::features {

void F0Score::Add(const F0Score& o) {
  frames += o.frames;
  voicing_errors += o.voicing_errors;
  voiced_as_unvoiced += o.voiced_as_unvoiced;
  unvoiced_as_voiced += o.unvoiced_as_voiced;
  both_voiced += o.both_voiced;
  gross_errors += o.gross_errors;
  fine_sum_cents += o.fine_sum_cents;
  fine_sum_sq_cents += o.fine_sum_sq_cents;
  fine_frames += o.fine_frames;
}

double F0Score::vde_percent() const {
  return frames > 0 ? 100.0 * static_cast<double>(voicing_errors) / static_cast<double>(frames)
                    : 0.0;
}
double F0Score::gpe_percent() const {
  return both_voiced > 0
             ? 100.0 * static_cast<double>(gross_errors) / static_cast<double>(both_voiced)
             : 0.0;
}
double F0Score::fine_mean_cents() const {
  return fine_frames > 0 ? fine_sum_cents / static_cast<double>(fine_frames) : 0.0;
}
double F0Score::fine_sd_cents() const {
  if (fine_frames < 2) return 0.0;
  const double m = fine_mean_cents();
  const double var = fine_sum_sq_cents / static_cast<double>(fine_frames) - m * m;
  return std::sqrt(std::max(0.0, var));
}

namespace {

// Scores with every reference frame i read against the estimate at reference time i + shift
// (shift in reference frames), or, for per_frame, at the best of i - slack .. i + slack.
F0Score ScoreAt(std::span<const double> reference_hz, std::span<const double> estimate_hz,
                const F0ScoreOptions& options, int shift, bool per_frame) {
  F0Score s;
  const int64_t m = static_cast<int64_t>(reference_hz.size());
  const int64_t n = static_cast<int64_t>(estimate_hz.size());
  auto estimate_at = [&](int64_t ref_index) -> double {
    const double t = static_cast<double>(ref_index) * options.reference_step_s;
    const int64_t j = std::llround(t * options.estimate_rate_hz);
    if (j < 0 || j >= n) return 0.0;
    return estimate_hz[j];
  };
  const int lo = per_frame ? -options.slack_frames : shift;
  const int hi = per_frame ? options.slack_frames : shift;
  for (int64_t i = 0; i < m; ++i) {
    const double ref = reference_hz[i];
    const bool ref_voiced = ref > 0.0;
    // Best match among the allowed shifts: agreeing voicing first, then the smallest error.
    bool have = false;
    bool best_agree = false;
    double best_err = 0.0;
    double best_est = 0.0;
    for (int d = lo; d <= hi; ++d) {
      const double est = estimate_at(i + d);
      const bool agree = (est > 0.0) == ref_voiced;
      const double err = (agree && ref_voiced) ? std::abs(est - ref) / ref : 0.0;
      const bool better =
          !have || (agree && !best_agree) || (agree == best_agree && err < best_err);
      if (better) {
        have = true;
        best_agree = agree;
        best_err = err;
        best_est = est;
      }
    }
    ++s.frames;
    if (!best_agree) {
      ++s.voicing_errors;
      if (ref_voiced) {
        ++s.voiced_as_unvoiced;
      } else {
        ++s.unvoiced_as_voiced;
      }
      continue;
    }
    if (!ref_voiced) continue;
    ++s.both_voiced;
    if (best_err > options.gross_threshold) {
      ++s.gross_errors;
      continue;
    }
    const double cents = std::abs(1200.0 * std::log2(best_est / ref));
    s.fine_sum_cents += cents;
    s.fine_sum_sq_cents += cents * cents;
    ++s.fine_frames;
  }
  return s;
}

}  // namespace

F0Score ScoreF0(std::span<const double> reference_hz, std::span<const double> estimate_hz,
                const F0ScoreOptions& options) {
  if (options.slack == F0ScoreOptions::Slack::kPerFrame) {
    return ScoreAt(reference_hz, estimate_hz, options, 0, true);
  }
  F0Score best = ScoreAt(reference_hz, estimate_hz, options, 0, false);
  for (int d = 1; d <= options.slack_frames; ++d) {
    for (int shift : {-d, d}) {
      const F0Score s = ScoreAt(reference_hz, estimate_hz, options, shift, false);
      if (s.voicing_errors + s.gross_errors < best.voicing_errors + best.gross_errors) best = s;
    }
  }
  return best;
}

Result<std::vector<double>> ReadF0Reference(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
  std::vector<double> values;
  std::istringstream in(text);
  std::string line;
  int line_number = 0;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    try {
      size_t used = 0;
      const double v = std::stod(line, &used);
      if (!std::isfinite(v) || v < 0.0) throw std::invalid_argument("range");
      values.push_back(v);
    } catch (const std::exception&) {
      return InvalidInput(
          path.string(),
          "line " + std::to_string(line_number) + ": '" + line + "' is not a non-negative F0 in Hz",
          "one number per line, 0 for unvoiced frames");
    }
  }
  return values;
}

}  // namespace headwarp::features
