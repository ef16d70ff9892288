// Real data (../shared/data): the committed corpus trains, synthesises and evaluates through
// the CLI. Labelled data + e2e.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "core/csv.h"
#include "synth/model/corpus.h"
#include "synth/model/template_model.h"
#include "tests/common/test_support.h"

namespace headwarp::model {
namespace {

using namespace headwarp::testing;  // the shared test helpers (test_support.h)

TEST(ModelDataTest, TrainSynthEvaluateOnTheSharedCorpus) {
  HW_REQUIRE_DATA("mocap_speech_beat2/2_scott_0_1_1.npz");
  HW_REQUIRE_DATA("talking_head_pose_styletalk/pose_csv/Obama_clip1.csv");
  TempDir tmp;
  const std::string cli = (BinDir() / "cli/headwarp").string();
  const std::string corpus = (SourceDir() / "models/corpus_shared.json").string();
  const std::string model = (tmp / "m.json").string();
  auto train = RunCommand(cli + " train " + corpus + " -o " + model);
  ASSERT_EQ(train.exit_code, 0) << train.output;
  auto m = TemplateModel::Load(model);
  ASSERT_TRUE(m.ok()) << m.status().ToString();
  EXPECT_EQ(m->provenance().items.size(), 11u);
  for (const auto& item : m->provenance().items) EXPECT_EQ(item.audio_sha256.size(), 64u);
  for (int a = 0; a < kNumAngles; ++a) {
    for (int s = 0; s < kNumStates; ++s) EXPECT_GT(m->angle(a).states[s].samples, 0);
  }
  // The same training twice gives the same file.
  const std::string model2 = (tmp / "m2.json").string();
  ASSERT_EQ(RunCommand(cli + " train " + corpus + " -o " + model2 + " --threads 1").exit_code, 0);
  std::ifstream f1(model), f2(model2);
  std::stringstream s1, s2;
  s1 << f1.rdbuf();
  s2 << f2.rdbuf();
  // Only the recorded command line (created_by: another output name) may differ.
  auto without_created_by = [](std::string t) {
    const size_t a = t.find("\"created_by\"");
    const size_t b = t.find('\n', a);
    if (a != std::string::npos) t.erase(a, b - a);
    return t;
  };
  EXPECT_GT(s1.str().size(), 1000u);
  EXPECT_EQ(without_created_by(s1.str()), without_created_by(s2.str()));

  const std::string wav =
      headwarp::testing::DataPath("talking_head_pose_styletalk/wav/Obama_clip1.wav").string();
  const std::string out = (tmp / "c.csv").string();
  auto synth = RunCommand(cli + " synth " + wav + " --model " + model + " --seed 3 -o " + out);
  ASSERT_EQ(synth.exit_code, 0) << synth.output;
  auto table = ReadCsv(out);
  ASSERT_TRUE(table.ok()) << table.status().ToString();
  EXPECT_NEAR(static_cast<double>(table->rows.size()), 2000.0, 5.0);  // 20 s at 100 Hz
  // The shipped default model loads and synthesises.
  const std::string def = (SourceDir() / "models/default.json").string();
  auto synth_def = RunCommand(cli + " synth " + wav + " --model " + def + " -o " + out);
  EXPECT_EQ(synth_def.exit_code, 0) << synth_def.output;
  // Bad input: a missing model, exit 2 and nothing written.
  const std::string out2 = (tmp / "none.csv").string();
  auto bad = RunCommand(cli + " synth " + wav + " --model " + (tmp / "nope.json").string() +
                        " -o " + out2);
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(out2));

  auto ev = RunCommand(cli + " evaluate " + corpus + " --model " + model + " -o " +
                       (tmp / "eval").string());
  ASSERT_EQ(ev.exit_code, 0) << ev.output;
  EXPECT_TRUE(std::filesystem::exists(tmp / "eval/summary.json"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "eval/confusion_most_likely.csv"));
  EXPECT_TRUE(std::filesystem::exists(tmp / "eval/divergences.csv"));
}

}  // namespace
}  // namespace headwarp::model
