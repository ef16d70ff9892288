// Real data (../shared/data) through the CLI: `headwarp evaluate` puts every system side by
// side on a small corpus of StyleTalk clips, frame-wise synthesis covers real speech, and
// `evaluate-motion` measures given curves. Labelled data + e2e.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "core/csv.h"
#include "core/rotation.h"
#include "tests/common/test_support.h"

namespace headwarp::eval {
namespace {

using namespace headwarp::testing;  // the shared test helpers (test_support.h)

const char* const kClips[] = {"feifeili_clip1", "feifeili_clip2_short", "feifeili_clip3",
                              "KristiNoem"};

std::string Cli() { return (BinDir() / "cli/headwarp").string(); }
std::string ModelPath(const char* name) { return (SourceDir() / "models" / name).string(); }

// A corpus of four StyleTalk clips (absolute paths; options as models/corpus_shared.json).
std::string WriteSmallCorpus(const TempDir& tmp) {
  std::ostringstream s;
  s << R"({"format": "headwarp-corpus", "version": 1, "name": "small", "items": [)";
  for (size_t i = 0; i < std::size(kClips); ++i) {
    const std::string c = kClips[i];
    s << (i ? "," : "") << R"({"id": ")" << c << R"(", "audio": ")"
      << DataPath("talking_head_pose_styletalk/wav/" + c + ".wav").string() << R"(", "motion": ")"
      << DataPath("talking_head_pose_styletalk/pose_csv/" + c + ".csv").string()
      << R"(", "motion_options": {"euler_order": "ZYX", "lowpass": true,)"
      << R"( "lowpass_cutoff_hz": 8.0}})";
  }
  s << "]}\n";
  const std::string path = (tmp / "corpus.json").string();
  headwarp::testing::WriteText(path, s.str());
  return path;
}

double Number(const CsvTable& t, size_t row, const std::string& column) {
  for (size_t c = 0; c < t.header.size(); ++c) {
    if (t.header[c] == column) return std::stod(t.rows[row][c]);
  }
  ADD_FAILURE() << "no column " << column;
  return NAN;
}

TEST(EvaluateCliTest, EverySystemSideBySideOnASmallCorpus) {
  HW_REQUIRE_DATA("talking_head_pose_styletalk/pose_csv/KristiNoem.csv");
  TempDir tmp;
  const std::string corpus = WriteSmallCorpus(tmp);
  const std::string out = (tmp / "eval").string();
  const auto run =
      RunCommand(Cli() + " evaluate " + corpus + " --model " + ModelPath("default.json") +
                 " --baseline-model " + ModelPath("framewise.json") + " --le2012-model " +
                 ModelPath("le2012.json") + " -o " + out);
  ASSERT_EQ(run.exit_code, 0) << run.output;
  for (const char* name : {"natural", "template", "framewise", "le2012", "beat consistency"}) {
    EXPECT_NE(run.output.find(name), std::string::npos) << name << "\n" << run.output;
  }
  auto t = ReadCsv(std::filesystem::path(out) / "systems.csv");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_EQ(t->rows.size(), 4u);
  const char* systems[] = {"natural", "template", "framewise", "le2012"};
  for (size_t r = 0; r < 4; ++r) {
    EXPECT_EQ(t->rows[r][0], systems[r]);
    // The held-out clips' motion, every system covering the same audio (~50 s).
    EXPECT_NEAR(Number(*t, r, "seconds"), Number(*t, 0, "seconds"), 1.0) << systems[r];
    for (const char* m : {"speed_deg_s_p50", "acceleration_deg_s2_p50", "jerk_deg_s3_p50"}) {
      const double v = Number(*t, r, m);
      EXPECT_TRUE(std::isfinite(v) && v > 0.0) << systems[r] << " " << m << " " << v;
      // Head motion, not noise: medians below 200 deg/s, 20000 deg/s^2, 10^6 deg/s^3.
      EXPECT_LT(v, std::string(m).starts_with("speed") ? 200.0
                   : std::string(m).starts_with("acc") ? 2e4
                                                       : 1e6)
          << systems[r] << " " << m;
    }
    const double bc = Number(*t, r, "beat_consistency");
    EXPECT_TRUE(bc >= 0.0 && bc <= 1.0) << systems[r] << " " << bc;
    const double js = Number(*t, r, "speed_deg_s_js_bits");
    EXPECT_TRUE(js >= 0.0 && js <= 1.0) << systems[r] << " " << js;
  }
  EXPECT_EQ(Number(*t, 0, "speed_deg_s_w1"), 0.0);  // natural against itself
  EXPECT_GT(Number(*t, 0, "templates"), 20.0);
  EXPECT_GT(Number(*t, 1, "templates"), 20.0);
  for (size_t r = 1; r < 4; ++r) EXPECT_GT(Number(*t, r, "speed_deg_s_w1"), 0.0) << systems[r];
  // The template model's Table 1 and Fig. 3 files, with every system's templates.
  for (const char* f : {"confusion_most_likely.csv", "summary.json", "divergences.csv",
                        "templates.csv", "systems.json", "samples.csv", "beats.csv"}) {
    EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(out) / f)) << f;
  }
  auto beats = ReadCsv(std::filesystem::path(out) / "beats.csv");
  ASSERT_TRUE(beats.ok());
  EXPECT_EQ(beats->rows.size(), 4u * std::size(kClips));
  std::ifstream templates(std::filesystem::path(out) / "templates.csv");
  std::stringstream ts;
  ts << templates.rdbuf();
  EXPECT_NE(ts.str().find("\nle2012,"), std::string::npos);
}

// `synth` without --model uses the system's shipped model: the same curve as naming it.
TEST(EvaluateCliTest, SynthDefaultsToTheShippedModels) {
  TempDir tmp;
  const std::string wav = (tmp / "speech.wav").string();
  ASSERT_EQ(
      RunCommand("espeak-ng -s 160 -w " + wav + " 'a short sentence for the models'").exit_code, 0);
  for (const auto& [system, model] :
       {std::pair{"template", "default.json"}, std::pair{"framewise", "framewise.json"}}) {
    const std::string named = (tmp / (std::string(system) + "_named.csv")).string();
    const std::string implicit = (tmp / (std::string(system) + "_implicit.csv")).string();
    auto r = RunCommand(Cli() + " synth " + wav + " --system " + system + " --model " +
                        ModelPath(model) + " -o " + named);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    r = RunCommand(Cli() + " synth " + wav + " --system " + system + " -o " + implicit);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_NE(r.output.find(model), std::string::npos) << "names the model used: " << r.output;
    std::ifstream fa(named), fb(implicit);
    std::stringstream sa, sb;
    sa << fa.rdbuf();
    sb << fb.rdbuf();
    EXPECT_GT(sa.str().size(), 100u);
    EXPECT_EQ(sa.str(), sb.str()) << system;
  }
}

TEST(EvaluateCliTest, BadArgumentsFailBeforeWritingAnything) {
  HW_REQUIRE_DATA("talking_head_pose_styletalk/pose_csv/KristiNoem.csv");
  TempDir tmp;
  const std::string corpus = WriteSmallCorpus(tmp);
  const std::string out = (tmp / "eval").string();
  // A selected system without its model.
  auto r = RunCommand(Cli() + " evaluate " + corpus + " --systems natural,le2012 -o " + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("--le2012-model"), std::string::npos) << r.output;
  // An unknown system.
  r = RunCommand(Cli() + " evaluate " + corpus + " --baseline-model " +
                 ModelPath("framewise.json") + " --systems natural,jerky -o " + out);
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("jerky"), std::string::npos) << r.output;
  // A broken baseline model file: named in the message.
  const std::string broken = (tmp / "broken.json").string();
  headwarp::testing::WriteText(broken, "{\"format\": \"headwarp-framewise-model\"");
  r = RunCommand(Cli() + " evaluate " + corpus + " --baseline-model " + broken + " -o " + out);
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("broken.json"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(out));
}

TEST(EvaluateCliTest, FramewiseOnRealSpeechCoversTheAudioAndIsMeasured) {
  HW_REQUIRE_DATA("talking_head_pose_styletalk/wav/Obama_clip1.wav");
  TempDir tmp;
  const std::string wav = DataPath("talking_head_pose_styletalk/wav/Obama_clip1.wav").string();
  std::string curves;
  for (const char* m : {"framewise", "le2012"}) {
    const std::string a = (tmp / (std::string(m) + "_a.csv")).string();
    const std::string b = (tmp / (std::string(m) + "_b.csv")).string();
    for (const std::string& o : {a, b}) {
      const auto r = RunCommand(Cli() + " synth " + wav + " --system framewise --model " +
                                ModelPath((std::string(m) + ".json").c_str()) + " -o " + o);
      ASSERT_EQ(r.exit_code, 0) << r.output;
    }
    auto t = ReadCsv(a);
    ASSERT_TRUE(t.ok()) << t.status().ToString();
    // 20.0 s of audio at 100 Hz: one pose per feature frame, the whole audio.
    EXPECT_NEAR(static_cast<double>(t->rows.size()), 2000.0, 3.0) << m;
    for (const auto& row : t->rows) {
      for (size_t c = 1; c < 4; ++c) {
        const double v = std::stod(row[c]);
        ASSERT_TRUE(std::isfinite(v) && std::abs(v) <= kPi / 2) << m << " " << v;
      }
    }
    std::ifstream fa(a), fb(b);
    std::stringstream sa, sb;
    sa << fa.rdbuf();
    sb << fb.rdbuf();
    EXPECT_EQ(sa.str(), sb.str()) << m << ": synthesis is deterministic";
    curves += std::string(" --curve ") + m + "=" + a;
  }
  const std::string natural =
      DataPath("talking_head_pose_styletalk/pose_csv/Obama_clip1.csv").string();
  const std::string out = (tmp / "m").string();
  const auto r = RunCommand(Cli() + " evaluate-motion " + wav + " --natural " + natural +
                            " --euler-order ZYX --lowpass" + curves + " -o " + out);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto t = ReadCsv(std::filesystem::path(out) / "systems.csv");
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  ASSERT_EQ(t->rows.size(), 3u);
  EXPECT_EQ(t->rows[1][0], "framewise");
  EXPECT_EQ(t->rows[2][0], "le2012");
  EXPECT_GT(Number(*t, 1, "speed_deg_s_p50"), 0.0);
  // A curve argument without a name is an error, and nothing is written.
  const std::string out2 = (tmp / "m2").string();
  const auto bad = RunCommand(Cli() + " evaluate-motion " + wav + " --natural " + natural +
                              " --curve " + (tmp / "framewise_a.csv").string() + " -o " + out2);
  EXPECT_EQ(bad.exit_code, 2) << bad.output;
  EXPECT_FALSE(std::filesystem::exists(out2));
}

}  // namespace
}  // namespace headwarp::eval
