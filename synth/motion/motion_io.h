// Motion import and export: any supported head-motion file -> the project's RotationCurve.
//
// ReadMotion(path, options) -> RotationCurve: rotation vectors (radians) of the head relative
// to the torso, in the project head frame (glTF axes: +X the subject's left, +Y up, +Z out of
// the face; r.x ~ pitch, r.y ~ yaw, r.z ~ roll; docs/architecture.md), at options.rate_hz.
// Stages, in order:
//   1. format: by extension (.csv, .bvh, .npz) or options.format; a .csv is a marker capture
//      when it is a Motive export or options.head_markers is set, a rotation table otherwise;
//   2. parse strictly (every error names the file and the line, joint or key);
//   3. head relative to the reference (torso) joint: compose the local rotations along the
//      chain (BVH, SMPL-X), or R_body^-1 * R_head from per-frame Kabsch fits (markers);
//   4. convert the source axes into the project frame (options.source_forward);
//   5. resample by slerp onto the 100 Hz grid (frame i at i / rate_hz, core/clock.h);
//   6. optionally a zero-phase low-pass (forward-backward Butterworth) for jittery tracking.
//
// Formats (docs/motion.md has examples):
//   - rotation CSV: a header row; `time_s` (or `time`) column unless declared_rate_hz > 0;
//     then either rotation vectors `<prefix>rx,<prefix>ry,<prefix>rz` (already in the project
//     frame) or Euler angles `pitch,yaw,roll` (optionally suffixed `_rad` / `_deg`) with a
//     declared euler_order over the axes pitch = X, yaw = Y, roll = Z (core EulerOrder syntax:
//     "ZYX" intrinsic means R = Rz(roll) * Ry(yaw) * Rx(pitch)).
//   - marker CSV: `time_s` and `<marker>_x, <marker>_y, <marker>_z` per marker (an empty or
//     NaN field is a dropped marker); >= 3 head and >= 3 body markers named in the options.
//     An OptiTrack Motive export (first line "Format Version,...") is recognised by itself:
//     its header rows give the marker columns, its metadata the rate and length units
//     (motive_csv.h).
//   - BVH: full hierarchy, per-joint channel orders, frame time -> rate.
//   - SMPL / SMPL-H / SMPL-X .npz (BEAT2): `poses` (frames x 3J, little-endian f4/f8, C order)
//     and `mocap_frame_rate`; head relative to spine3 = R_neck * R_head.
//
// WriteMotion(path, curve): `.csv` -> columns time_s,rx,ry,rz (radians, shortest round-trip
// text); `.bvh` -> a minimal skeleton (root Hips + Neck + Head, the rotation on Head, ZXY
// degrees) that Blender imports. Written atomically (`path.part`, then rename).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/curve.h"
#include "core/status.h"

namespace headwarp::motion {

enum class MotionFormat { kAuto, kRotationCsv, kMarkerCsv, kBvh, kNpz };

struct MotionReadOptions {
  MotionFormat format = MotionFormat::kAuto;

  // Output rate (Hz); 0 keeps the source's own rate (no resampling).
  double rate_hz = 100.0;

  // BVH / SMPL-X joints. Empty head_joint: BVH the joint named "Head" (case-insensitive,
  // namespace prefixes like "mixamorig:" ignored), SMPL-X "head". Empty ref_joint: BVH the
  // nearest ancestor of the head whose name contains "spine", "chest" or "torso" (else the
  // root); SMPL-X "spine3". ref_joint must be an ancestor of head_joint.
  std::string head_joint;
  std::string ref_joint;

  // Axes of BVH and marker data: Y is up and the subject faces this axis in the rest pose
  // ("+Z" as in glTF, CMU and Mixamo BVH; also "-Z", "+X", "-X"). SMPL-X is always +Z.
  std::string source_forward = "+Z";

  // Rotation CSV.
  double declared_rate_hz = 0;  // > 0: rows are frames at this rate; the time column is ignored
  std::string euler_order;      // required for pitch/yaw/roll columns, e.g. "ZYX"
  std::string angle_unit;       // "rad" or "deg"; empty: from the column suffix, else "rad"
  std::string column_prefix;    // rotation-vector columns <prefix>rx..; empty: "rx" or one *_rx set

  // Marker CSV: marker names on the head and on the body (torso), >= 3 each.
  std::vector<std::string> head_markers;
  std::vector<std::string> body_markers;

  // Zero-phase low-pass after resampling (component-wise on the rotation vectors, which is
  // accurate for head rotations well below 90 degrees). Off by default; 8 Hz keeps the
  // fastest template state (Hadar: up to 7 Hz) and removes frame-to-frame tracking jitter.
  bool lowpass = false;
  double lowpass_cutoff_hz = 8.0;
};

Result<RotationCurve> ReadMotion(const std::filesystem::path& path,
                                 const MotionReadOptions& options = {});

// The same, from bytes already in memory (tests, benchmarks); `name` gives the format by its
// extension and appears in messages.
Result<RotationCurve> ParseMotion(std::string_view bytes, const std::string& name,
                                  const MotionReadOptions& options = {});

// The curve before resampling, at the source's own rate (ReadMotion with rate_hz = 0).
// Resampling and low-pass as stages of their own:
RotationCurve ResampleMotion(const RotationCurve& curve, double rate_hz);
// Zero-phase (forward-backward) 2nd-order Butterworth low-pass per component, with the
// ends padded by reflection so that the filter starts and ends without transients.
RotationCurve LowpassMotion(const RotationCurve& curve, double cutoff_hz);

Status WriteMotion(const std::filesystem::path& path, const RotationCurve& curve);
// The text WriteMotion would write for `format_ext` ("csv" or "bvh").
Result<std::string> FormatMotion(const RotationCurve& curve, const std::string& format_ext);

}  // namespace headwarp::motion
