// The frame-wise baseline and the shared motion measures on the command line:
//   headwarp train-framewise CORPUS.json -o models/framewise.json [--variant joint|le2012]
//   headwarp synth IN.wav --system framewise --model models/framewise.json -o curve.csv
//   headwarp evaluate-motion CORPUS.json --baseline-model FW.json [--model TEMPLATE.json] -o DIR
// evaluate-motion puts every system (natural, template, framewise) through the same measures
// (synth/eval, docs/evaluation.md) and writes kinematics.csv, summary.json, beats.csv and,
// with python3 + matplotlib, kinematics.png (synth/eval/plot_kinematics.py).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/csv.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/version.h"
#include "synth/baseline/framewise.h"
#include "synth/baseline/framewise_train.h"
#include "synth/eval/beats.h"
#include "synth/eval/distributions.h"
#include "synth/eval/kinematics.h"
#include "synth/eval/plot_script.h"
#include "synth/features/extract.h"
#include "synth/model/corpus.h"
#include "synth/model/evaluate.h"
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
  HW_ASSIGN_OR_RETURN(o.variant, baseline::ParseVariant(a.variant));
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

// ---- evaluate-motion ----

struct EvalArgs {
  std::string corpus;
  std::string template_model;
  std::string baseline_model;
  std::string output;
  uint64_t seed = 1;
  double analysis_rate_hz = 30.0;
};

struct SystemMeasures {
  std::vector<double> speed, acc, jerk;  // pooled over clips, deg/s, deg/s^2, deg/s^3
  std::vector<double> tpl_freq, tpl_amp;
  double l1div_sum = 0.0;
  double bc_sum = 0.0;
  int bc_clips = 0;
  int64_t frames = 0;
};

Status RunEvaluateMotion(const EvalArgs& a) {
  HW_ASSIGN_OR_RETURN(const model::Corpus corpus, model::LoadCorpus(a.corpus));
  HW_ASSIGN_OR_RETURN(std::vector<model::LoadedClip> clips,
                      model::LoadClips(corpus, features::FeatureOptions{}, 2));
  HW_ASSIGN_OR_RETURN(const baseline::FramewiseModel fw,
                      baseline::FramewiseModel::Load(a.baseline_model));
  std::optional<model::TemplateModel> tm;
  if (!a.template_model.empty()) {
    HW_ASSIGN_OR_RETURN(model::TemplateModel t, model::TemplateModel::Load(a.template_model));
    tm = std::move(t);
  }
  std::vector<std::string> systems = {"natural", "framewise"};
  if (tm) systems.insert(systems.begin() + 1, "template");
  std::map<std::string, SystemMeasures> meas;
  std::ostringstream beats_csv;
  beats_csv
      << "clip,system,audio_onsets,motion_beats,beat_consistency,mean_abs_dt_s,l1_diversity_rad\n";
  eval::KinematicsOptions ko{.analysis_rate_hz = a.analysis_rate_hz};
  eval::MotionBeatOptions bo;
  bo.kinematics = ko;
  double fw_seconds = 0.0, audio_seconds = 0.0;
  for (const model::LoadedClip& lc : clips) {
    const features::FeatureTrack& track = lc.clip.features;
    const std::vector<double> onsets = eval::AudioOnsetTimes(track);
    audio_seconds += track.duration_s();
    for (const std::string& sys : systems) {
      RotationCurve curve;
      if (sys == "natural") {
        curve = lc.clip.motion;
      } else if (sys == "template") {
        model::SynthesisOptions so;
        so.seed = a.seed;
        HW_ASSIGN_OR_RETURN(curve, tm->Synthesize(track, so));
      } else {
        const auto t0 = std::chrono::steady_clock::now();
        HW_ASSIGN_OR_RETURN(curve, fw.Synthesize(track));
        fw_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      }
      SystemMeasures& m = meas[sys];
      const eval::Kinematics k = eval::ComputeKinematics(curve, ko);
      for (double v : k.speed_rad_s) m.speed.push_back(RadToDeg(v));
      for (double v : k.acceleration_rad_s2) m.acc.push_back(RadToDeg(v));
      for (double v : k.jerk_rad_s3) m.jerk.push_back(RadToDeg(v));
      const double l1 = eval::L1Diversity(curve);
      m.l1div_sum += l1 * static_cast<double>(curve.size());
      m.frames += curve.size();
      const eval::BeatConsistency bc = eval::ScoreBeats(onsets, eval::MotionBeatTimes(curve, bo));
      if (std::isfinite(bc.score)) {
        m.bc_sum += bc.score;
        ++m.bc_clips;
      }
      beats_csv << lc.clip.id << "," << sys << "," << bc.num_audio_onsets << ","
                << bc.num_motion_beats << "," << FormatDouble(bc.score) << ","
                << FormatDouble(bc.mean_abs_dt_s) << "," << FormatDouble(l1) << "\n";
      if (tm) {
        const auto samples = model::CurveTemplates(curve, sys, lc.clip.id, tm->shape(),
                                                   tm->options().segmentation, tm->thresholds());
        for (const auto& s : samples) {
          m.tpl_freq.push_back(s.frequency_hz);
          m.tpl_amp.push_back(s.amplitude_deg);
        }
      }
    }
  }
  std::filesystem::create_directories(a.output);
  // Per-frame kinematics samples for the figure, and the side-by-side summary.
  std::ostringstream kin;
  kin << "system,measure,value\n";
  for (const std::string& sys : systems) {
    const SystemMeasures& m = meas[sys];
    for (double v : m.speed) kin << sys << ",speed_deg_s," << FormatDouble(v) << "\n";
    for (double v : m.acc) kin << sys << ",acceleration_deg_s2," << FormatDouble(v) << "\n";
    for (double v : m.jerk) kin << sys << ",jerk_deg_s3," << FormatDouble(v) << "\n";
  }
  HW_RETURN_IF_ERROR(
      WriteFileAtomic(std::filesystem::path(a.output) / "kinematics.csv", kin.str()));
  HW_RETURN_IF_ERROR(
      WriteFileAtomic(std::filesystem::path(a.output) / "beats.csv", beats_csv.str()));
  std::ostringstream js;
  js << "{\n  \"corpus\": \"" << a.corpus << "\",\n  \"analysis_rate_hz\": " << a.analysis_rate_hz
     << ",\n  \"audio_seconds\": " << FormatDouble(audio_seconds)
     << ",\n  \"framewise_synthesis_seconds\": " << FormatDouble(fw_seconds)
     << ",\n  \"systems\": {";
  std::printf("%-10s %28s %28s %30s %8s %8s\n", "system", "speed deg/s p50/p95 (W1)",
              "accel deg/s2 p50/p95 (W1)", "jerk deg/s3 p50/p95 (W1)", "BC", "L1div");
  const SystemMeasures& nat = meas["natural"];
  for (size_t si = 0; si < systems.size(); ++si) {
    const std::string& sys = systems[si];
    const SystemMeasures& m = meas[sys];
    auto block = [&](const char* name, const std::vector<double>& v, const std::vector<double>& n) {
      const eval::Summary s = eval::Summarize(v);
      std::ostringstream o;
      o << "\"" << name << "\": {\"mean\": " << FormatDouble(s.mean)
        << ", \"p50\": " << FormatDouble(s.p50) << ", \"p95\": " << FormatDouble(s.p95)
        << ", \"wasserstein_vs_natural\": " << FormatDouble(eval::Wasserstein1(v, n))
        << ", \"js_bits_vs_natural\": " << FormatDouble(eval::JensenShannonSamples(v, n, 50))
        << "}";
      return o.str();
    };
    js << (si ? "," : "") << "\n    \"" << sys << "\": {"
       << block("speed_deg_s", m.speed, nat.speed) << ", "
       << block("acceleration_deg_s2", m.acc, nat.acc) << ", "
       << block("jerk_deg_s3", m.jerk, nat.jerk);
    if (tm) {
      js << ", " << block("template_frequency_hz", m.tpl_freq, nat.tpl_freq) << ", "
         << block("template_amplitude_deg", m.tpl_amp, nat.tpl_amp)
         << ", \"templates\": " << m.tpl_freq.size();
    }
    const double bc = m.bc_clips ? m.bc_sum / m.bc_clips : NAN;
    const double l1 = m.frames ? m.l1div_sum / static_cast<double>(m.frames) : NAN;
    js << ", \"beat_consistency\": " << FormatDouble(bc)
       << ", \"l1_diversity_rad\": " << FormatDouble(l1) << "}";
    const eval::Summary sp = eval::Summarize(m.speed), ac = eval::Summarize(m.acc),
                        je = eval::Summarize(m.jerk);
    std::printf("%-10s %9.1f/%7.1f (%7.2f) %10.0f/%7.0f (%7.1f) %11.0f/%8.0f (%8.0f) %8.3f %8.4f\n",
                sys.c_str(), sp.p50, sp.p95, eval::Wasserstein1(m.speed, nat.speed), ac.p50, ac.p95,
                eval::Wasserstein1(m.acc, nat.acc), je.p50, je.p95,
                eval::Wasserstein1(m.jerk, nat.jerk), bc, l1);
  }
  js << "\n  }\n}\n";
  HW_RETURN_IF_ERROR(WriteFileAtomic(std::filesystem::path(a.output) / "summary.json", js.str()));
  std::fprintf(stderr, "frame-wise synthesis: %.2f s for %.1f s of audio (%.0fx real time)\n",
               fw_seconds, audio_seconds, audio_seconds / std::max(fw_seconds, 1e-9));
  // The figure: optional (needs python3 + matplotlib); the numbers above do not depend on it.
  const std::filesystem::path script = eval::KinematicsPlotScript();
  if (std::filesystem::exists(script)) {
    // Debian's python3 has matplotlib; a python3 earlier on PATH (pyenv) may not.
    const std::string python =
        std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
    const std::string cmd = python + " '" + script.string() + "' '" + a.output + "' 2>&1";
    if (std::system(cmd.c_str()) != 0) LogWarning("plot_kinematics.py failed; no PNG written");
  }
  return Status::Ok();
}

}  // namespace

Status RunSynthFramewise(const std::string& input, const std::string& model_path,
                         const std::string& output, const Vec3& start_pose_rad) {
  HW_ASSIGN_OR_RETURN(const baseline::FramewiseModel m, baseline::FramewiseModel::Load(model_path));
  HW_ASSIGN_OR_RETURN(const features::FeatureTrack track,
                      features::ExtractFromFile(input, features::FeatureOptions{}));
  if (track.size() == 0) {
    return InvalidInput(input, "is too short to synthesise (no 10 ms feature frame)");
  }
  baseline::FramewiseSynthOptions so;
  so.start_pose_rad = start_pose_rad;
  const auto t0 = std::chrono::steady_clock::now();
  baseline::FramewiseSynthStats stats;
  HW_ASSIGN_OR_RETURN(const RotationCurve curve, m.Synthesize(track, so, &stats));
  const auto t1 = std::chrono::steady_clock::now();
  HW_RETURN_IF_ERROR(motion::WriteMotion(output, curve));
  std::fprintf(stderr,
               "%s: %lld frames (%.2f s, %lld voiced) synthesised frame-wise in %.3f s -> %s\n",
               input.c_str(), static_cast<long long>(curve.size()), curve.duration_s(),
               static_cast<long long>(stats.voiced_frames),
               std::chrono::duration<double>(t1 - t0).count(), output.c_str());
  return Status::Ok();
}

void AddTrainFramewiseCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("train-framewise",
                                 "Train the frame-wise GMM baseline (paper Eq. 19) on a corpus");
  static TrainFramewiseArgs args;
  cmd->add_option("CORPUS", args.corpus, "Corpus file (docs/model.md)")->required();
  cmd->add_option("-o,--output", args.output, "Model file to write (JSON, atomic)")->required();
  cmd->add_option("--variant", args.variant, "joint (the paper's Eq. 19) or le2012")
      ->capture_default_str();
  cmd->add_option("--unvoiced", args.unvoiced, "separate_model or hold")->capture_default_str();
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
      "Natural vs template vs frame-wise motion: kinematics, template statistics, beats");
  static EvalArgs args;
  cmd->add_option("CORPUS", args.corpus, "Corpus file (docs/model.md)")->required();
  cmd->add_option("--baseline-model", args.baseline_model, "Frame-wise model file")->required();
  cmd->add_option("--model", args.template_model, "Template model file (optional)");
  cmd->add_option("-o,--output", args.output, "Output directory")->required();
  cmd->add_option("--seed", args.seed, "Seed of the template synthesis")->capture_default_str();
  cmd->add_option("--analysis-rate-hz", args.analysis_rate_hz,
                  "Rate the kinematics are measured at")
      ->capture_default_str();
  cmd->callback([] { SetAction([] { return RunEvaluateMotion(args); }); });
}

}  // namespace headwarp::cli
