#include "pipeline/synthesis.h"

#include <chrono>
#include <optional>

#include "core/file_util.h"
#include "core/resources.h"
#include "synth/baseline/framewise.h"
#include "synth/model/adapt.h"
#include "synth/model/template_model.h"
#include "synth/motion/motion_io.h"

namespace headwarp::pipeline {

namespace fs = std::filesystem;

struct Synthesizer::Models {
  std::optional<model::TemplateModel> template_model;
  std::optional<baseline::FramewiseModel> framewise_model;
};

Synthesizer::~Synthesizer() = default;
Synthesizer::Synthesizer(Synthesizer&&) noexcept = default;
Synthesizer& Synthesizer::operator=(Synthesizer&&) noexcept = default;

Result<Synthesizer> Synthesizer::Load(SystemSource source, const fs::path& model) {
  if (!SynthesisesFromModel(source)) {
    return InvalidInput({}, "system source '" + std::string(SourceName(source)) +
                                "' reads motion and has no model to synthesise with");
  }
  Synthesizer s;
  s.source_ = source;
  s.model_path_ = model.empty() ? DefaultModelPath(source) : model;
  s.models_ = std::make_unique<Models>();
  if (source == SystemSource::kTemplate) {
    HW_ASSIGN_OR_RETURN(auto m, model::TemplateModel::Load(s.model_path_));
    s.models_->template_model = std::move(m);
  } else {
    HW_ASSIGN_OR_RETURN(auto m, baseline::FramewiseModel::Load(s.model_path_));
    s.models_->framewise_model = std::move(m);
  }
  HW_ASSIGN_OR_RETURN(s.model_sha256_, Sha256File(s.model_path_));
  return s;
}

features::FeatureOptions Synthesizer::feature_options() const {
  features::FeatureOptions fo;
  if (models_->template_model) {
    // The tracker name was checked when the model was loaded.
    auto tracker = features::ParsePitchTracker(models_->template_model->options().feature_tracker);
    if (tracker.ok()) fo.tracker = *tracker;
  }
  return fo;
}

namespace {

model::SynthesisOptions TemplateOptions(const SynthesisSettings& settings) {
  model::SynthesisOptions so;
  so.seed = settings.seed;
  so.start_pose_rad = settings.start_pose_rad;
  so.state_selection = settings.most_likely_state ? model::StateSelection::kMostLikely
                                                  : model::StateSelection::kSample;
  return so;
}

}  // namespace

Result<RotationCurve> Synthesizer::Synthesize(const features::FeatureTrack& track,
                                              const SynthesisSettings& settings) const {
  if (models_->template_model) {
    const model::SynthesisOptions so = TemplateOptions(settings);
    if (settings.speed_scale == 1.0 && settings.amplitude_scale == 1.0) {
      return models_->template_model->Synthesize(track, so);
    }
    HW_ASSIGN_OR_RETURN(const model::TemplateModel scaled,
                        model::ScaleMotionLevel(*models_->template_model, settings.speed_scale,
                                                settings.amplitude_scale));
    return scaled.Synthesize(track, so);
  }
  baseline::FramewiseSynthOptions so;
  so.start_pose_rad = settings.start_pose_rad;
  return models_->framewise_model->Synthesize(track, so);
}

Status Synthesizer::WriteRecord(const fs::path& path, const fs::path& audio,
                                const SynthesisSettings& settings) const {
  if (!models_->template_model) return Status::Ok();
  HW_ASSIGN_OR_RETURN(const model::TemplateModel scaled,
                      model::ScaleMotionLevel(*models_->template_model, settings.speed_scale,
                                              settings.amplitude_scale));
  return model::WriteSynthesisRecord(path, scaled, model_path_.string(), model_sha256_,
                                     audio.string(), TemplateOptions(settings));
}

Result<SynthesizeFileReport> SynthesizeFile(const SynthesizeFileRequest& r) {
  HW_ASSIGN_OR_RETURN(const Synthesizer s, Synthesizer::Load(r.source, r.model));
  HW_ASSIGN_OR_RETURN(const features::FeatureTrack track,
                      features::ExtractFromFile(r.audio, s.feature_options()));
  if (track.size() == 0) {
    return InvalidInput(r.audio.string(), "is too short to synthesise (no 10 ms feature frame)");
  }
  const auto t0 = std::chrono::steady_clock::now();
  HW_ASSIGN_OR_RETURN(const RotationCurve curve, s.Synthesize(track, r.settings));
  SynthesizeFileReport report;
  report.synthesis_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  HW_RETURN_IF_ERROR(motion::WriteMotion(r.output, curve));
  HW_RETURN_IF_ERROR(s.WriteRecord(r.output.string() + ".json", r.audio, r.settings));
  report.model_path = s.model_path();
  report.frames = curve.size();
  report.rate_hz = curve.rate_hz;
  report.duration_s = curve.duration_s();
  return report;
}

}  // namespace headwarp::pipeline
