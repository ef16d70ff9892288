// headwarp adapt MODEL --corpus SPEAKER.json -o ADAPTED.json [--sample-seconds S]: the
// template model adapted to a short sample of one speaker's speech and motion
// (synth/model/adapt.h, docs/model.md), or a frame-wise model with global variance given the
// speaker's GV targets (baseline::AdaptGlobalVariance, docs/baseline.md). The sample is the
// corpus's items in order, or their first S seconds; its files and hashes are recorded in the
// adapted model ("edits", or the frame-wise file's "global_variance.adaptation").
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "cli/commands.h"
#include "core/csv.h"
#include "core/file_util.h"
#include "core/limits.h"
#include "synth/baseline/framewise.h"
#include "synth/baseline/framewise_train.h"
#include "synth/model/adapt.h"
#include "synth/model/corpus.h"
#include "synth/model/folds.h"
#include "synth/model/template_model.h"

namespace headwarp::cli {
namespace {

struct AdaptArgs {
  std::string model;
  std::string corpus;
  std::string output;
  double sample_seconds = 0;  // 0: all of the corpus
  std::vector<double> relevance = {1, 2, 4, 8, 16, 32, 64, 128, 256};
  int threads = 2;
};

// True when MODEL is a frame-wise model file (its "format"); anything else is read as a
// template model, whose loader reports what is wrong with it.
bool IsFramewiseModelFile(const std::string& path) {
  auto text = ReadFile(path);
  if (!text.ok()) return false;
  const nlohmann::json j = nlohmann::json::parse(*text, nullptr, /*allow_exceptions=*/false);
  return j.is_object() && j.contains("format") && j["format"] == "headwarp-framewise-model";
}

Status RunAdapt(const AdaptArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  const bool framewise = IsFramewiseModelFile(a.model);
  std::optional<model::TemplateModel> m;
  std::optional<baseline::FramewiseModel> fw;
  features::FeatureOptions fo;
  if (framewise) {
    HW_ASSIGN_OR_RETURN(fw, baseline::FramewiseModel::Load(a.model));
  } else {
    HW_ASSIGN_OR_RETURN(m, model::TemplateModel::Load(a.model));
    HW_ASSIGN_OR_RETURN(fo.tracker, features::ParsePitchTracker(m->options().feature_tracker));
  }
  HW_ASSIGN_OR_RETURN(const model::Corpus corpus, model::LoadCorpus(a.corpus));
  HW_ASSIGN_OR_RETURN(std::vector<model::LoadedClip> loaded,
                      model::LoadClips(corpus, fo, a.threads));
  std::vector<model::TrainingClip> sample;
  std::vector<model::SampleItem> items;
  // The frames still wanted, counted in double and compared before any conversion: "all of
  // the corpus" (0) and a sample longer than the corpus take each item whole.
  double left_s = a.sample_seconds > 0 ? a.sample_seconds : HUGE_VAL;
  for (model::LoadedClip& lc : loaded) {
    if (left_s <= 0) break;
    const int64_t n = std::min(lc.clip.features.size(), lc.clip.motion.size());
    const double rate = lc.clip.features.rate_hz;
    const double wanted = std::round(left_s * rate);
    const int64_t take = !(wanted < static_cast<double>(n)) ? n : static_cast<int64_t>(wanted);
    model::SampleItem it;
    it.id = lc.provenance.id;
    it.audio = lc.provenance.audio;
    it.audio_sha256 = lc.provenance.audio_sha256;
    it.motion = lc.provenance.motion;
    it.motion_sha256 = lc.provenance.motion_sha256;
    it.end_s = static_cast<double>(take) / rate;
    items.push_back(it);
    sample.push_back(take == n ? std::move(lc.clip) : model::SliceClip(lc.clip, 0, take));
    left_s -= it.end_s;
  }
  if (framewise) {
    std::vector<RotationCurve> motion;
    std::vector<baseline::ProvenanceItem> fw_items;
    for (size_t i = 0; i < sample.size(); ++i) {
      motion.push_back(sample[i].motion);
      fw_items.push_back({items[i].id, items[i].audio, items[i].audio_sha256, items[i].motion,
                          items[i].motion_sha256, static_cast<int64_t>(sample[i].motion.r.size())});
    }
    // A model without global variance is the model's fault; anything else is the sample's.
    const Result<baseline::FramewiseModel> adapted_or =
        baseline::AdaptGlobalVariance(*fw, motion, fw_items);
    if (!adapted_or.ok()) {
      return adapted_or.status().WithContext(fw->global_variance.enabled ? a.corpus : a.model);
    }
    const baseline::FramewiseModel& adapted = *adapted_or;
    HW_RETURN_IF_ERROR(adapted.Save(a.output));
  } else {
    model::AdaptationOptions ao;
    ao.relevance_candidates = a.relevance;
    // Its failures are the sample's (too short, too still), named after the corpus file.
    const Result<model::TemplateModel> adapted_or =
        model::AdaptTemplateModel(*m, sample, items, ao);
    if (!adapted_or.ok()) return adapted_or.status().WithContext(a.corpus);
    const model::TemplateModel& adapted = *adapted_or;
    HW_RETURN_IF_ERROR(adapted.Save(a.output));
  }
  const auto t1 = std::chrono::steady_clock::now();
  double seconds = 0;
  for (const model::SampleItem& it : items) seconds += it.end_s - it.start_s;
  std::fprintf(stderr, "adapted %s to %.1f s of %zu item(s) of %s in %.1f s -> %s\n",
               a.model.c_str(), seconds, items.size(), a.corpus.c_str(),
               std::chrono::duration<double>(t1 - t0).count(), a.output.c_str());
  return Status::Ok();
}

}  // namespace

void AddAdaptCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "adapt",
      "Adapt a template model to a short sample (20 s or more) of one speaker's speech and "
      "motion: MAP adaptation of its mixtures, state priors and position range; a frame-wise "
      "model with global variance gets the speaker's GV targets");
  static AdaptArgs args;
  cmd->add_option("MODEL", args.model,
                  "Template model (e.g. models/default.json) or frame-wise GV model "
                  "(models/framewise_gv.json) to adapt")
      ->required();
  cmd->add_option("--corpus", args.corpus,
                  "Corpus file listing the speaker's recordings (docs/model.md)")
      ->required();
  cmd->add_option("-o,--output", args.output, "Adapted model file (atomic)")->required();
  CheckFlag(cmd->add_option("--sample-seconds", args.sample_seconds,
                            "Use only the first S seconds of the corpus's items, in order (0: all; "
                            "at most 24 h)"),
            [] {
              const double s = args.sample_seconds;
              if (s >= 0 && s <= limits::kMaxMotionDurationS) return Status::Ok();
              return InvalidInput("", FormatDouble(s) + " s is not a sample length",
                                  "give 0 (all of the corpus) or seconds up to " +
                                      FormatDouble(limits::kMaxMotionDurationS) + " (24 h)");
            })
      ->capture_default_str();
  CheckFlag(cmd->add_option("--relevance", args.relevance,
                            "Relevance factors to choose from by held-out likelihood (events; "
                            "> 0, inf keeps the model)"),
            [] { return model::ValidateRelevanceCandidates(args.relevance); })
      ->delimiter(',');
  cmd->add_option("--threads", args.threads, "Threads for decoding the corpus")
      ->capture_default_str();
  cmd->callback([] { SetAction([] { return RunAdapt(args); }); });
}

}  // namespace headwarp::cli
