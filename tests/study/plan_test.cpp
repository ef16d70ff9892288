#include "study/plan.h"

#include <gtest/gtest.h>

#include <map>
#include <set>

#include "core/check.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/resources.h"
#include "study/render_jobs.h"
#include "tests/common/test_support.h"
#include "tests/study/study_test_util.h"

namespace headwarp::study {
namespace {

using headwarp::testing::TempDir;
using testing::kThreeSystems;
using testing::WriteStories;

StudySpec Spec(const TempDir& dir, const std::string& body, int stories, int segments) {
  const std::string json = "{" + body + ",\"systems\":" + kThreeSystems +
                           ",\"stories\":" + WriteStories(dir.path(), stories, segments) + "}";
  auto spec = ParseStudySpec(json, "study.json", dir.path());
  EXPECT_TRUE(spec.ok()) << spec.status().ToString();
  return spec.ok() ? *spec : StudySpec{};
}

using Ordered = std::pair<std::string, std::string>;

struct Counts {
  std::map<Ordered, int> ordered;
  std::map<std::string, int> left, right;
};

Counts Count(const std::vector<Trial>& trials) {
  Counts c;
  for (const auto& t : trials) {
    if (!t.attention_check.empty()) continue;
    ++c.ordered[{t.left_system, t.right_system}];
    ++c.left[t.left_system];
    ++c.right[t.right_system];
  }
  return c;
}

// The paper's design (§3.3), for many seeds: per participant 10 comparisons, natural vs
// template 4 times and each against frame-wise 3 times; no segment twice; over the study every
// ordered pairing as often as its reverse and every system as often left as right.
TEST(PlanTest, PaperDesignIsBalancedForManySeeds) {
  TempDir dir;
  for (uint64_t seed = 1; seed <= 60; ++seed) {
    StudySpec spec =
        Spec(dir,
             "\"design\":\"paper\",\"participants\":" + std::to_string(2 * (1 + seed % 8)) +
                 ",\"seed\":" + std::to_string(seed) + ",\"attention_checks\":2",
             4, 3);
    auto plan = MakePlan(spec);
    ASSERT_TRUE(plan.ok()) << plan.status().ToString();
    ASSERT_EQ(plan->participants.size(), static_cast<size_t>(spec.participants));
    std::vector<Trial> all;
    for (const auto& p : plan->participants) {
      ASSERT_EQ(p.trials.size(), 12u) << "10 comparisons + 2 attention checks";
      std::set<std::pair<std::string, int>> segments;
      std::map<std::set<std::string>, int> pairings;
      for (const auto& t : p.trials) {
        all.push_back(t);
        if (!t.attention_check.empty()) continue;
        EXPECT_NE(t.left_system, t.right_system);
        EXPECT_TRUE(segments.insert({t.story_id, t.segment_index}).second)
            << "seed " << seed << ": " << p.id << " sees " << t.story_id << "/" << t.segment_index
            << " twice";
        ++pairings[{t.left_system, t.right_system}];
      }
      EXPECT_EQ((pairings[{"natural", "template"}]), 4) << "seed " << seed << " " << p.id;
      EXPECT_EQ((pairings[{"natural", "framewise"}]), 3);
      EXPECT_EQ((pairings[{"framewise", "template"}]), 3);
      // Within one participant, sides are as even as odd counts allow.
      const Counts c = Count(p.trials);
      for (const auto& s : spec.systems) {
        EXPECT_LE(std::abs(c.left.count(s.id) ? c.left.at(s.id) - c.right.at(s.id) : 99), 1)
            << "seed " << seed << " " << p.id << " " << s.id;
      }
    }
    const Counts c = Count(all);
    for (const auto& [o, n] : c.ordered) {
      EXPECT_EQ(n, (c.ordered.at({o.second, o.first})))
          << "seed " << seed << ": " << o.first << " left of " << o.second;
    }
    for (const auto& s : spec.systems) {
      EXPECT_EQ(c.left.at(s.id), c.right.at(s.id)) << "seed " << seed << " " << s.id;
    }
  }
}

TEST(PlanTest, AllPairsLatinSquareBalancesOrdersAndStories) {
  TempDir dir;
  for (uint64_t seed = 1; seed <= 40; ++seed) {
    // 6 stories, 6 comparisons: each participant sees each story once and each of the
    // 6 ordered pairings once.
    StudySpec spec =
        Spec(dir,
             "\"design\":\"all_pairs\",\"participants\":" + std::to_string(1 + seed % 7) +
                 ",\"seed\":" + std::to_string(seed) + ",\"comparisons_per_participant\":6",
             6, 2);
    auto plan = MakePlan(spec);
    ASSERT_TRUE(plan.ok()) << plan.status().ToString();
    std::vector<Trial> all;
    for (const auto& p : plan->participants) {
      std::set<std::string> stories;
      std::set<Ordered> orders;
      for (const auto& t : p.trials) {
        all.push_back(t);
        EXPECT_TRUE(stories.insert(t.story_id).second)
            << "seed " << seed << ": " << p.id << " sees story " << t.story_id << " twice";
        EXPECT_TRUE(orders.insert({t.left_system, t.right_system}).second)
            << "seed " << seed << ": " << p.id << " sees an ordered pairing twice";
      }
    }
    const Counts c = Count(all);
    EXPECT_EQ(c.ordered.size(), 6u);
    for (const auto& [o, n] : c.ordered) {
      EXPECT_EQ(n, spec.participants) << o.first << " vs " << o.second;
    }
    // Over 6 participants (a full square) each story meets each ordered pairing exactly once.
    if (spec.participants == 6) {
      std::set<std::pair<std::string, Ordered>> cells;
      for (const auto& t : all) cells.insert({t.story_id, {t.left_system, t.right_system}});
      EXPECT_EQ(cells.size(), 36u) << "seed " << seed;
    }
  }
}

TEST(PlanTest, FourSystemsAllPairsVisitsEveryOrderedPairing) {
  TempDir dir;
  const std::string four =
      "[{\"id\":\"a\",\"source\":\"template\"},{\"id\":\"b\",\"source\":\"template\"},"
      "{\"id\":\"c\",\"source\":\"framewise\"},{\"id\":\"d\",\"source\":\"framewise\"}]";
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const std::string json =
        "{\"design\":\"all_pairs\",\"participants\":4,\"comparisons_per_participant\":6,"
        "\"seed\":" +
        std::to_string(seed) + ",\"systems\":" + four +
        ",\"stories\":" + WriteStories(dir.path(), 6, 2) + "}";
    auto spec = ParseStudySpec(json, "study.json", dir.path());
    ASSERT_TRUE(spec.ok()) << spec.status().ToString();
    auto plan = MakePlan(*spec);
    ASSERT_TRUE(plan.ok());
    std::vector<Trial> all;
    for (const auto& p : plan->participants) {
      std::map<Ordered, int> mine;
      for (const auto& t : p.trials) {
        all.push_back(t);
        EXPECT_LE((++mine[{t.left_system, t.right_system}]), 1);
      }
    }
    const Counts c = Count(all);
    ASSERT_EQ(c.ordered.size(), 12u);
    for (const auto& [o, n] : c.ordered) EXPECT_EQ(n, 2) << o.first << " vs " << o.second;
    for (const char* s : {"a", "b", "c", "d"}) EXPECT_EQ(c.left.at(s), c.right.at(s));
  }
}

TEST(PlanTest, DeterministicOpaqueAndShuffledPerParticipant) {
  TempDir dir;
  StudySpec spec = Spec(dir, "\"design\":\"paper\",\"participants\":8,\"seed\":11", 4, 3);
  auto a = MakePlan(spec);
  auto b = MakePlan(spec);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(KeyCsv(*a), KeyCsv(*b));
  EXPECT_EQ(PlanJson(*a), PlanJson(*b));
  spec.seed = 12;
  auto c = MakePlan(spec);
  ASSERT_TRUE(c.ok());
  EXPECT_NE(KeyCsv(*a), KeyCsv(*c));
  // Orders differ between participants: the sequence of stories seen is not all the same.
  std::set<std::string> sequences;
  for (const auto& p : a->participants) {
    std::string seq;
    for (const auto& t : p.trials) seq += t.left_system + t.right_system + "|";
    sequences.insert(seq);
  }
  EXPECT_GT(sequences.size(), 4u);
  // Nothing participant-facing names a system or a story.
  const std::string page = PageDataJs(*a);
  for (const char* hidden : {"natural", "template", "framewise", "s0", "s1"}) {
    for (const auto& p : a->participants) {
      for (const auto& t : p.trials) {
        EXPECT_EQ(t.trial_id.find(hidden), std::string::npos);
        EXPECT_EQ(t.left_video.find(hidden), std::string::npos);
      }
    }
    EXPECT_EQ(page.find(std::string("\"") + hidden), std::string::npos) << hidden;
  }
  // Separate layout: one job per (segment, system) used, shared by the trials showing it.
  std::set<std::string> videos;
  for (const auto& p : a->participants) {
    for (const auto& t : p.trials) {
      videos.insert(t.left_video);
      videos.insert(t.right_video);
    }
  }
  EXPECT_EQ(videos.size(), a->jobs.size());
  for (const auto& j : a->jobs) {
    EXPECT_TRUE(j.right_system.empty());
    EXPECT_EQ(j.output_path, std::filesystem::path("videos") / (j.id + ".mp4"));
  }
  // The same segment has the same synthesis seed in every video that shows it.
  std::map<std::pair<std::string, double>, uint64_t> seeds;
  for (const auto& j : a->jobs) {
    auto [it, fresh] = seeds.emplace(std::make_pair(j.story_id, j.start_s), j.seed);
    EXPECT_EQ(it->second, j.seed);
  }
}

TEST(PlanTest, AttentionChecksFollowHemvipNaming) {
  TempDir dir;
  StudySpec spec =
      Spec(dir, "\"design\":\"paper\",\"participants\":6,\"attention_checks\":3", 4, 3);
  auto plan = MakePlan(spec);
  ASSERT_TRUE(plan.ok());
  for (const auto& p : plan->participants) {
    std::set<std::string> names;
    for (const auto& t : p.trials) {
      if (t.attention_check.empty()) continue;
      names.insert(t.attention_check);
      EXPECT_GT(t.position, 0) << "an attention check is never the first page";
      EXPECT_TRUE(t.expected_answer == "left" || t.expected_answer == "right");
      // The video on the expected side carries the instruction.
      const std::string& expected_video =
          t.expected_answer == "left" ? t.left_video : t.right_video;
      bool found = false;
      for (const auto& j : plan->jobs) {
        if (j.id + ".mp4" == expected_video) found = !j.overlay_text.empty();
      }
      EXPECT_TRUE(found) << t.attention_check;
    }
    EXPECT_EQ(names, (std::set<std::string>{"attn_check_1", "attn_check_2", "attn_check_3"}));
  }
  const std::string hemvip = HemvipConfigJson(*plan, plan->participants[0]);
  EXPECT_NE(hemvip.find("\"attn_check_1_t"), std::string::npos);
  EXPECT_NE(hemvip.find("\"videopc\""), std::string::npos);
}

TEST(PlanTest, WritePlanOutputsAndKeyRoundTrip) {
  TempDir dir;
  StudySpec spec =
      Spec(dir, "\"design\":\"paper\",\"participants\":2,\"attention_checks\":1", 4, 3);
  auto plan = MakePlan(spec);
  ASSERT_TRUE(plan.ok());
  const auto out = dir / "plan";
  ASSERT_TRUE(WritePlan(*plan, out).ok());
  for (const char* f : {"plan.json", "key.json", "key.csv", "participants/P01.csv",
                        "participants/P02.csv", "hemvip/P01.json", "page/index.html", "page/app.js",
                        "page/style.css", "page/study_data.js", "render_array.sbatch"}) {
    EXPECT_TRUE(std::filesystem::exists(out / f)) << f;
  }
  auto jobs = LoadJobs(out);
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  ASSERT_EQ(jobs->size(), plan->jobs.size());
  EXPECT_EQ((*jobs)[3].output_path, out / "videos" / ((*jobs)[3].id + ".mp4"));
  EXPECT_EQ((*jobs)[3].seed, plan->jobs[3].seed);
  for (const char* name : {"key.json", "key.csv"}) {
    auto key = ReadKey(out / name);
    ASSERT_TRUE(key.ok()) << key.status().ToString();
    ASSERT_EQ(key->trials.size(), 22u);
    EXPECT_EQ(key->trials[5].trial_id, plan->participants[0].trials[5].trial_id);
    EXPECT_EQ(key->trials[5].left_system, plan->participants[0].trials[5].left_system);
    EXPECT_EQ(key->systems.size(), 3u);
  }
  const std::string slurm = SlurmArrayScript(*plan);
  EXPECT_NE(slurm.find("#SBATCH --array=0-" + std::to_string(plan->jobs.size() - 1)),
            std::string::npos);
  EXPECT_NE(slurm.find("--job \"$K\""), std::string::npos);
  // Same plan again: fine. A different plan into the same folder: refused.
  EXPECT_TRUE(WritePlan(*plan, out).ok());
  spec.seed = 99;
  auto other = MakePlan(spec);
  ASSERT_TRUE(other.ok());
  Status s = WritePlan(*other, out);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("different plan"), std::string::npos);
  EXPECT_TRUE(WritePlan(*other, out, /*overwrite=*/true).ok());
}

TEST(PlanTest, OutOfRangeNumbersInKeyAndPlanAreBadInput) {
  // Positions, segment indices and sizes are whole numbers from 0 to INT_MAX: 3e29 in
  // key.csv or key.json, or in plan.json's width_px, was cast to int (undefined behaviour).
  TempDir dir;
  auto plan = MakePlan(Spec(dir, "\"design\":\"paper\",\"participants\":2", 4, 3));
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  const auto out = dir / "plan";
  ASSERT_TRUE(WritePlan(*plan, out).ok());
  // edited/`name`: `file` with the value after the first `key` behind `after` replaced.
  auto edit = [&](const char* file, const char* name, const std::string& key,
                  const std::string& value, const std::string& after = "") {
    auto text = ReadFile(out / file);
    HW_CHECK(text.ok());
    const size_t at = text->find(key, text->find(after));
    HW_CHECK(at != std::string::npos) << key;
    const size_t begin = at + key.size(), end = text->find_first_of(",\n}", begin);
    headwarp::testing::WriteText(dir / "edited" / name,
                                 text->substr(0, begin) + value + text->substr(end));
    return dir / "edited" / name;
  };
  std::filesystem::create_directories(dir / "edited");
  // key.csv: the first row's third field is its position.
  auto csv = ReadFile(out / "key.csv");
  ASSERT_TRUE(csv.ok());
  const size_t row = csv->find('\n') + 1;
  const size_t f2 = csv->find(',', csv->find(',', row) + 1) + 1;
  const size_t f3 = csv->find(',', f2);
  headwarp::testing::WriteText(dir / "edited" / "key.csv",
                               csv->substr(0, f2) + "3e29" + csv->substr(f3));
  for (const auto& [path, needle] : std::vector<std::pair<std::filesystem::path, std::string>>{
           {dir / "edited" / "key.csv", "key.csv:2: position is 3e+29, not a whole number"},
           {edit("key.json", "position.json", "\"position\": ", "1e30"),
            "position is 1e+30, not a whole number"},
           {edit("key.json", "segment.json", "\"segment\": ", "-2"),
            "segment is -2, not a whole number"}}) {
    auto key = ReadKey(path);
    ASSERT_FALSE(key.ok()) << path;
    EXPECT_EQ(key.status().code(), StatusCode::kInvalidInput) << key.status().ToString();
    EXPECT_NE(key.status().message().find(needle), std::string::npos) << key.status().ToString();
  }
  edit("plan.json", "plan.json", "\"width_px\": ", "1e30", "\"jobs\"");
  auto jobs = LoadJobs(dir / "edited");
  ASSERT_FALSE(jobs.ok());
  EXPECT_EQ(jobs.status().code(), StatusCode::kInvalidInput) << jobs.status().ToString();
  EXPECT_NE(jobs.status().message().find("width_px is 1e+30, not a whole number"),
            std::string::npos)
      << jobs.status().ToString();
}

TEST(PlanTest, SystemModelsReachJobsPlanKeyAndFingerprint) {
  TempDir dir;
  headwarp::testing::WriteText(dir / "mine.json", "{\"format\":\"headwarp-template-model\"}");
  const std::string json =
      "{\"name\":\"m\",\"design\":\"all_pairs\",\"participants\":3,"
      "\"comparisons_per_participant\":2,\"systems\":[{\"id\":\"nat\",\"source\":\"mocap\"},"
      "{\"id\":\"tpl\",\"source\":\"template\"},{\"id\":\"mine\",\"source\":\"template\","
      "\"model\":\"mine.json\"}],\"stories\":" +
      WriteStories(dir.path(), 3, 2) + "}";
  auto spec = ParseStudySpec(json, "study.json", dir.path());
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  auto plan = MakePlan(*spec);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  auto sha = Sha256File(dir / "mine.json");
  ASSERT_TRUE(sha.ok());
  EXPECT_EQ(plan->spec.systems[2].model_sha256, *sha);
  // A system without "model" gets the shipped default, resolved and hashed at plan time.
  const std::filesystem::path default_model =
      std::filesystem::absolute(DefaultModelPath(SystemSource::kTemplate));
  auto default_sha = Sha256File(default_model);
  ASSERT_TRUE(default_sha.ok());
  EXPECT_EQ(plan->spec.systems[1].model.lexically_normal(), default_model.lexically_normal());
  EXPECT_EQ(plan->spec.systems[1].model_sha256, *default_sha);
  std::map<std::string, int> seen;
  for (const auto& j : plan->jobs) {
    ASSERT_TRUE(j.right_system.empty()) << "layout separate: one system per video";
    ++seen[j.left_system];
    if (j.left_system == "nat") {
      EXPECT_EQ(j.left_source, "natural");
      EXPECT_TRUE(j.left_model.empty());
    } else if (j.left_system == "tpl") {
      EXPECT_EQ(j.left_source, "template");
      EXPECT_EQ(j.left_model.lexically_normal(), default_model.lexically_normal());
      EXPECT_EQ(j.left_model_sha256, *default_sha);
    } else {
      EXPECT_EQ(j.left_source, "template");
      EXPECT_EQ(j.left_model, dir.path() / "mine.json");
      EXPECT_EQ(j.left_model_sha256, *sha);
    }
  }
  EXPECT_EQ(seen.size(), 3u);

  const auto out = dir / "plan";
  ASSERT_TRUE(WritePlan(*plan, out).ok());
  auto jobs = LoadJobs(out);
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  for (size_t i = 0; i < jobs->size(); ++i) {
    EXPECT_EQ((*jobs)[i].left_source, plan->jobs[i].left_source);
    EXPECT_EQ((*jobs)[i].left_model, plan->jobs[i].left_model);
    EXPECT_EQ((*jobs)[i].left_model_sha256, plan->jobs[i].left_model_sha256);
  }
  auto key = ReadFile(out / "key.json");
  ASSERT_TRUE(key.ok());
  EXPECT_NE(key->find("\"model_sha256\": \"" + *sha + "\""), std::string::npos) << *key;
  auto plan_json = ReadFile(out / "plan.json");
  ASSERT_TRUE(plan_json.ok());
  EXPECT_NE(plan_json->find("\"left_model_sha256\": \"" + *sha + "\""), std::string::npos);

  // The fingerprint follows the model's content, not only its path.
  StimulusJob job = plan->jobs[0];
  const std::string before = JobFingerprint(job, "real");
  job.left_model_sha256 = "0" + job.left_model_sha256;
  EXPECT_NE(JobFingerprint(job, "real"), before);
  job = plan->jobs[0];
  job.left_source = job.left_source == "template" ? "framewise" : "template";
  EXPECT_NE(JobFingerprint(job, "real"), before);
  // Everything else that changes pixels or sound: the renderer, scene, size, motion, overlay.
  job = plan->jobs[0];
  EXPECT_EQ(JobFingerprint(job, "real"), before);
  EXPECT_NE(JobFingerprint(job, "preview"), before);
  for (int field = 0; field < 6; ++field) {
    job = plan->jobs[0];
    switch (field) {
      case 0:
        job.scene_sha256 += "0";
        break;
      case 1:
        job.width_px += 2;
        break;
      case 2:
        job.height_px += 2;
        break;
      case 3:
        job.left_motion_sha256 += "0";
        break;
      case 4:
        job.overlay_text = "x";
        break;
      case 5:
        job.pad = !job.pad;
        break;
    }
    EXPECT_NE(JobFingerprint(job, "real"), before) << "field " << field;
  }
}

TEST(PlanTest, SideBySideLayoutMakesOneCompositePerTrial) {
  TempDir dir;
  StudySpec spec =
      Spec(dir, "\"design\":\"paper\",\"participants\":2,\"layout\":\"side_by_side\"", 4, 3);
  auto plan = MakePlan(spec);
  ASSERT_TRUE(plan.ok());
  for (const auto& p : plan->participants) {
    for (const auto& t : p.trials) {
      EXPECT_TRUE(t.left_video.empty());
      ASSERT_FALSE(t.video.empty());
      for (const auto& j : plan->jobs) {
        if (j.id + ".mp4" != t.video) continue;
        EXPECT_EQ(j.left_system, t.left_system);
        EXPECT_EQ(j.right_system, t.right_system);
      }
    }
  }
}

// "match_motion_level": checked when the study is read (naming the file and the key), carried
// by exactly the videos it scales (the reference's files with their hashes, the scaled
// sides), recorded in plan.json, and absent from everything else: a plan with it off, or the
// reference's own videos with it on, are byte for byte the plan and fingerprints without it.
TEST(PlanTest, MotionLevelMatchingReachesOnlyTheVideosItScales) {
  TempDir dir;
  const std::string stories = WriteStories(dir.path(), 3, 2);
  const auto parse = [&](const std::string& systems, const std::string& extra) {
    return ParseStudySpec(
        "{\"name\":\"lv\",\"design\":\"all_pairs\",\"participants\":3,"
        "\"comparisons_per_participant\":2,\"systems\":" +
            systems + ",\"stories\":" + stories + extra + "}",
        "study.json", dir.path());
  };
  const std::string four =
      std::string(kThreeSystems).substr(0, std::string(kThreeSystems).size() - 1) +
      ",{\"id\":\"sub\",\"source\":\"files\"}]";
  for (int i = 0; i < 3; ++i) {
    headwarp::testing::WriteText(dir / ("s" + std::to_string(i) + "_sub.bvh"), "HIERARCHY");
  }
  const auto parse_four = [&](const std::string& extra) {
    std::string st = stories;
    for (int i = 0; i < 3; ++i) {
      const std::string id = "s" + std::to_string(i);
      const std::string from = "\"mocap\":\"" + id + ".bvh\"";
      st.replace(st.find(from), from.size(), from + ",\"motion\":{\"sub\":\"" + id + "_sub.bvh\"}");
    }
    return ParseStudySpec(
        "{\"name\":\"lv\",\"design\":\"all_pairs\",\"participants\":6,"
        "\"comparisons_per_participant\":2,\"systems\":" +
            four + ",\"stories\":" + st + extra + "}",
        "study.json", dir.path());
  };
  // Errors name the study file and the key.
  for (const auto& [extra, wanted] : std::vector<std::pair<std::string, std::string>>{
           {",\"match_motion_level\":{\"referense\":\"natural\"}",
            "study.json: unknown key 'referense' in match_motion_level"},
           {",\"match_motion_level\":{\"reference\":\"nobody\"}",
            "study.json: match_motion_level.reference 'nobody' names no system"},
           {",\"match_motion_level\":\"yes\"", "study.json: match_motion_level must be"},
           {",\"match_motion_level\":{\"scale_files\":1}",
            "study.json: match_motion_level.scale_files must be true or false"}}) {
    auto bad = parse(kThreeSystems, extra);
    ASSERT_FALSE(bad.ok()) << extra;
    EXPECT_EQ(bad.status().code(), StatusCode::kInvalidInput);
    EXPECT_NE(bad.status().ToString().find(wanted), std::string::npos) << bad.status().ToString();
  }
  auto no_natural =
      parse("[{\"id\":\"template\"},{\"id\":\"framewise\"}]", ",\"match_motion_level\":true");
  ASSERT_FALSE(no_natural.ok());
  EXPECT_NE(no_natural.status().message().find("has no natural system"), std::string::npos)
      << no_natural.status().message();

  auto off = parse(kThreeSystems, "");
  auto off_explicit = parse(kThreeSystems, ",\"match_motion_level\":false");
  auto on = parse(kThreeSystems, ",\"match_motion_level\":true");
  ASSERT_TRUE(off.ok() && off_explicit.ok() && on.ok()) << on.status().ToString();
  EXPECT_EQ(on->match_motion_level.reference, "natural");
  auto plan_off = MakePlan(*off), plan_off2 = MakePlan(*off_explicit), plan_on = MakePlan(*on);
  ASSERT_TRUE(plan_off.ok() && plan_off2.ok() && plan_on.ok());
  EXPECT_EQ(PlanJson(*plan_off), PlanJson(*plan_off2));
  EXPECT_EQ(PlanJson(*plan_off).find("match_motion_level"), std::string::npos);
  EXPECT_NE(PlanJson(*plan_on).find("\"match_motion_level\": {\n   \"reference\": \"natural\""),
            std::string::npos)
      << PlanJson(*plan_on).substr(0, 800);
  ASSERT_EQ(plan_on->jobs.size(), plan_off->jobs.size());
  int scaled = 0;
  for (size_t i = 0; i < plan_on->jobs.size(); ++i) {
    const StimulusJob& a = plan_off->jobs[i];
    const StimulusJob& b = plan_on->jobs[i];
    ASSERT_EQ(a.id, b.id) << "ids do not depend on matching";
    EXPECT_EQ(JobFingerprint(a, "real"), JobFingerprint(plan_off2->jobs[i], "real"));
    EXPECT_TRUE(a.level_match.reference.empty());
    if (b.left_system == "natural") {
      EXPECT_TRUE(b.level_match.reference.empty()) << "the reference is never scaled";
      EXPECT_EQ(JobFingerprint(a, "real"), JobFingerprint(b, "real"));
      continue;
    }
    ++scaled;
    EXPECT_EQ(b.level_match.reference, "natural");
    EXPECT_EQ(b.level_match.source, "natural");
    EXPECT_EQ(b.level_match.motion, b.mocap_path);
    EXPECT_EQ(b.level_match.motion_sha256.size(), 64u);
    EXPECT_TRUE(b.level_match.left);
    EXPECT_FALSE(b.level_match.right);
    EXPECT_NE(JobFingerprint(a, "real"), JobFingerprint(b, "real"));
    StimulusJob c = b;
    c.level_match.motion_sha256[0] = c.level_match.motion_sha256[0] == '0' ? '1' : '0';
    EXPECT_NE(JobFingerprint(c, "real"), JobFingerprint(b, "real"));
  }
  EXPECT_GT(scaled, 0);
  const auto out = dir / "plan_on";
  ASSERT_TRUE(WritePlan(*plan_on, out).ok());
  auto jobs = LoadJobs(out);
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  for (size_t i = 0; i < jobs->size(); ++i) {
    EXPECT_EQ(JobFingerprint((*jobs)[i], "real"), JobFingerprint(plan_on->jobs[i], "real")) << i;
  }

  // A template reference: natural stays as captured, the files system as submitted unless
  // scale_files; the reference's model travels with the job.
  for (const bool scale_files : {false, true}) {
    auto spec = parse_four(",\"match_motion_level\":{\"reference\":\"template\",\"scale_files\":" +
                           std::string(scale_files ? "true" : "false") + "}");
    ASSERT_TRUE(spec.ok()) << spec.status().ToString();
    auto plan = MakePlan(*spec);
    ASSERT_TRUE(plan.ok()) << plan.status().ToString();
    std::map<std::string, bool> is_scaled;
    for (const StimulusJob& j : plan->jobs) {
      is_scaled[j.left_system] = !j.level_match.reference.empty();
      if (j.level_match.reference.empty()) continue;
      EXPECT_EQ(j.level_match.source, "template");
      EXPECT_EQ(j.level_match.model, plan->spec.systems[1].model);
      EXPECT_EQ(j.level_match.model_sha256, plan->spec.systems[1].model_sha256);
    }
    EXPECT_FALSE(is_scaled["natural"]);
    EXPECT_FALSE(is_scaled["template"]);
    EXPECT_TRUE(is_scaled["framewise"]);
    EXPECT_EQ(is_scaled["sub"], scale_files);
  }
}

// A GENEA-style evaluation: natural motion, the two built-in systems and seven submitted
// systems read from files, every ordered pairing of the ten shown equally often.
TEST(PlanTest, TenSystemsWithFilesBalanceInAllPairs) {
  TempDir dir;
  std::string systems = "[{\"id\":\"natural\"},{\"id\":\"template\"},{\"id\":\"framewise\"}";
  std::vector<std::string> submitted;
  for (int k = 0; k < 7; ++k) {
    submitted.push_back("S" + std::to_string(k));
    systems += ",{\"id\":\"" + submitted.back() + "\",\"source\":\"files\"}";
  }
  systems += "]";
  std::string stories = "[";
  for (int st = 0; st < 10; ++st) {
    const std::string id = "s" + std::to_string(st);
    headwarp::testing::WriteText(dir / (id + ".wav"), "RIFF");
    headwarp::testing::WriteText(dir / (id + ".bvh"), "HIERARCHY " + id);
    std::string motion;
    for (const std::string& sys : submitted) {
      headwarp::testing::WriteText(dir / (id + "_" + sys + ".bvh"), "HIERARCHY " + id + sys);
      motion +=
          std::string(motion.empty() ? "" : ",") + "\"" + sys + "\":\"" + id + "_" + sys + ".bvh\"";
    }
    stories += std::string(st ? "," : "") + "{\"id\":\"" + id + "\",\"audio\":\"" + id +
               ".wav\",\"mocap\":\"" + id + ".bvh\",\"motion\":{" + motion + "}}";
  }
  stories += "]";
  // 9 participants x 10 comparisons = 90 = 10 x 9 ordered pairings, each once.
  const std::string json =
      "{\"name\":\"genea\",\"design\":\"all_pairs\",\"participants\":9,"
      "\"comparisons_per_participant\":10,\"attention_checks\":1,\"systems\":" +
      systems + ",\"stories\":" + stories + "}";
  auto spec = ParseStudySpec(json, "study.json", dir.path());
  ASSERT_TRUE(spec.ok()) << spec.status().ToString();
  auto plan = MakePlan(*spec);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  std::map<std::pair<std::string, std::string>, int> pairings;
  std::map<std::string, int> left, right;
  for (const auto& p : plan->participants) {
    for (const auto& t : p.trials) {
      if (!t.attention_check.empty()) continue;
      ++pairings[{t.left_system, t.right_system}];
      ++left[t.left_system];
      ++right[t.right_system];
    }
  }
  EXPECT_EQ(pairings.size(), 90u);
  for (const auto& [pair, count] : pairings) {
    EXPECT_EQ(count, 1) << pair.first << " vs " << pair.second;
  }
  for (const auto& sys : spec->systems) {
    EXPECT_EQ(left[sys.id], 9) << sys.id;
    EXPECT_EQ(right[sys.id], 9) << sys.id;
  }
  // Each files system's videos read that story's file, hashed at plan time.
  int files_jobs = 0;
  for (const auto& j : plan->jobs) {
    if (j.left_source != "files") continue;
    ++files_jobs;
    const std::filesystem::path expected = dir / (j.story_id + "_" + j.left_system + ".bvh");
    EXPECT_EQ(j.left_motion, expected);
    auto sha = Sha256File(expected);
    ASSERT_TRUE(sha.ok());
    EXPECT_EQ(j.left_motion_sha256, *sha);
    EXPECT_TRUE(j.left_model.empty());
  }
  EXPECT_GT(files_jobs, 0);
  // The written plan: LoadJobs gives the files back; HEMVIP pages name opaque videos only.
  const auto out = dir / "plan";
  ASSERT_TRUE(WritePlan(*plan, out).ok());
  auto jobs = LoadJobs(out);
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  for (size_t i = 0; i < jobs->size(); ++i) {
    EXPECT_EQ((*jobs)[i].left_motion, plan->jobs[i].left_motion);
    EXPECT_EQ((*jobs)[i].left_motion_sha256, plan->jobs[i].left_motion_sha256);
    EXPECT_EQ((*jobs)[i].scene_sha256, plan->jobs[i].scene_sha256);
  }
  for (const auto& p : plan->participants) {
    const std::string hemvip = HemvipConfigJson(*plan, p);
    for (const std::string& sys : submitted) {
      EXPECT_EQ(hemvip.find("\"" + sys), std::string::npos) << "system name in " << p.id;
    }
  }
  auto key = ReadKey(out / "key.json");
  ASSERT_TRUE(key.ok()) << key.status().ToString();
  ASSERT_EQ(key->systems.size(), 10u);
  EXPECT_EQ(key->systems[5].source, SystemSource::kFiles);
}

// More jobs than MaxArraySize: the array has max_array_size tasks, each striding the plan.
TEST(PlanTest, SlurmArrayFitsAnyMaxArraySize) {
  TempDir dir;
  auto parsed =
      ParseStudySpec(std::string("{\"name\":\"big\",\"design\":\"all_pairs\",\"participants\":6,") +
                         "\"comparisons_per_participant\":4,\"systems\":" + testing::kThreeSystems +
                         ",\"stories\":" + WriteStories(dir.path(), 4, 3) + "}",
                     "study.json", dir.path());
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  auto plan = MakePlan(*parsed);
  ASSERT_TRUE(plan.ok());
  const size_t n = plan->jobs.size();
  ASSERT_GT(n, 5u);
  SlurmScriptOptions o;
  o.headwarp = "/opt/hw dir/bin/headwarp";
  o.max_array_size = 5;
  const std::string script = SlurmArrayScript(*plan, o);
  EXPECT_NE(script.find("#SBATCH --array=0-4\n"), std::string::npos) << script;
  EXPECT_NE(script.find("K < " + std::to_string(n) + "; K += 5"), std::string::npos) << script;
  EXPECT_NE(script.find("then HEADWARP='/opt/hw dir/bin/headwarp'; fi"), std::string::npos)
      << script;
  o.max_array_size = 100000;
  EXPECT_NE(SlurmArrayScript(*plan, o).find("#SBATCH --array=0-" + std::to_string(n - 1) + "\n"),
            std::string::npos);
  // Written: the plan folder's absolute path replaces the placeholder.
  ASSERT_TRUE(WritePlan(*plan, dir / "p", o, false).ok());
  auto written = ReadFile(dir / "p" / "render_array.sbatch");
  ASSERT_TRUE(written.ok());
  EXPECT_EQ(written->find("@PLAN_DIR"), std::string::npos);
  EXPECT_NE(written->find("#SBATCH --output=" + (dir / "p").string() + "/slurm/%A_%a.out"),
            std::string::npos)
      << *written;
}

}  // namespace
}  // namespace headwarp::study
