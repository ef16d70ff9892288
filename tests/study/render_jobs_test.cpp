// The worker pool with a job function that writes real MP4s (the ffmpeg CLI through
// RenderPreviewStimulus), so the skip-after-checking logic meets real files. Label e2e: it
// needs the ffmpeg executable.
#include "study/render_jobs.h"

#include <gtest/gtest.h>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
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
    EXPECT_TRUE(CheckFinishedOutput(j, 0.25, "").ok()) << j.id;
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
  for (const auto& j : jobs) EXPECT_TRUE(CheckFinishedOutput(j, 0.25, "").ok()) << j.id;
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
  EXPECT_FALSE(CheckFinishedOutput(jobs[3], 0.25, "").ok());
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
  EXPECT_TRUE(CheckInputsUnchanged(jobs[0]).ok());
  headwarp::testing::WriteText(dir / "model.json", "{\"format\":\"headwarp-template-model\"} ");
  CountingRenderer r;
  auto report = RunStimulusJobs(jobs, r.Fn(), {.jobs = 1, .threads_total = 1});
  ASSERT_TRUE(report.ok());
  EXPECT_EQ(r.calls, 0) << "nothing rendered with a model the plan does not describe";
  EXPECT_EQ(report->failed, 2);
  ASSERT_FALSE(report->failures.empty());
  EXPECT_NE(report->failures[0].find("model.json: the file changed since the plan was made"),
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

// Files in the videos folder other than finished videos and their .done records.
std::vector<std::string> Leftovers(const fs::path& videos) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(videos)) {
    const std::string name = e.path().filename().string();
    const bool video = e.path().extension() == ".mp4" && name[0] != '.';
    const bool done = name.size() > 9 && name.substr(name.size() - 9) == ".mp4.done";
    if (!video && !done) out.push_back(name);
  }
  return out;
}

// Two pools on the same plan at once (as two array tasks or two submissions would be): each
// job is rendered exactly once, by whichever worker holds its lock; every MP4 is complete and
// its .done matches; no temporary or lock file is left behind.
TEST(RenderJobsTest, OverlappingPoolsRenderEachJobOnce) {
  TempDir dir;
  const auto jobs = MakeJobs(dir.path(), 6);
  CountingRenderer r;
  const StimulusJobFn slow = [&](const StimulusJob& job) {
    std::this_thread::sleep_for(std::chrono::milliseconds(150));  // widen the overlap
    return r.Fn()(job);
  };
  Result<RenderJobsReport> a = InvalidInput("", "not run"), b = InvalidInput("", "not run");
  const RenderJobsOptions o{
      .jobs = 2, .threads_total = 2, .show_progress = false, .renderer_id = "test"};
  std::thread ta([&] { a = RunStimulusJobs(jobs, slow, o); });
  std::thread tb([&] { b = RunStimulusJobs(jobs, slow, o); });
  ta.join();
  tb.join();
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->failed + b->failed, 0);
  EXPECT_EQ(r.calls.load(), 6) << "every job rendered once";
  EXPECT_EQ(a->rendered + b->rendered, 6);
  EXPECT_EQ(a->rendered + a->skipped + a->busy, 6);
  EXPECT_EQ(b->rendered + b->skipped + b->busy, 6);
  for (const auto* rep : {&*a, &*b}) {
    for (const std::string& note : rep->busy_jobs) {
      EXPECT_NE(note.find("being rendered by another worker ("), std::string::npos) << note;
      EXPECT_NE(note.find(", pid " + std::to_string(::getpid())), std::string::npos) << note;
    }
  }
  for (const auto& j : jobs) EXPECT_TRUE(CheckFinishedOutput(j, 0.25, "test").ok()) << j.id;
  EXPECT_EQ(Leftovers(dir / "videos"), std::vector<std::string>{});
}

// A lock held elsewhere is reported and left alone (not a failure); once its holder is gone
// (the kernel releases a flock with the process) the lock is taken over.
TEST(RenderJobsTest, HeldLockIsLeftAloneAndADeadHoldersLockTakenOver) {
  TempDir dir;
  const auto jobs = MakeJobs(dir.path(), 2);
  fs::create_directories(dir / "videos");
  const fs::path lock_path = dir / "videos" / (jobs[0].id + ".lock");
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  const std::string holder = "otherhost 4242\n";
  ASSERT_EQ(::write(fd, holder.data(), holder.size()), static_cast<ssize_t>(holder.size()));
  CountingRenderer r;
  auto held = RunStimulusJobs(jobs, r.Fn(), {.jobs = 1, .threads_total = 1});
  ASSERT_TRUE(held.ok());
  EXPECT_EQ(held->failed, 0);
  EXPECT_EQ(held->busy, 1);
  EXPECT_EQ(held->rendered, 1);
  ASSERT_EQ(held->busy_jobs.size(), 1u);
  EXPECT_EQ(held->busy_jobs[0],
            jobs[0].id + ": being rendered by another worker (otherhost, pid 4242)");
  EXPECT_FALSE(fs::exists(jobs[0].output_path));
  ::close(fd);  // the holder "dies": its lock file stays, its flock goes
  ASSERT_TRUE(fs::exists(lock_path));
  auto after = RunStimulusJobs(jobs, r.Fn(), {.jobs = 1, .threads_total = 1});
  ASSERT_TRUE(after.ok());
  EXPECT_EQ(after->rendered, 1);
  EXPECT_EQ(after->skipped, 1);
  EXPECT_TRUE(CheckFinishedOutput(jobs[0], 0.25, "").ok());
  EXPECT_FALSE(fs::exists(lock_path));
}

// The renderer is part of the fingerprint: previews are never kept by the real renderer.
TEST(RenderJobsTest, APreviewIsNeverKeptByTheRealRenderer) {
  TempDir dir;
  const auto jobs = MakeJobs(dir.path(), 2);
  CountingRenderer r;
  ASSERT_TRUE(
      RunStimulusJobs(jobs, r.Fn(), {.jobs = 1, .threads_total = 1, .renderer_id = "preview"})
          .ok());
  EXPECT_FALSE(CheckFinishedOutput(jobs[0], 0.25, "real").ok());
  auto real = RunStimulusJobs(jobs, r.Fn(), {.jobs = 1, .threads_total = 1, .renderer_id = "real"});
  ASSERT_TRUE(real.ok());
  EXPECT_EQ(real->rendered, 2);
  auto again =
      RunStimulusJobs(jobs, r.Fn(), {.jobs = 1, .threads_total = 1, .renderer_id = "real"});
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->skipped, 2);
  EXPECT_EQ(r.calls.load(), 4);
}

}  // namespace
}  // namespace headwarp::study
