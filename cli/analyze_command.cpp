// headwarp analyze ANSWERS.csv... --key KEY -o DIR: preferences, tests, intervals, figure.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "cli/commands.h"
#include "core/file_util.h"
#include "core/log.h"
#include "study/analysis.h"
#include "study/page_assets.h"
#include "study/subprocess.h"

namespace headwarp::cli {

namespace {

struct AnalyzeArgs {
  std::vector<std::string> answers;
  std::string key;
  std::string out;
  int bootstrap = 2000;
  uint64_t seed = 1;
  int max_failed = -1;
  bool no_plot = false;
};

std::string Percent(double v) {
  if (std::isnan(v)) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f%%", 100 * v);
  return buf;
}

Status RunAnalyze(const AnalyzeArgs& a) {
  HW_ASSIGN_OR_RETURN(const study::StudyKey key, study::ReadKey(a.key));
  std::vector<std::filesystem::path> files(a.answers.begin(), a.answers.end());
  HW_ASSIGN_OR_RETURN(const std::vector<study::Answer> answers, study::ReadAnswers(files));
  study::AnalysisOptions options;
  options.bootstrap_samples = a.bootstrap;
  options.seed = a.seed;
  options.max_failed_attention_checks = a.max_failed;
  auto result = study::Analyze(key, answers, options);
  if (!result.ok()) return result.status().WithContext(a.key);
  HW_RETURN_IF_ERROR(study::WriteAnalysis(*result, a.out));
  for (const auto& p : result->pairings) {
    char p_text[32];
    std::snprintf(p_text, sizeof p_text, "%.3g", p.p_value);
    LogInfo(p.label_a + " vs " + p.label_b + ": " + std::to_string(p.wins_a) + "-" +
            std::to_string(p.wins_b) + (p.ties ? " (" + std::to_string(p.ties) + " ties)" : "") +
            ", " + Percent(p.proportion_a) + " for " + p.label_a + " [" + Percent(p.wilson.lo) +
            ", " + Percent(p.wilson.hi) + "], p = " + p_text);
  }
  for (const auto& p : result->participants) {
    if (p.excluded) {
      LogInfo("excluded " + p.id + ": failed " + std::to_string(p.attention_failed) + " of " +
              std::to_string(p.attention_checks) + " attention checks");
    }
  }
  if (!a.no_plot) {
    // The figure script is embedded in the executable; python3-matplotlib draws it.
    const auto script = std::filesystem::temp_directory_path() /
                        ("headwarp-plot-" + std::to_string(getpid()) + ".py");
    HW_RETURN_IF_ERROR(WriteFileAtomic(script, std::string(study::PlotPreferencesScript())));
    const auto png = std::filesystem::path(a.out) / "preferences.png";
    // Debian's python3-matplotlib belongs to /usr/bin/python3, which another python3 earlier
    // on PATH (pyenv, conda) may not see: HEADWARP_PYTHON first, then the system's, then PATH's.
    std::vector<std::string> pythons;
    if (const char* env = std::getenv("HEADWARP_PYTHON")) pythons.push_back(env);
    pythons.push_back("/usr/bin/python3");
    pythons.push_back("python3");
    Status s;
    for (const auto& py : pythons) {
      s = study::RunProgram({py, script.string(),
                             (std::filesystem::path(a.out) / "summary.json").string(), "-o",
                             png.string()});
      if (s.ok()) break;
    }
    std::error_code ec;
    std::filesystem::remove(script, ec);
    if (!s.ok()) {
      LogWarning("no figure: " + s.ToString() + " (install python3-matplotlib, or --no-plot)");
    }
  }
  LogInfo("wrote " + a.out + "/{pairings.csv, participants.csv, summary.json" +
          (result->have_bradley_terry ? ", bradley_terry.csv" : "") +
          (a.no_plot ? "" : ", preferences.png") + "}");
  return Status::Ok();
}

}  // namespace

void AddAnalyzeCommand(CLI::App& app) {
  static AnalyzeArgs args;
  auto* cmd = app.add_subcommand(
      "analyze",
      "Analyse A/B answers against the study key: counts, proportions, exact binomial tests, "
      "Wilson and bootstrap intervals, side bias, Bradley-Terry, and a Fig. 4-style figure");
  cmd->add_option("ANSWERS", args.answers, "Answer CSV files exported by the test page")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--key", args.key, "The plan's key.json (or key.csv)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("-o,--output", args.out, "Folder for the results")->required();
  cmd->add_option("--bootstrap", args.bootstrap, "Bootstrap resamples of participants")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--seed", args.seed, "Seed of the bootstrap");
  cmd->add_option("--max-failed-attention", args.max_failed,
                  "Attention checks a participant may fail before exclusion (default: the "
                  "study file's max_failed_attention_checks)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--no-plot", args.no_plot, "Do not draw preferences.png");
  cmd->callback([] { SetAction([] { return RunAnalyze(args); }); });
}

}  // namespace headwarp::cli
