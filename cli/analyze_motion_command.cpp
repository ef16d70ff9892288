// headwarp analyze-motion FILE... -o DIR: template statistics of real motion (paper Fig. 1,
// Fig. 2): segments.csv, normalised_segments.csv and summary.json in DIR, plus a table on
// stdout; scripts/plot_motion.py DIR draws the figures.
#include <cstdio>
#include <string>
#include <vector>

#include "cli/commands.h"
#include "core/log.h"
#include "synth/motion/analysis.h"
#include "synth/motion/motion_io.h"

namespace headwarp::cli {
namespace {

void PrintSummary(const motion::AngleSummary& s) {
  const auto& q = s.frequency_quantiles_hz;
  std::printf("%-6s %6lld  f[5,25,50,75,95%%] %.2f %.2f %.2f %.2f %.2f Hz", s.angle.c_str(),
              static_cast<long long>(s.segments), q[0], q[1], q[2], q[3], q[4]);
  if (s.fitted) {
    std::printf("  thresholds %.2f / %.2f Hz (Hadar %.2f / %.2f)", s.fitted->slow_medium_hz,
                s.fitted->medium_fast_hz, s.hadar.slow_medium_hz, s.hadar.medium_fast_hz);
  }
  std::printf("  rms deg:");
  for (const auto& f : s.fits) {
    std::printf(" %s %.3f", std::string(motion::TemplateShapeName(f.shape)).c_str(),
                f.reconstruction_rms_deg);
  }
  std::printf("\n");
}

Status RunAnalyzeMotion(const std::vector<std::string>& files, const std::string& out,
                        const motion::MotionReadOptions& read, const std::string& shape,
                        double min_excursion_deg, double min_duration_s) {
  motion::AnalysisOptions options;
  HW_ASSIGN_OR_RETURN(options.shape, motion::ParseTemplateShape(shape));
  if (!(min_excursion_deg >= 0) || !(min_duration_s >= 0)) {
    return InvalidInput({}, "--min-excursion-deg and --min-duration-s must be >= 0");
  }
  options.segmentation.min_excursion_rad = DegToRad(min_excursion_deg);
  options.segmentation.min_duration_s = min_duration_s;
  std::vector<motion::NamedCurve> curves;
  for (const std::string& f : files) {
    HW_ASSIGN_OR_RETURN(RotationCurve c, motion::ReadMotion(f, read));
    curves.push_back({std::filesystem::path(f).filename().string(), std::move(c)});
  }
  const motion::MotionAnalysis a = motion::AnalyzeMotion(curves, options);
  HW_RETURN_IF_ERROR(motion::WriteAnalysis(a, out));
  std::printf("%zu files, frequency = %s of %s\n", files.size(),
              options.shape == motion::TemplateShape::kQuarterCosine ? "1/(4d)" : "1/(2d)",
              shape.c_str());
  for (const auto& s : a.angles) PrintSummary(s);
  PrintSummary(a.pooled);
  LogInfo("wrote " + out + "/{segments.csv,normalised_segments.csv,summary.json}; figures: " +
          "python3 scripts/plot_motion.py " + out);
  return Status::Ok();
}

}  // namespace

void AddAnalyzeMotionCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "analyze-motion",
      "Segment motion into templates; write per-segment CSV, summary JSON (counts, quantiles, "
      "state thresholds, fit errors per template shape)");
  static std::vector<std::string> files;
  static std::string out;
  static motion::MotionReadOptions read;
  static std::string shape(motion::TemplateShapeName(motion::DefaultTemplateShape()));
  static double min_excursion_deg = 0.3;
  static double min_duration_s = 0.06;
  cmd->add_option("FILE", files, "Motion files (.csv, .bvh, .npz)")->required();
  cmd->add_option("-o,--output", out, "Output directory")->required();
  CheckFlag(cmd->add_option("--shape", shape,
                            "Template shape defining the frequency: quarter_cosine (Eq. 18, "
                            "1/(4d)), half_cosine or minimum_jerk (1/(2d))"),
            [] { return motion::ParseTemplateShape(shape).status(); })
      ->capture_default_str();
  cmd->add_option("--min-excursion-deg", min_excursion_deg, "Segmentation hysteresis (degrees)")
      ->capture_default_str();
  cmd->add_option("--min-duration-s", min_duration_s, "Shortest segment (seconds)")
      ->capture_default_str();
  AddMotionReadOptions(*cmd, read);
  cmd->callback([] {
    SetAction([] {
      return RunAnalyzeMotion(files, out, read, shape, min_excursion_deg, min_duration_s);
    });
  });
}

}  // namespace headwarp::cli
