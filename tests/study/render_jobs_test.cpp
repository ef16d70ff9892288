// The worker pool with a job function that writes real MP4s (the ffmpeg CLI through
// RenderPreviewStimulus), so the skip-after-checking logic meets real files. Label e2e: it
// needs the ffmpeg executable.
#include "study/render_jobs.h"

#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>
#include <mutex>
#include <set>
#include <thread>

#include "core/file_util.h"
#include "core/log.h"
#include "study/mp4_check.h"
#include "study/preview_render.h"
#include "tests/common/test_support.h"

namespace headwarp::study {
namespace {

namespace fs = std::filesystem;
using headwarp::testing::TempDir;

std::vector<StimulusJob> MakeJobs(const fs::path& dir, int n, double duration_s = 0.4) {
  std::vector<StimulusJob> jobs;
  for (int i = 0; i < n; ++i) {
    StimulusJob j;
    j.id = "v" + std::to_string(1000 + i);
    j.story_id = "s";
    j.duration_s = duration_s;
    j.fps = 10;
    j.left_system = "template";
    j.seed = static_cast<uint64_t>(i);
    j.output_path = dir / "videos" / (j.id + ".mp4");
    jobs.push_back(j);
  }
  return jobs;
}

// Counts calls, the threads each job was given and the peak number running at once.
struct CountingRenderer {
  std::atomic<int> calls{0};
  std::atomic<int> running{0};
  std::atomic<int> peak{0};
  std::mutex mu;
  std::set<int> threads_seen;
  std::set<std::string> ids;

  StimulusJobFn Fn() {
    return [this](const StimulusJob& job) {
      ++calls;
      const int now = ++running;
      int p = peak.load();
      while (now > p && !peak.compare_exchange_weak(p, now)) {
      }
      {
        std::lock_guard<std::mutex> lock(mu);
        threads_seen.insert(job.threads);
        ids.insert(job.id);
      }
      Status s = RenderPreviewStimulus(job);
      --running;
      return s;
    };
  }
};

TEST(Mp4CheckTest, CompleteTruncatedAndForeignFiles) {
  TempDir dir;
  auto jobs = MakeJobs(dir.path(), 1, 0.8);
  ASSERT_TRUE(RenderPreviewStimulus(jobs[0]).ok());
  auto info = InspectMp4(jobs[0].output_path);
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_NEAR(info->duration_s, 0.8, 0.1);
  EXPECT_EQ(info->num_tracks, 2);
  EXPECT_TRUE(info->faststart);
  const auto size = fs::file_size(jobs[0].output_path);
  fs::copy_file(jobs[0].output_path, dir / "cut.mp4");
  fs::resize_file(dir / "cut.mp4", size * 2 / 3);
  auto cut = InspectMp4(dir / "cut.mp4");
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.status().message().find("truncated"), std::string::npos) << cut.status().message();
  headwarp::testing::WriteText(dir / "text.mp4", "this is not a video at all");
  EXPECT_FALSE(InspectMp4(dir / "text.mp4").ok());
  EXPECT_EQ(InspectMp4(dir / "missing.mp4").status().code(), StatusCode::kNotFound);
}

TEST(RenderJobsTest, RunsAllThenSkipsVerifiedOutputs) {
  TempDir dir;
  const auto jobs = MakeJobs(dir.path(), 6);
  CountingRenderer r;
  auto report = RunStimulusJobs(jobs, r.Fn(), {.jobs = 2, .threads_total = 2});
  ASSERT_TRUE(report.ok()) << report.status().ToString();
  EXPECT_EQ(report->rendered, 6);
  EXPECT_EQ(report->failed, 0) << (report->failures.empty() ? "" : report->failures[0]);
  EXPECT_EQ(report->workers, 2);
  EXPECT_EQ(report->threads_per_job, 1);
  EXPECT_EQ(r.threads_seen, (std::set<int>{1}));
  EXPECT_LE(r.peak.load(), 2);
  EXPECT_EQ(r.ids.size(), 6u);
  for (const auto& j : jobs) {
    EXPECT_TRUE(CheckFinishedOutput(j, 0.25).ok()) << j.id;
    EXPECT_FALSE(fs::exists(headwarp::PartPath(j.output_path)));
  }
  // Second run: everything is checked and skipped; the job function is never called.
  CountingRenderer again;
  auto second = RunStimulusJobs(jobs, again.Fn(), {.jobs = 2, .threads_total = 2});
  ASSERT_TRUE(second.ok());
  EXPECT_EQ(second->skipped, 6);
  EXPECT_EQ(second->rendered, 0);
  EXPECT_EQ(again.calls.load(), 0);
}

TEST(RenderJobsTest, RerendersDamagedWrongOrChangedOutputsOnly) {
  TempDir dir;
  auto jobs = MakeJobs(dir.path(), 4);
  CountingRenderer first;
  ASSERT_TRUE(RunStimulusJobs(jobs, first.Fn(), {.jobs = 1, .threads_total = 2}).ok());
  EXPECT_EQ(first.threads_seen, (std::set<int>{2})) << "one job at a time gets both threads";
  // Damage job 0 (truncated), replace job 1 by a video of the wrong length, change job 2's seed.
  fs::resize_file(jobs[0].output_path, fs::file_size(jobs[0].output_path) / 2);
  StimulusJob longer = jobs[1];
  longer.duration_s = 1.5;
  longer.output_path = dir / "long.mp4";
  ASSERT_TRUE(RenderPreviewStimulus(longer).ok());
  fs::copy_file(longer.output_path, jobs[1].output_path, fs::copy_options::overwrite_existing);
  jobs[2].seed = 77;
  CountingRenderer second;
  auto report = RunStimulusJobs(jobs, second.Fn(), {.jobs = 2, .threads_total = 2});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->rendered, 3);
  EXPECT_EQ(report->skipped, 1);
  EXPECT_EQ(second.ids, (std::set<std::string>{jobs[0].id, jobs[1].id, jobs[2].id}));
  for (const auto& j : jobs) EXPECT_TRUE(CheckFinishedOutput(j, 0.25).ok()) << j.id;
  // --force renders everything again.
  CountingRenderer forced;
  auto all = RunStimulusJobs(jobs, forced.Fn(), {.jobs = 2, .threads_total = 2, .force = true});
  ASSERT_TRUE(all.ok());
  EXPECT_EQ(forced.calls.load(), 4);
}

TEST(RenderJobsTest, SingleJobForArrays) {
  TempDir dir;
  const auto jobs = MakeJobs(dir.path(), 5);
  CountingRenderer r;
  auto report = RunStimulusJobs(jobs, r.Fn(), {.only_job = 3});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->rendered, 1);
  EXPECT_EQ(r.ids, (std::set<std::string>{jobs[3].id}));
  EXPECT_TRUE(fs::exists(jobs[3].output_path));
  EXPECT_FALSE(fs::exists(jobs[2].output_path));
  auto bad = RunStimulusJobs(jobs, r.Fn(), {.only_job = 5});
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("out of range"), std::string::npos);
}

TEST(RenderJobsTest, FailuresAreReportedAndOthersFinish) {
  TempDir dir;
  const auto jobs = MakeJobs(dir.path(), 4);
  StimulusJobFn fn = [&](const StimulusJob& job) -> Status {
    if (job.id == jobs[1].id) return IoError(job.id, "simulated crash");
    if (job.id == jobs[2].id) return Status::Ok();  // claims success, writes nothing
    if (job.id == jobs[3].id) {
      headwarp::testing::WriteText(job.output_path, "garbage");
      return Status::Ok();
    }
    return RenderPreviewStimulus(job);
  };
  auto report = RunStimulusJobs(jobs, fn, {.jobs = 2, .threads_total = 2});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->rendered, 1);
  EXPECT_EQ(report->failed, 3);
  ASSERT_EQ(report->failures.size(), 3u);
  std::string all;
  for (const auto& f : report->failures) all += f + "\n";
  EXPECT_NE(all.find("simulated crash"), std::string::npos) << all;
  EXPECT_NE(all.find("wrote no file"), std::string::npos) << all;
  EXPECT_NE(all.find(jobs[3].id + ": "), std::string::npos) << all;
  EXPECT_FALSE(CheckFinishedOutput(jobs[3], 0.25).ok());
}

TEST(RenderJobsTest, ModelChangedSincePlanningIsNotRendered) {
  TempDir dir;
  auto jobs = MakeJobs(dir.path(), 2);
  headwarp::testing::WriteText(dir / "model.json", "{\"format\":\"headwarp-template-model\"}");
  auto sha = Sha256File(dir / "model.json");
  ASSERT_TRUE(sha.ok());
  for (auto& j : jobs) {
    j.left_source = "template";
    j.left_model = dir / "model.json";
    j.left_model_sha256 = *sha;
  }
  EXPECT_TRUE(CheckModelsUnchanged(jobs[0]).ok());
  headwarp::testing::WriteText(dir / "model.json", "{\"format\":\"headwarp-template-model\"} ");
  CountingRenderer r;
  auto report = RunStimulusJobs(jobs, r.Fn(), {.jobs = 1, .threads_total = 1});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(r.calls, 0) << "nothing rendered with a model the plan does not describe";
  EXPECT_EQ(report->failed, 2);
  ASSERT_FALSE(report->failures.empty());
  EXPECT_NE(report->failures[0].find("model.json: the model file changed since the plan was made"),
            std::string::npos)
      << report->failures[0];
  // Restored: rendered.
  headwarp::testing::WriteText(dir / "model.json", "{\"format\":\"headwarp-template-model\"}");
  auto again = RunStimulusJobs(jobs, r.Fn(), {.jobs = 1, .threads_total = 1});
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->rendered, 2);
  EXPECT_EQ(r.calls, 2);
}

TEST(RenderJobsTest, NoOversubscription) {
  TempDir dir;
  const auto jobs = MakeJobs(dir.path(), 4);
  CountingRenderer r;
  ScopedLogCapture log;
  auto report = RunStimulusJobs(jobs, r.Fn(), {.jobs = 8, .threads_total = 2});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(report->workers, 2);
  EXPECT_LE(r.peak.load(), 2);
  EXPECT_TRUE(log.Contains(LogLevel::kWarning, "oversubscription"));
}

}  // namespace
}  // namespace headwarp::study
