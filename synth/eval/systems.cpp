#include "synth/eval/systems.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/parallel.h"
#include "core/system.h"
#include "synth/baseline/framewise_train.h"
#include "synth/eval/plot_script.h"

namespace headwarp::eval {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

MeasureComparison Compare(const std::vector<double>& values, const std::vector<double>& natural,
                          int js_bins) {
  MeasureComparison m;
  m.summary = Summarize(values);
  m.p99 = Quantile(values, 0.99);
  m.wasserstein = Wasserstein1(values, natural);
  m.jensen_shannon_bits = JensenShannonQuantileBins(natural, values, js_bins);
  return m;
}

void AppendDeg(const std::vector<double>& rad, std::vector<double>* deg) {
  for (double v : rad) deg->push_back(RadToDeg(v));
}

}  // namespace

Result<SystemComparison> CompareSystems(const std::vector<ClipSystems>& clips,
                                        const ComparisonOptions& options) {
  if (clips.empty()) return InvalidInput("", "no clips to compare");
  std::vector<std::string> names;
  for (const SystemCurve& c : clips.front().curves) names.push_back(c.system);
  if (names.empty() || names.front() != kNaturalSystem) {
    return InvalidInput(clips.front().clip, "the first system of every clip must be '" +
                                                std::string(kNaturalSystem) + "'");
  }
  SystemComparison out;
  out.analysis_rate_hz = options.kinematics.analysis_rate_hz;
  out.systems.resize(names.size());
  std::vector<double> bc_sum(names.size(), 0.0), l1_sum(names.size(), 0.0);
  std::vector<int> bc_clips(names.size(), 0);
  std::vector<int64_t> frames(names.size(), 0);
  std::vector<std::vector<double>> tpl_freq(names.size()), tpl_amp(names.size());
  // Per group, per system: speed and template amplitude samples.
  std::vector<std::string> group_names;
  std::vector<std::vector<std::vector<double>>> group_speed, group_amp;
  std::vector<std::vector<double>> group_seconds;
  MotionBeatOptions bo;
  bo.kinematics = options.kinematics;
  bo.min_prominence_fraction = options.beat_min_prominence_fraction;
  for (const ClipSystems& clip : clips) {
    if (clip.curves.size() != names.size()) {
      return InvalidInput(clip.clip, "has " + std::to_string(clip.curves.size()) +
                                         " systems, the first clip " +
                                         std::to_string(names.size()));
    }
    const std::string group = clip.group.empty() ? clip.clip : clip.group;
    auto git = std::find(group_names.begin(), group_names.end(), group);
    if (git == group_names.end()) {
      group_names.push_back(group);
      group_speed.emplace_back(names.size());
      group_amp.emplace_back(names.size());
      group_seconds.emplace_back(names.size(), 0.0);
      git = group_names.end() - 1;
    }
    const auto g = static_cast<size_t>(git - group_names.begin());
    const std::vector<double> onsets = AudioOnsetTimes(clip.track, options.onsets);
    out.audio_seconds += clip.track.duration_s();
    for (size_t s = 0; s < names.size(); ++s) {
      const SystemCurve& sc = clip.curves[s];
      if (sc.system != names[s]) {
        return InvalidInput(clip.clip, "system " + std::to_string(s) + " is '" + sc.system +
                                           "', expected '" + names[s] + "'");
      }
      HW_RETURN_IF_ERROR(ValidateCurve(sc.curve, clip.clip + " (" + sc.system + ")"));
      SystemResult& r = out.systems[s];
      const Kinematics k = ComputeKinematics(sc.curve, options.kinematics);
      AppendDeg(k.speed_rad_s, &r.speed_samples);
      AppendDeg(k.speed_rad_s, &group_speed[g][s]);
      group_seconds[g][s] += sc.curve.duration_s();
      AppendDeg(k.acceleration_rad_s2, &r.acceleration_samples);
      AppendDeg(k.jerk_rad_s3, &r.jerk_samples);
      r.seconds += sc.curve.duration_s();
      ClipBeats cb{clip.clip, sc.system,
                   ScoreBeats(onsets, MotionBeatTimes(sc.curve, bo), options.beat_sigma_s),
                   L1Diversity(sc.curve)};
      if (std::isfinite(cb.beats.score)) {
        bc_sum[s] += cb.beats.score;
        ++bc_clips[s];
      }
      r.audio_onsets += cb.beats.num_audio_onsets;
      r.motion_beats += cb.beats.num_motion_beats;
      l1_sum[s] += cb.l1_diversity_rad * static_cast<double>(sc.curve.size());
      frames[s] += sc.curve.size();
      out.clip_beats.push_back(cb);
      for (model::TemplateSample& t :
           model::CurveTemplates(sc.curve, sc.system, clip.clip, options.shape,
                                 options.segmentation, clip.thresholds)) {
        tpl_freq[s].push_back(t.frequency_hz);
        tpl_amp[s].push_back(t.amplitude_deg);
        group_amp[g][s].push_back(t.amplitude_deg);
        out.templates.push_back(std::move(t));
      }
    }
  }
  const SystemResult& nat = out.systems.front();
  for (size_t s = 0; s < names.size(); ++s) {
    SystemResult& r = out.systems[s];
    r.system = names[s];
    const int bins = options.kinematics_js_bins;
    r.speed = Compare(r.speed_samples, nat.speed_samples, bins);
    r.acceleration = Compare(r.acceleration_samples, nat.acceleration_samples, bins);
    r.jerk = Compare(r.jerk_samples, nat.jerk_samples, bins);
    // Template distributions: JS on equal-width bins, as the Fig. 3 evaluation.
    for (auto [m, v, n] : {std::tuple{&r.template_frequency, &tpl_freq[s], &tpl_freq[0]},
                           std::tuple{&r.template_amplitude, &tpl_amp[s], &tpl_amp[0]}}) {
      *m = Compare(*v, *n, bins);
      m->jensen_shannon_bits = JensenShannonSamples(*n, *v, options.template_histogram_bins);
    }
    r.jerk_per_speed_s2 = r.jerk.summary.p50 / r.speed.summary.p50;
    r.beat_consistency = bc_clips[s] > 0 ? bc_sum[s] / bc_clips[s] : kNaN;
    r.motion_beats_per_s = r.seconds > 0 ? static_cast<double>(r.motion_beats) / r.seconds : kNaN;
    r.l1_diversity_rad = frames[s] > 0 ? l1_sum[s] / static_cast<double>(frames[s]) : kNaN;
  }
  out.template_distances =
      model::CompareDistributions(out.templates, options.template_histogram_bins);
  for (size_t g = 0; g < group_names.size(); ++g) {
    for (size_t s = 0; s < names.size(); ++s) {
      GroupResult gr;
      gr.group = group_names[g];
      gr.system = names[s];
      gr.seconds = group_seconds[g][s];
      gr.speed_p50 = Quantile(group_speed[g][s], 0.5);
      gr.speed_w1 = Wasserstein1(group_speed[g][s], group_speed[g][0]);
      gr.amplitude_p50 = group_amp[g][s].empty() ? kNaN : Quantile(group_amp[g][s], 0.5);
      gr.amplitude_w1 = group_amp[g][s].empty() || group_amp[g][0].empty()
                            ? kNaN
                            : Wasserstein1(group_amp[g][s], group_amp[g][0]);
      out.groups.push_back(gr);
    }
  }
  return out;
}

Result<SystemsEvaluation> EvaluateSystems(const std::vector<model::TrainingClip>& clips,
                                          const std::vector<model::Fold>& folds,
                                          const SystemsEvaluationOptions& options) {
  if (folds.size() < 2) {
    return InvalidInput(
        "", "the evaluation needs at least 2 folds, got " + std::to_string(folds.size()));
  }
  SystemsEvaluation ev;
  if (options.template_evaluation) {
    HW_ASSIGN_OR_RETURN(ev.template_result,
                        model::EvaluateFolds(clips, folds, *options.template_evaluation));
  }
  const int64_t n = static_cast<int64_t>(folds.size());
  const size_t nf = options.framewise.size();
  auto to_baseline = [](const model::TrainingClip& c) {
    baseline::TrainingClip b;
    b.name = c.id;
    b.track = c.features;
    b.motion = c.motion;
    return b;
  };
  struct FoldCurves {  // per frame-wise system: each job writes only its own slots
    std::vector<std::vector<RotationCurve>> curves;  // [system][scored item]
    std::vector<double> seconds;
  };
  std::vector<FoldCurves> out(
      static_cast<size_t>(n),
      FoldCurves{std::vector<std::vector<RotationCurve>>(nf), std::vector<double>(nf, 0.0)});
  const auto fold_system = [&](int64_t job) -> Status {
    const auto f = static_cast<size_t>(job / static_cast<int64_t>(nf));
    const size_t s = static_cast<size_t>(job % static_cast<int64_t>(nf));
    const model::Fold& fold = folds[f];
    FoldCurves& fc = out[f];
    const FramewiseSystem& sys = options.framewise[s];
    std::vector<baseline::TrainingClip> train;
    for (int i : fold.train) train.push_back(to_baseline(clips[static_cast<size_t>(i)]));
    baseline::FramewiseTrainOptions to = baseline::RefitOptions(sys.model);
    if (options.reselect_components) {
      to.fixed_voiced_components.clear();
      to.fixed_unvoiced_components.clear();
      to.candidate_components = options.candidate_components;
    }
    Status st;
    auto model = baseline::TrainFramewise(train, to);
    if (model.ok()) {
      for (const model::TrainingClip& clip : fold.scored) {
        const auto t0 = std::chrono::steady_clock::now();
        auto curve = model->Synthesize(clip.features);
        fc.seconds[s] +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        if (!curve.ok()) {
          st = curve.status();
          break;
        }
        fc.curves[s].push_back(std::move(*curve));
      }
    } else {
      st = model.status();
    }
    if (!st.ok()) return st.WithContext(sys.name + ", fold without " + fold.name);
    return Status::Ok();
  };
  HW_RETURN_IF_ERROR(
      ParallelFor(n * static_cast<int64_t>(nf), options.threads, "the systems", fold_system));
  ev.framewise_synthesis_seconds.assign(nf, 0.0);
  std::vector<ClipSystems> held_out;
  size_t item = 0;
  for (int64_t f = 0; f < n; ++f) {
    const model::Fold& fold = folds[static_cast<size_t>(f)];
    const FoldCurves& fc = out[static_cast<size_t>(f)];
    for (size_t k = 0; k < fold.scored.size(); ++k, ++item) {
      const model::TrainingClip& clip = fold.scored[k];
      ClipSystems cs;
      cs.clip = clip.id;
      cs.group = fold.name;
      cs.track = clip.features;
      cs.curves.push_back({std::string(kNaturalSystem), clip.motion});
      cs.thresholds = options.thresholds;
      if (ev.template_result) {
        const model::EvaluationResult& tr = *ev.template_result;
        cs.curves.push_back({std::string(SourceName(SystemSource::kTemplate)), tr.curves[item]});
        if (!tr.adapted_curves.empty()) {
          cs.curves.push_back({"template_adapted", tr.adapted_curves[item]});
        }
        cs.thresholds = tr.fold_thresholds[static_cast<size_t>(f)];
      }
      for (size_t s = 0; s < nf; ++s)
        cs.curves.push_back({options.framewise[s].name, fc.curves[s][k]});
      held_out.push_back(std::move(cs));
    }
    for (size_t s = 0; s < nf; ++s) ev.framewise_synthesis_seconds[s] += fc.seconds[s];
  }
  HW_ASSIGN_OR_RETURN(ev.comparison, CompareSystems(held_out, options.comparison));
  if (ev.template_result) {
    // Table 1's files then list every system's templates, not only the template model's.
    ev.template_result->templates = ev.comparison.templates;
    ev.template_result->distances = ev.comparison.template_distances;
  }
  return ev;
}

Result<SystemsEvaluation> EvaluateSystemsLeaveOneClipOut(
    const std::vector<model::TrainingClip>& clips, const SystemsEvaluationOptions& options) {
  if (clips.size() < 2) {
    return InvalidInput(
        "", "leave-one-clip-out needs at least 2 clips, got " + std::to_string(clips.size()));
  }
  HW_ASSIGN_OR_RETURN(const std::vector<model::Fold> folds,
                      model::MakeFolds(clips, {}, model::FoldKind::kClip));
  return EvaluateSystems(clips, folds, options);
}

std::string FormatSystemTable(const SystemComparison& c) {
  std::ostringstream o;
  char buf[64];
  auto row = [&](const char* label, auto value) {
    std::snprintf(buf, sizeof buf, "%-42s", label);
    o << buf;
    for (const SystemResult& r : c.systems) {
      std::snprintf(buf, sizeof buf, " %11.4g", static_cast<double>(value(r)));
      o << buf;
    }
    o << "\n";
  };
  std::snprintf(buf, sizeof buf, "%-42s", "measure");
  o << buf;
  for (const SystemResult& r : c.systems) {
    std::snprintf(buf, sizeof buf, " %11s", r.system.c_str());
    o << buf;
  }
  o << "\n";
  struct M {
    const char* name;
    MeasureComparison SystemResult::*field;
  };
  for (const M& m : {M{"speed deg/s", &SystemResult::speed},
                     M{"acceleration deg/s^2", &SystemResult::acceleration},
                     M{"jerk deg/s^3", &SystemResult::jerk},
                     M{"template frequency Hz", &SystemResult::template_frequency},
                     M{"template amplitude deg", &SystemResult::template_amplitude}}) {
    const std::string n = m.name;
    row((n + "  p50").c_str(), [&](const SystemResult& r) { return (r.*m.field).summary.p50; });
    row((n + "  p95").c_str(), [&](const SystemResult& r) { return (r.*m.field).summary.p95; });
    row((n + "  W1 vs natural").c_str(),
        [&](const SystemResult& r) { return (r.*m.field).wasserstein; });
    row((n + "  JS bits vs natural").c_str(),
        [&](const SystemResult& r) { return (r.*m.field).jensen_shannon_bits; });
  }
  row("templates (all angles)",
      [](const SystemResult& r) { return r.template_frequency.summary.count; });
  row("jerk p50 / speed p50  1/s^2", [](const SystemResult& r) { return r.jerk_per_speed_s2; });
  row("beat consistency (sigma 0.3 s)", [](const SystemResult& r) { return r.beat_consistency; });
  row("motion beats per s", [](const SystemResult& r) { return r.motion_beats_per_s; });
  row("L1 diversity rad", [](const SystemResult& r) { return r.l1_diversity_rad; });
  return o.str();
}

std::string FormatGroupTable(const SystemComparison& c) {
  std::ostringstream o;
  char buf[160];
  std::snprintf(buf, sizeof buf, "%-16s %-18s %8s %10s %8s %10s %8s\n", "held out", "system",
                "seconds", "speed p50", "ratio", "ampl. p50", "ratio");
  o << buf;
  const GroupResult* natural = nullptr;
  for (const GroupResult& g : c.groups) {
    if (g.system == kNaturalSystem) natural = &g;
    const double sr = natural != nullptr ? g.speed_p50 / natural->speed_p50 : kNaN;
    const double ar = natural != nullptr ? g.amplitude_p50 / natural->amplitude_p50 : kNaN;
    std::snprintf(buf, sizeof buf, "%-16s %-18s %8.1f %10.2f %8.2f %10.2f %8.2f\n", g.group.c_str(),
                  g.system.c_str(), g.seconds, g.speed_p50, sr, g.amplitude_p50, ar);
    o << buf;
  }
  return o.str();
}

namespace {

nlohmann::json MeasureJson(const MeasureComparison& m) {
  auto num = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  const Summary& s = m.summary;
  return {{"count", s.count},
          {"mean", num(s.mean)},
          {"sd", num(s.sd)},
          {"p05", num(s.p05)},
          {"p25", num(s.p25)},
          {"p50", num(s.p50)},
          {"p75", num(s.p75)},
          {"p95", num(s.p95)},
          {"p99", num(m.p99)},
          {"max", num(s.max)},
          {"wasserstein_vs_natural", num(m.wasserstein)},
          {"js_bits_vs_natural", num(m.jensen_shannon_bits)}};
}

}  // namespace

Status WriteSystemComparison(const SystemComparison& c, const std::filesystem::path& dir,
                             const std::string& plot_script) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError(dir.string(), "cannot create the output directory: " + ec.message());
  struct M {
    const char* name;
    MeasureComparison SystemResult::*field;
  };
  const M measures[] = {{"speed_deg_s", &SystemResult::speed},
                        {"acceleration_deg_s2", &SystemResult::acceleration},
                        {"jerk_deg_s3", &SystemResult::jerk},
                        {"template_frequency_hz", &SystemResult::template_frequency},
                        {"template_amplitude_deg", &SystemResult::template_amplitude}};
  {
    std::ostringstream s;
    s << "system,seconds";
    for (const M& m : measures) {
      for (const char* q : {"mean", "p05", "p25", "p50", "p75", "p95", "p99", "w1", "js_bits"}) {
        s << "," << m.name << "_" << q;
      }
    }
    s << ",templates,jerk_per_speed_s2,beat_consistency,audio_onsets,motion_beats,"
         "motion_beats_per_s,l1_diversity_rad\n";
    for (const SystemResult& r : c.systems) {
      s << CsvField(r.system) << "," << FormatDouble(r.seconds);
      for (const M& m : measures) {
        const MeasureComparison& x = r.*m.field;
        for (double v : {x.summary.mean, x.summary.p05, x.summary.p25, x.summary.p50, x.summary.p75,
                         x.summary.p95, x.p99, x.wasserstein, x.jensen_shannon_bits}) {
          s << "," << FormatDouble(v);
        }
      }
      s << "," << r.template_frequency.summary.count << "," << FormatDouble(r.jerk_per_speed_s2)
        << "," << FormatDouble(r.beat_consistency) << "," << r.audio_onsets << "," << r.motion_beats
        << "," << FormatDouble(r.motion_beats_per_s) << "," << FormatDouble(r.l1_diversity_rad)
        << "\n";
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "systems.csv", s.str()));
  }
  {
    std::ostringstream s;
    s << "group,system,seconds,speed_p50_deg_s,speed_w1_deg_s,amplitude_p50_deg,"
         "amplitude_w1_deg\n";
    for (const GroupResult& g : c.groups) {
      s << CsvField(g.group) << "," << CsvField(g.system) << "," << FormatDouble(g.seconds) << ","
        << FormatDouble(g.speed_p50) << "," << FormatDouble(g.speed_w1) << ","
        << FormatDouble(g.amplitude_p50) << "," << FormatDouble(g.amplitude_w1) << "\n";
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "groups.csv", s.str()));
  }
  {
    std::ostringstream s;
    s << "system,measure,value\n";
    for (const SystemResult& r : c.systems) {
      for (auto [name, v] : {std::pair{"speed_deg_s", &r.speed_samples},
                             std::pair{"acceleration_deg_s2", &r.acceleration_samples},
                             std::pair{"jerk_deg_s3", &r.jerk_samples}}) {
        for (double x : *v)
          s << CsvField(r.system) << "," << name << "," << FormatDouble(x) << "\n";
      }
    }
    for (const model::TemplateSample& t : c.templates) {
      s << CsvField(t.system) << ",template_frequency_hz," << FormatDouble(t.frequency_hz) << "\n"
        << CsvField(t.system) << ",template_amplitude_deg," << FormatDouble(t.amplitude_deg)
        << "\n";
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "samples.csv", s.str()));
  }
  {
    std::ostringstream s;
    s << "clip,system,audio_onsets,motion_beats,beat_consistency,mean_abs_dt_s,l1_diversity_rad\n";
    for (const ClipBeats& b : c.clip_beats) {
      s << CsvField(b.clip) << "," << CsvField(b.system) << "," << b.beats.num_audio_onsets << ","
        << b.beats.num_motion_beats << "," << FormatDouble(b.beats.score) << ","
        << FormatDouble(b.beats.mean_abs_dt_s) << "," << FormatDouble(b.l1_diversity_rad) << "\n";
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "beats.csv", s.str()));
  }
  nlohmann::json j;
  j["analysis_rate_hz"] = c.analysis_rate_hz;
  j["audio_seconds"] = c.audio_seconds;
  nlohmann::json systems = nlohmann::json::object();
  nlohmann::json order = nlohmann::json::array();
  auto num = [](double v) {
    return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr);
  };
  for (const SystemResult& r : c.systems) {
    nlohmann::json sj;
    for (const M& m : measures) sj[m.name] = MeasureJson(r.*m.field);
    sj["seconds"] = r.seconds;
    sj["jerk_per_speed_s2"] = num(r.jerk_per_speed_s2);
    sj["beat_consistency"] = num(r.beat_consistency);
    sj["audio_onsets"] = r.audio_onsets;
    sj["motion_beats"] = r.motion_beats;
    sj["motion_beats_per_s"] = num(r.motion_beats_per_s);
    sj["l1_diversity_rad"] = num(r.l1_diversity_rad);
    systems[r.system] = sj;
    order.push_back(r.system);
  }
  j["system_order"] = order;
  j["systems"] = systems;
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "systems.json", j.dump(2) + "\n"));
  RunPlotScript(plot_script.empty() ? KinematicsPlotScript() : std::filesystem::path(plot_script),
                dir);
  return Status::Ok();
}

}  // namespace headwarp::eval
