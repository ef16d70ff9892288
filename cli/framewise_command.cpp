// The frame-wise baseline and the shared motion measures on the command line:
//   headwarp train-framewise CORPUS.json -o models/framewise.json [--variant joint|le2012]
//   headwarp evaluate-motion IN.wav --natural NAT.bvh --curve framewise=curve.csv -o DIR
// evaluate-motion is the per-recording form of `headwarp evaluate` (which retrains every
// system leave-one-clip-out on a corpus): the natural motion and the given curves through the
// same measures (synth/eval/systems.h), the same files (systems.csv, systems.json,
// samples.csv, beats.csv, kinematics.png).
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "cli/commands.h"
#include "core/file_util.h"
#include "core/system.h"
#include "core/version.h"
#include "synth/baseline/framewise_train.h"
#include "synth/eval/systems.h"
#include "synth/features/extract.h"
#include "synth/model/corpus.h"
#include "synth/model/template_model.h"
#include "synth/motion/motion_io.h"

namespace headwarp::cli {
namespace {

struct TrainFramewiseArgs {
  std::string corpus;
  std::string output;
  std::string variant = "joint";
  std::string unvoiced = "separate_model";
  std::vector<int> components = {1, 2, 4, 6, 8, 12, 16};
  uint64_t seed = 1;
  int threads = 2;
};

Status RunTrainFramewise(const TrainFramewiseArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  baseline::FramewiseTrainOptions o;
  HW_ASSIGN_OR_RETURN(const auto variant, baseline::ParseVariantAndGv(a.variant));
  o.variant = variant.first;
  o.global_variance = variant.second;
  HW_ASSIGN_OR_RETURN(o.unvoiced, baseline::ParseUnvoicedPolicy(a.unvoiced));
  o.candidate_components = a.components;
  o.fit.seed = a.seed;
  HW_ASSIGN_OR_RETURN(const model::Corpus corpus, model::LoadCorpus(a.corpus));
  HW_ASSIGN_OR_RETURN(std::vector<model::LoadedClip> loaded,
                      model::LoadClips(corpus, features::FeatureOptions{}, a.threads));
  std::vector<baseline::TrainingClip> clips;
  for (model::LoadedClip& lc : loaded) {
    baseline::TrainingClip c;
    c.name = lc.clip.id;
    c.track = std::move(lc.clip.features);
    c.motion = std::move(lc.clip.motion);
    c.provenance.name = lc.provenance.id;
    c.provenance.audio = lc.provenance.audio;
    c.provenance.audio_sha256 = lc.provenance.audio_sha256;
    c.provenance.motion = lc.provenance.motion;
    c.provenance.motion_sha256 = lc.provenance.motion_sha256;
    clips.push_back(std::move(c));
  }
  baseline::Provenance prov;
  prov.software_version = kVersion;
  prov.git_revision = kGitRevision;
  prov.corpus = a.corpus;
  HW_ASSIGN_OR_RETURN(prov.corpus_sha256, Sha256File(a.corpus));
  std::ostringstream cmd;
  cmd << "headwarp train-framewise " << a.corpus << " -o " << a.output << " --variant " << a.variant
      << " --unvoiced " << a.unvoiced << " --seed " << a.seed << " --components ";
  for (size_t i = 0; i < a.components.size(); ++i) cmd << (i ? "," : "") << a.components[i];
  prov.training_command = cmd.str();
  prov.licence_note =
      "Derived from BEAT2 (CC BY-NC 4.0, non-commercial) and the StyleTalk samples (research "
      "use only); see ../shared/data/*/PROVENANCE.md. The data itself is not included.";
  const auto t1 = std::chrono::steady_clock::now();
  HW_ASSIGN_OR_RETURN(baseline::FramewiseModel m, baseline::TrainFramewise(clips, o, prov));
  const auto t2 = std::chrono::steady_clock::now();
  HW_RETURN_IF_ERROR(m.Save(a.output));
  std::fprintf(stderr,
               "trained the frame-wise baseline (%s) on %zu clips: loading %.1f s, "
               "fitting %.1f s -> %s\n",
               a.variant.c_str(), clips.size(), std::chrono::duration<double>(t1 - t0).count(),
               std::chrono::duration<double>(t2 - t1).count(), a.output.c_str());
  for (const auto* terms : {&m.voiced_terms, &m.unvoiced_terms}) {
    for (const baseline::FramewiseTerm& t : *terms) {
      std::fprintf(stderr, "  %s %-12s K=%d  held-out ll:",
                   terms == &m.voiced_terms ? "voiced  " : "unvoiced", t.name.c_str(),
                   t.gmm.num_components());
      for (size_t i = 0; i < t.candidates.size(); ++i) {
        std::fprintf(stderr, " %d:%.3f", t.candidates[i], t.heldout_mean_loglik[i]);
      }
      std::fprintf(stderr, "\n");
    }
  }
  return Status::Ok();
}

// ---- evaluate-motion: the side-by-side measures on given files ----

struct EvalMotionArgs {
  std::string audio;
  std::string natural;
  std::vector<std::string> curves;  // NAME=FILE
  std::string template_model;
  std::string output;
  double analysis_rate_hz = 30.0;
  motion::MotionReadOptions read;
};

Status RunEvaluateMotion(const EvalMotionArgs& a) {
  eval::ClipSystems clip;
  clip.clip = std::filesystem::path(a.audio).stem().string();
  eval::ComparisonOptions co;
  co.kinematics.analysis_rate_hz = a.analysis_rate_hz;
  features::FeatureOptions fo;
  if (!a.template_model.empty()) {
    HW_ASSIGN_OR_RETURN(const model::TemplateModel tm,
                        model::TemplateModel::Load(a.template_model));
    HW_ASSIGN_OR_RETURN(fo.tracker, features::ParsePitchTracker(tm.options().feature_tracker));
    clip.thresholds = tm.thresholds();
    co.shape = tm.shape();
    co.segmentation = tm.options().segmentation;
  }
  // Every input is read and checked before anything is written.
  std::vector<std::pair<std::string, std::string>> named;
  for (const std::string& c : a.curves) {
    const size_t eq = c.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == c.size() ||
        c.substr(0, eq) == kNaturalSystem) {
      return InvalidInput(c, "--curve takes NAME=FILE with a name other than 'natural'",
                          "e.g. --curve framewise=fw.csv");
    }
    named.emplace_back(c.substr(0, eq), c.substr(eq + 1));
  }
  HW_ASSIGN_OR_RETURN(clip.track, features::ExtractFromFile(a.audio, fo));
  motion::MotionReadOptions natural_read = a.read;
  natural_read.rate_hz = 100.0;
  HW_ASSIGN_OR_RETURN(RotationCurve natural, motion::ReadMotion(a.natural, natural_read));
  clip.curves.push_back({std::string(kNaturalSystem), std::move(natural)});
  for (const auto& [name, file] : named) {
    motion::MotionReadOptions r;
    r.rate_hz = 100.0;
    HW_ASSIGN_OR_RETURN(RotationCurve c, motion::ReadMotion(file, r));
    clip.curves.push_back({name, std::move(c)});
  }
  HW_ASSIGN_OR_RETURN(const eval::SystemComparison cmp, eval::CompareSystems({clip}, co));
  HW_RETURN_IF_ERROR(eval::WriteSystemComparison(cmp, a.output));
  std::printf("%s", eval::FormatSystemTable(cmp).c_str());
  return Status::Ok();
}

}  // namespace

void AddTrainFramewiseCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("train-framewise",
                                 "Train the frame-wise GMM baseline (paper Eq. 19) on a corpus");
  static TrainFramewiseArgs args;
  cmd->add_option("CORPUS", args.corpus, "Corpus file (docs/model.md)")->required();
  cmd->add_option("-o,--output", args.output, "Model file to write (JSON, atomic)")->required();
  CheckFlag(cmd->add_option("--variant", args.variant,
                            "joint (the paper's Eq. 19), le2012, or joint_gv / le2012_gv (with "
                            "global-variance compensation against over-smoothing)"),
            [] { return baseline::ParseVariantAndGv(args.variant).status(); })
      ->capture_default_str();
  CheckFlag(cmd->add_option("--unvoiced", args.unvoiced, "separate_model or hold"), [] {
    return baseline::ParseUnvoicedPolicy(args.unvoiced).status();
  })->capture_default_str();
  cmd->add_option("--components", args.components,
                  "Candidate mixture sizes, chosen by held-out likelihood")
      ->delimiter(',');
  cmd->add_option("--seed", args.seed, "Seed of the EM initialisations")->capture_default_str();
  cmd->add_option("--threads", args.threads, "Threads for loading the corpus")
      ->capture_default_str();
  cmd->callback([] { SetAction([] { return RunTrainFramewise(args); }); });
}

void AddEvaluateMotionCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "evaluate-motion",
      "One recording: natural motion and any synthesised curves through the side-by-side "
      "measures of `evaluate` (kinematics, template statistics, beats)");
  static EvalMotionArgs args;
  cmd->add_option("AUDIO", args.audio, "The speech (WAV or any audio FFmpeg decodes)")->required();
  cmd->add_option("--natural", args.natural, "Natural motion of the same recording")->required();
  cmd->add_option("--curve", args.curves,
                  "NAME=FILE: a synthesised curve (e.g. `headwarp synth` output), repeatable");
  cmd->add_option("--model", args.template_model,
                  "Template model whose segmentation and state thresholds the template "
                  "statistics use (default: the motion module's defaults)");
  cmd->add_option("-o,--output", args.output, "Output directory")->required();
  cmd->add_option("--analysis-rate-hz", args.analysis_rate_hz,
                  "Rate the kinematics are measured at")
      ->check(CLI::Range(0.0, 1000.0))  // 0: the curve's own rate; curves are 100 Hz
      ->capture_default_str();
  AddMotionReadOptions(*cmd, args.read);
  cmd->callback([] { SetAction([] { return RunEvaluateMotion(args); }); });
}

}  // namespace headwarp::cli
