#include "study/render_jobs.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <thread>
#include <utility>
#include <variant>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/interrupt.h"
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

fs::path LockPath(const StimulusJob& job) {
  fs::path p = job.output_path;
  return p.replace_extension(".lock");
}

std::string HostName() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0) return "unknown-host";
  return host;
}

// The exclusive right to render one job: flock on PLAN_DIR/videos/<id>.lock, whose content
// names the holder ("host pid"). The kernel releases a flock when its holder dies, so a lock
// left by a killed worker is simply taken over. The lock file is removed by its holder on
// release; a worker that locked a file removed meanwhile (its inode no longer at the path)
// tries again, so two workers never hold "the" lock through different files.
class JobLock {
 public:
  JobLock() = default;
  JobLock(JobLock&& o) noexcept : fd_(std::exchange(o.fd_, -1)), path_(std::move(o.path_)) {}
  JobLock& operator=(JobLock&&) = delete;
  JobLock(const JobLock&) = delete;
  ~JobLock() {
    if (fd_ < 0) return;
    std::error_code ec;
    fs::remove(path_, ec);  // while still holding it
    ::close(fd_);
  }

  // A held lock, or the holder's "host, pid" when another worker has it.
  static Result<std::variant<JobLock, std::string>> TryAcquire(const fs::path& path) {
    std::error_code ec;
    fs::create_directories(path.parent_path(), ec);  // the videos folder
    for (int attempt = 0; attempt < 100; ++attempt) {
      const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
      if (fd < 0) {
        return IoError(path.string(),
                       std::string("cannot open the job lock: ") + std::strerror(errno),
                       "check that the plan's videos/ folder is writable");
      }
      if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
        const int err = errno;
        if (err != EWOULDBLOCK) {
          ::close(fd);
          return IoError(path.string(), std::string("cannot lock: ") + std::strerror(err));
        }
        std::string holder = ReadHolder(fd);
        ::close(fd);
        while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) {
          holder.pop_back();
        }
        const size_t space = holder.find(' ');
        if (space != std::string::npos)
          holder = holder.substr(0, space) + ", pid" + holder.substr(space);
        return std::variant<JobLock, std::string>(holder.empty() ? "unknown" : holder);
      }
      struct stat held = {}, now = {};
      if (::fstat(fd, &held) == 0 && ::stat(path.c_str(), &now) == 0 && held.st_ino == now.st_ino &&
          held.st_dev == now.st_dev) {
        const std::string me = HostName() + " " + std::to_string(::getpid()) + "\n";
        if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, me.data(), me.size(), 0) < 0) {
          ::close(fd);
          return IoError(path.string(), "cannot write the job lock's holder");
        }
        JobLock lock;
        lock.fd_ = fd;
        lock.path_ = path;
        return std::variant<JobLock, std::string>(std::move(lock));
      }
      ::close(fd);  // the file was removed by its previous holder after we opened it
    }
    return Internal(path.string() + ": the job lock keeps being replaced");
  }

 private:
  // The holder's "host pid" line. The holder writes it just after taking the lock, so a
  // worker that arrives in between sees an empty or partial file: wait briefly (up to
  // 200 ms) for the line to end before calling the holder unknown.
  static std::string ReadHolder(int fd) {
    std::string line;
    for (int tries = 0; tries < 40; ++tries) {
      char buf[300] = {};
      const ssize_t got = ::pread(fd, buf, sizeof buf - 1, 0);
      line.assign(buf, got > 0 ? static_cast<size_t>(got) : 0);
      if (!line.empty() && line.back() == '\n') return line;
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return line;
  }

  int fd_ = -1;
  fs::path path_;
};

// A name no other process or thread uses: PLAN_DIR/videos/.<id>.<host>-<pid>-<n>.mp4.
fs::path TemporaryOutput(const StimulusJob& job) {
  static std::atomic<uint64_t> counter{0};
  return job.output_path.parent_path() /
         ("." + job.id + "." + HostName() + "-" + std::to_string(::getpid()) + "-" +
          std::to_string(counter++) + ".mp4");
}

// Temporary files of `job` left by workers that died (only the lock holder calls this, so
// none of them is being written).
void RemoveAbandonedTemporaries(const StimulusJob& job) {
  std::error_code ec;
  const std::string prefix = "." + job.id + ".";
  for (const auto& entry : fs::directory_iterator(job.output_path.parent_path(), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(prefix, 0) == 0) fs::remove(entry.path(), ec);
  }
}

}  // namespace

std::string JobFingerprint(const StimulusJob& job, std::string_view renderer_id) {
  // Files enter by their content (SHA-256), not their path: a moved copy renders the same.
  const std::vector<std::string> fields = {
      "headwarp-stimulus-3",
      std::string(renderer_id),
      job.id,
      job.audio_path.string(),
      FormatDouble(job.start_s),
      FormatDouble(job.duration_s),
      job.left_system,
      job.right_system,
      job.left_source,
      job.right_source,
      job.left_model_sha256,
      job.right_model_sha256,
      job.left_motion_sha256,
      job.right_motion_sha256,
      job.scene_sha256,
      std::to_string(job.width_px) + "x" + std::to_string(job.height_px),
      job.pad ? "pad" : "nopad",
      job.overlay_text,
      std::to_string(job.seed),
      FormatDouble(job.fps)};
  std::string s;
  for (const std::string& f : fields) s += f + "|";
  // Import options enter only when set, so plans without them keep their fingerprints.
  for (const auto& [key, value] : job.motion_read) s += "motion_read." + key + "=" + value + "|";
  // Motion-level matching likewise, only for the videos it scales; the measure and the
  // factor range are the renderer's (synth/motion/motion_level.h) and enter by version.
  if (const JobLevelMatch& lm = job.level_match; !lm.reference.empty()) {
    s += "match_motion_level-1|" + lm.reference + "|" + lm.source + "|" + lm.model_sha256 + "|" +
         lm.motion_sha256 + "|" + (lm.left ? "left" : "") + "|" + (lm.right ? "right" : "") + "|";
  }
  return Sha256Hex(s);
}

Status CheckInputsUnchanged(const StimulusJob& job) {
  const std::vector<std::pair<const fs::path*, const std::string*>> files = {
      {&job.left_model, &job.left_model_sha256},
      {&job.right_model, &job.right_model_sha256},
      {&job.left_motion, &job.left_motion_sha256},
      {&job.right_motion, &job.right_motion_sha256},
      {&job.level_match.model, &job.level_match.model_sha256},
      {&job.level_match.motion, &job.level_match.motion_sha256},
      {&job.scene, &job.scene_sha256}};
  for (const auto& [file, planned] : files) {
    if (file->empty()) continue;
    HW_ASSIGN_OR_RETURN(const std::string now, Sha256File(*file));
    if (now != *planned) {
      return InvalidInput(file->string(),
                          "the file changed since the plan was made (SHA-256 " + now.substr(0, 12) +
                              "..., the plan has " + planned->substr(0, 12) + "...)",
                          "re-plan (`headwarp stimuli plan ... --force`) so the plan and the key "
                          "record what the videos show, or restore the file");
    }
  }
  return Status::Ok();
}

Status CheckFinishedOutput(const StimulusJob& job, double duration_tolerance_s,
                           std::string_view renderer_id) {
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
  if (recorded != JobFingerprint(job, renderer_id)) {
    return InvalidInput(DonePath(job).string(),
                        "was rendered for different job settings or by another renderer");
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
    if (!options.force &&
        CheckFinishedOutput(jobs[i], options.duration_tolerance_s, options.renderer_id).ok()) {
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
  enum class Outcome { kRendered, kSkipped, kBusy, kFailed };
  // Stages 2 and 3 for one job, under its lock.
  // Sets *outcome to what happened unless it returns an error (then: failed).
  const auto run_one = [&](StimulusJob job, Outcome* outcome, std::string* note) -> Status {
    job.threads = report.threads_per_job;
    HW_ASSIGN_OR_RETURN(auto acquired, JobLock::TryAcquire(LockPath(job)));
    if (auto* holder = std::get_if<std::string>(&acquired)) {
      *note = job.id + ": being rendered by another worker (" + *holder + ")";
      *outcome = Outcome::kBusy;
      return Status::Ok();
    }
    const JobLock lock = std::move(std::get<JobLock>(acquired));
    // Another worker may have finished it between stage 1 and the lock.
    if (!options.force &&
        CheckFinishedOutput(job, options.duration_tolerance_s, options.renderer_id).ok()) {
      *outcome = Outcome::kSkipped;
      return Status::Ok();
    }
    RemoveAbandonedTemporaries(job);
    std::error_code ec;
    fs::remove(DonePath(job), ec);
    HW_RETURN_IF_ERROR(CheckInputsUnchanged(job));
    const fs::path final_path = job.output_path;
    StimulusJob work = job;
    work.output_path = TemporaryOutput(job);
    Status s;
    try {
      s = job_fn(work);
    } catch (const std::exception& e) {
      s = Internal(std::string("exception while rendering: ") + e.what());
    }
    if (s.ok() && !fs::exists(work.output_path)) {
      s = Internal(final_path.string() + ": the job reported success but wrote no file");
    }
    if (s.ok()) {
      auto info = InspectMp4(work.output_path);
      if (!info.ok()) {
        s = info.status();
      } else if (std::abs(info->duration_s - job.duration_s) > options.duration_tolerance_s) {
        s = InvalidInput(final_path.string(),
                         "the rendered video lasts " + FormatDouble(info->duration_s) +
                             " s instead of " + FormatDouble(job.duration_s) + " s");
      }
    }
    if (s.ok()) {
      // Only the lock holder renames onto the final name, then records completion.
      fs::rename(work.output_path, final_path, ec);
      if (ec) s = IoError(final_path.string(), "cannot rename the finished video: " + ec.message());
    }
    if (s.ok()) s = WriteFileAtomic(DonePath(job), JobFingerprint(job, options.renderer_id) + "\n");
    if (!s.ok()) fs::remove(work.output_path, ec);
    *outcome = Outcome::kRendered;
    return s;
  };
  auto work = [&] {
    for (;;) {
      const size_t k = next.fetch_add(1);
      if (k >= pending.size() || InterruptRequested()) return;  // core/interrupt.h
      const StimulusJob& job = jobs[pending[k]];
      std::string note;
      Outcome outcome = Outcome::kFailed;
      Status status;
      try {
        status = run_one(job, &outcome, &note);
      } catch (const std::exception& e) {
        status = Internal(std::string("exception: ") + e.what());
      }
      if (!status.ok()) outcome = Outcome::kFailed;
      {
        std::lock_guard<std::mutex> lock(mu);
        switch (outcome) {
          case Outcome::kRendered:
            ++report.rendered;
            break;
          case Outcome::kSkipped:
            ++report.skipped;
            break;
          case Outcome::kBusy:
            ++report.busy;
            report.busy_jobs.push_back(note);
            LogInfo(note);
            break;
          case Outcome::kFailed:
            ++report.failed;
            report.failures.push_back(job.id + ": " + status.ToString());
            break;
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
  std::sort(report.busy_jobs.begin(), report.busy_jobs.end());
  return report;
}

}  // namespace headwarp::study
