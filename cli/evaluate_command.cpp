// headwarp evaluate CORPUS.json --model M [--baseline-model FW] [--le2012-model LE] -o DIR:
// leave-one-clip-out objective evaluation on the corpus. Every fold retrains each system on
// the other clips with its model file's options and synthesises the held-out clip; natural
// motion and every system then go through the same measures side by side
// (synth/eval/systems.h, docs/evaluation.md): kinematics on SO(3), template statistics, beat
// consistency, L1 diversity. With the template model also the paper's Table 1 (state
// confusion) and Fig. 3 (synth/model/evaluate.h). CSV, JSON and PNG figures in DIR.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/log.h"
#include "core/system.h"
#include "synth/baseline/framewise.h"
#include "synth/eval/systems.h"
#include "synth/model/adapt.h"
#include "synth/model/corpus.h"
#include "synth/model/evaluate.h"
#include "synth/model/folds.h"
#include "synth/model/template_model.h"

namespace headwarp::cli {
namespace {

struct EvaluateArgs {
  std::string corpus;
  std::string model;
  std::string baseline_model;
  std::string le2012_model;
  std::string gv_model;
  std::vector<std::string> systems;
  std::string output;
  uint64_t seed = 1;
  int threads = 2;
  double analysis_rate_hz = 30.0;
  bool reselect_components = false;
  std::string plot_script;
  std::string folds = "clip";
  double adapt_fraction = 0.0;
  double adapt_seconds = 0.0;
  bool adapt_per_clip = false;
};

void PrintConfusion(const char* title, const model::ConfusionMatrix& c) {
  std::printf("%s (rows true, columns predicted)\n         slow  medium    fast   recall\n", title);
  const char* names[] = {"slow", "medium", "fast"};
  for (int t = 0; t < 3; ++t) {
    std::printf("%-6s %6lld  %6lld  %6lld   %5.1f %%\n", names[t],
                static_cast<long long>(c.counts[t][0]), static_cast<long long>(c.counts[t][1]),
                static_cast<long long>(c.counts[t][2]), 100.0 * c.Recall(t));
  }
  std::printf("balanced accuracy %.1f %%, accuracy %.1f %%\n\n", 100.0 * c.BalancedAccuracy(),
              100.0 * c.Accuracy());
}

// The systems to evaluate: --systems, or every system whose model is given. Each selected
// system needs its model file.
Result<std::vector<std::string>> SelectSystems(const EvaluateArgs& a) {
  const std::vector<std::pair<std::string, const std::string*>> known = {
      {std::string(kNaturalSystem), nullptr},
      {"template", &a.model},
      {"framewise", &a.baseline_model},
      {"le2012", &a.le2012_model},
      {"framewise_gv", &a.gv_model}};
  std::vector<std::string> out;
  if (a.systems.empty()) {
    for (const auto& [name, path] : known) {
      if (path == nullptr || !path->empty()) out.push_back(name);
    }
  } else {
    for (const auto& [name, path] : known) {
      if (std::find(a.systems.begin(), a.systems.end(), name) != a.systems.end()) {
        out.push_back(name);
      }
    }
    for (const std::string& s : a.systems) {
      if (std::none_of(known.begin(), known.end(), [&](const auto& k) { return k.first == s; })) {
        return InvalidInput("--systems", "unknown system '" + s + "'",
                            "use natural, template, framewise, le2012, framewise_gv");
      }
    }
    if (out.empty() || out.front() != kNaturalSystem) {
      out.insert(out.begin(), std::string(kNaturalSystem));
    }
  }
  for (const auto& [name, path] : known) {
    if (path && path->empty() && std::find(out.begin(), out.end(), name) != out.end()) {
      const char* option = name == "template"       ? "--model"
                           : name == "framewise"    ? "--baseline-model"
                           : name == "framewise_gv" ? "--gv-model"
                                                    : "--le2012-model";
      return InvalidInput("--systems", "system '" + name + "' needs its model file",
                          std::string("give ") + option + " MODEL.json");
    }
  }
  if (out.size() < 2) {
    return InvalidInput("", "nothing to compare with natural motion",
                        "give --model, --baseline-model, --le2012-model and/or --gv-model");
  }
  return out;
}

Status RunEvaluate(const EvaluateArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  HW_ASSIGN_OR_RETURN(const std::vector<std::string> systems, SelectSystems(a));
  auto selected = [&](const char* s) {
    return std::find(systems.begin(), systems.end(), s) != systems.end();
  };
  // Every model file is read before the (long) evaluation starts.
  eval::SystemsEvaluationOptions so;
  features::FeatureOptions fo;
  if (!a.model.empty()) {
    HW_ASSIGN_OR_RETURN(const model::TemplateModel m, model::TemplateModel::Load(a.model));
    HW_ASSIGN_OR_RETURN(fo.tracker, features::ParsePitchTracker(m.options().feature_tracker));
    if (m.options().feature_tracker != "default" &&
        (selected("framewise") || selected("le2012") || selected("framewise_gv"))) {
      LogWarning("the template model uses the '" + m.options().feature_tracker +
                 "' F0 tracker; the frame-wise models were trained on the default tracker's "
                 "features and are evaluated on the template model's");
    }
    so.thresholds = m.thresholds();
    so.comparison.shape = m.shape();
    so.comparison.segmentation = m.options().segmentation;
    if (selected("template")) {
      model::EvaluationOptions eo;
      eo.training = m.options();
      eo.synthesis_seed = a.seed;
      eo.threads = a.threads;
      if (a.adapt_fraction > 0 || a.adapt_seconds > 0) {
        // The fraction decides the sample's length here: a held-out speaker with 60 s gets
        // 18 s at 0.3, below `headwarp adapt`'s 20 s floor, and is still scored.
        model::AdaptationOptions ao;
        ao.min_sample_seconds = 5.0;
        eo.adaptation = ao;
      }
      so.template_evaluation = eo;
    }
  }
  for (const auto& [name, path] :
       {std::pair{"framewise", &a.baseline_model}, std::pair{"le2012", &a.le2012_model},
        std::pair{"framewise_gv", &a.gv_model}}) {
    if (!selected(name)) continue;
    HW_ASSIGN_OR_RETURN(baseline::FramewiseModel fw, baseline::FramewiseModel::Load(*path));
    so.framewise.push_back({name, std::move(fw)});
  }
  so.reselect_components = a.reselect_components;
  so.threads = a.threads;
  so.comparison.kinematics.analysis_rate_hz = a.analysis_rate_hz;

  HW_ASSIGN_OR_RETURN(const model::Corpus corpus, model::LoadCorpus(a.corpus));
  HW_ASSIGN_OR_RETURN(std::vector<model::LoadedClip> loaded,
                      model::LoadClips(corpus, fo, a.threads));
  std::vector<model::TrainingClip> clips;
  std::vector<std::string> speakers;
  for (auto& lc : loaded) {
    clips.push_back(std::move(lc.clip));
    speakers.push_back(lc.speaker);
  }
  HW_ASSIGN_OR_RETURN(const model::FoldKind kind, model::ParseFoldKind(a.folds));
  HW_ASSIGN_OR_RETURN(
      const std::vector<model::Fold> folds,
      model::MakeFolds(clips, speakers, kind, a.adapt_fraction, a.adapt_seconds, a.adapt_per_clip));
  HW_ASSIGN_OR_RETURN(const eval::SystemsEvaluation ev, eval::EvaluateSystems(clips, folds, so));
  if (ev.template_result) {
    HW_RETURN_IF_ERROR(model::WriteEvaluation(*ev.template_result, a.output, a.plot_script));
  }
  HW_RETURN_IF_ERROR(eval::WriteSystemComparison(ev.comparison, a.output));
  const auto t1 = std::chrono::steady_clock::now();

  if (ev.template_result) {
    PrintConfusion("state confusion, most likely state", ev.template_result->most_likely);
    PrintConfusion("state confusion, sampled state (as in synthesis)", ev.template_result->sampled);
  }
  if (ev.template_result && !ev.template_result->fold_adaptation.empty()) {
    PrintConfusion("state confusion, most likely state, adapted model",
                   ev.template_result->most_likely_adapted);
    const model::EvaluationResult& tr = *ev.template_result;
    for (size_t f = 0; f < tr.fold_not_adapted.size(); ++f) {
      if (tr.fold_not_adapted[f].empty()) continue;
      std::printf("not adapted (scored with the unadapted model as template_adapted): %s: %s\n",
                  tr.folds[f].c_str(), tr.fold_not_adapted[f].c_str());
    }
  }
  std::printf(
      "leave one %s out, %d folds, %.0f s of held-out speech scored%s; kinematics on "
      "SO(3) at %g Hz\n",
      a.folds.c_str(), static_cast<int>(folds.size()), ev.comparison.audio_seconds,
      a.adapt_fraction > 0 ? " (after each fold's adaptation sample)" : "", a.analysis_rate_hz);
  std::printf("%s", eval::FormatSystemTable(ev.comparison).c_str());
  if (kind == model::FoldKind::kSpeaker) {
    std::printf("\nper held-out speaker (medians; ratio to natural)\n%s",
                eval::FormatGroupTable(ev.comparison).c_str());
  }
  for (size_t s = 0; s < so.framewise.size(); ++s) {
    const double sec = ev.framewise_synthesis_seconds[s];
    std::fprintf(stderr, "%s synthesis: %.2f s wall for %.1f s of audio (%.0fx real time)\n",
                 so.framewise[s].name.c_str(), sec, ev.comparison.audio_seconds,
                 ev.comparison.audio_seconds / std::max(sec, 1e-9));
  }
  std::fprintf(stderr, "evaluated %zu folds in %.1f s -> %s\n", folds.size(),
               std::chrono::duration<double>(t1 - t0).count(), a.output.c_str());
  return Status::Ok();
}

}  // namespace

void AddEvaluateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "evaluate",
      "Leave-one-clip-out or leave-one-speaker-out evaluation of every system side by side: "
      "kinematics, template statistics, beat consistency; Table 1 and Fig. 3 for the template "
      "model; optionally adapted to each held-out speaker's first part");
  static EvaluateArgs args;
  cmd->add_option("CORPUS", args.corpus, "Corpus file (docs/model.md)")->required();
  cmd->add_option("--model", args.model,
                  "Template model: its training options are used for every fold; its "
                  "segmentation and state thresholds for every system's template statistics");
  cmd->add_option("--baseline-model", args.baseline_model,
                  "Frame-wise model (the paper's joint GMM, e.g. models/framewise.json): "
                  "system 'framewise'");
  cmd->add_option("--le2012-model", args.le2012_model,
                  "Frame-wise model of the le2012 variant (models/le2012.json): system 'le2012'");
  cmd->add_option("--gv-model", args.gv_model,
                  "Frame-wise model with global-variance compensation (models/framewise_gv.json): "
                  "system 'framewise_gv'");
  cmd->add_option("--systems", args.systems,
                  "Systems to evaluate, comma-separated (natural, template, framewise, "
                  "le2012, framewise_gv); default: natural and every system whose model is given")
      ->delimiter(',');
  cmd->add_option("-o,--output", args.output, "Output directory")->required();
  cmd->add_option("--seed", args.seed, "Seed of template synthesis and state sampling")
      ->capture_default_str();
  cmd->add_option("--threads", args.threads, "Folds in parallel (results do not depend on it)")
      ->capture_default_str();
  cmd->add_option("--analysis-rate-hz", args.analysis_rate_hz,
                  "Rate the kinematics and motion beats are measured at")
      ->check(CLI::Range(0.0, 1000.0))  // 0: the curve's own rate; curves are 100 Hz
      ->capture_default_str();
  cmd->add_flag("--reselect-components", args.reselect_components,
                "Choose every frame-wise GMM's component count again on each fold by held-out "
                "likelihood, fitting every candidate count (default: the model file's counts)");
  cmd->add_option("--folds", args.folds,
                  "clip: leave one clip out; speaker: leave one speaker out (every system "
                  "retrained without all of the held-out speaker's clips; the corpus items' "
                  "\"speaker\")")
      ->capture_default_str();
  cmd->add_option("--adapt-fraction", args.adapt_fraction,
                  "Adapt the template model to the first FRACTION of each fold's held-out "
                  "material (headwarp adapt) and score every system on the rest, the adapted "
                  "model as 'template_adapted' beside the unadapted one (0: no adaptation)")
      ->capture_default_str();
  cmd->add_option("--adapt-seconds", args.adapt_seconds,
                  "As --adapt-fraction, with the first SECONDS of each fold's held-out material "
                  "as the sample (e.g. 30: a new speaker's 30 s sample)")
      ->capture_default_str();
  cmd->add_flag("--adapt-per-clip", args.adapt_per_clip,
                "With --adapt-fraction: the sample is the first FRACTION of each held-out clip "
                "(the rest of each clip is scored), not of the held-out clips in corpus order");
  cmd->add_option("--plot-script", args.plot_script,
                  "Table 1 / Fig. 3 figure script (default: synth/model/plot_evaluation.py)");
  cmd->callback([] { SetAction([] { return RunEvaluate(args); }); });
}

}  // namespace headwarp::cli
