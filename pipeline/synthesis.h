// Synthesis: speech -> features -> one system's head rotation curve. The one place the
// synthesising systems (template model, frame-wise baseline) are loaded and run, for
// `headwarp synth`, render-compare and the study's stimuli.
//
//   HW_ASSIGN_OR_RETURN(Synthesizer s, Synthesizer::Load(SystemSource::kTemplate, ""));
//   HW_ASSIGN_OR_RETURN(auto track, features::Extract(speech, s.feature_options()));
//   HW_ASSIGN_OR_RETURN(RotationCurve curve, s.Synthesize(track, SynthesisSettings{}));
//
// Stages: Load reads the model (an empty path is the shipped default, core/resources.h) and
// its SHA-256; feature_options() is the pitch tracker the model was trained with;
// Synthesize gives a 100 Hz curve with one frame per feature frame (radians, head relative to
// torso). SynthesizeFile runs all three from an audio file and writes the curve (CSV or BVH,
// atomically), which is `headwarp synth`.
#pragma once

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include "core/curve.h"
#include "core/status.h"
#include "core/system.h"
#include "synth/features/extract.h"

namespace headwarp::pipeline {

struct SynthesisSettings {
  uint64_t seed = 1;  // the template model's sampling
  // Template: the motion level, applied to the model's distributions (model::ScaleMotionLevel):
  // durations / speed_scale, amplitudes x amplitude_scale (1 = as trained).
  double speed_scale = 1.0;
  double amplitude_scale = 1.0;
  Vec3 start_pose_rad = Vec3::Zero();  // the pose the head starts at and moves around
  bool most_likely_state = false;      // template: argmax instead of sampling (analysis only)
};

class Synthesizer {
 public:
  // `source` must synthesise from a model (SynthesisesFromModel); `model` empty: the default.
  static Result<Synthesizer> Load(SystemSource source, const std::filesystem::path& model);
  ~Synthesizer();
  Synthesizer(Synthesizer&&) noexcept;
  Synthesizer& operator=(Synthesizer&&) noexcept;

  SystemSource source() const { return source_; }
  const std::filesystem::path& model_path() const { return model_path_; }
  const std::string& model_sha256() const { return model_sha256_; }
  // The feature extraction the model expects (its pitch tracker).
  features::FeatureOptions feature_options() const;
  // The track must be non-empty.
  Result<RotationCurve> Synthesize(const features::FeatureTrack& track,
                                   const SynthesisSettings& settings) const;
  // Template: the record of a synthesis with `settings` from `audio` (model file, SHA-256,
  // edits, seed, ...; model::WriteSynthesisRecord) written to `path`. Framewise: nothing.
  Status WriteRecord(const std::filesystem::path& path, const std::filesystem::path& audio,
                     const SynthesisSettings& settings) const;

 private:
  struct Models;
  Synthesizer() = default;
  SystemSource source_ = SystemSource::kTemplate;
  std::filesystem::path model_path_;
  std::string model_sha256_;
  std::unique_ptr<Models> models_;
};

struct SynthesizeFileRequest {
  std::filesystem::path audio;  // speech, any format FFmpeg decodes
  SystemSource source = SystemSource::kTemplate;
  std::filesystem::path model;   // empty: the shipped default of `source`
  std::filesystem::path output;  // .csv (time_s,rx,ry,rz) or .bvh; template: also OUT.json,
                                 // the synthesis record (model::WriteSynthesisRecord)
  SynthesisSettings settings;
};
struct SynthesizeFileReport {
  std::filesystem::path model_path;  // the model used (the default when none was given)
  int64_t frames = 0;
  double rate_hz = 0;
  double duration_s = 0;
  double synthesis_s = 0;  // wall seconds of Synthesize alone
};
// Features -> synthesis -> the curve written to `output`.
Result<SynthesizeFileReport> SynthesizeFile(const SynthesizeFileRequest& request);

}  // namespace headwarp::pipeline
