// The logistic state selector (StateSelectorKind::kLogistic): a class-weighted (balanced)
// multinomial logistic regression p_w(s | x) on x = SelectorFeatures(angle, s_prev, u)
// (synth/model/logistic.h, ridge TrainingOptions::logistic_l2). With balanced class weights
// p_w is the posterior under equal state proportions, so argmax p_w is the balanced-accuracy
// decision, and the posterior under the training proportions is p(s | x) ∝ p_w(s | x)
// prior_pooled(s).
#include <cmath>
#include <optional>

#include "synth/model/fitting.h"
#include "synth/model/state_selector.h"

namespace headwarp::model {
namespace {

// The regression fitted on the events `idx`, with balanced class weights over all angles.
Result<LogisticRegression> FitRegression(const std::vector<ChangeEvent>& events,
                                         const std::vector<int>& idx,
                                         const TrainingOptions& options) {
  const int dims = static_cast<int>(events[idx.front()].inputs.size()) + 2 * kNumAngles;
  Eigen::MatrixXd x(static_cast<int>(idx.size()), dims);
  std::vector<int> y(idx.size());
  for (int k = 0; k < static_cast<int>(idx.size()); ++k) {
    const ChangeEvent& e = events[idx[k]];
    x.row(k) = SelectorFeatures(e.angle, e.prev_state, e.inputs).transpose();
    y[k] = static_cast<int>(e.state);
  }
  LogisticOptions lo;
  lo.l2 = options.logistic_l2;
  return LogisticRegression::Fit(x, y, kNumStates, lo);
}

class LogisticSelector final : public StateSelector {
 public:
  StateSelectorKind kind() const override { return StateSelectorKind::kLogistic; }

  Result<double> HeldoutBalancedAccuracy(const SelectorTrainingSet& set) const override {
    Confusion counts{};
    for (int held = 0; held < set.num_clips; ++held) {
      std::vector<int> train, test;
      SplitHeldOut(set.clip_of, held, &train, &test);
      if (test.empty() || train.empty()) continue;
      HW_ASSIGN_OR_RETURN(const LogisticRegression lr,
                          FitRegression(set.events, train, set.options));
      for (int i : test) {
        const ChangeEvent& e = set.events[i];
        const Eigen::VectorXd lp =
            lr.LogPosterior(SelectorFeatures(e.angle, e.prev_state, e.inputs));
        int arg = 0;
        lp.maxCoeff(&arg);
        ++counts[static_cast<int>(e.state)][arg];
      }
    }
    return BalancedAccuracyOf(counts);
  }

  Status Fit(const SelectorTrainingSet& set) override {
    std::vector<int> all(set.events.size());
    for (int i = 0; i < static_cast<int>(all.size()); ++i) all[i] = i;
    HW_ASSIGN_OR_RETURN(regression_, FitRegression(set.events, all, set.options));
    return Status::Ok();
  }

  StateScores DecisionScores(const TemplateModel& /*model*/, int angle, int prev_state,
                             const Eigen::VectorXd& u) const override {
    HW_CHECK(regression_.has_value());
    const Eigen::VectorXd lp = regression_->LogPosterior(SelectorFeatures(angle, prev_state, u));
    return {lp[0], lp[1], lp[2]};
  }

  StateScores LogPosterior(const TemplateModel& model, int angle, int prev_state,
                           const Eigen::VectorXd& u) const override {
    StateScores lp = DecisionScores(model, angle, prev_state, u);
    const StateScores pooled = model.PooledStatePrior();
    for (int s = 0; s < kNumStates; ++s) lp[s] += std::log(pooled[s]);
    return lp;
  }

  bool has_own_parameters() const override { return true; }

  nlohmann::json ParametersJson() const override {
    HW_CHECK(regression_.has_value());
    nlohmann::json coefficients = nlohmann::json::array();
    for (int k = 0; k < regression_->num_classes(); ++k) {
      coefficients.push_back(VecJson(regression_->coefficients().row(k)));
    }
    return {{"features",
             "inputs, angle one-hot (pitch, yaw, roll), previous-state "
             "one-hot (slow, medium, fast; all 0 when unknown)"},
            {"feature_mean", VecJson(regression_->feature_mean())},
            {"feature_sd", VecJson(regression_->feature_sd())},
            {"coefficients", coefficients}};  // [state][intercept, slopes...]
  }

  Status LoadParameters(const nlohmann::json& lj, ModelJsonReader& r, const std::string& lp,
                        int u_dims) override {
    const int dims = u_dims + 2 * kNumAngles;
    HW_RETURN_IF_ERROR(r.Keys(lj, lp, {"features", "feature_mean", "feature_sd", "coefficients"}));
    HW_ASSIGN_OR_RETURN(const nlohmann::json* mj, r.Field(lj, "feature_mean", lp));
    HW_ASSIGN_OR_RETURN(Eigen::VectorXd mean, r.Vector(*mj, lp + ".feature_mean", dims));
    HW_ASSIGN_OR_RETURN(const nlohmann::json* sdj, r.Field(lj, "feature_sd", lp));
    HW_ASSIGN_OR_RETURN(Eigen::VectorXd sd, r.Vector(*sdj, lp + ".feature_sd", dims));
    HW_ASSIGN_OR_RETURN(const nlohmann::json* cj, r.Field(lj, "coefficients", lp));
    if (!cj->is_array() || cj->size() != kNumStates) {
      return r.Bad(lp + ".coefficients", "must have one row per state (3)");
    }
    Eigen::MatrixXd coefficients(kNumStates, dims + 1);
    for (int k = 0; k < kNumStates; ++k) {
      HW_ASSIGN_OR_RETURN(
          Eigen::VectorXd row,
          r.Vector((*cj)[k], lp + ".coefficients[" + std::to_string(k) + "]", dims + 1));
      coefficients.row(k) = row.transpose();
    }
    auto lr = LogisticRegression::Create(std::move(mean), std::move(sd), std::move(coefficients));
    if (!lr.ok()) return r.Bad(lp, lr.status().message());
    regression_ = std::move(*lr);
    return Status::Ok();
  }

  const LogisticRegression& regression() const { return *regression_; }

 private:
  std::optional<LogisticRegression> regression_;
};

}  // namespace

std::unique_ptr<StateSelector> MakeLogisticSelector() {
  return std::make_unique<LogisticSelector>();
}

const LogisticRegression* LogisticSelectorRegression(const StateSelector& selector) {
  const auto* logistic = dynamic_cast<const LogisticSelector*>(&selector);
  return logistic != nullptr ? &logistic->regression() : nullptr;
}

}  // namespace headwarp::model
