// headwarp evaluate CORPUS.json --model M -o DIR: leave-one-clip-out objective evaluation of
// the template model with M's training options (paper §3.2): the Table-1 state confusion
// matrix with recall and balanced accuracy, and Fig.-3 distributions of template frequency and
// amplitude against natural motion with Wasserstein / Jensen-Shannon distances; CSV, JSON
// and PNG figures in DIR (synth/model/evaluate.h).
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "synth/model/corpus.h"
#include "synth/model/evaluate.h"
#include "synth/model/template_model.h"

namespace headwarp::cli {
namespace {

struct EvaluateArgs {
  std::string corpus;
  std::string model;
  std::string output;
  uint64_t seed = 1;
  int threads = 2;
  std::string plot_script;
};

Status RunEvaluate(const EvaluateArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  HW_ASSIGN_OR_RETURN(const model::TemplateModel m, model::TemplateModel::Load(a.model));
  features::FeatureOptions fo;
  HW_ASSIGN_OR_RETURN(fo.tracker, features::ParsePitchTracker(m.options().feature_tracker));
  HW_ASSIGN_OR_RETURN(const model::Corpus corpus, model::LoadCorpus(a.corpus));
  HW_ASSIGN_OR_RETURN(std::vector<model::LoadedClip> loaded,
                      model::LoadClips(corpus, fo, a.threads));
  std::vector<model::TrainingClip> clips;
  for (auto& lc : loaded) clips.push_back(std::move(lc.clip));
  model::EvaluationOptions eo;
  eo.training = m.options();
  eo.synthesis_seed = a.seed;
  eo.threads = a.threads;
  HW_ASSIGN_OR_RETURN(const model::EvaluationResult r, model::EvaluateLeaveOneClipOut(clips, eo));
  HW_RETURN_IF_ERROR(model::WriteEvaluation(r, a.output, a.plot_script));
  const auto t1 = std::chrono::steady_clock::now();
  auto print_matrix = [](const char* title, const model::ConfusionMatrix& c) {
    std::printf("%s (rows true, columns predicted)\n         slow  medium    fast   recall\n",
                title);
    const char* names[] = {"slow", "medium", "fast"};
    for (int t = 0; t < 3; ++t) {
      std::printf("%-6s %6lld  %6lld  %6lld   %5.1f %%\n", names[t],
                  static_cast<long long>(c.counts[t][0]), static_cast<long long>(c.counts[t][1]),
                  static_cast<long long>(c.counts[t][2]), 100.0 * c.Recall(t));
    }
    std::printf("balanced accuracy %.1f %%, accuracy %.1f %%\n\n", 100.0 * c.BalancedAccuracy(),
                100.0 * c.Accuracy());
  };
  print_matrix("state confusion, most likely state", r.most_likely);
  print_matrix("state confusion, sampled state (as in synthesis)", r.sampled);
  std::printf("distributions (template vs natural, held-out clips pooled)\n");
  const char* angle_names[] = {"pitch", "yaw", "roll", "all"};
  for (const auto& d : r.distances) {
    std::printf("  %-9s %-5s %-13s W1 %8.4f  JS %.4f bits  (n %lld vs %lld)\n", d.system.c_str(),
                angle_names[d.angle], d.measure.c_str(), d.wasserstein, d.jensen_shannon_bits,
                static_cast<long long>(d.system_count), static_cast<long long>(d.natural_count));
  }
  std::fprintf(stderr, "evaluated %zu folds in %.1f s -> %s\n", r.clips.size(),
               std::chrono::duration<double>(t1 - t0).count(), a.output.c_str());
  return Status::Ok();
}

}  // namespace

void AddEvaluateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "evaluate",
      "Leave-one-clip-out objective evaluation: state confusion (Table 1) and template "
      "frequency / amplitude distributions (Fig. 3)");
  static EvaluateArgs args;
  cmd->add_option("CORPUS", args.corpus, "Corpus file (docs/model.md)")->required();
  cmd->add_option("--model", args.model, "Model whose training options are used for every fold")
      ->required();
  cmd->add_option("-o,--output", args.output, "Output directory")->required();
  cmd->add_option("--seed", args.seed, "Seed of synthesis and state sampling")
      ->capture_default_str();
  cmd->add_option("--threads", args.threads, "Folds in parallel (results do not depend on it)")
      ->capture_default_str();
  cmd->add_option("--plot-script", args.plot_script,
                  "Figure script (default: synth/model/plot_evaluation.py of this source tree)");
  cmd->callback([] { SetAction([] { return RunEvaluate(args); }); });
}

}  // namespace headwarp::cli
