// headwarp render: draws a head pose or a rotation curve as PNG frames.
//
//   headwarp render --pose-deg 0,20,0 -o still.png
//   headwarp render --scene scenes/default.json --curve curve.csv --fps 25 -o frames/
// Without --scene the shipped scene is used (scenes/default.json under the resource root,
// core/resources.h).
//
// The curve CSV has columns time_s, rx, ry, rz (a rotation vector in radians, head relative
// to torso, glTF axes) on a uniform grid starting at 0; it is resampled to --fps by slerp
// (core Resample) and frame j, at j / fps, is written as frames/frame_%06d.png, atomically.
#include <cmath>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "cli/commands.h"
#include "core/csv.h"
#include "core/curve.h"
#include "core/limits.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/resources.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "render/scene_config.h"

namespace headwarp::cli {
namespace {

namespace fs = std::filesystem;

struct RenderArgs {
  std::string scene;
  std::string curve;
  double fps = 25;
  std::string pose;
  std::string pose_deg;
  std::string out;
  int width = 0, height = 0, threads = 0;
  std::string quality;
  bool skip_existing = false;
};

// Exactly three finite numbers "x,y,z", each within +-max_abs.
Result<Vec3> ParseTriple(const std::string& text, const std::string& flag, double max_abs) {
  std::vector<std::string> parts;
  std::stringstream ss(text);
  std::string part;
  while (std::getline(ss, part, ',')) parts.push_back(part);
  if (!text.empty() && text.back() == ',') parts.push_back("");
  if (parts.size() != 3) {
    return InvalidInput("", flag + " '" + text + "' must be three comma-separated numbers",
                        "e.g. " + flag + " 0,20,0");
  }
  Vec3 v;
  for (int n = 0; n < 3; ++n) {
    bool number = false;
    try {
      size_t used = 0;
      v[n] = std::stod(parts[n], &used);
      number = used == parts[n].size();
    } catch (const std::out_of_range&) {
      number = true;  // e.g. 1e999
      v[n] = HUGE_VAL;
    } catch (const std::exception&) {
    }
    if (!number || !std::isfinite(v[n])) {
      return InvalidInput("",
                          flag + " '" + text + "': '" + parts[n] + "' is not a " +
                              (number ? "finite number" : "number"),
                          "give three numbers: rx,ry,rz");
    }
    HW_RETURN_IF_ERROR(CheckCap("", flag + " component", std::abs(v[n]), max_abs));
  }
  return v;
}

// 0 (the scene's size) or a side the renderer accepts.
Status CheckSide(int px, const std::string& flag) {
  if (px == 0 || (px >= limits::kMinImageSidePx && px <= limits::kMaxImageSidePx)) {
    return Status::Ok();
  }
  return InvalidInput("",
                      flag + " " + std::to_string(px) + " must be " +
                          std::to_string(limits::kMinImageSidePx) + " to " +
                          std::to_string(limits::kMaxImageSidePx) + " pixels",
                      "or leave it out for the scene's size");
}

Result<RotationCurve> ReadCurveCsv(const fs::path& path) {
  HW_ASSIGN_OR_RETURN(CsvTable t, ReadCsv(path));
  HW_RETURN_IF_ERROR(t.CheckUniqueColumns());
  HW_ASSIGN_OR_RETURN(int ct, t.RequireColumn("time_s"));
  HW_ASSIGN_OR_RETURN(int cx, t.RequireColumn("rx"));
  HW_ASSIGN_OR_RETURN(int cy, t.RequireColumn("ry"));
  HW_ASSIGN_OR_RETURN(int cz, t.RequireColumn("rz"));
  if (t.rows.size() < 2)
    return InvalidInput(path.string(), "needs at least two rows to know its rate");
  RotationCurve c;
  std::vector<double> times;
  for (size_t i = 0; i < t.rows.size(); ++i) {
    HW_ASSIGN_OR_RETURN(double ts, t.Number(i, ct));
    HW_ASSIGN_OR_RETURN(double x, t.Number(i, cx));
    HW_ASSIGN_OR_RETURN(double y, t.Number(i, cy));
    HW_ASSIGN_OR_RETURN(double z, t.Number(i, cz));
    times.push_back(ts);
    c.r.emplace_back(x, y, z);
  }
  const double dt = (times.back() - times.front()) / double(times.size() - 1);
  if (!(dt > 0)) return InvalidInput(path.string(), "time_s does not increase");
  if (std::abs(times.front()) > dt * 1e-3) {
    return InvalidInput(path.string(),
                        "time_s starts at " + FormatDouble(times.front()) + ", not 0",
                        "write the curve from t = 0 (frame i at i / rate)");
  }
  for (size_t i = 0; i < times.size(); ++i) {
    if (std::abs(times[i] - i * dt) > dt * 1e-3) {
      return InvalidInput(path.string(), "line " + std::to_string(t.line_numbers[i]) + ": time_s " +
                                             FormatDouble(times[i]) +
                                             " is off the uniform grid of step " +
                                             FormatDouble(dt));
    }
  }
  c.rate_hz = 1.0 / dt;
  HW_RETURN_IF_ERROR(ValidateCurve(c, path.string()));
  return c;
}

Status RunRender(const RenderArgs& a) {
  if (a.out.empty()) return InvalidInput("", "-o is required");
  const int sources = int(!a.curve.empty()) + int(!a.pose.empty()) + int(!a.pose_deg.empty());
  if (sources != 1) return InvalidInput("", "give exactly one of --curve, --pose or --pose-deg");
  HW_RETURN_IF_ERROR(CheckSide(a.width, "--width"));
  HW_RETURN_IF_ERROR(CheckSide(a.height, "--height"));
  HW_ASSIGN_OR_RETURN(
      render::SceneConfig config,
      render::LoadSceneConfig(a.scene.empty() ? DefaultScenePath() : fs::path(a.scene)));
  render::RenderOptions opt;
  opt.width_px = a.width;
  opt.height_px = a.height;
  opt.threads = a.threads;
  if (!a.quality.empty()) {
    HW_ASSIGN_OR_RETURN(render::Quality q, render::ParseQuality(a.quality));
    opt.quality = q;
  }
  // Read the inputs before the (slower) scene build, so bad input fails fast.
  RotationCurve frames;
  if (!a.curve.empty()) {
    if (!(a.fps > 0 && a.fps <= 1000)) return InvalidInput("", "--fps must be in (0, 1000]");
    HW_ASSIGN_OR_RETURN(RotationCurve c, ReadCurveCsv(a.curve));
    HW_RETURN_IF_ERROR(
        CheckCap(a.curve, "the curve's duration (s)", c.duration_s(), limits::kMaxMotionDurationS));
    frames = Resample(c, a.fps);
  } else {
    HW_ASSIGN_OR_RETURN(
        Vec3 p, a.pose.empty()
                    ? ParseTriple(a.pose_deg, "--pose-deg", RadToDeg(limits::kMaxRotationRad))
                    : ParseTriple(a.pose, "--pose", limits::kMaxRotationRad));
    if (!a.pose_deg.empty()) p = Vec3(DegToRad(p.x()), DegToRad(p.y()), DegToRad(p.z()));
    frames.r.push_back(p);
  }
  HW_ASSIGN_OR_RETURN(auto renderer, render::Renderer::Create(config, opt));
  ImageU8 img;
  if (a.curve.empty()) {
    HW_RETURN_IF_ERROR(renderer->Render(frames.r[0], &img));
    return render::WriteImage(a.out, img);
  }
  std::error_code ec;
  fs::create_directories(a.out, ec);
  if (ec) return IoError(a.out, "cannot create the output folder: " + ec.message());
  ProgressReporter progress("rendering", frames.size(), "frames");
  for (int64_t j = 0; j < frames.size(); ++j) {
    char name[32];
    std::snprintf(name, sizeof(name), "frame_%06lld.png", static_cast<long long>(j));
    const fs::path path = fs::path(a.out) / name;
    if (a.skip_existing && fs::exists(path)) {
      progress.Add();
      continue;
    }
    HW_RETURN_IF_ERROR(renderer->Render(frames.r[j], &img));
    HW_RETURN_IF_ERROR(render::WriteImage(path, img));
    progress.Add();
  }
  progress.Finish();
  LogInfo("wrote " + std::to_string(frames.size()) + " frames to " + a.out);
  return Status::Ok();
}

}  // namespace

void AddRenderCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "Render a head pose or a rotation curve to PNG frames");
  static RenderArgs args;
  cmd->add_option("--scene", args.scene,
                  "Scene config (scenes/*.json; default: the shipped scenes/default.json)");
  cmd->add_option("--curve", args.curve, "Rotation curve CSV: time_s,rx,ry,rz (radians)");
  cmd->add_option("--fps", args.fps, "Frame rate for --curve (default 25)");
  cmd->add_option("--pose", args.pose, "One still: rx,ry,rz rotation vector in radians");
  cmd->add_option("--pose-deg", args.pose_deg, "One still: rx,ry,rz rotation vector in degrees");
  cmd->add_option("-o,--output", args.out, "Output PNG (still) or folder (curve)")->required();
  cmd->add_option("--width", args.width, "Width in pixels (default: the scene's)");
  cmd->add_option("--height", args.height, "Height in pixels (default: the scene's)");
  cmd->add_option("--threads", args.threads, "Render threads (default: all)");
  cmd->add_option("--quality", args.quality, "draft, default or high (default: the scene's)");
  cmd->add_flag("--skip-existing", args.skip_existing, "Keep frames that already exist");
  cmd->callback([] { SetAction([] { return RunRender(args); }); });
}

}  // namespace headwarp::cli
