// Running the render jobs of a plan: a local worker pool, idempotent re-runs, one job at a
// time for cluster job arrays.
//
//   LoadJobs(PLAN_DIR) -> RunStimulusJobs(jobs, job_fn, options) -> PLAN_DIR/videos/*.mp4
//
// Stages for each job, in order:
//  1. Skip check: the output exists, is a complete MP4 (InspectMp4) within
//     `duration_tolerance_s` of the job's duration, and its `<output>.done` record holds this
//     job's fingerprint (a hash of every field that changes the video). Anything else is
//     rendered again; `force` renders everything.
//  2. The stale `.done` record is removed; the job's model files must still have the SHA-256
//     the plan recorded (CheckModelsUnchanged); then `job_fn` renders (it must write
//     atomically: `x.part`, then rename, as media::Mp4Writer and core::AtomicFile do).
//  3. The new output is checked as in 1 and the `.done` record written. A job whose function
//     fails or whose output fails the check is reported; the other jobs go on.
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
};

struct RenderJobsReport {
  int rendered = 0;
  int skipped = 0;  // finished outputs that passed the check
  int failed = 0;
  std::vector<std::string> failures;  // "v1234...: <status>"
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
Status CheckFinishedOutput(const StimulusJob& job, double duration_tolerance_s);

// Ok when every model file of `job` still has the SHA-256 recorded at plan time.
Status CheckModelsUnchanged(const StimulusJob& job);

// Hex hash of the fields that determine the video (not `threads`, not the output folder;
// models by their SHA-256).
std::string JobFingerprint(const StimulusJob& job);

}  // namespace headwarp::study
