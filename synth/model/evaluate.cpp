#include "synth/model/evaluate.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/parallel.h"
#include "core/random.h"
#include "core/system.h"
#include "synth/eval/distributions.h"

namespace headwarp::model {
namespace {

constexpr double kRadToDeg = 57.295779513082320876798154814105;
const char* const kAngleNames[4] = {"pitch", "yaw", "roll", "all"};

}  // namespace

void ConfusionMatrix::Add(const ConfusionMatrix& other) {
  for (int i = 0; i < kNumStates; ++i) {
    for (int j = 0; j < kNumStates; ++j) counts[i][j] += other.counts[i][j];
  }
}

int64_t ConfusionMatrix::RowTotal(int truth) const {
  int64_t t = 0;
  for (int j = 0; j < kNumStates; ++j) t += counts[truth][j];
  return t;
}

double ConfusionMatrix::Recall(int state) const {
  const int64_t t = RowTotal(state);
  return t == 0 ? std::numeric_limits<double>::quiet_NaN()
                : static_cast<double>(counts[state][state]) / static_cast<double>(t);
}

double ConfusionMatrix::BalancedAccuracy() const {
  double s = 0;
  int n = 0;
  for (int k = 0; k < kNumStates; ++k) {
    const double r = Recall(k);
    if (std::isfinite(r)) {
      s += r;
      ++n;
    }
  }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : s / n;
}

double ConfusionMatrix::Accuracy() const {
  int64_t diag = 0, total = 0;
  for (int k = 0; k < kNumStates; ++k) {
    diag += counts[k][k];
    total += RowTotal(k);
  }
  return total == 0 ? std::numeric_limits<double>::quiet_NaN()
                    : static_cast<double>(diag) / static_cast<double>(total);
}

std::vector<TemplateSample> CurveTemplates(const RotationCurve& curve, const std::string& system,
                                           const std::string& clip, motion::TemplateShape shape,
                                           const motion::SegmentationOptions& seg,
                                           const motion::StateThresholds& thresholds) {
  AngleThresholds per_angle;
  per_angle.fill(thresholds);
  return CurveTemplates(curve, system, clip, shape, seg, per_angle);
}

std::vector<TemplateSample> CurveTemplates(const RotationCurve& curve, const std::string& system,
                                           const std::string& clip, motion::TemplateShape shape,
                                           const motion::SegmentationOptions& seg,
                                           const AngleThresholds& thresholds) {
  std::vector<TemplateSample> out;
  const auto tl = motion::SegmentCurve(CentreMotion(curve), seg);
  for (int a = 0; a < kNumAngles; ++a) {
    for (const motion::Template& t : tl[a]) {
      if (t.boundary || !(t.duration_s > 0)) continue;
      TemplateSample s;
      s.system = system;
      s.clip = clip;
      s.angle = a;
      s.frequency_hz = motion::TemplateFrequencyHz(t, shape);
      s.state = motion::StateOf(s.frequency_hz, thresholds[a]);
      s.amplitude_deg = t.amplitude * kRadToDeg;
      s.duration_s = t.duration_s;
      out.push_back(s);
    }
  }
  return out;
}

std::vector<DistributionDistance> CompareDistributions(const std::vector<TemplateSample>& samples,
                                                       int histogram_bins) {
  std::vector<std::string> systems;
  for (const auto& s : samples) {
    if (s.system != kNaturalSystem &&
        std::find(systems.begin(), systems.end(), s.system) == systems.end()) {
      systems.push_back(s.system);
    }
  }
  std::vector<DistributionDistance> out;
  for (const std::string& sys : systems) {
    for (int a = 0; a <= kNumAngles; ++a) {
      for (int m = 0; m < 2; ++m) {
        std::vector<double> nat, syn;
        for (const auto& s : samples) {
          if (a < kNumAngles && s.angle != a) continue;
          const double v = m == 0 ? s.frequency_hz : s.amplitude_deg;
          if (s.system == kNaturalSystem) nat.push_back(v);
          if (s.system == sys) syn.push_back(v);
        }
        DistributionDistance d;
        d.system = sys;
        d.angle = a;
        d.measure = m == 0 ? "frequency_hz" : "amplitude_deg";
        d.natural_count = static_cast<int64_t>(nat.size());
        d.system_count = static_cast<int64_t>(syn.size());
        d.wasserstein = eval::Wasserstein1(nat, syn);
        d.jensen_shannon_bits = eval::JensenShannonSamples(nat, syn, histogram_bins);
        out.push_back(d);
      }
    }
  }
  return out;
}

namespace {

// State prediction on the events of `clip` (Table 1) under `model`.
void ScoreStates(const TemplateModel& model, const TrainingClip& clip, Rng& rng,
                 ConfusionMatrix* most_likely, ConfusionMatrix* sampled) {
  const ClipEvents ce = ExtractEvents(clip, model.inputs(), model.shape(),
                                      model.options().segmentation, model.angle_thresholds());
  for (const ChangeEvent& e : ce.events) {
    const int truth = static_cast<int>(e.state);
    most_likely->Add(truth,
                     static_cast<int>(model.MostLikelyState(e.angle, e.prev_state, e.inputs)));
    const auto p = model.StatePosterior(e.angle, e.prev_state, e.inputs);
    sampled->Add(truth, rng.Categorical(Eigen::Map<const Eigen::VectorXd>(p.data(), 3)));
  }
}

}  // namespace

Result<EvaluationResult> EvaluateFolds(const std::vector<TrainingClip>& clips,
                                       const std::vector<Fold>& folds,
                                       const EvaluationOptions& options) {
  if (folds.size() < 2) {
    return InvalidInput(
        "", "the evaluation needs at least 2 folds, got " + std::to_string(folds.size()));
  }
  HW_RETURN_IF_ERROR(ValidateTrainingOptions(options.training));
  const int64_t n = static_cast<int64_t>(folds.size());
  // Item numbers (the synthesis seeds) in fold order: with one fold per clip, the clip's index.
  std::vector<uint64_t> first_item(folds.size(), 0);
  for (size_t f = 1; f < folds.size(); ++f) {
    first_item[f] = first_item[f - 1] + folds[f - 1].scored.size();
  }
  struct Result1 {
    ConfusionMatrix ml, sampled, ml_adapted, sampled_adapted;
    std::vector<TemplateSample> templates;
    motion::StateThresholds thresholds;
    AngleThresholds angle_thresholds;
    double transition_weight = 0;
    std::string state_selector;
    motion::TemplateShape shape = motion::TemplateShape::kHalfCosine;
    std::vector<RotationCurve> curves, adapted_curves;
    std::string adaptation;
    std::string not_adapted;  // why the fold's sample was not adapted to; empty: adapted
  };
  std::vector<Result1> out(static_cast<size_t>(n));
  // Folds in parallel; each fold trains single-threaded so the work is spread evenly.
  HW_RETURN_IF_ERROR(ParallelFor(n, options.threads, "the evaluation", [&](int64_t f) -> Status {
    const Fold& fold = folds[static_cast<size_t>(f)];
    Result1& res = out[static_cast<size_t>(f)];
    std::vector<TrainingClip> train;
    for (int i : fold.train) train.push_back(clips[static_cast<size_t>(i)]);
    TrainingOptions to = options.training;
    to.threads = 1;
    auto model = TemplateModel::Train(train, to);
    if (!model.ok()) return model.status().WithContext("fold without " + fold.name);
    std::optional<TemplateModel> adapted;
    if (options.adaptation.has_value()) {
      if (fold.adaptation.empty()) {
        res.not_adapted = "no adaptation sample (the held-out material is too short to cut)";
      } else {
        std::vector<SampleItem> items;
        for (const TrainingClip& c : fold.adaptation) {
          items.push_back(SampleItem{c.id, "", "", "", "", 0.0, c.features.duration_s()});
        }
        auto a = AdaptTemplateModel(*model, fold.adaptation, items, *options.adaptation);
        if (a.ok()) {
          res.adaptation = a->edits().back();
          adapted = std::move(*a);
        } else if (a.status().code() == StatusCode::kInvalidInput) {
          res.not_adapted = a.status().message();  // the sample cannot be adapted to
        } else {
          return a.status().WithContext("adapting the fold without " + fold.name);
        }
      }
      if (!res.not_adapted.empty()) {
        // Scored all the same: "template_adapted" is the unadapted model on this fold.
        nlohmann::json j = {{"kind", "adaptation"},
                            {"applied", false},
                            {"reason", res.not_adapted},
                            {"sample_seconds", fold.adaptation_seconds}};
        res.adaptation = j.dump();
        adapted = *model;
      }
    }
    res.thresholds = model->thresholds();
    res.angle_thresholds = model->angle_thresholds();
    res.transition_weight = model->transition_weight();
    res.state_selector = std::string(Name(model->selected_state_selector()));
    res.shape = model->shape();
    Rng rng(DeriveSeed(options.synthesis_seed, static_cast<uint64_t>(f)));
    Rng rng_adapted(DeriveSeed(options.synthesis_seed, 5000 + static_cast<uint64_t>(f)));
    for (size_t k = 0; k < fold.scored.size(); ++k) {
      const TrainingClip& clip = fold.scored[k];
      ScoreStates(*model, clip, rng, &res.ml, &res.sampled);
      SynthesisOptions so;
      so.seed = DeriveSeed(options.synthesis_seed, 1000 + first_item[f] + k);
      auto curve = model->Synthesize(clip.features, so);
      if (!curve.ok()) return curve.status().WithContext("synthesising " + clip.id);
      auto add = [&](const RotationCurve& c, const std::string& system) {
        auto t = CurveTemplates(c, system, clip.id, model->shape(), model->options().segmentation,
                                model->angle_thresholds());
        res.templates.insert(res.templates.end(), t.begin(), t.end());
      };
      add(clip.motion, std::string(kNaturalSystem));
      add(*curve, std::string(SourceName(SystemSource::kTemplate)));
      res.curves.push_back(std::move(*curve));
      if (adapted.has_value()) {
        ScoreStates(*adapted, clip, rng_adapted, &res.ml_adapted, &res.sampled_adapted);
        auto ac = adapted->Synthesize(clip.features, so);
        if (!ac.ok()) return ac.status().WithContext("synthesising " + clip.id + " (adapted)");
        add(*ac, "template_adapted");
        res.adapted_curves.push_back(std::move(*ac));
      }
    }
    return Status::Ok();
  }));
  EvaluationResult r;
  r.fold_kind = std::string(FoldKindName(folds.front().kind));
  for (int64_t f = 0; f < n; ++f) {
    Result1& res = out[static_cast<size_t>(f)];
    const Fold& fold = folds[static_cast<size_t>(f)];
    r.folds.push_back(fold.name);
    for (const TrainingClip& c : fold.scored) {
      r.clips.push_back(c.id);
      r.item_fold.push_back(static_cast<int>(f));
    }
    for (RotationCurve& c : res.curves) r.curves.push_back(std::move(c));
    for (RotationCurve& c : res.adapted_curves) r.adapted_curves.push_back(std::move(c));
    r.fold_most_likely.push_back(res.ml);
    r.fold_sampled.push_back(res.sampled);
    r.most_likely.Add(res.ml);
    r.sampled.Add(res.sampled);
    if (options.adaptation.has_value()) {
      r.fold_most_likely_adapted.push_back(res.ml_adapted);
      r.most_likely_adapted.Add(res.ml_adapted);
      r.sampled_adapted.Add(res.sampled_adapted);
      r.fold_adaptation.push_back(res.adaptation);
      r.fold_not_adapted.push_back(res.not_adapted);
      if (!res.not_adapted.empty()) {
        LogWarning(fold.name + ": not adapted (" + res.not_adapted +
                   "); its template_adapted is the unadapted model");
      }
    }
    r.fold_adaptation_seconds.push_back(fold.adaptation_seconds);
    r.fold_scored_seconds.push_back(fold.scored_seconds);
    r.templates.insert(r.templates.end(), res.templates.begin(), res.templates.end());
    r.fold_thresholds.push_back(res.thresholds);
    r.fold_angle_thresholds.push_back(res.angle_thresholds);
    r.fold_transition_weights.push_back(res.transition_weight);
    r.fold_state_selectors.push_back(res.state_selector);
    r.shape = res.shape;
  }
  r.distances = CompareDistributions(r.templates, options.histogram_bins);
  return r;
}

Result<EvaluationResult> EvaluateLeaveOneClipOut(const std::vector<TrainingClip>& clips,
                                                 const EvaluationOptions& options) {
  if (clips.size() < 2) {
    return InvalidInput(
        "", "leave-one-clip-out needs at least 2 clips, got " + std::to_string(clips.size()));
  }
  HW_ASSIGN_OR_RETURN(const std::vector<Fold> folds, MakeFolds(clips, {}, FoldKind::kClip));
  return EvaluateFolds(clips, folds, options);
}

namespace {

std::string ConfusionCsv(const ConfusionMatrix& m) {
  std::ostringstream s;
  s << "true_state,pred_slow,pred_medium,pred_fast,total,recall\n";
  for (int t = 0; t < kNumStates; ++t) {
    s << motion::MotionStateName(static_cast<motion::MotionState>(t));
    for (int p = 0; p < kNumStates; ++p) s << "," << m.counts[t][p];
    s << "," << m.RowTotal(t) << "," << FormatDouble(m.Recall(t)) << "\n";
  }
  return s.str();
}

nlohmann::json ConfusionJson(const ConfusionMatrix& m) {
  nlohmann::json j;
  j["counts"] = m.counts;
  nlohmann::json recall;
  for (int t = 0; t < kNumStates; ++t) {
    const double r = m.Recall(t);
    recall[std::string(motion::MotionStateName(static_cast<motion::MotionState>(t)))] =
        std::isfinite(r) ? nlohmann::json(r) : nlohmann::json(nullptr);
  }
  j["recall"] = recall;
  j["balanced_accuracy"] = m.BalancedAccuracy();
  j["accuracy"] = m.Accuracy();
  return j;
}

}  // namespace

Status WriteEvaluation(const EvaluationResult& r, const std::filesystem::path& dir,
                       const std::string& plot_script) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError(dir.string(), "cannot create the output directory: " + ec.message());
  HW_RETURN_IF_ERROR(
      WriteFileAtomic(dir / "confusion_most_likely.csv", ConfusionCsv(r.most_likely)));
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "confusion_sampled.csv", ConfusionCsv(r.sampled)));
  if (!r.fold_adaptation.empty()) {
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "confusion_most_likely_adapted.csv",
                                       ConfusionCsv(r.most_likely_adapted)));
  }
  {
    std::ostringstream s;
    s << "system,clip,angle,state,frequency_hz,amplitude_deg,duration_s\n";
    for (const auto& t : r.templates) {
      s << t.system << "," << CsvField(t.clip) << "," << kAngleNames[t.angle] << ","
        << motion::MotionStateName(t.state) << "," << FormatDouble(t.frequency_hz) << ","
        << FormatDouble(t.amplitude_deg) << "," << FormatDouble(t.duration_s) << "\n";
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "templates.csv", s.str()));
  }
  {
    std::ostringstream s;
    s << "system,angle,measure,wasserstein,jensen_shannon_bits,natural_count,system_count\n";
    for (const auto& d : r.distances) {
      s << d.system << "," << kAngleNames[d.angle] << "," << d.measure << ","
        << FormatDouble(d.wasserstein) << "," << FormatDouble(d.jensen_shannon_bits) << ","
        << d.natural_count << "," << d.system_count << "\n";
    }
    HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "divergences.csv", s.str()));
  }
  nlohmann::json j;
  j["evaluation"] = "leave-one-" + r.fold_kind + "-out";
  j["clips"] = r.clips;
  j["template_shape"] = std::string(motion::TemplateShapeName(r.shape));
  j["most_likely"] = ConfusionJson(r.most_likely);
  j["sampled"] = ConfusionJson(r.sampled);
  if (!r.fold_adaptation.empty()) {
    j["most_likely_adapted"] = ConfusionJson(r.most_likely_adapted);
    j["sampled_adapted"] = ConfusionJson(r.sampled_adapted);
  }
  nlohmann::json folds = nlohmann::json::array();
  for (size_t f = 0; f < r.folds.size(); ++f) {
    folds.push_back({{"held_out", r.folds[f]},
                     {"slow_medium_hz", r.fold_thresholds[f].slow_medium_hz},
                     {"medium_fast_hz", r.fold_thresholds[f].medium_fast_hz},
                     {"transition_weight", f < r.fold_transition_weights.size()
                                               ? nlohmann::json(r.fold_transition_weights[f])
                                               : nlohmann::json(nullptr)},
                     {"state_selector", f < r.fold_state_selectors.size()
                                            ? nlohmann::json(r.fold_state_selectors[f])
                                            : nlohmann::json(nullptr)},
                     {"most_likely", ConfusionJson(r.fold_most_likely[f])},
                     {"sampled", ConfusionJson(r.fold_sampled[f])}});
    if (f < r.fold_scored_seconds.size()) {
      folds.back()["scored_seconds"] = r.fold_scored_seconds[f];
      folds.back()["adaptation_seconds"] = r.fold_adaptation_seconds[f];
    }
    if (f < r.fold_adaptation.size()) {
      folds.back()["most_likely_adapted"] = ConfusionJson(r.fold_most_likely_adapted[f]);
      folds.back()["adaptation"] = nlohmann::json::parse(r.fold_adaptation[f]);
    }
    if (f < r.fold_angle_thresholds.size()) {
      nlohmann::json per_angle = nlohmann::json::object();
      for (int a = 0; a < kNumAngles; ++a) {
        per_angle[kAngleNames[a]] = {r.fold_angle_thresholds[f][a].slow_medium_hz,
                                     r.fold_angle_thresholds[f][a].medium_fast_hz};
      }
      folds.back()["angle_thresholds_hz"] = per_angle;
    }
  }
  j["folds"] = folds;
  if (!r.fold_adaptation.empty()) {
    nlohmann::json skipped = nlohmann::json::array();
    for (size_t f = 0; f < r.fold_not_adapted.size(); ++f) {
      if (!r.fold_not_adapted[f].empty()) {
        skipped.push_back({{"held_out", r.folds[f]}, {"reason", r.fold_not_adapted[f]}});
      }
    }
    j["folds_not_adapted"] = skipped;  // scored with the unadapted model as template_adapted
  }
  nlohmann::json dist = nlohmann::json::array();
  for (const auto& d : r.distances) {
    dist.push_back({{"system", d.system},
                    {"angle", kAngleNames[d.angle]},
                    {"measure", d.measure},
                    {"wasserstein", d.wasserstein},
                    {"jensen_shannon_bits", d.jensen_shannon_bits},
                    {"natural_count", d.natural_count},
                    {"system_count", d.system_count}});
  }
  j["divergences"] = dist;
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "summary.json", j.dump(2) + "\n"));

  const std::string script = plot_script.empty() ? HEADWARP_MODEL_PLOT_SCRIPT : plot_script;
  if (!std::filesystem::exists(script)) {
    LogWarning("plot script " + script + " not found; figures skipped");
    return Status::Ok();
  }
  // Debian's python3-matplotlib belongs to /usr/bin/python3; another python3 earlier on PATH
  // (pyenv, a virtualenv) may lack it.
  const std::string python =
      std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = python + " '" + script + "' '" + dir.string() + "' 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc != 0) {
    LogWarning("figures not drawn (python3 with matplotlib is needed; '" + cmd + "' exited " +
               std::to_string(rc) + "); the CSV and JSON results are complete");
  }
  return Status::Ok();
}

}  // namespace headwarp::model
