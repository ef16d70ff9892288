// `headwarp stimuli plan|render` and `headwarp analyze` as a user runs them (label e2e).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "core/file_util.h"
#include "synth/motion/motion_level.h"
#include "tests/common/motion_files.h"
#include "tests/common/test_support.h"

namespace headwarp::study {
namespace {

namespace fs = std::filesystem;
using namespace headwarp::testing;  // the shared test helpers (test_support.h)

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
    WriteText(dir / (id + ".bvh"), headwarp::testing::TinyBvh(2.0));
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

// WriteStudy, then `stimuli plan` into dir/plan: the plan folder.
std::string PlanStudy(const TempDir& dir) {
  WriteStudy(dir);
  const std::string plan = (dir / "plan").string();
  const auto r =
      RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " + plan);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return plan;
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

// Natural motion is read and checked at plan time like a files system's: mocap that ends
// before its story's last segment is refused before anything is written, "pad" holds it.
TEST(StudyCliTest, ShortMocapIsRefusedWhenPlanning) {
  TempDir dir;
  WriteStudy(dir);
  WriteText(dir / "st2.bvh", headwarp::testing::TinyBvh(1.2));
  const auto plan = [&](const std::string& out) {
    return RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " +
                      (dir / out).string());
  };
  auto r = plan("plan");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find((dir / "st2.bvh").string() +
                          ": the motion of system 'natural' in story 'st2' lasts 1.2 s but its "
                          "segments end at 2 s"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "plan"));
  WriteText(dir / "st2.bvh", "HIERARCHY\n");
  r = plan("plan");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("st2.bvh"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "plan"));
  WriteStudy(dir, ",\"pad\":true");
  WriteText(dir / "st2.bvh", headwarp::testing::TinyBvh(1.2));
  r = plan("padded");
  EXPECT_EQ(r.exit_code, 0) << r.output;
}

TEST(StudyCliTest, PlanRenderOneJobThenAllThenSkip) {
  TempDir dir;
  const std::string plan = PlanStudy(dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
  // The Slurm script runs one job: emulate an array task with a wrapper that adds --preview.
  WriteText(dir / "hw.sh", "#!/bin/sh\nexec " + Cli() + " \"$@\" --preview\n");
  fs::permissions(dir / "hw.sh", fs::perms::owner_all);
  auto r = RunCommand("cd " + dir.path().string() +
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
  const std::string plan = PlanStudy(dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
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
  const std::string plan = PlanStudy(dir);
  ASSERT_FALSE(::testing::Test::HasFailure());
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

// One spoken sentence (espeak-ng), about 3.5 s, into `wav`.
void SpeakStory(const fs::path& wav) {
  const auto r = RunCommand("espeak-ng -s 160 -w " + wav.string() +
                            " 'The keeper climbed the steps and lit the lamp before the storm.'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
}

// A system's "model" reaches the renderer. One segment of real speech shown by three template
// systems: the default model, a copy of it named in the study, and a copy whose state choice
// is pushed to "fast". The copy must render exactly the default's frames, the changed model
// other frames, and a study naming a missing model must fail before anything is planned.
TEST(StudyCliTest, SystemModelsReachTheRenderer) {
  TempDir dir;
  ASSERT_NO_FATAL_FAILURE(SpeakStory(dir / "story.wav"));
  CommandResult r;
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

// A GENEA-style study: ten systems -- natural, template, frame-wise and seven submitted
// systems read from files (BVH and CSV) -- all pairs, nine participants. Every ordered pairing
// is planned once, every video renders with the real renderer, the HEMVIP configs carry no
// system name and point at rendered videos, and `analyze` on answers that always pick one
// submitted system ranks it first against each of the nine others.
TEST(StudyCliTest, TenSystemsFromFilesRenderAndAnalyze) {
  TempDir dir;
  auto r = RunCommand("espeak-ng -s 160 -w " + (dir / "story.wav").string() +
                      " 'The keeper climbed the steps and lit the lamp before the storm came in.'");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  WriteText(dir / "mocap.bvh", headwarp::testing::TinyBvh(2.5));
  nlohmann::json systems =
      nlohmann::json::array({{{"id", "natural"}}, {{"id", "template"}}, {{"id", "framewise"}}});
  nlohmann::json motion = nlohmann::json::object();
  for (int k = 0; k < 7; ++k) {
    const std::string id = "S" + std::to_string(k);
    systems.push_back({{"id", id}, {"source", "files"}});
    if (k < 4) {
      WriteText(dir / (id + ".bvh"), headwarp::testing::TinyBvh(2.5, 3.0 + 4.0 * k));
      motion[id] = id + ".bvh";
    } else {  // a rotation CSV at 50 Hz, yaw swinging at a rate of its own
      std::string csv = "time_s,rx,ry,rz\n";
      for (int i = 0; i <= 125; ++i) {
        const double t = i / 50.0;
        csv += std::to_string(t) + ",0," + std::to_string(0.05 * k * std::sin(3.0 * t)) + ",0\n";
      }
      WriteText(dir / (id + ".csv"), csv);
      motion[id] = id + ".csv";
    }
  }
  const nlohmann::json study = {{"name", "genea10"},
                                {"design", "all_pairs"},
                                {"participants", 9},
                                {"comparisons_per_participant", 10},
                                {"attention_checks", 1},
                                {"allow_repeat_segments", true},
                                {"segment_duration_s", 1},
                                {"fps", 10},
                                {"width_px", 64},
                                {"height_px", 72},
                                {"systems", systems},
                                {"stories",
                                 {{{"id", "s"},
                                   {"audio", "story.wav"},
                                   {"mocap", "mocap.bvh"},
                                   {"segments_s", {0, 1}},
                                   {"motion", motion}}}}};
  WriteText(dir / "study.json", study.dump(1));
  const fs::path plan = dir / "plan";
  r = RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " + plan.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Cli() + " stimuli render " + plan.string() + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto plan_json = nlohmann::json::parse(*ReadFile(plan / "plan.json"));
  const auto key = nlohmann::json::parse(*ReadFile(plan / "key.json"));
  EXPECT_EQ(plan_json.at("jobs").size(), 2u * 10u + 1u) << "two segments per system + a check";
  r = RunCommand(Cli() + " stimuli render " + plan.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("0 rendered, 21 already finished"), std::string::npos) << r.output;

  // Each system shows its own motion: the ten first-segment videos differ pairwise.
  std::map<std::string, std::vector<std::string>> frames;
  for (const auto& job : plan_json.at("jobs")) {
    if (job.at("start_s").get<double>() != 0.0 ||
        !job.at("right_system").get<std::string>().empty())
      continue;
    frames[job.at("left_system").get<std::string>()] =
        FrameHashes(plan / job.at("output").get<std::string>());
  }
  ASSERT_EQ(frames.size(), 10u);
  for (const auto& [a, fa] : frames) {
    EXPECT_EQ(fa.size(), 10u) << a;
    for (const auto& [b, fb] : frames) {
      if (a < b) {
        EXPECT_NE(fa, fb) << a << " and " << b << " render the same frames";
      }
    }
  }

  // Ordered pairings each once; simulated answers always prefer S3.
  std::map<std::pair<std::string, std::string>, int> pairings;
  std::string answers = "participant,trial_id,answer\n";
  for (const auto& t : key.at("trials")) {
    const std::string left = t.at("left_system"), right = t.at("right_system");
    std::string answer = t.at("expected_answer");
    if (t.at("attention_check").get<std::string>().empty()) {
      ++pairings[{left, right}];
      answer = right == "S3" ? "right" : "left";
    }
    answers += t.at("participant").get<std::string>() + "," + t.at("trial_id").get<std::string>() +
               "," + answer + "\n";
  }
  EXPECT_EQ(pairings.size(), 90u);
  for (const auto& [pair, count] : pairings)
    EXPECT_EQ(count, 1) << pair.first << "-" << pair.second;

  // HEMVIP: opaque pages whose videos all exist.
  int pages = 0;
  for (const auto& e : fs::directory_iterator(plan / "hemvip")) {
    const std::string text = *ReadFile(e.path());
    for (const auto& sys : systems) {
      const std::string id = sys.at("id");
      EXPECT_EQ(text.find("\"" + id + "\""), std::string::npos) << e.path() << " names " << id;
    }
    const nlohmann::json config = nlohmann::json::parse(text);
    for (const auto& p : config.at("pages")) {
      if (p.at("type").get<std::string>() != "videopc") continue;
      ++pages;
      for (const auto& s : p.at("stimuli")) {
        EXPECT_TRUE(fs::exists(plan / s.at(1).get<std::string>())) << s.at(1);
      }
    }
  }
  EXPECT_EQ(pages, 9 * 11);

  WriteText(dir / "answers.csv", answers);
  r = RunCommand(Cli() + " analyze " + (dir / "answers.csv").string() + " --key " +
                 (plan / "key.json").string() + " -o " + (dir / "out").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto summary = nlohmann::json::parse(*ReadFile(dir / "out" / "summary.json"));
  EXPECT_EQ(summary.at("judgements"), 90);
  std::string strongest;
  double best = -1e9;
  for (const auto& s : summary.at("systems")) {
    if (s.at("bradley_terry_log_strength").get<double>() > best) {
      best = s.at("bradley_terry_log_strength");
      strongest = s.at("id");
    }
  }
  EXPECT_EQ(strongest, "S3");
  const std::string table = *ReadFile(dir / "out" / "pairings.csv");
  int s3_rows = 0;
  std::istringstream lines(table);
  for (std::string line; std::getline(lines, line);)
    s3_rows += line.find("S3") != std::string::npos;
  EXPECT_EQ(s3_rows, 9) << table;
}

// The study's "motion_read" options reach the importer at plan time and in the renderer: a
// submitted BVH whose head joint is "Kopf" is refused with the defaults, planned and rendered
// with {"head_joint": "Kopf"}; an unknown option name is refused before anything is written.
TEST(StudyCliTest, MotionReadOptionsReachPlanAndRenderer) {
  TempDir dir;
  auto r = RunCommand(
      "ffmpeg -nostdin -loglevel error -y -f lavfi -i sine=frequency=300:sample_rate=16000:"
      "duration=2 " +
      (dir / "s0.wav").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string kopf = headwarp::testing::TinyBvh(2.0, 20.0);
  kopf.replace(kopf.find("JOINT Head"), 10, "JOINT Kopf");
  WriteText(dir / "s0_mysys.bvh", kopf);
  const auto study = [&](const std::string& extra) {
    WriteText(dir / "study.json",
              "{\"name\":\"read\",\"design\":\"all_pairs\",\"participants\":2,"
              "\"comparisons_per_participant\":1,\"segment_duration_s\":1,\"fps\":10,"
              "\"width_px\":64,\"height_px\":72" +
                  extra +
                  ",\"systems\":[{\"id\":\"template\"},{\"id\":\"mysys\",\"source\":\"files\"}],"
                  "\"stories\":[{\"id\":\"s0\",\"audio\":\"s0.wav\",\"segments_s\":[0],"
                  "\"motion\":{\"mysys\":\"s0_mysys.bvh\"}}]}");
    return RunCommand(Cli() + " stimuli plan " + (dir / "study.json").string() + " -o " +
                      (dir / "plan").string());
  };
  r = study("");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("s0_mysys.bvh"), std::string::npos) << r.output;
  EXPECT_FALSE(fs::exists(dir / "plan"));
  r = study(",\"motion_read\":{\"head_jiont\":\"Kopf\"}");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("study.json: unknown motion_read key 'head_jiont'"), std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "plan"));
  r = study(",\"motion_read\":{\"head_joint\":\"Kopf\"}");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const auto plan_json = nlohmann::json::parse(*ReadFile(dir / "plan" / "plan.json"));
  for (const auto& job : plan_json.at("jobs")) {
    EXPECT_EQ(job.at("motion_read").at("head_joint").get<std::string>(), "Kopf");
  }
  r = RunCommand(Cli() + " stimuli render " + (dir / "plan").string() + " --jobs 2");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::map<std::string, std::vector<std::string>> frames;
  for (const auto& job : plan_json.at("jobs")) {
    frames[job.at("left_system").get<std::string>()] =
        FrameHashes(dir / "plan" / job.at("output").get<std::string>());
  }
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(frames["mysys"].size(), 10u);
  EXPECT_NE(frames["mysys"], frames["template"]);
  // The head turns in the submitted motion: its first and last frames differ.
  EXPECT_NE(frames["mysys"].front(), frames["mysys"].back());
}

// A curve CSV of the renderer (time_s,rx,ry,rz) as a curve.
RotationCurve ReadCurveCsv(const fs::path& path) {
  RotationCurve c;
  std::istringstream lines(*ReadFile(path));
  std::string line;
  std::getline(lines, line);  // header
  while (std::getline(lines, line)) {
    std::istringstream f(line);
    std::string t, x, y, z;
    std::getline(f, t, ',');
    std::getline(f, x, ',');
    std::getline(f, y, ',');
    std::getline(f, z, ',');
    c.r.emplace_back(std::stod(x), std::stod(y), std::stod(z));
  }
  return c;
}

// "match_motion_level" end to end at 64 x 72: `stimuli plan` + `stimuli render` of one spoken
// story with a moving and a still motion capture. Every synthetic video's record gives its
// level equal to natural's on that segment, and the rendered curves it wrote show it; on the
// still segment nothing is scaled (with a warning). The natural videos, which matching never
// touches, are the same bytes and fingerprints as in the plan without it, while the scaled
// systems' frames differ from theirs.
TEST(StudyCliTest, MotionLevelMatchingScalesEverySyntheticVideoToNatural) {
  TempDir dir;
  ASSERT_NO_FATAL_FAILURE(SpeakStory(dir / "story.wav"));
  CommandResult r;
  WriteText(dir / "moving.bvh", headwarp::testing::TinyBvh(4.0, 4.0));
  WriteText(dir / "still.bvh", headwarp::testing::TinyBvh(4.0, 0.0));
  const auto plan = [&](const std::string& name, const std::string& extra) {
    WriteText(dir / (name + ".json"),
              "{\"name\":\"level\",\"design\":\"all_pairs\",\"participants\":2,"
              "\"comparisons_per_participant\":3,\"allow_repeat_segments\":true,"
              "\"segment_duration_s\":1.5,\"fps\":10,\"width_px\":64,\"height_px\":72" +
                  extra +
                  ",\"systems\":[{\"id\":\"natural\",\"source\":\"mocap\"},{\"id\":\"template\"},"
                  "{\"id\":\"framewise\"}],\"stories\":[{\"id\":\"moving\",\"audio\":\"story.wav\","
                  "\"mocap\":"
                  "\"moving.bvh\",\"segments_s\":[0.5]},{\"id\":\"still\",\"audio\":"
                  "\"story.wav\",\"mocap\":\"still.bvh\",\"segments_s\":[0.5]}]}");
    return RunCommand(Cli() + " stimuli plan " + (dir / (name + ".json")).string() + " -o " +
                      (dir / name).string());
  };
  r = plan("bad", ",\"match_motion_level\":{\"reference\":\"natral\"}");
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find("bad.json: match_motion_level.reference 'natral' names no system"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "bad"));
  ASSERT_EQ(plan("off", "").exit_code, 0);
  r = plan("on", ",\"match_motion_level\":true");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const std::string name : {"off", "on"}) {
    r = RunCommand(Cli() + " stimuli render " + (dir / name).string() + " --jobs 2");
    ASSERT_EQ(r.exit_code, 0) << r.output;
    if (name == "on") {
      EXPECT_NE(r.output.find("the reference 'natural' is still on this segment"),
                std::string::npos)
          << r.output;
    }
  }
  const auto on = nlohmann::json::parse(*ReadFile(dir / "on" / "plan.json"));
  EXPECT_EQ(on.at("study").at("match_motion_level").at("reference"), "natural");
  int scaled = 0, still = 0, natural = 0;
  for (const auto& job : on.at("jobs")) {
    const std::string id = job.at("id").get<std::string>();
    const std::string system = job.at("left_system").get<std::string>();
    const fs::path video = dir / "on" / job.at("output").get<std::string>();
    const fs::path off_video = dir / "off" / job.at("output").get<std::string>();
    const fs::path record = dir / "on" / "videos" / (id + ".level");
    if (system == "natural") {
      ++natural;
      EXPECT_FALSE(job.contains("match_motion_level"));
      EXPECT_FALSE(fs::exists(record));
      EXPECT_EQ(*ReadFile(video), *ReadFile(off_video)) << "natural video changed: " << id;
      EXPECT_EQ(*ReadFile(fs::path(video.string() + ".done")),
                *ReadFile(fs::path(off_video.string() + ".done")));
      continue;
    }
    EXPECT_EQ(job.at("match_motion_level").at("reference"), "natural");
    const auto level = nlohmann::json::parse(*ReadFile(record / "level.json"));
    ASSERT_EQ(level.at("systems").size(), 1u) << level.dump(1);
    const auto& m = level.at("systems")[0];
    const double reference_deg = level.at("reference_level_deg").get<double>();
    const RotationCurve ref_curve = ReadCurveCsv(record / "curves" / "reference.csv");
    const RotationCurve shown = ReadCurveCsv(record / "curves" / (system + ".csv"));
    EXPECT_EQ(ref_curve.size(), 150);
    EXPECT_EQ(shown.size(), 150);
    EXPECT_NEAR(RadToDeg(motion::MeasureMotionLevel(ref_curve).rms_rad), reference_deg, 1e-9);
    const double shown_deg = RadToDeg(motion::MeasureMotionLevel(shown).rms_rad);
    if (job.at("story") == "still") {
      ++still;
      EXPECT_LT(reference_deg, 1e-9);
      EXPECT_EQ(m.at("outcome"), "reference_still");
      EXPECT_EQ(m.at("factor").get<double>(), 1.0);
      EXPECT_NEAR(shown_deg, m.at("level_deg").get<double>(), 1e-9);
    } else {
      ++scaled;
      EXPECT_EQ(m.at("outcome"), "scaled") << level.dump(1);
      EXPECT_GT(reference_deg, 0.5);
      EXPECT_NEAR(m.at("result_level_deg").get<double>(), reference_deg, 1e-9 * reference_deg);
      EXPECT_NEAR(shown_deg, reference_deg, 1e-9 * reference_deg);
      EXPECT_NE(m.at("factor").get<double>(), 1.0);
      EXPECT_NE(FrameHashes(video), FrameHashes(off_video)) << "scaling did not reach " << id;
    }
  }
  EXPECT_GT(natural, 0);
  EXPECT_GT(scaled, 0);
  EXPECT_GT(still, 0);
}

}  // namespace
}  // namespace headwarp::study
