// Speech features for head-motion synthesis: waveform -> FeatureTrack at 100 Hz
// (synth/features/feature_track.h), as the paper's §3.1.2 describes (openSMILE: 16 kHz,
// 25 ms windows, 10 ms hop).
//
//   features::FeatureOptions options;                 // default tracker, F0 50-500 Hz
//   auto track = features::ExtractFromFile("story.wav", options);  // Result<FeatureTrack>
//   double f0 = track->f0_hz[i];                      // frame i at t = i * 10 ms; 0 = unvoiced
//
// Stages, in order:
//   1. validate (finite samples, positive rate) and resample to 16 kHz (media::ResampleAudio)
//      when the input has another rate;
//   2. frame (framing.h: frame i centred at i * 10 ms, 25 ms window, mirrored edges);
//   3. per frame: log-energy and loudness (contours.h) on the raw samples; ACF voicing
//      probability and, for the `acf` tracker, cepstral F0 (pitch_acf.h) on DC-blocked
//      samples; the default tracker's F0 (pitch_nccf.h) over the whole utterance;
//   4. openSMILE's 3-frame contour smoother (sma_frames) on log-energy, loudness and voicing
//      probability (and on F0 over voiced frames only, for the `acf` tracker as in openSMILE);
//   5. HTK delta (window 2) of the smoothed log-energy;
//   6. the paper's 13-frame moving average of log-energy, its delta and loudness (*_smooth);
//   7. modelling F0: ln F0 interpolated through unvoiced frames (log_f0_interp) and voiced.
// Every channel has one finite value per frame. A file with no voiced frame gets
// log_f0_interp = ln(fallback_f0_hz) everywhere and a warning.
//
// Errors: non-finite samples or a non-positive rate are InvalidInput. Audio shorter than one
// 25 ms window gives an empty track and a warning.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "core/status.h"
#include "core/waveform.h"
#include "synth/features/feature_track.h"
#include "synth/features/pitch_nccf.h"

namespace headwarp::features {

enum class PitchTracker {
  kDefault,  // NCCF candidates + Viterbi (pitch_nccf.h): the accurate one
  kAcf,      // openSMILE's cPitchACF (pitch_acf.h): the paper's, for reproduction
};

std::string_view PitchTrackerName(PitchTracker tracker);  // "default", "acf"
// Accepts "default" (or "nccf") and "acf".
Result<PitchTracker> ParsePitchTracker(std::string_view name);

inline constexpr double kFeatureSampleRateHz = 16000.0;

struct FeatureOptions {
  PitchTracker tracker = PitchTracker::kDefault;
  double f0_min_hz = 50.0;        // one speaker-independent range (both trackers)
  double f0_max_hz = 500.0;       // the paper's openSMILE maxPitch
  int smoothing_frames = 13;      // the paper's moving average for the *_smooth channels (odd)
  int sma_frames = 3;             // openSMILE's contour smoother on the raw channels (odd; 1 = off)
  int delta_window = 2;           // HTK regression half-window, frames
  double fallback_f0_hz = 150.0;  // log_f0_interp when no frame at all is voiced
  // Advanced: the default tracker's costs (its f0 range is taken from f0_min_hz/f0_max_hz).
  NccfPitchOptions nccf;
  std::string source_name;  // names the input in warnings (ExtractFromFile sets it)
};

// InvalidInput when the options are inconsistent (range, odd windows, ...).
Status ValidateFeatureOptions(const FeatureOptions& options);

Result<FeatureTrack> Extract(const Waveform& wave, const FeatureOptions& options);
// The same track, consuming `wave` (left empty): its samples (or their 16 kHz resampling)
// are the analysis buffer, so an hour-long input is not copied (230 MB at 16 kHz).
Result<FeatureTrack> Extract(Waveform&& wave, const FeatureOptions& options);
// Decodes any audio file FFmpeg reads (media::DecodeAudio, mono, 16 kHz) and extracts.
Result<FeatureTrack> ExtractFromFile(const std::filesystem::path& audio,
                                     const FeatureOptions& options);

// CSV with a header row: time_s, f0_hz, voicing_prob, log_energy, d_log_energy, loudness,
// log_energy_smooth, d_log_energy_smooth, loudness_smooth, log_f0_interp, voiced. Written
// atomically with shortest round-trip numbers, so Write then Read gives the same track.
Status WriteFeatureCsv(const std::filesystem::path& path, const FeatureTrack& track);
// Reads that format back (columns found by name, extra columns ignored); the rate comes from
// the time_s column (100 Hz when there are fewer than two rows).
Result<FeatureTrack> ReadFeatureCsv(const std::filesystem::path& path);

}  // namespace headwarp::features
