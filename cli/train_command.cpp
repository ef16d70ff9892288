// headwarp train CORPUS.json -o MODEL.json: features + motion of every corpus item ->
// templates -> training tuples -> the template-warping model (synth/model/template_model.h),
// saved as a versioned JSON model file with its provenance (docs/model.md).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/log.h"
#include "synth/features/extract.h"
#include "synth/model/corpus.h"
#include "synth/model/template_model.h"
#include "synth/motion/templates.h"

namespace headwarp::cli {

// The training choices as typed on the command line; ApplyModelChoices parses them into the
// typed TrainingOptions (bad names are bad input, exit 2, naming the allowed values).
struct ModelChoiceArgs {
  explicit ModelChoiceArgs(const model::TrainingOptions& defaults);
  std::string thresholds, threshold_scope, input_model, transition, state_selector;
};
Status ApplyModelChoices(const ModelChoiceArgs& choices, model::TrainingOptions* options);

namespace {

struct TrainArgs {
  std::string corpus;
  std::string output;
  model::TrainingOptions options;
  ModelChoiceArgs choices{model::TrainingOptions()};
  std::string shape;
  int threads = 2;
  std::string command_line;
};

Status RunTrain(TrainArgs args) {
  const auto t0 = std::chrono::steady_clock::now();
  if (!args.shape.empty()) {
    HW_ASSIGN_OR_RETURN(args.options.shape, motion::ParseTemplateShape(args.shape));
  }
  args.options.threads = args.threads;
  HW_RETURN_IF_ERROR(ApplyModelChoices(args.choices, &args.options));
  HW_RETURN_IF_ERROR(model::ValidateTrainingOptions(args.options));
  features::FeatureOptions fo;
  HW_ASSIGN_OR_RETURN(fo.tracker, features::ParsePitchTracker(args.options.feature_tracker));
  args.options.feature_tracker = std::string(features::PitchTrackerName(fo.tracker));
  HW_ASSIGN_OR_RETURN(const model::Corpus corpus, model::LoadCorpus(args.corpus));
  HW_ASSIGN_OR_RETURN(std::vector<model::LoadedClip> loaded,
                      model::LoadClips(corpus, fo, args.threads));
  const auto t1 = std::chrono::steady_clock::now();
  std::vector<model::TrainingClip> clips;
  model::Provenance prov;
  prov.corpus = args.corpus;
  prov.created_by = args.command_line;
  double seconds = 0;
  for (auto& lc : loaded) {
    seconds += lc.clip.motion.duration_s();
    prov.items.push_back(lc.provenance);
    clips.push_back(std::move(lc.clip));
  }
  HW_ASSIGN_OR_RETURN(model::TemplateModel m, model::TemplateModel::Train(clips, args.options));
  const auto t2 = std::chrono::steady_clock::now();
  m.set_provenance(prov);
  HW_RETURN_IF_ERROR(m.Save(args.output));
  std::fprintf(stderr,
               "trained on %zu clips (%.1f s of motion): thresholds %.3f / %.3f Hz (%s, %s), "
               "transition weight %g (%s); loading %.2f s, fitting %.2f s -> %s\n",
               clips.size(), seconds, m.thresholds().slow_medium_hz, m.thresholds().medium_fast_hz,
               std::string(model::Name(m.options().thresholds)).c_str(),
               std::string(motion::TemplateShapeName(m.shape())).c_str(), m.transition_weight(),
               std::string(model::ChoiceName(m.options().transition)).c_str(),
               std::chrono::duration<double>(t1 - t0).count(),
               std::chrono::duration<double>(t2 - t1).count(), args.output.c_str());
  // ", held-out balanced accuracy: a 51.8 % b 49.9 %", or nothing without scores.
  const auto scores = [](const auto& by_name) {
    std::string text;
    for (const auto& [name, ba] : by_name) {
      // A score below 0 or not finite means nothing was held out (one clip).
      text += " " + std::string(model::Name(name)) + " " +
              (std::isfinite(ba) && ba >= 0 ? std::to_string(100.0 * ba).substr(0, 4) + " %"
                                            : std::string("n/a (needs two or more clips)"));
    }
    return text.empty() ? text : ", held-out balanced accuracy:" + text;
  };
  std::fprintf(stderr, "  threshold scope %s (%s)%s\n",
               std::string(model::Name(m.selected_threshold_scope())).c_str(),
               std::string(model::ChoiceName(m.options().threshold_scope)).c_str(),
               scores(m.threshold_scope_scores()).c_str());
  std::fprintf(stderr, "  state selector %s (%s)%s\n",
               std::string(model::Name(m.selected_state_selector())).c_str(),
               std::string(model::ChoiceName(m.options().state_selector)).c_str(),
               scores(m.state_selector_selection().heldout_balanced_accuracy).c_str());
  for (int a = 0; a < model::kNumAngles; ++a) {
    const char* names[] = {"pitch", "yaw", "roll"};
    if (m.selected_threshold_scope() == model::ThresholdScope::kAngle) {
      std::fprintf(stderr, "  %-5s thresholds %.3f / %.3f Hz\n", names[a],
                   m.angle_thresholds()[a].slow_medium_hz, m.angle_thresholds()[a].medium_fast_hz);
    }
    std::fprintf(stderr, "  %-5s samples slow %lld, medium %lld, fast %lld\n", names[a],
                 static_cast<long long>(m.angle(a).states[0].samples),
                 static_cast<long long>(m.angle(a).states[1].samples),
                 static_cast<long long>(m.angle(a).states[2].samples));
  }
  return Status::Ok();
}

}  // namespace

ModelChoiceArgs::ModelChoiceArgs(const model::TrainingOptions& o)
    : thresholds(model::Name(o.thresholds)),
      threshold_scope(model::ChoiceName(o.threshold_scope)),
      input_model(model::ChoiceName(o.input_model)),
      transition(model::ChoiceName(o.transition)),
      state_selector(model::ChoiceName(o.state_selector)) {}

Status ApplyModelChoices(const ModelChoiceArgs& c, model::TrainingOptions* o) {
  HW_ASSIGN_OR_RETURN(o->thresholds, model::ParseEnum<model::ThresholdMethod>(c.thresholds));
  HW_ASSIGN_OR_RETURN(o->threshold_scope,
                      model::ParseChoice<model::ThresholdScope>(c.threshold_scope));
  HW_ASSIGN_OR_RETURN(o->input_model, model::ParseChoice<model::InputPooling>(c.input_model));
  HW_ASSIGN_OR_RETURN(o->transition, model::ParseChoice<model::Transition>(c.transition));
  HW_ASSIGN_OR_RETURN(o->state_selector,
                      model::ParseChoice<model::StateSelectorKind>(c.state_selector));
  return Status::Ok();
}

void AddModelTrainingOptions(CLI::App& cmd, model::TrainingOptions& o, ModelChoiceArgs& c,
                             std::string& shape) {
  // Every option shows its default in --help.
  const auto option = [&cmd](const char* name, auto& value, const char* help) {
    return cmd.add_option(name, value, help)->capture_default_str();
  };
  option("--seed", o.seed, "Seed of the EM initialisations");
  cmd.add_option(
         "--inputs", o.inputs,
         "Model inputs (comma-separated): prev_log_duration, prev_log_amplitude, "
         "signed_position, other_log_duration, other_log_amplitude, other_phase, "
         "log_energy, d_log_energy, loudness, log_f0, voicing, log_energy_ahead, voicing_ahead")
      ->delimiter(',')
      ->capture_default_str();
  option("--thresholds", c.thresholds,
         "State thresholds: 'stable_fit' (3-component mixture on log frequency, one EM "
         "run from fixed quantiles), 'fit' (the same, best of many starts) or 'hadar'");
  CheckFlag(cmd.add_option("--shape", shape,
                           "Template shape: quarter_cosine (Eq. 18), half_cosine, minimum_jerk "
                           "(default: the motion module's default)"),
            [&shape] {
              return shape.empty() ? Status::Ok() : motion::ParseTemplateShape(shape).status();
            });
  option("--amplitude-components", o.amplitude_components,
         "Mixture components of the amplitude model");
  option("--duration-components", o.duration_components,
         "Mixture components of the duration model");
  option("--input-model", c.input_model,
         "State-selection model p(inputs | state): 'angle' (one per angle), 'pooled' "
         "(over the three angles) or 'select' (the better one by held-out likelihood "
         "over the training clips)");
  option("--input-components", o.input_components,
         "Mixture components of the state-selection model p(inputs | state) (with "
         "--input-model select: the most tried)");
  option("--threshold-scope", c.threshold_scope,
         "State thresholds from all angles' templates ('pooled'), per angle ('angle') or "
         "'select' (the one with the higher held-out balanced accuracy over the "
         "training clips)");
  option("--transition", c.transition,
         "Transition term P(state | previous state) of the state choice: 'none', "
         "'markov' (weight 1) or 'select' (weight 0, 0.5, 1 or 2 by held-out balanced "
         "accuracy over the training clips)");
  option("--state-selector", c.state_selector,
         "State choice at each template change: 'gmm' (generative, p(inputs | state) "
         "with the transition term), 'logistic' (class-weighted multinomial logistic "
         "regression on the inputs, the angle and the previous state) or 'select' (the "
         "one with the higher held-out balanced accuracy over the training clips)");
  option("--logistic-l2", o.logistic_l2,
         "Ridge penalty of the logistic state selector on its standardised slopes");
  option("--shrinkage-samples", o.shrinkage_samples,
         "Pseudo-count of the pooled model that sparse states are shrunk towards");
  CheckFlag(option("--tracker", o.feature_tracker, "F0 tracker for the features: default, acf"),
            [&o] { return features::ParsePitchTracker(o.feature_tracker).status(); });
}

void AddTrainCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "train", "Train the template-warping model on a corpus of audio + motion (corpus.json)");
  static TrainArgs args;
  static std::string shape;
  cmd->add_option("CORPUS", args.corpus, "Corpus file (docs/model.md)")->required();
  cmd->add_option("-o,--output", args.output, "Model file to write (JSON, atomic)")->required();
  cmd->add_option("--threads", args.threads, "Worker threads (results do not depend on it)")
      ->capture_default_str();
  AddModelTrainingOptions(*cmd, args.options, args.choices, shape);
  cmd->callback([cmd] {
    args.shape = shape;
    // The command line as a user would retype it (recorded in the model's provenance).
    std::string line = "headwarp train " + args.corpus + " -o " + args.output;
    for (const CLI::Option* opt : cmd->get_options()) {
      const std::string name = opt->get_name();
      if (opt->count() == 0 || opt->check_name("CORPUS") || opt->check_name("--output") ||
          opt->check_name("--threads") || opt->check_name("--help")) {
        continue;
      }
      line += " " + name;
      std::string vals;
      for (const auto& r : opt->results()) vals += (vals.empty() ? "" : ",") + r;
      line += " " + vals;
    }
    args.command_line = line;
    SetAction([] { return RunTrain(args); });
  });
}

}  // namespace headwarp::cli
