// headwarp convert-motion IN -o OUT.csv|OUT.bvh: any supported motion file (rotation or
// Euler CSV, marker CSV, BVH, SMPL-X npz) -> the project's head rotation relative to the
// torso, resampled to --rate-hz, as CSV (time_s,rx,ry,rz radians) or a minimal BVH.
#include <cstdio>
#include <string>

#include "cli/commands.h"
#include "synth/motion/motion_io.h"

namespace headwarp::cli {

namespace {

Status RunConvertMotion(const std::string& in, const std::string& out,
                        const motion::MotionReadOptions& options) {
  HW_ASSIGN_OR_RETURN(const RotationCurve curve, motion::ReadMotion(in, options));
  HW_RETURN_IF_ERROR(motion::WriteMotion(out, curve));
  std::printf("%s: %lld frames at %g Hz (%.3f s) -> %s\n", in.c_str(),
              static_cast<long long>(curve.size()), curve.rate_hz, curve.duration_s(), out.c_str());
  return Status::Ok();
}

}  // namespace

void AddConvertMotionCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "convert-motion",
      "Convert motion (CSV, marker CSV, BVH, SMPL-X npz) to the project's head rotation "
      "(CSV time_s,rx,ry,rz radians, or BVH)");
  static std::string in, out;
  static motion::MotionReadOptions options;
  cmd->add_option("IN", in, "Motion file (.csv, .bvh, .npz)")->required();
  cmd->add_option("-o,--output", out, "Output .csv or .bvh (written atomically)")->required();
  AddMotionReadOptions(*cmd, options);
  cmd->callback([] { SetAction([] { return RunConvertMotion(in, out, options); }); });
}

}  // namespace headwarp::cli
