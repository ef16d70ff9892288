// The choices of template-model training (TemplateModel::Train), typed. Each choice that the
// trainer can also make itself is a Choice<E>: either fixed by the user or "select", i.e.
// chosen by a held-out score in a leave-one-clip-out over the TRAINING clips
// (synth/model/heldout.h). Every enum has one table of names (NamesOf), used by the CLI,
// the model file and the error messages alike:
//
//   TrainingOptions o;                                  // the defaults: every choice "select"
//   o.transition = Transition::kMarkov;                 // fix one
//   HW_ASSIGN_OR_RETURN(o.state_selector,
//                       ParseChoice<StateSelectorKind>("logistic"));  // from text
//   ChoiceName(o.threshold_scope) == "select";
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "core/check.h"
#include "core/status.h"
#include "synth/motion/states.h"
#include "synth/motion/templates.h"

namespace headwarp::model {

inline constexpr int kNumAngles = 3;  // rotation-vector components: 0 pitch, 1 yaw, 2 roll
inline constexpr int kNumStates = 3;  // motion::MotionState slow, medium, fast

// How the state thresholds on the template frequency are found.
enum class ThresholdMethod {
  // 3-component mixture on log frequency (motion::FitStateThresholds) of the training
  // templates, one EM run from the 1/6, 1/2, 5/6 quantiles (MixtureStart::kQuantiles: moves
  // continuously with the data, so leave-one-clip-out folds share one definition).
  kStableFit,
  // The same mixture, best of many starts (MixtureStart::kGrid; on the real data it jumps
  // between two optima of nearly equal likelihood from fold to fold).
  kFit,
  kHadar,  // Hadar et al.'s bands (1.85 / 3.65 Hz)
};

// Which templates the thresholds are fitted on.
enum class ThresholdScope {
  kPooled,  // one pair from the templates of all three angles (the paper's Fig. 2)
  kAngle,   // each angle's own pair from its own templates (pitch, yaw and roll differ)
};

// The state-selection model p(u | s) of one state.
enum class InputPooling {
  kAngle,   // one GMM per angle, shrunk towards the pooled Gaussian of the state
  kPooled,  // one GMM over the events of all three angles
};

// The transition term of the GMM selector's state choice (template_model.h), weight w.
enum class Transition {
  kNone,    // w = 0: p(s | u) ∝ prior_s p(u | s) only
  kMarkov,  // w = 1: the input-output Markov model
};

// The state selector (synth/model/state_selector.h; one class per selector).
enum class StateSelectorKind {
  kGmm,       // generative: p(s | s_prev, u) ∝ prior_s (P(s | s_prev) / prior_s)^w p(u | s)
  kLogistic,  // class-weighted multinomial logistic regression on SelectorFeatures
};

// The names of an enum, in declaration order (the order candidates are tried in "select"),
// and what the enum is called in messages. One table per enum, found by overload.
template <size_t N>
struct EnumNames {
  std::string_view what;
  std::array<std::string_view, N> names;
};
constexpr EnumNames<3> NamesOf(ThresholdMethod) {
  return {"threshold method", {"stable_fit", "fit", "hadar"}};
}
constexpr EnumNames<2> NamesOf(ThresholdScope) { return {"threshold scope", {"pooled", "angle"}}; }
constexpr EnumNames<2> NamesOf(InputPooling) { return {"input model", {"angle", "pooled"}}; }
constexpr EnumNames<2> NamesOf(Transition) { return {"transition term", {"none", "markov"}}; }
constexpr EnumNames<2> NamesOf(StateSelectorKind) {
  return {"state selector", {"gmm", "logistic"}};
}

// Every value of E in declaration order.
template <typename E>
constexpr auto AllValues() {
  std::array<E, NamesOf(E{}).names.size()> all{};
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<E>(i);
  return all;
}

template <typename E>
std::string_view Name(E value) {
  const auto i = static_cast<size_t>(value);
  HW_CHECK(i < NamesOf(E{}).names.size()) << NamesOf(E{}).what << " " << i;
  return NamesOf(E{}).names[i];
}

// "use 'a', 'b' or 'c'" (with `extra` appended as the last alternative when given).
template <typename E>
std::string UseOneOf(std::string_view extra = {}) {
  const auto table = NamesOf(E{});  // one object: begin and end of the same array
  std::vector<std::string_view> names(table.names.begin(), table.names.end());
  if (!extra.empty()) names.push_back(extra);
  std::string text = "use ";
  for (size_t i = 0; i < names.size(); ++i) {
    if (i > 0) text += i + 1 == names.size() ? " or " : ", ";
    text += "'" + std::string(names[i]) + "'";
  }
  return text;
}

template <typename E>
Result<E> ParseEnum(std::string_view text) {
  for (E value : AllValues<E>()) {
    if (Name(value) == text) return value;
  }
  return InvalidInput("",
                      "unknown " + std::string(NamesOf(E{}).what) + " '" + std::string(text) + "'",
                      UseOneOf<E>());
}

inline constexpr std::string_view kSelectName = "select";

// A training choice: a fixed value, or "select" (chosen by held-out score over the training
// clips). Implicit from E, so `options.transition = Transition::kNone` reads as it means.
template <typename E>
class Choice {
 public:
  static constexpr Choice Select() { return Choice(); }
  constexpr Choice(E value) : fixed_(value) {}  // NOLINT(google-explicit-constructor)

  bool is_select() const { return !fixed_.has_value(); }
  bool is(E value) const { return fixed_ == value; }  // false for "select"
  E fixed() const {
    HW_CHECK(fixed_.has_value()) << NamesOf(E{}).what << " is 'select', not fixed";
    return *fixed_;
  }
  // The fixed value, or `fallback` for "select" (what training uses when there are too few
  // training clips to select).
  E value_or(E fallback) const { return fixed_.value_or(fallback); }
  bool operator==(const Choice&) const = default;

 private:
  constexpr Choice() = default;
  std::optional<E> fixed_;
};

template <typename E>
std::string_view ChoiceName(const Choice<E>& choice) {
  return choice.is_select() ? kSelectName : Name(choice.fixed());
}

template <typename E>
Result<Choice<E>> ParseChoice(std::string_view text) {
  if (text == kSelectName) return Choice<E>::Select();
  for (E value : AllValues<E>()) {
    if (Name(value) == text) return Choice<E>(value);
  }
  return InvalidInput("",
                      "unknown " + std::string(NamesOf(E{}).what) + " '" + std::string(text) + "'",
                      UseOneOf<E>(kSelectName));
}

// The names of the inputs a model can condition on (TrainingOptions::inputs):
//   "prev_log_duration", "prev_log_amplitude"  the template of the same angle that just ended
//   "signed_position"                          direction of the new move x its start value (rad)
//   "other_log_duration", "other_log_amplitude" the current templates of the other two angles
//                                              (two values each, in angle order)
//   "other_phase"                              elapsed fraction of the other angles' templates
//   "log_energy", "d_log_energy", "loudness"   smoothed (13-frame) channels, z-scored per clip
//   "log_f0"                                   log F0 interpolated through unvoiced, z-scored
//   "voicing"                                  voicing probability (raw, [0, 1])
//   "log_energy_ahead", "voicing_ahead"        mean z-scored smoothed log-energy and voiced
//                                              fraction over the 0.5 s from the change on
//                                              (the paper's "window X_s around tau_s",
//                                              Eq. 14)
const std::vector<std::string>& KnownInputNames();
std::vector<std::string> DefaultInputs();
// Values an input contributes to u (2 for the "other_*" inputs, else 1).
int InputWidth(const std::string& name);
int InputDims(const std::vector<std::string>& inputs);

struct TrainingOptions {
  std::optional<motion::TemplateShape> shape;  // empty: motion::DefaultTemplateShape()
  motion::SegmentationOptions segmentation;
  ThresholdMethod thresholds = ThresholdMethod::kStableFit;
  // "select": a model is trained with each scope, and the one with the higher held-out
  // balanced accuracy of its state selector is kept (ties: pooled).
  Choice<ThresholdScope> threshold_scope = Choice<ThresholdScope>::Select();
  std::vector<std::string> inputs = DefaultInputs();
  int duration_components = 1;   // the paper's duration model
  int amplitude_components = 3;  // the paper's amplitude model
  // The state-selection model p(u | s), per state, with `input_components` components;
  // "select": the candidate among {angle, pooled} x {1 .. input_components} components with
  // the highest held-out log-likelihood log p(u | s) (InputModelSelection records the
  // scores). With fewer than 2 training clips: "angle" with `input_components`.
  Choice<InputPooling> input_model = Choice<InputPooling>::Select();
  int input_components = 3;
  // "select": w from kTransitionWeights with the highest held-out balanced accuracy of the
  // most likely state (input models refitted per held-out clip with the chosen pooling and
  // components; TransitionSelection records the scores). With fewer than 2 clips: "markov".
  Choice<Transition> transition = Choice<Transition>::Select();
  // "select": the selector with the higher held-out balanced accuracy of the most likely
  // state (gmm: its best allowed transition weight's score; ties: the earlier in
  // StateSelectorKind). With fewer than 2 clips: "gmm".
  Choice<StateSelectorKind> state_selector = Choice<StateSelectorKind>::Select();
  double logistic_l2 = 1.0;  // ridge on the standardised slopes, in units of samples
  // Pseudo-count of the pooled model in the shrinkage (template_model.h, stage 4).
  double shrinkage_samples = 20.0;
  // A mixture component needs about this many samples; fewer samples use fewer components.
  int min_samples_per_component = 25;
  double covariance_floor_relative = 1e-2;
  uint64_t seed = 1;
  int threads = 1;  // GMM fits run in parallel; the result does not depend on this
  // The F0 tracker the features were extracted with (features::PitchTrackerName); synthesis
  // must extract its input features the same way. Recorded in the model file.
  std::string feature_tracker = "default";
};

Status ValidateTrainingOptions(const TrainingOptions& options);

}  // namespace headwarp::model
