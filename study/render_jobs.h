// Running the render jobs of a plan: a local worker pool, idempotent re-runs, one job at a
// time for cluster job arrays, any number of workers (threads, processes, hosts sharing the
// plan folder) at once.
//
//   LoadJobs(PLAN_DIR) -> RunStimulusJobs(jobs, job_fn, options) -> PLAN_DIR/videos/*.mp4
//
// Stages for each job, in order:
//  1. Skip check: the output exists, is a complete MP4 (InspectMp4) within
//     `duration_tolerance_s` of the job's duration, and its `<output>.done` record holds this
//     job's fingerprint (JobFingerprint: every field that changes the pixels or the sound,
//     files by SHA-256, and the renderer's id). Anything else is rendered again; `force`
//     renders everything.
//  2. Lock: an exclusive flock on videos/<id>.lock (its content: the holder's host and pid).
//     Held by another worker: the job is reported as "being rendered by another worker
//     (host, pid)" and counted in `busy`, not failed. A lock whose holder died is released by
//     the kernel and taken over. Under the lock the skip check runs again.
//  3. The stale `.done` and temporaries of dead workers are removed; the job's files must
//     still have the SHA-256 the plan recorded (CheckInputsUnchanged); `job_fn` renders into a
//     name of this process and thread (videos/.<id>.<host>-<pid>-<n>.mp4; StimulusJob::
//     output_path is set to it).
//  4. The temporary is checked as in 1, renamed onto the output by the lock holder alone, and
//     the `.done` record written. A job whose function fails or whose output fails the check
//     is reported; the other jobs go on.
//
// Threads: each job is itself multi-threaded (tracing and encoding). The pool runs
// `jobs` workers and gives each job `threads_total / workers` threads in StimulusJob::threads,
// so workers × threads never exceeds the cores (no oversubscription); `jobs` above
// `threads_total` is lowered with a warning. With two cores the default is two jobs of one
// thread each: per-job serial stages (decoding, synthesis, muxing) then overlap. Results do
// not depend on the split: a video is a function of its job alone.
#pragma once

#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "study/plan.h"

namespace headwarp::study {

using StimulusJobFn = std::function<Status(const StimulusJob&)>;

struct RenderJobsOptions {
  int jobs = 0;           // concurrent jobs; 0 = threads_total
  int threads_total = 0;  // threads to share out; 0 = std::thread::hardware_concurrency()
  int only_job = -1;      // >= 0: run only jobs[only_job] (a Slurm array task)
  bool force = false;     // render even outputs that pass the skip check
  double duration_tolerance_s = 0.25;  // AAC priming and frame rounding make files a bit longer
  bool show_progress = true;           // ProgressReporter on stderr (terminals only)
  // Names what job_fn renders with (preview or the real renderer and its encoder settings);
  // part of every fingerprint, so a preview is never kept by a real render.
  std::string renderer_id = "";
};

struct RenderJobsReport {
  int rendered = 0;
  int skipped = 0;  // finished outputs that passed the check
  int failed = 0;
  int busy = 0;                        // being rendered by another worker: left to it
  std::vector<std::string> failures;   // "v1234...: <status>"
  std::vector<std::string> busy_jobs;  // "v1234...: being rendered by another worker (host, pid)"
  int workers = 0;
  int threads_per_job = 0;
  double elapsed_s = 0;
};

// Runs the jobs. An error only for bad options (e.g. only_job out of range); job failures are
// counted in the report.
Result<RenderJobsReport> RunStimulusJobs(const std::vector<StimulusJob>& jobs,
                                         const StimulusJobFn& job_fn,
                                         const RenderJobsOptions& options);

// Ok when `job`'s output can be kept (stage 1 above); otherwise why not.
Status CheckFinishedOutput(const StimulusJob& job, double duration_tolerance_s,
                           std::string_view renderer_id);

// Ok when every model, motion and scene file of `job` still has the SHA-256 of plan time.
Status CheckInputsUnchanged(const StimulusJob& job);

// Hex hash of the fields that determine the video and of `renderer_id` (not `threads`, not
// the output folder; files by their SHA-256).
std::string JobFingerprint(const StimulusJob& job, std::string_view renderer_id);

}  // namespace headwarp::study
