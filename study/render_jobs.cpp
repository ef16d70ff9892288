#include "study/render_jobs.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <mutex>
#include <thread>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/progress.h"
#include "study/mp4_check.h"

namespace headwarp::study {

namespace fs = std::filesystem;

namespace {
fs::path DonePath(const StimulusJob& job) {
  fs::path p = job.output_path;
  p += ".done";
  return p;
}
}  // namespace

std::string JobFingerprint(const StimulusJob& job) {
  // The model enters by its content (SHA-256), not its path: a moved copy renders the same.
  const std::string s = "headwarp-stimulus-2|" + job.id + "|" + job.audio_path.string() + "|" +
                        job.mocap_path.string() + "|" + FormatDouble(job.start_s) + "|" +
                        FormatDouble(job.duration_s) + "|" + job.left_system + "|" +
                        job.right_system + "|" + job.left_source + "|" + job.right_source + "|" +
                        job.left_model_sha256 + "|" + job.right_model_sha256 + "|" +
                        job.overlay_text + "|" + std::to_string(job.seed) + "|" +
                        FormatDouble(job.fps);
  return Sha256Hex(s);
}

Status CheckModelsUnchanged(const StimulusJob& job) {
  for (const auto& [model, planned] : {std::pair{&job.left_model, &job.left_model_sha256},
                                       std::pair{&job.right_model, &job.right_model_sha256}}) {
    if (model->empty()) continue;
    HW_ASSIGN_OR_RETURN(const std::string now, Sha256File(*model));
    if (now != *planned) {
      return InvalidInput(model->string(),
                          "the model file changed since the plan was made (SHA-256 " +
                              now.substr(0, 12) + "..., the plan has " + planned->substr(0, 12) +
                              "...)",
                          "re-plan (`headwarp stimuli plan ... --force`) so the plan and the key "
                          "record the model the videos show, or restore the file");
    }
  }
  return Status::Ok();
}

Status CheckFinishedOutput(const StimulusJob& job, double duration_tolerance_s) {
  const std::string out = job.output_path.string();
  if (!fs::exists(job.output_path)) return NotFound(out, "not rendered yet");
  HW_ASSIGN_OR_RETURN(const Mp4Info info, InspectMp4(job.output_path));
  if (std::abs(info.duration_s - job.duration_s) > duration_tolerance_s) {
    return InvalidInput(out, "lasts " + FormatDouble(info.duration_s) + " s but the job asks for " +
                                 FormatDouble(job.duration_s) + " s");
  }
  auto done = ReadFile(DonePath(job));
  if (!done.ok()) return NotFound(DonePath(job).string(), "no completion record");
  std::string recorded = *done;
  while (!recorded.empty() && (recorded.back() == '\n' || recorded.back() == '\r')) {
    recorded.pop_back();
  }
  if (recorded != JobFingerprint(job)) {
    return InvalidInput(DonePath(job).string(), "was rendered for different job settings");
  }
  return Status::Ok();
}

Result<RenderJobsReport> RunStimulusJobs(const std::vector<StimulusJob>& jobs,
                                         const StimulusJobFn& job_fn,
                                         const RenderJobsOptions& options) {
  std::vector<size_t> selected;
  if (options.only_job >= 0) {
    if (static_cast<size_t>(options.only_job) >= jobs.size()) {
      return InvalidInput("", "--job " + std::to_string(options.only_job) +
                                  " is out of range: the plan has " + std::to_string(jobs.size()) +
                                  " jobs (0 to " + std::to_string(jobs.size() - 1) + ")");
    }
    selected.push_back(static_cast<size_t>(options.only_job));
  } else {
    for (size_t i = 0; i < jobs.size(); ++i) selected.push_back(i);
  }
  RenderJobsReport report;
  // Stage 1 for all first, so the worker count and thread split fit the work really left.
  std::vector<size_t> pending;
  for (const size_t i : selected) {
    if (!options.force && CheckFinishedOutput(jobs[i], options.duration_tolerance_s).ok()) {
      ++report.skipped;
    } else {
      pending.push_back(i);
    }
  }
  int total = options.threads_total > 0 ? options.threads_total
                                        : static_cast<int>(std::thread::hardware_concurrency());
  total = std::max(total, 1);
  int workers = options.jobs > 0 ? options.jobs : total;
  if (workers > total) {
    LogWarning("--jobs " + std::to_string(workers) + " exceeds the " + std::to_string(total) +
               " available threads; running " + std::to_string(total) +
               " jobs at a time to avoid oversubscription");
    workers = total;
  }
  workers = std::max(1, std::min<int>(workers, static_cast<int>(pending.size())));
  report.workers = workers;
  report.threads_per_job = std::max(1, total / workers);
  if (pending.empty()) return report;

  ProgressReporter progress("rendering stimuli", static_cast<int64_t>(pending.size()), "videos");
  if (!options.show_progress) progress.set_enabled(false);
  std::atomic<size_t> next{0};
  std::mutex mu;
  auto work = [&] {
    for (;;) {
      const size_t k = next.fetch_add(1);
      if (k >= pending.size()) return;
      StimulusJob job = jobs[pending[k]];
      job.threads = report.threads_per_job;
      std::error_code ec;
      fs::remove(DonePath(job), ec);
      Status s = CheckModelsUnchanged(job);
      try {
        if (s.ok()) s = job_fn(job);
      } catch (const std::exception& e) {
        s = Internal(std::string("exception while rendering: ") + e.what());
      }
      if (s.ok() && !fs::exists(job.output_path)) {
        s = Internal(job.output_path.string() + ": the job reported success but wrote no file");
      }
      if (s.ok()) {
        auto info = InspectMp4(job.output_path);
        if (!info.ok()) {
          s = info.status();
        } else if (std::abs(info->duration_s - job.duration_s) > options.duration_tolerance_s) {
          s = InvalidInput(job.output_path.string(),
                           "the rendered video lasts " + FormatDouble(info->duration_s) +
                               " s instead of " + FormatDouble(job.duration_s) + " s");
        } else {
          s = WriteFileAtomic(DonePath(job), JobFingerprint(job) + "\n");
        }
      }
      {
        std::lock_guard<std::mutex> lock(mu);
        if (s.ok()) {
          ++report.rendered;
        } else {
          ++report.failed;
          report.failures.push_back(job.id + ": " + s.ToString());
        }
      }
      progress.Add(1);
    }
  };
  std::vector<std::thread> threads;
  for (int w = 1; w < workers; ++w) threads.emplace_back(work);
  work();
  for (auto& t : threads) t.join();
  progress.Finish();
  report.elapsed_s = progress.elapsed_s();
  std::sort(report.failures.begin(), report.failures.end());
  return report;
}

}  // namespace headwarp::study
