// Fitting a trained template model to one speaker, from a short sample of that speaker's
// speech and motion (AdaptTemplateModel, `headwarp adapt`), or to a chosen motion level
// without any motion of the speaker (ScaleMotionLevel, `headwarp synth --speed-scale
// --amplitude-scale`). Both return a new model; what they did is recorded in it
// (TemplateModel::edits(), the model file's "edits"). docs/model.md, docs/decisions/.
//
// AdaptTemplateModel, stages in order:
//   1. the sample's change events (ExtractEvents with the model's inputs, template shape,
//      segmentation and state thresholds: the states keep the model's definition);
//   2. the relevance factor r (a pseudo-count, in events: how much the template model's
//      parameters are worth against the sample) chosen among `relevance_candidates` by
//      held-out likelihood: the sample's events are cut by time into `heldout_blocks`
//      contiguous blocks; each block is scored under the model adapted (stage 3) to the
//      other blocks, score = mean log p(s | s_prev, u) + log p(log d | u, s) +
//      log p(log a | log d, u, s) of its events (the state, duration and amplitude the model
//      would have to produce); the best mean wins (ties: the larger r, the smaller change);
//   3. with r, on all the sample's events, per angle x state (synth/gmm/map_adapt.h):
//      the duration p(log d, u | s), amplitude p(log a, log d, u | s) and input p(u | s)
//      mixtures MAP-adapted (means; covariances and weights too when the state has at least
//      `min_events_for_covariances` events), the amplitude and duration bands widened to
//      include the sample's; per angle the state prior and transition rows
//      ((n_s + r p_s) / (n + r), a Dirichlet MAP), the pooled state prior the logistic
//      selector samples with (the same form), the position range and the typical (start)
//      duration and amplitude moved by alpha = n / (n + r) towards the sample's.
// The logistic selector's coefficients are kept (a discriminative boundary is not
// re-estimated from a few dozen events). Deterministic: the same model and sample give the
// same bytes.
//
// ScaleMotionLevel(model, speed_scale, amplitude_scale): every template's duration divided
// by speed_scale and amplitude multiplied by amplitude_scale, applied to the model's
// distributions, not to a finished curve: the duration and amplitude mixtures, their bands,
// the inputs that carry durations and amplitudes of ended templates (their means and
// covariances in every mixture and the logistic selector's standardisation, so the model
// sees its own scaled motion as it saw training motion), the typical start values and the
// state thresholds (frequencies x speed_scale). The position range is kept: the curve stays
// continuous (templates chain as always, Eq. 4) and inside the natural range of positions;
// speed scales by about speed_scale x amplitude_scale.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"
#include "synth/model/template_model.h"

namespace headwarp::model {

struct AdaptationOptions {
  // Relevance factors tried (events; +infinity: no change). Chosen by held-out likelihood.
  std::vector<double> relevance_candidates = {1, 2, 4, 8, 16, 32, 64, 128, 256};
  int heldout_blocks = 3;
  // A state with at least this many sample events also gets its mixtures' covariances and
  // weights adapted (a 7-dimensional amplitude covariance has 28 parameters).
  int min_events_for_covariances = 150;
  // Below this much motion the sample is refused (the "from 20 s up").
  double min_sample_seconds = 20.0;
};

// The relevance candidates: at least one, each > 0 (+infinity keeps the model). The CLI runs
// it on --relevance before reading the sample; AdaptTemplateModel runs it again.
Status ValidateRelevanceCandidates(const std::vector<double>& candidates);

// One clip of the sample, for the provenance record.
struct SampleItem {
  std::string id;
  std::string audio, audio_sha256, motion, motion_sha256;
  double start_s = 0, end_s = 0;  // the part of the recording used
};

// Errors: a sample shorter than min_sample_seconds, a sample with no change event of some
// angle, non-finite data.
Result<TemplateModel> AdaptTemplateModel(const TemplateModel& model,
                                         const std::vector<TrainingClip>& sample,
                                         const std::vector<SampleItem>& items,
                                         const AdaptationOptions& options = {});

// speed_scale, amplitude_scale within kMinMotionScale to kMaxMotionScale (1/100 to 100 x as
// trained); 1, 1 returns the model unchanged (no edit). A larger speed scale shrinks
// templates far below a frame and synthesis runs without bound.
inline constexpr double kMinMotionScale = 0.01;
inline constexpr double kMaxMotionScale = 100.0;

Result<TemplateModel> ScaleMotionLevel(const TemplateModel& model, double speed_scale,
                                       double amplitude_scale);

// The record of one synthesis (`headwarp synth` writes it next to the curve as OUT.json):
// the audio, the model file and its SHA-256, the seed, start pose and state selection, and
// every edit of the model (adaptation, motion scale). Atomic.
Status WriteSynthesisRecord(const std::filesystem::path& path, const TemplateModel& model,
                            const std::string& model_file, const std::string& model_sha256,
                            const std::string& audio, const SynthesisOptions& options);

}  // namespace headwarp::model
