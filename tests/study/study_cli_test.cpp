// `headwarp stimuli plan|render` and `headwarp analyze` as a user runs them (label e2e).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "core/file_util.h"
#include "tests/common/test_support.h"

namespace headwarp::study {
namespace {

namespace fs = std::filesystem;
using headwarp::testing::BinDir;
using headwarp::testing::RunCommand;
using headwarp::testing::TempDir;
using headwarp::testing::WriteText;

std::string Cli() { return (BinDir() / "cli" / "headwarp").string(); }

// Four stories of 2 s with real audio (so --preview can cut it), 1 s segments.
void WriteStudy(const TempDir& dir, const std::string& extra = "") {
  std::string stories;
  for (int i = 0; i < 4; ++i) {
    const std::string id = "st" + std::to_string(i);
    const auto r = RunCommand(
        "ffmpeg -nostdin -loglevel error -y -f lavfi -i "
        "sine=frequency=300:sample_rate=16000:duration=2 " +
        (dir / (id + ".wav")).string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    WriteText(dir / (id + ".bvh"), "HIERARCHY\n");
    stories += std::string(i ? "," : "") + "{\"id\":\"" + id + "\",\"audio\":\"" + id +
               ".wav\",\"mocap\":\"" + id + ".bvh\",\"duration_s\":2}";
  }
  WriteText(dir / "study.json",
            "{\"name\":\"clitest\",\"design\":\"paper\",\"participants\":2,"
            "\"comparisons_per_participant\":4,\"segment_duration_s\":1,"
            "\"attention_checks\":1" +
                extra +
                ",\"systems\":[{\"id\":\"natural\",\"source\":\"mocap\"},{\"id\":\"template\"},"
                "{\"id\":\"framewise\"}],\"stories\":[" +
                stories + "]}");
}

int CountVideos(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.path().extension() == ".mp4";
  return n;
}

TEST(StudyCliTest, BadStudyFileFailsBeforeWritingAnything) {
  TempDir dir;
  WriteStudy(dir, ",\"participantz\":3");
  const auto r = RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " +
                            (dir / "plan").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("unknown key 'participantz'"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "plan"));
}

TEST(StudyCliTest, PlanRenderOneJobThenAllThenSkip) {
  TempDir dir;
  WriteStudy(dir);
  const std::string plan = (dir / "plan").string();
  auto r = RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " + plan);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The Slurm script runs one job: emulate an array task with a wrapper that adds --preview.
  WriteText(dir / "hw.sh", "#!/bin/sh\nexec " + Cli() + " \"$@\" --preview\n");
  fs::permissions(dir / "hw.sh", fs::perms::owner_all);
  r = RunCommand("cd " + dir.path().string() +
                 " && SLURM_ARRAY_TASK_ID=1 SLURM_CPUS_PER_TASK=1 "
                 "HEADWARP=" +
                 (dir / "hw.sh").string() + " bash " + plan + "/render_array.sbatch " + plan);
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(CountVideos(dir / "plan" / "videos"), 1);
  r = RunCommand(Cli() + " stimuli render " + plan + " --preview --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("1 already finished"), std::string::npos) << r.output;
  const int total = CountVideos(dir / "plan" / "videos");
  EXPECT_GT(total, 8);
  r = RunCommand(Cli() + " stimuli render " + plan + " --preview");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0 rendered, " + std::to_string(total) + " already finished"),
            std::string::npos)
      << r.output;
  r = RunCommand(Cli() + " stimuli render " + plan + " --preview --job 999");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("out of range"), std::string::npos) << r.output;
}

// Two `stimuli render` processes on one plan at once (a second run started while the first
// still renders): every video is complete with its .done, each rendered by one of them.
TEST(StudyCliTest, TwoOverlappingProcessesLeaveEveryVideoComplete) {
  TempDir dir;
  WriteStudy(dir);
  const std::string plan = (dir / "plan").string();
  ASSERT_EQ(RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " + plan)
                .exit_code,
            0);
  const std::string render = Cli() + " stimuli render " + plan + " --preview --jobs 1";
  const auto r = RunCommand("(" + render + " > " + (dir / "a.log").string() + " 2>&1 & " + render +
                            " > " + (dir / "b.log").string() + " 2>&1 & wait)");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string logs;
  for (const char* name : {"a.log", "b.log"}) {
    std::ifstream f(dir / name);
    std::stringstream ss;
    ss << f.rdbuf();
    logs += ss.str();
    EXPECT_NE(ss.str().find(" 0 failed"), std::string::npos) << ss.str();
  }
  const auto check = RunCommand(Cli() + " stimuli render " + plan + " --preview");
  ASSERT_EQ(check.exit_code, 0) << check.output;
  const int total = CountVideos(dir / "plan" / "videos");
  EXPECT_GT(total, 8);
  EXPECT_NE(check.output.find("0 rendered, " + std::to_string(total) + " already finished"),
            std::string::npos)
      << check.output << "\n"
      << logs;
  for (const auto& e : fs::directory_iterator(dir / "plan" / "videos")) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(e.path().extension() == ".mp4" || e.path().extension() == ".done") << name;
  }
}

TEST(StudyCliTest, AnalyzeNamesRowsThatDoNotMatchTheKey) {
  TempDir dir;
  WriteStudy(dir);
  const std::string plan = (dir / "plan").string();
  ASSERT_EQ(RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " + plan)
                .exit_code,
            0);
  WriteText(dir / "answers.csv",
            "participant,trial_id,answer\nP01,tnothere,left\nP01,tnothere2,right\n");
  auto r = RunCommand(Cli() + " analyze " + (dir / "answers.csv").string() + " --key " + plan +
                      "/key.json -o " + (dir / "out").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("answers.csv:2: trial 'tnothere' is not in the key"), std::string::npos)
      << r.output;
  EXPECT_NE(r.output.find("answers.csv:3:"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "out" / "summary.json"));
}

// The frames of a video's picture stream, one MD5 per decoded frame (ffmpeg's framemd5).
std::vector<std::string> FrameHashes(const fs::path& video) {
  const auto r = RunCommand("ffmpeg -nostdin -loglevel error -i " + video.string() +
                            " -map 0:v -f framemd5 -");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  std::vector<std::string> hashes;
  std::istringstream lines(r.output);
  for (std::string line; std::getline(lines, line);) {
    if (!line.empty() && line[0] != '#') hashes.push_back(line.substr(line.rfind(',') + 1));
  }
  return hashes;
}

// A system's "model" reaches the renderer. One segment of real speech shown by three template
// systems: the default model, a copy of it named in the study, and a copy whose state choice
// is pushed to "fast". The copy must render exactly the default's frames, the changed model
// other frames, and a study naming a missing model must fail before anything is planned.
TEST(StudyCliTest, SystemModelsReachTheRenderer) {
  TempDir dir;
  auto r = RunCommand("espeak-ng -s 160 -w " + (dir / "story.wav").string() +
                      " 'The keeper climbed the steps and lit the lamp before the storm.'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto text = ReadFile(headwarp::testing::SourceDir() / "models" / "default.json");
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  WriteText(dir / "same.json", *text);
  auto model = nlohmann::json::parse(*text);
  // Both state choices pushed to "fast": the GMM selector's priors, and the logistic
  // selector's intercept of the fast class (row 2, column 0), whichever the default uses.
  for (auto& angle : model.at("angles")) angle["state_prior"] = {0.001, 0.001, 0.998};
  if (model.contains("state_selector") && model["state_selector"].contains("logistic")) {
    model["state_selector"]["logistic"]["coefficients"][2][0] = 20.0;
  }
  WriteText(dir / "fast.json", model.dump(1));
  const auto study = [&](const std::string& fast_model) {
    return "{\"name\":\"models\",\"design\":\"all_pairs\",\"participants\":2,"
           "\"comparisons_per_participant\":3,\"allow_repeat_segments\":true,"
           "\"segment_duration_s\":1.5,\"fps\":10,\"systems\":[{\"id\":\"template\"},"
           "{\"id\":\"same\",\"source\":\"template\",\"model\":\"same.json\"},"
           "{\"id\":\"fast\",\"source\":\"template\",\"model\":\"" +
           fast_model + "\"}],\"stories\":[{\"id\":\"s\",\"audio\":\"story.wav\"}]}";
  };
  WriteText(dir / "missing_model_study.json", study("nothere.json"));
  r = RunCommand(Cli() + " stimuli plan " + (dir / "missing_model_study.json").string() + " -o " +
                 (dir / "bad_plan").string());
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("system 'fast': model file " + (dir / "nothere.json").string() +
                          " is missing or unreadable"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "bad_plan"));

  WriteText(dir / "study.json", study("fast.json"));
  const fs::path plan = dir / "plan";
  r = RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " + plan.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Cli() + " stimuli render " + plan.string() + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  auto plan_text = ReadFile(plan / "plan.json");
  ASSERT_TRUE(plan_text.ok());
  std::map<std::string, std::vector<std::string>> frames;
  const auto plan_json = nlohmann::json::parse(*plan_text);
  for (const auto& job : plan_json.at("jobs")) {
    frames[job.at("left_system").get<std::string>()] =
        FrameHashes(plan / job.at("output").get<std::string>());
  }
  ASSERT_EQ(frames.size(), 3u);
  ASSERT_EQ(frames["template"].size(), 15u);
  EXPECT_EQ(frames["same"], frames["template"]) << "the same model renders the same frames";
  EXPECT_NE(frames["fast"], frames["template"]) << "the study's model was not used";
}

}  // namespace
}  // namespace headwarp::study
