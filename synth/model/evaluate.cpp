#include "synth/model/evaluate.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include <nlohmann/json.hpp>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/log.h"
#include "synth/eval/distributions.h"
#include "synth/gmm/rng.h"
#include "synth/model/parallel.h"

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
    if (s.system != "natural" &&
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
          if (s.system == "natural") nat.push_back(v);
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

Result<EvaluationResult> EvaluateLeaveOneClipOut(const std::vector<TrainingClip>& clips,
                                                 const EvaluationOptions& options) {
  if (clips.size() < 2) {
    return InvalidInput(
        "", "leave-one-clip-out needs at least 2 clips, got " + std::to_string(clips.size()));
  }
  HW_RETURN_IF_ERROR(ValidateTrainingOptions(options.training));
  const int64_t n = static_cast<int64_t>(clips.size());
  struct Fold {
    Status status;
    ConfusionMatrix ml, sampled;
    std::vector<TemplateSample> templates;
    motion::StateThresholds thresholds;
    AngleThresholds angle_thresholds;
    double transition_weight = 0;
    std::string state_selector;
    motion::TemplateShape shape = motion::TemplateShape::kHalfCosine;
    RotationCurve curve;
  };
  std::vector<Fold> folds(n);
  // Folds in parallel; each fold trains single-threaded so the work is spread evenly.
  ParallelFor(n, options.threads, [&](int64_t f) {
    std::vector<TrainingClip> train;
    for (int64_t i = 0; i < n; ++i) {
      if (i != f) train.push_back(clips[i]);
    }
    TrainingOptions to = options.training;
    to.threads = 1;
    auto model = TemplateModel::Train(train, to);
    Fold& fold = folds[f];
    if (!model.ok()) {
      fold.status = model.status().WithContext("fold without " + clips[f].id);
      return;
    }
    fold.thresholds = model->thresholds();
    fold.angle_thresholds = model->angle_thresholds();
    fold.transition_weight = model->transition_weight();
    fold.state_selector = std::string(Name(model->selected_state_selector()));
    fold.shape = model->shape();
    const ClipEvents ce = ExtractEvents(clips[f], model->inputs(), model->shape(),
                                        model->options().segmentation, model->angle_thresholds());
    gmm::Rng rng(gmm::Rng::DeriveSeed(options.synthesis_seed, static_cast<uint64_t>(f)));
    for (const ChangeEvent& e : ce.events) {
      const int truth = static_cast<int>(e.state);
      fold.ml.Add(truth, static_cast<int>(model->MostLikelyState(e.angle, e.prev_state, e.inputs)));
      const auto p = model->StatePosterior(e.angle, e.prev_state, e.inputs);
      fold.sampled.Add(truth, rng.Categorical(Eigen::Map<const Eigen::VectorXd>(p.data(), 3)));
    }
    SynthesisOptions so;
    so.seed = gmm::Rng::DeriveSeed(options.synthesis_seed, 1000 + static_cast<uint64_t>(f));
    auto curve = model->Synthesize(clips[f].features, so);
    if (!curve.ok()) {
      fold.status = curve.status().WithContext("synthesising " + clips[f].id);
      return;
    }
    fold.templates = CurveTemplates(clips[f].motion, "natural", clips[f].id, model->shape(),
                                    model->options().segmentation, model->angle_thresholds());
    auto synth = CurveTemplates(*curve, "template", clips[f].id, model->shape(),
                                model->options().segmentation, model->angle_thresholds());
    fold.templates.insert(fold.templates.end(), synth.begin(), synth.end());
    fold.curve = std::move(*curve);
  });
  EvaluationResult r;
  for (int64_t f = 0; f < n; ++f) {
    if (!folds[f].status.ok()) return folds[f].status;
    r.clips.push_back(clips[f].id);
    r.fold_most_likely.push_back(folds[f].ml);
    r.fold_sampled.push_back(folds[f].sampled);
    r.most_likely.Add(folds[f].ml);
    r.sampled.Add(folds[f].sampled);
    r.templates.insert(r.templates.end(), folds[f].templates.begin(), folds[f].templates.end());
    r.fold_thresholds.push_back(folds[f].thresholds);
    r.fold_angle_thresholds.push_back(folds[f].angle_thresholds);
    r.fold_transition_weights.push_back(folds[f].transition_weight);
    r.fold_state_selectors.push_back(folds[f].state_selector);
    r.shape = folds[f].shape;
    r.fold_curves.push_back(std::move(folds[f].curve));
  }
  r.distances = CompareDistributions(r.templates, options.histogram_bins);
  return r;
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
  j["evaluation"] = "leave-one-clip-out";
  j["clips"] = r.clips;
  j["template_shape"] = std::string(motion::TemplateShapeName(r.shape));
  j["most_likely"] = ConfusionJson(r.most_likely);
  j["sampled"] = ConfusionJson(r.sampled);
  nlohmann::json folds = nlohmann::json::array();
  for (size_t f = 0; f < r.clips.size(); ++f) {
    folds.push_back({{"held_out", r.clips[f]},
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
