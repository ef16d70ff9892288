// The motion-import options of every command that reads motion files (convert-motion,
// analyze-motion, evaluate-motion, render-compare): one set of flags for
// motion::MotionReadOptions.
#include "cli/commands.h"
#include "core/rotation.h"
#include "synth/motion/motion_io.h"
#include "synth/motion/source_axes.h"

namespace headwarp::cli {

void AddMotionReadOptions(CLI::App& cmd, motion::MotionReadOptions& o, bool with_rate) {
  cmd.add_option("--head-joint", o.head_joint,
                 "BVH / SMPL-X head joint (default: 'Head' / 'head')");
  cmd.add_option("--ref-joint", o.ref_joint,
                 "Torso reference joint, an ancestor of the head (default: BVH the nearest "
                 "spine/chest joint, SMPL-X 'spine3'; SMPL-X also 'world')");
  if (with_rate) {
    cmd.add_option("--rate-hz", o.rate_hz, "Output rate in Hz, 0 keeps the source rate")
        ->capture_default_str();
  }
  CheckFlag(cmd.add_option("--forward", o.source_forward,
                           "BVH / marker data: the axis the subject faces (Y up): +Z, -Z, +X, -X"),
            [&o] { return motion::SourceToProject(o.source_forward).status(); })
      ->capture_default_str();
  cmd.add_option("--declared-rate-hz", o.declared_rate_hz,
                 "CSV / npz: rows are frames at this rate (ignore the time column)");
  CheckFlag(cmd.add_option("--euler-order", o.euler_order,
                           "CSV pitch/yaw/roll columns: axis order, X pitch Y yaw Z roll; upper "
                           "case intrinsic (ZYX: R = Rz(roll) Ry(yaw) Rx(pitch)), lower case "
                           "extrinsic"),
            [&o] { return EulerOrder::Parse(o.euler_order).status(); });
  cmd.add_option("--angle-unit", o.angle_unit,
                 "CSV Euler angles: rad or deg (default: column suffix)");
  cmd.add_option("--column-prefix", o.column_prefix,
                 "CSV rotation-vector columns <prefix>rx,<prefix>ry,<prefix>rz");
  cmd.add_option("--head-markers", o.head_markers,
                 "Marker CSV (flat or an OptiTrack Motive export): head marker names (>= 3)")
      ->delimiter(',');
  cmd.add_option("--body-markers", o.body_markers, "Marker CSV: body marker names (>= 3)")
      ->delimiter(',');
  cmd.add_flag("--lowpass", o.lowpass, "Zero-phase low-pass (for jittery tracked data)");
  cmd.add_option("--lowpass-hz", o.lowpass_cutoff_hz, "Low-pass cutoff in Hz")
      ->capture_default_str();
}

}  // namespace headwarp::cli
