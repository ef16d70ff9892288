// The CLI's argument handling as a user meets it (label e2e): every command has --help,
// usage errors exit 1, bad values exit 2 naming what is allowed, and nothing is written.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "tests/common/test_support.h"

namespace headwarp::cli {
namespace {

namespace fs = std::filesystem;
using headwarp::testing::RunCommand;
using headwarp::testing::TempDir;

std::string Cli() { return (headwarp::testing::BinDir() / "cli" / "headwarp").string(); }

// The subcommands listed by `headwarp --help`.
std::vector<std::string> Subcommands() {
  const auto r = RunCommand(Cli() + " --help");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  std::vector<std::string> names;
  const size_t list = r.output.find("Subcommands:");
  if (list == std::string::npos) return names;
  size_t pos = r.output.find('\n', list);
  while (pos != std::string::npos && pos + 1 < r.output.size()) {
    const size_t end = r.output.find('\n', pos + 1);
    const std::string line = r.output.substr(pos + 1, end - pos - 1);
    const size_t first = line.find_first_not_of(' ');
    if (first == 2) names.push_back(line.substr(2, line.find(' ', 2) - 2));
    pos = end;
  }
  return names;
}

TEST(CliArgsTest, EveryCommandHasHelp) {
  const auto names = Subcommands();
  EXPECT_GE(names.size(), 13u);
  for (const std::string& name : names) {
    const auto r = RunCommand(Cli() + " " + name + " --help");
    EXPECT_EQ(r.exit_code, 0) << name << ": " << r.output;
    EXPECT_NE(r.output.find("Usage:"), std::string::npos) << name << ": " << r.output;
  }
}

TEST(CliArgsTest, UsageErrorsExitOne) {
  EXPECT_EQ(RunCommand(Cli()).exit_code, 1);
  EXPECT_EQ(RunCommand(Cli() + " --no-such-flag").exit_code, 1);
  EXPECT_EQ(RunCommand(Cli() + " no-such-command").exit_code, 1);
  const auto missing = RunCommand(Cli() + " synth");
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_NE(missing.output.find("IN is required"), std::string::npos) << missing.output;
}

TEST(CliArgsTest, BadTrainingChoicesAreBadInputNamingTheAllowedValues) {
  TempDir dir;
  const fs::path out = dir / "model.json";
  struct Case {
    std::string option, expect;
  };
  const std::vector<Case> cases = {
      {"--state-selector svm", "use 'gmm', 'logistic' or 'select'"},
      {"--threshold-scope both", "use 'pooled', 'angle' or 'select'"},
      {"--input-model both", "use 'angle', 'pooled' or 'select'"},
      {"--transition hmm", "use 'none', 'markov' or 'select'"},
      {"--thresholds median", "use 'stable_fit', 'fit' or 'hadar'"},
  };
  for (const Case& c : cases) {
    // The choices are checked before the corpus is read, so no corpus is needed.
    const auto r = RunCommand(Cli() + " train " + (dir / "corpus.json").string() + " -o " +
                              out.string() + " " + c.option);
    EXPECT_EQ(r.exit_code, 2) << c.option << ": " << r.output;
    EXPECT_NE(r.output.find(c.expect), std::string::npos) << c.option << ": " << r.output;
    EXPECT_FALSE(fs::exists(out)) << c.option;
  }
}

TEST(CliArgsTest, BadSystemIsBadInput) {
  TempDir dir;
  const auto r = RunCommand(Cli() + " synth " + (dir / "a.wav").string() + " --model m.json -o " +
                            (dir / "c.csv").string() + " --system gru");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--system 'gru' is not available"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "c.csv"));
}

}  // namespace
}  // namespace headwarp::cli
