// headwarp analyze ANSWERS.csv... --key KEY -o DIR: preferences, tests, intervals, figure.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "cli/commands.h"
#include "core/file_util.h"
#include "core/interrupt.h"
#include "core/limits.h"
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
  if (a.bootstrap < 0) return InvalidInput("", "--bootstrap must be >= 0 (0: no bootstrap)");
  HW_RETURN_IF_ERROR(CheckCap("", "--bootstrap", a.bootstrap, limits::kMaxBootstrapSamples));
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
    // Drawn into preferences.png.part and renamed once it is a complete PNG (its last chunk
    // is IEND): a full disk never leaves a truncated figure under the final name.
    const auto part = PartPath(png);
    RegisterPartFile(part);
    Status s;
    std::string write_failure;  // a python that ran matplotlib but could not write the file
    for (const auto& py : pythons) {
      s = study::RunProgram({py, script.string(),
                             (std::filesystem::path(a.out) / "summary.json").string(), "-o",
                             part.string()});
      if (s.ok()) break;
      if (write_failure.empty() && s.message().find("[Errno ") != std::string::npos) {
        write_failure = s.message();
      }
    }
    std::error_code part_ec;
    const bool part_written = std::filesystem::exists(part, part_ec);
    const auto bytes = part_written ? ReadFile(part) : Result<std::string>(NotFound("", ""));
    static constexpr std::string_view kIend("IEND\xae\x42\x60\x82", 8);
    const bool complete = bytes.ok() && bytes->size() > 8 &&
                          std::string_view(*bytes).substr(bytes->size() - 8) == kIend;
    if (complete) {
      std::filesystem::rename(part, png, part_ec);
      if (part_ec) s = IoError(png.string(), "cannot rename the figure: " + part_ec.message());
    }
    std::filesystem::remove(part, part_ec);
    UnregisterPartFile(part);
    if ((part_written && !complete) || (!complete && !write_failure.empty())) {
      std::filesystem::remove(script, part_ec);
      return IoError(png.string(), "the figure could not be written completely",
                     "is the disk full? nothing was written under this name");
    }
    std::error_code ec;
    std::filesystem::remove(script, ec);
    if (!s.ok()) {
      LogWarning("no figure: " + s.ToString() + " (install python3-matplotlib, or --no-plot)");
    }
  }
  LogInfo("wrote " + a.out + "/{pairings.csv, participants.csv, summary.json" +
          (result->have_bradley_terry ? ", bradley_terry.csv" : "") +
          (std::filesystem::exists(std::filesystem::path(a.out) / "preferences.png")
               ? ", preferences.png"
               : "") +
          "}");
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
