#include "synth/features/extract.h"

#include <cmath>
#include <string>

#include "core/csv.h"
#include "core/log.h"
#include "media/audio.h"
#include "synth/features/contours.h"
#include "synth/features/framing.h"
#include "synth/features/pitch_acf.h"
#include "synth/features/pitch_nccf.h"

namespace headwarp::features {
namespace {

// y[i] = x[i] - x[i-1] + 0.995 y[i-1], in place: the raw samples are not needed afterwards,
// and an hour at 16 kHz is 230 MB a copy.
void DcBlockInPlace(std::vector<float>& x) {
  double prev_x = x.empty() ? 0.0 : x[0], prev_y = 0.0;
  for (float& sample : x) {
    const float raw = sample;
    const double v = raw - prev_x + 0.995 * prev_y;
    prev_x = raw;
    prev_y = v;
    sample = static_cast<float>(v);
  }
}

std::string Name(const FeatureOptions& options) {
  return options.source_name.empty() ? std::string("input audio") : options.source_name;
}

}  // namespace

std::string_view PitchTrackerName(PitchTracker tracker) {
  switch (tracker) {
    case PitchTracker::kDefault:
      return "default";
    case PitchTracker::kAcf:
      return "acf";
  }
  return "unknown";
}

Result<PitchTracker> ParsePitchTracker(std::string_view name) {
  if (name == "default" || name == "nccf") return PitchTracker::kDefault;
  if (name == "acf") return PitchTracker::kAcf;
  return InvalidInput("", "unknown F0 tracker '" + std::string(name) + "'",
                      "use 'default' (NCCF + Viterbi) or 'acf' (openSMILE cPitchACF)");
}

Status ValidateFeatureOptions(const FeatureOptions& o) {
  if (!(o.f0_min_hz > 0.0) || !(o.f0_max_hz > o.f0_min_hz) || !(o.f0_max_hz <= 2000.0)) {
    return InvalidInput("",
                        "F0 range " + FormatDouble(o.f0_min_hz) + " to " +
                            FormatDouble(o.f0_max_hz) + " Hz is not usable",
                        "give 0 < f0_min_hz < f0_max_hz <= 2000 (e.g. 50 and 500)");
  }
  if (o.f0_min_hz < 25.0) {
    return InvalidInput("", "f0_min_hz " + FormatDouble(o.f0_min_hz) + " is below 25 Hz",
                        "no speech has a lower F0; use 50");
  }
  auto odd = [](int v) { return v >= 1 && v % 2 == 1; };
  if (!odd(o.smoothing_frames) || !odd(o.sma_frames)) {
    return InvalidInput("", "smoothing windows must be odd frame counts >= 1 (got " +
                                std::to_string(o.smoothing_frames) + " and " +
                                std::to_string(o.sma_frames) + ")");
  }
  if (o.delta_window < 1) return InvalidInput("", "delta_window must be >= 1");
  if (!(o.fallback_f0_hz > 0.0)) return InvalidInput("", "fallback_f0_hz must be > 0");
  return Status::Ok();
}

namespace {

Status ValidateInput(const Waveform& wave, const FeatureOptions& options) {
  HW_RETURN_IF_ERROR(ValidateFeatureOptions(options));
  const std::string name = Name(options);
  if (!(wave.sample_rate_hz > 0.0) || !std::isfinite(wave.sample_rate_hz)) {
    return InvalidInput(name, "sample rate " + std::to_string(wave.sample_rate_hz) + " Hz",
                        "give a positive sample rate");
  }
  for (size_t i = 0; i < wave.samples.size(); ++i) {
    if (!std::isfinite(wave.samples[i])) {
      return InvalidInput(name, "sample " + std::to_string(i) + " is not finite (NaN or infinite)",
                          "repair or re-export the audio; features need finite samples");
    }
  }
  return Status::Ok();
}

// Stages 2-7 on 16 kHz samples that this function owns (they are DC-blocked in place once
// the energies are taken).
Result<FeatureTrack> Extract16k(std::vector<float> x, const FeatureOptions& options) {
  const std::string name = Name(options);
  const FrameGeometry geometry = DefaultFrameGeometry();
  const int64_t num_frames = NumFeatureFrames(static_cast<int64_t>(x.size()), geometry);

  FeatureTrack track;
  track.rate_hz = geometry.frame_rate_hz();
  if (num_frames == 0) {
    LogWarning(name + ": " + std::to_string(x.size()) +
               " samples at 16 kHz is shorter than one 25 ms analysis window; the feature "
               "track is empty");
    return track;
  }

  // Energy and loudness on the raw samples (openSMILE's definitions include any DC).
  std::vector<double> log_energy(static_cast<size_t>(num_frames));
  std::vector<double> loudness(static_cast<size_t>(num_frames));
  {
    const std::vector<double> hamming = HammingWindow(static_cast<int>(geometry.window_samples));
    double hamming_sum = 0.0;
    for (double w : hamming) hamming_sum += w;
    std::vector<float> frame(static_cast<size_t>(geometry.window_samples));
    for (int64_t t = 0; t < num_frames; ++t) {
      CopyFrame(x, t, geometry, frame);
      log_energy[t] = LogEnergy(frame);
      loudness[t] = Loudness(frame, hamming, hamming_sum);
    }
  }

  // Periodicity on DC-blocked samples, so offsets do not read as voicing.
  DcBlockInPlace(x);
  const std::vector<float>& blocked = x;
  AcfPitchOptions acf_options;
  acf_options.min_pitch_hz = options.f0_min_hz;
  acf_options.max_pitch_hz = options.f0_max_hz;
  acf_options.compute_f0 = options.tracker == PitchTracker::kAcf;
  AcfPitch acf = TrackPitchAcf(blocked, geometry, acf_options);

  std::vector<double> f0;
  if (options.tracker == PitchTracker::kAcf) {
    f0 = options.sma_frames > 1 ? MovingAverageNonZero(acf.f0_hz, options.sma_frames) : acf.f0_hz;
  } else {
    NccfPitchOptions nccf = options.nccf;
    nccf.f0_min_hz = options.f0_min_hz;
    nccf.f0_max_hz = options.f0_max_hz;
    nccf.dc_block = false;  // `blocked` is already DC-blocked
    // The tracker takes the samples and frees them once it has its padded copy.
    f0 = TrackPitchNccf(std::move(x), geometry, nccf).f0_hz;
  }

  if (options.sma_frames > 1) {
    log_energy = MovingAverage(log_energy, options.sma_frames);
    loudness = MovingAverage(loudness, options.sma_frames);
    acf.voicing_prob = MovingAverage(acf.voicing_prob, options.sma_frames);
  }
  track.d_log_energy = HtkDelta(log_energy, options.delta_window);
  track.log_energy_smooth = MovingAverage(log_energy, options.smoothing_frames);
  track.d_log_energy_smooth = MovingAverage(track.d_log_energy, options.smoothing_frames);
  track.loudness_smooth = MovingAverage(loudness, options.smoothing_frames);
  track.log_energy = std::move(log_energy);
  track.loudness = std::move(loudness);
  track.voicing_prob = std::move(acf.voicing_prob);
  track.voiced.resize(f0.size());
  for (size_t i = 0; i < f0.size(); ++i) track.voiced[i] = f0[i] > 0.0 ? 1 : 0;
  if (!InterpolateLogF0(f0, options.fallback_f0_hz, &track.log_f0_interp)) {
    LogWarning(name + ": no voiced frames; log_f0_interp is held at " +
               std::to_string(options.fallback_f0_hz) + " Hz");
  }
  track.f0_hz = std::move(f0);
  return track;
}

}  // namespace

Result<FeatureTrack> Extract(const Waveform& wave, const FeatureOptions& options) {
  HW_RETURN_IF_ERROR(ValidateInput(wave, options));
  if (wave.sample_rate_hz != kFeatureSampleRateHz && !wave.samples.empty()) {
    HW_ASSIGN_OR_RETURN(Waveform resampled, media::ResampleAudio(wave, kFeatureSampleRateHz));
    return Extract16k(std::move(resampled.samples), options);
  }
  return Extract16k(wave.samples, options);
}

Result<FeatureTrack> Extract(Waveform&& wave, const FeatureOptions& options) {
  HW_RETURN_IF_ERROR(ValidateInput(wave, options));
  std::vector<float> x = std::move(wave.samples);
  wave.samples = {};
  if (wave.sample_rate_hz != kFeatureSampleRateHz && !x.empty()) {
    Waveform in{wave.sample_rate_hz, std::move(x)};
    HW_ASSIGN_OR_RETURN(Waveform resampled, media::ResampleAudio(in, kFeatureSampleRateHz));
    in = {};  // the source-rate samples are not needed past here
    return Extract16k(std::move(resampled.samples), options);
  }
  return Extract16k(std::move(x), options);
}

Result<FeatureTrack> ExtractFromFile(const std::filesystem::path& audio,
                                     const FeatureOptions& options) {
  HW_ASSIGN_OR_RETURN(media::DecodedAudio decoded, media::DecodeAudio(audio, kFeatureSampleRateHz));
  FeatureOptions named = options;
  if (named.source_name.empty()) named.source_name = audio.string();
  return Extract(std::move(decoded.wave), named);
}

}  // namespace headwarp::features
