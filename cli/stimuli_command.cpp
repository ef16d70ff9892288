// headwarp stimuli plan STUDY.json -o PLAN_DIR     balanced A/B plan, key, page, Slurm script
// headwarp stimuli render PLAN_DIR [--jobs N] [--job K]   render the plan's videos (docs/study.md)
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <thread>
#include <utility>
#include <vector>

#include "cli/commands.h"
#include "core/csv.h"
#include "core/interrupt.h"
#include "core/log.h"
#include "core/resources.h"
#include "media/audio.h"
#include "pipeline/render_compare.h"
#include "study/plan.h"
#include "study/preview_render.h"
#include "study/render_jobs.h"
#include "synth/motion/motion_io.h"
#include "synth/motion/read_options.h"

namespace headwarp::cli {

namespace {

struct PlanArgs {
  std::string study;
  std::string out;
  int max_array_size = 0;  // 0: the cluster's (scontrol), else Slurm's default 1001
  int cpus_per_task = study::SlurmScriptOptions{}.cpus_per_task;
  bool force = false;
};

struct RenderArgs {
  std::string plan_dir;
  int jobs = 0;
  int job = -1;
  int threads = 0;
  bool force = false;
  bool preview = false;
};

// MaxArraySize of the Slurm cluster this machine submits to (`scontrol show config`), or
// Slurm's default when there is none.
int ClusterMaxArraySize() {
  constexpr int kSlurmDefault = 1001;
  FILE* p = ::popen("scontrol show config 2>/dev/null", "r");
  if (p == nullptr) return kSlurmDefault;
  int found = kSlurmDefault;
  char line[512];
  while (std::fgets(line, sizeof line, p) != nullptr) {
    int v = 0;
    if (std::sscanf(line, "MaxArraySize = %d", &v) == 1 && v > 0) found = v;
  }
  ::pclose(p);
  return found;
}

// Every motion a video shows -- each files system's file and, when a system is natural, the
// story's mocap -- must read and cover the story's last segment, unless the study holds the
// last pose ("pad"). Checked before the plan is written, so a study never plans videos that
// cannot be rendered.
Status CheckStudyMotion(const study::StudySpec& spec, const std::string& study_path) {
  HW_ASSIGN_OR_RETURN(motion::MotionReadOptions read,
                      motion::MotionReadOptionsFromKeys(spec.motion_read, study_path));
  read.rate_hz = 100.0;
  std::string natural;  // the id of a natural system, if the study has one
  for (const auto& s : spec.systems) {
    if (s.source == SystemSource::kNatural) natural = s.id;
  }
  for (const auto& st : spec.stories) {
    double end_s = 0;
    for (const double start : st.segment_starts_s) {
      end_s = std::max(end_s, start + spec.segment_duration_s);
    }
    std::vector<std::pair<std::string, std::filesystem::path>> shown(st.motion.begin(),
                                                                     st.motion.end());
    if (!natural.empty() && !st.mocap.empty()) shown.emplace_back(natural, st.mocap);
    for (const auto& [id, file] : shown) {
      HW_ASSIGN_OR_RETURN(const RotationCurve curve, motion::ReadMotion(file, read));
      if (spec.pad || curve.duration_s() + 1.0 / spec.fps >= end_s) continue;
      return InvalidInput(file.string(),
                          "the motion of system '" + id + "' in story '" + st.id + "' lasts " +
                              FormatDouble(curve.duration_s()) + " s but its segments end at " +
                              FormatDouble(end_s) + " s",
                          "give motion covering the segments, or set \"pad\": true in the "
                          "study to hold the last pose");
    }
  }
  return Status::Ok();
}

// Every story's audio opens as audio before the plan is written (its render jobs would fail
// hours later otherwise); its motion is read by CheckStudyMotion.
Status CheckStoryAudio(const study::StudySpec& spec, const std::string& study_path) {
  for (const auto& st : spec.stories) {
    auto audio = media::AudioReader::Open(st.audio, 0.0);
    if (!audio.ok())
      return audio.status().WithContext(study_path + ": story '" + st.id + "' audio");
  }
  return Status::Ok();
}

Status RunPlan(const PlanArgs& a) {
  HW_ASSIGN_OR_RETURN(const study::StudySpec spec, study::LoadStudySpec(a.study));
  HW_RETURN_IF_ERROR(CheckStoryAudio(spec, a.study));
  HW_RETURN_IF_ERROR(CheckStudyMotion(spec, a.study));
  HW_ASSIGN_OR_RETURN(const study::StudyPlan plan, study::MakePlan(spec));
  study::SlurmScriptOptions slurm;
  slurm.headwarp = CurrentExecutable();
  slurm.max_array_size = a.max_array_size > 0 ? a.max_array_size : ClusterMaxArraySize();
  slurm.cpus_per_task = a.cpus_per_task;
  HW_RETURN_IF_ERROR(study::WritePlan(plan, a.out, slurm, a.force));
  size_t trials = 0;
  for (const auto& p : plan.participants) trials += p.trials.size();
  LogInfo("planned study '" + spec.name + "': " + std::to_string(plan.participants.size()) +
          " participants, " + std::to_string(trials) + " trials, " +
          std::to_string(plan.jobs.size()) + " videos to render -> " + a.out);
  const std::string dir = std::filesystem::absolute(a.out).lexically_normal().string();
  LogInfo("next: headwarp stimuli render " + dir + "   (or on Slurm: sbatch " + dir +
          "/render_array.sbatch)");
  return Status::Ok();
}

Status RunRender(const RenderArgs& a) {
  HW_ASSIGN_OR_RETURN(const std::vector<study::StimulusJob> jobs, study::LoadJobs(a.plan_dir));
  study::StimulusJobFn fn;
  study::RenderJobsOptions options;
  if (a.preview) {
    fn = study::RenderPreviewStimulus;
    options.renderer_id = study::kPreviewRendererId;
  } else {
    // The real stimulus: the same stages as render-compare (pipeline/render_compare.h).
    fn = [](const study::StimulusJob& job) -> Status {
      pipeline::StimulusRequest r;
      r.story = job.audio_path;
      r.mocap = job.mocap_path;
      r.start_s = job.start_s;
      r.duration_s = job.duration_s;
      // The study's system ids name researchers' systems; the renderer takes their source,
      // model and motion file as the plan resolved them (study/plan.h).
      const auto side = [](const std::string& id, const std::string& source,
                           const std::filesystem::path& model,
                           const std::filesystem::path& motion) -> Result<System> {
        System s;
        HW_ASSIGN_OR_RETURN(s.source, ParseSource(source));
        s.name = s.source == SystemSource::kFiles ? id : std::string(SourceName(s.source));
        s.model = model;
        if (s.source == SystemSource::kFiles) s.motion = motion;
        return s;
      };
      HW_ASSIGN_OR_RETURN(System left,
                          side(job.left_system, job.left_source, job.left_model, job.left_motion));
      r.systems.push_back(std::move(left));
      if (!job.right_system.empty()) {
        HW_ASSIGN_OR_RETURN(System right, side(job.right_system, job.right_source, job.right_model,
                                               job.right_motion));
        // Two systems of one source in one composite: names must differ in the renderer.
        if (right.name == r.systems[0].name) right.name += "_right";
        r.systems.push_back(std::move(right));
      }
      r.scene = job.scene;
      r.width_px = job.width_px;
      r.height_px = job.height_px;
      r.pad = job.pad;
      HW_ASSIGN_OR_RETURN(
          r.motion_read, motion::MotionReadOptionsFromKeys(
                             job.motion_read,
                             (job.output_path.parent_path().parent_path() / "plan.json").string()));
      if (const study::JobLevelMatch& lm = job.level_match; !lm.reference.empty()) {
        HW_ASSIGN_OR_RETURN(System reference, side(lm.reference, lm.source, lm.model, lm.motion));
        reference.name = lm.reference;
        r.level_reference = std::move(reference);
        r.match_level = {lm.left};
        if (r.systems.size() == 2) r.match_level.push_back(lm.right);
        // Next to the video, under its final name (job.output_path is this worker's
        // temporary): videos/<id>.level/.
        r.level_record = job.output_path.parent_path() / (job.id + ".level");
      }
      r.overlay_text = job.overlay_text;
      r.output = job.output_path;
      r.seed = job.seed;
      r.fps = job.fps;
      r.threads = job.threads;
      return pipeline::RenderStimulus(r);
    };
    options.renderer_id = pipeline::StimulusRendererId();
  }
  // SIGINT / SIGTERM stop every job at its next frame; finished videos stay
  // (core/interrupt.h).
  SetInterruptCooperative(true);
  options.jobs = a.jobs;
  options.only_job = a.job;
  options.threads_total = a.threads;
  options.force = a.force;
  HW_ASSIGN_OR_RETURN(const study::RenderJobsReport report,
                      study::RunStimulusJobs(jobs, fn, options));
  const double hours = report.elapsed_s / 3600.0;
  std::string rate;
  if (report.rendered > 0 && hours > 0) {
    rate = ", " + std::to_string(static_cast<long>(report.rendered / hours + 0.5)) + " videos/hour";
  }
  LogInfo("stimuli: " + std::to_string(report.rendered) + " rendered, " +
          std::to_string(report.skipped) + " already finished, " + std::to_string(report.busy) +
          " being rendered by another worker, " + std::to_string(report.failed) + " failed (" +
          std::to_string(report.workers) + " jobs at a time x " +
          std::to_string(report.threads_per_job) + " threads, " + std::to_string(report.elapsed_s) +
          " s" + rate + ")");
  if (report.failed > 0) {
    // The error is one line naming the first failed video and why; the next nine are logged
    // above it as warnings, one line each.
    for (size_t i = 1; i < report.failures.size() && i < 10; ++i) {
      LogWarning("stimuli: failed: " + report.failures[i]);
    }
    std::string msg = std::to_string(report.failed) + " video(s) failed";
    if (!report.failures.empty()) {
      msg += report.failed > 1 ? "; the first, " : ": ";
      msg += report.failures.front();
    }
    return IoError(a.plan_dir, msg, "fix the cause and run the same command again");
  }
  return Status::Ok();
}

}  // namespace

void AddStimuliCommand(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("stimuli", "Plan and render the videos of an A/B perception study");
  cmd->require_subcommand(1);

  static PlanArgs plan;
  auto* p = cmd->add_subcommand(
      "plan",
      "Make a balanced plan from a study file: plan.json, the hidden key (key.json, key.csv), "
      "per-participant lists, the test page, HEMVIP configs and a Slurm array script");
  p->add_option("STUDY", plan.study, "Study file (JSON; docs/study.md)")
      ->required()
      ->check(CLI::ExistingFile);
  p->add_option("-o,--output", plan.out, "Plan folder to write")->required();
  p->add_option("--max-array-size", plan.max_array_size,
                "MaxArraySize of the Slurm cluster the array is for (default: the one "
                "`scontrol show config` reports, else Slurm's default 1001)")
      ->check(CLI::PositiveNumber);
  p->add_option("--cpus-per-task", plan.cpus_per_task,
                "CPUs (renderer threads) of each Slurm array task")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  p->add_flag("--force", plan.force, "Replace a different plan already in the folder");
  p->callback([] { SetAction([] { return RunPlan(plan); }); });

  static RenderArgs render;
  auto* r = cmd->add_subcommand(
      "render",
      "Render the videos of a plan; finished, verified videos are skipped, so re-running is "
      "safe");
  r->add_option("PLAN_DIR", render.plan_dir, "Folder written by `stimuli plan`")
      ->required()
      ->check(CLI::ExistingDirectory);
  r->add_option("--jobs", render.jobs,
                "Videos rendered at a time (default: the number of cores; each job gets "
                "cores / jobs threads)")
      ->check(CLI::PositiveNumber);
  r->add_option("--job", render.job, "Render only job K (0-based; one Slurm array task)")
      ->check(CLI::NonNegativeNumber);
  r->add_option("--threads", render.threads, "Threads to share among the jobs (default: all cores)")
      ->check(CLI::PositiveNumber);
  r->add_flag("--force", render.force, "Render even videos that are already finished");
  r->add_flag("--preview", render.preview,
              "Placeholder videos (test pattern + story audio, via the ffmpeg CLI) to try the "
              "page and the analysis before the real renderer");
  r->callback([] { SetAction([] { return RunRender(render); }); });
}

}  // namespace headwarp::cli
