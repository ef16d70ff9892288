// headwarp stimuli plan STUDY.json -o PLAN_DIR     balanced A/B plan, key, page, Slurm script
// headwarp stimuli render PLAN_DIR [--jobs N] [--job K]   render the plan's videos (docs/study.md)
#include <thread>

#include "cli/commands.h"
#include "core/log.h"
#include "pipeline/render_compare.h"
#include "study/plan.h"
#include "study/preview_render.h"
#include "study/render_jobs.h"

namespace headwarp::cli {

namespace {

struct PlanArgs {
  std::string study;
  std::string out;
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

Status RunPlan(const PlanArgs& a) {
  HW_ASSIGN_OR_RETURN(const study::StudySpec spec, study::LoadStudySpec(a.study));
  HW_ASSIGN_OR_RETURN(const study::StudyPlan plan, study::MakePlan(spec));
  HW_RETURN_IF_ERROR(study::WritePlan(plan, a.out, a.force));
  size_t trials = 0;
  for (const auto& p : plan.participants) trials += p.trials.size();
  LogInfo("planned study '" + spec.name + "': " + std::to_string(plan.participants.size()) +
          " participants, " + std::to_string(trials) + " trials, " +
          std::to_string(plan.jobs.size()) + " videos to render -> " + a.out);
  LogInfo("next: headwarp stimuli render " + a.out + "   (or sbatch " + a.out +
          "/render_array.sbatch " + a.out + ")");
  return Status::Ok();
}

Status RunRender(const RenderArgs& a) {
  HW_ASSIGN_OR_RETURN(const std::vector<study::StimulusJob> jobs, study::LoadJobs(a.plan_dir));
  study::StimulusJobFn fn;
  if (a.preview) {
    fn = study::RenderPreviewStimulus;
  } else {
    // The real stimulus: the same stages as render-compare (pipeline/render_compare.h).
    fn = [](const study::StimulusJob& job) {
      pipeline::StimulusRequest r;
      r.story = job.audio_path;
      r.mocap = job.mocap_path;
      r.start_s = job.start_s;
      r.duration_s = job.duration_s;
      // The study's system ids name researchers' systems; the renderer takes their source
      // and model (study/plan.h).
      r.left_system = job.left_source;
      r.right_system = job.right_source;
      r.left_model = job.left_model;
      r.right_model = job.right_model;
      r.overlay_text = job.overlay_text;
      r.output = job.output_path;
      r.seed = job.seed;
      r.fps = job.fps;
      r.threads = job.threads;
      return pipeline::RenderStimulus(r);
    };
  }
  study::RenderJobsOptions options;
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
          std::to_string(report.skipped) + " already finished, " + std::to_string(report.failed) +
          " failed (" + std::to_string(report.workers) + " jobs at a time x " +
          std::to_string(report.threads_per_job) + " threads, " + std::to_string(report.elapsed_s) +
          " s" + rate + ")");
  if (report.failed > 0) {
    std::string msg = std::to_string(report.failed) + " video(s) failed:";
    for (size_t i = 0; i < report.failures.size() && i < 10; ++i) {
      msg += "\n  " + report.failures[i];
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
