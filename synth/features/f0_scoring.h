// Scoring an F0 track against a reference (e.g. laryngograph F0 of FDA-UE): the measures of
// the F0-tracking literature (docs/references.md §2.5; definitions in docs/features.md).
//
//   reference: one value per reference frame (frame i at i * reference_step_s), 0 = unvoiced;
//   estimate : a FeatureTrack-style F0 channel at estimate_rate_hz (frame j at j / rate),
//              0 = unvoiced; it is read at the frame nearest to each reference time.
//   Alignment slack: the reference timing is only known to about a frame, so with
//   slack_frames = 1 the whole file is compared at the three shifts t_i - 15 ms, t_i,
//   t_i + 15 ms and the shift with the fewest errors (voicing errors + gross errors) counts.
//   (kPerFrame instead lets every frame pick its own shift; far more lenient, reported for
//   comparison only.)
//   Counts: voicing decision error (VDE) over ALL reference frames; gross pitch error (GPE)
//   = |f_est - f_ref| > 20 % of f_ref over frames both call voiced; fine pitch error = mean
//   and s.d. of |1200 log2(f_est / f_ref)| (cents) over the non-gross voiced-voiced frames.
// Counts add over files (F0Score::Add), so corpus figures are frame-weighted.
#pragma once

#include <filesystem>
#include <span>
#include <vector>

#include "core/status.h"

namespace headwarp::features {

struct F0ScoreOptions {
  double reference_step_s = 0.015;
  double estimate_rate_hz = 100.0;
  int slack_frames = 1;  // +- reference frames of alignment slack (0 = none)
  enum class Slack { kPerFile, kPerFrame };
  Slack slack = Slack::kPerFile;
  double gross_threshold = 0.20;  // relative error that counts as gross
};

struct F0Score {
  int64_t frames = 0;          // all reference frames
  int64_t voicing_errors = 0;  // voiced/unvoiced disagreements
  int64_t voiced_as_unvoiced = 0;
  int64_t unvoiced_as_voiced = 0;
  int64_t both_voiced = 0;
  int64_t gross_errors = 0;
  double fine_sum_cents = 0.0;  // over non-gross voiced-voiced frames
  double fine_sum_sq_cents = 0.0;
  int64_t fine_frames = 0;

  void Add(const F0Score& other);
  double vde_percent() const;
  double gpe_percent() const;
  double fine_mean_cents() const;
  double fine_sd_cents() const;
};

F0Score ScoreF0(std::span<const double> reference_hz, std::span<const double> estimate_hz,
                const F0ScoreOptions& options);

// Reads a reference track with one number per line (Hz, 0 = unvoiced), e.g. FDA-UE's .f0ref.
Result<std::vector<double>> ReadF0Reference(const std::filesystem::path& path);

}  // namespace headwarp::features
