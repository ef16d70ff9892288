#include "synth/motion/motion_io.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <optional>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/limits.h"
#include "core/log.h"
#include "synth/motion/bvh.h"
#include "synth/motion/markers.h"
#include "synth/motion/motive_csv.h"
#include "synth/motion/npy.h"
#include "synth/motion/source_axes.h"

namespace headwarp::motion {

namespace {

std::string Lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

std::string Extension(const std::string& name) {
  return Lower(std::filesystem::path(name).extension().string());
}

Vec3 ToProject(const Mat3& c, const Mat3& r) { return RotVecFromMatrix(c * r * c.transpose()); }

// Frame rate from a time column: strictly increasing, uniform to a quarter frame.
Result<double> RateFromTimes(const std::vector<double>& t, const CsvTable& table) {
  if (t.size() < 2) {
    return InvalidInput(table.path, "one row is not enough to find the frame rate from 'time_s'",
                        "declare the rate (--declared-rate-hz)");
  }
  for (size_t i = 1; i < t.size(); ++i) {
    if (!(t[i] > t[i - 1])) {
      return InvalidInput(table.path + ":" + std::to_string(table.line_numbers[i]),
                          "time " + FormatDouble(t[i]) + " s is not after the previous row's " +
                              FormatDouble(t[i - 1]) + " s",
                          "rows must be in time order without repeats");
    }
  }
  const double rate = static_cast<double>(t.size() - 1) / (t.back() - t.front());
  for (size_t i = 0; i < t.size(); ++i) {
    const double expect = t.front() + static_cast<double>(i) / rate;
    if (std::abs(t[i] - expect) > 0.25 / rate) {
      return InvalidInput(table.path + ":" + std::to_string(table.line_numbers[i]),
                          "time " + FormatDouble(t[i]) + " s is off the uniform grid of " +
                              FormatDouble(rate) + " Hz by more than a quarter frame",
                          "resample the file first or declare the rate (--declared-rate-hz)");
    }
  }
  if (std::abs(t.front()) > 0.5 / rate) {
    LogWarning(table.path + ": times start at " + FormatDouble(t.front()) +
               " s; the curve is re-timed to start at 0");
  }
  return rate;
}

// The rate (from options or the time column) and the number of rows.
Result<double> CsvRate(const CsvTable& table, const MotionReadOptions& options) {
  if (options.declared_rate_hz > 0) return options.declared_rate_hz;
  int tc = table.Column("time_s");
  if (tc < 0) tc = table.Column("time");
  if (tc < 0) {
    HW_RETURN_IF_ERROR(table.RequireColumn("time_s").status());
  }
  std::vector<double> t(table.rows.size());
  for (size_t i = 0; i < t.size(); ++i) {
    HW_ASSIGN_OR_RETURN(t[i], table.Number(i, tc));
  }
  return RateFromTimes(t, table);
}

Result<RotationCurve> ParseRotationCsv(std::string_view bytes, const std::string& name,
                                       const MotionReadOptions& options) {
  HW_ASSIGN_OR_RETURN(CsvTable table, ParseCsv(bytes, name));
  HW_RETURN_IF_ERROR(table.CheckUniqueColumns());
  if (table.rows.empty()) {
    return InvalidInput(name, "no data rows", "the file needs a header and at least one row");
  }
  HW_ASSIGN_OR_RETURN(double rate, CsvRate(table, options));
  RotationCurve curve;
  curve.rate_hz = rate;
  curve.r.resize(table.rows.size());

  // Euler columns pitch/yaw/roll, optionally with a unit suffix.
  std::array<int, 3> ec{-1, -1, -1};
  std::string suffix_unit;
  for (const char* suffix : {"", "_rad", "_deg"}) {
    const std::array<std::string, 3> names = {
        std::string("pitch") + suffix, std::string("yaw") + suffix, std::string("roll") + suffix};
    std::array<int, 3> c{table.Column(names[0]), table.Column(names[1]), table.Column(names[2])};
    if (c[0] >= 0 && c[1] >= 0 && c[2] >= 0) {
      ec = c;
      suffix_unit = std::string(suffix).empty() ? "" : std::string(suffix).substr(1);
      break;
    }
  }
  const bool euler = ec[0] >= 0 && options.column_prefix.empty();
  if (euler) {
    if (options.euler_order.empty()) {
      return InvalidInput(name, "pitch/yaw/roll columns need a declared Euler order",
                          "pass --euler-order, e.g. ZYX for R = Rz(roll) Ry(yaw) Rx(pitch) "
                          "(upper case intrinsic, lower case extrinsic; X pitch, Y yaw, Z roll)");
    }
    HW_ASSIGN_OR_RETURN(EulerOrder order, EulerOrder::Parse(options.euler_order));
    if (order.axes[0] == order.axes[2]) {
      return InvalidInput(name, "Euler order '" + options.euler_order +
                                    "' repeats an axis; pitch/yaw/roll need three different axes");
    }
    std::string unit = options.angle_unit.empty() ? suffix_unit : options.angle_unit;
    if (unit.empty()) unit = "rad";
    if (unit != "rad" && unit != "deg") {
      return InvalidInput(name, "angle unit '" + unit + "' is not 'rad' or 'deg'");
    }
    if (!options.angle_unit.empty() && !suffix_unit.empty() && options.angle_unit != suffix_unit) {
      LogWarning(name + ": columns say '" + suffix_unit + "' but the declared unit is '" +
                 options.angle_unit + "'; using the declared unit");
    }
    const double scale = unit == "deg" ? kPi / 180.0 : 1.0;
    for (size_t i = 0; i < table.rows.size(); ++i) {
      Vec3 by_axis;  // angle about X (pitch), Y (yaw), Z (roll)
      for (int k = 0; k < 3; ++k) {
        HW_ASSIGN_OR_RETURN(by_axis[k], table.Number(i, ec[k]));
      }
      Vec3 angles;
      for (int k = 0; k < 3; ++k) angles[k] = scale * by_axis[static_cast<int>(order.axes[k])];
      curve.r[i] = RotVecFromMatrix(MatrixFromEuler(angles, order));
    }
    return curve;
  }

  // Rotation-vector columns.
  std::string prefix = options.column_prefix;
  if (prefix.empty() && table.Column("rx") < 0) {
    std::vector<std::string> prefixes;
    for (const std::string& h : table.header) {
      if (h.size() > 3 && h.substr(h.size() - 3) == "_rx") {
        const std::string p = h.substr(0, h.size() - 2);
        if (table.Column(p + "ry") >= 0 && table.Column(p + "rz") >= 0) prefixes.push_back(p);
      }
    }
    if (prefixes.size() == 1) {
      prefix = prefixes[0];
    } else if (prefixes.size() > 1) {
      std::string list;
      for (const auto& p : prefixes) list += (list.empty() ? "" : ", ") + p;
      return InvalidInput(name, "several rotation-vector column sets (" + list + ")",
                          "choose one with --column-prefix");
    }
  }
  std::array<int, 3> rc{};
  for (int k = 0; k < 3; ++k) {
    const std::string col = prefix + std::array<const char*, 3>{"rx", "ry", "rz"}[k];
    auto c = table.RequireColumn(col);
    if (!c.ok()) {
      return InvalidInput(name, "missing column '" + col + "'",
                          "a motion CSV needs rotation-vector columns rx,ry,rz (radians) or "
                          "pitch,yaw,roll with --euler-order; " +
                              c.status().message().substr(c.status().message().find("the header")));
    }
    rc[k] = *c;
  }
  for (size_t i = 0; i < table.rows.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      HW_ASSIGN_OR_RETURN(curve.r[i][k], table.Number(i, rc[k]));
    }
  }
  return curve;
}

// A Motive take's rate: declared, else Export Frame Rate checked against the time column
// (uniform, and advancing at that rate), else the time column alone.
Result<double> MotiveRate(const CsvTable& table, double export_rate_hz,
                          const MotionReadOptions& options) {
  if (options.declared_rate_hz > 0) return options.declared_rate_hz;
  if (table.rows.size() < 2 && export_rate_hz > 0) return export_rate_hz;
  HW_ASSIGN_OR_RETURN(const double from_times, CsvRate(table, options));
  if (export_rate_hz > 0 && std::abs(from_times - export_rate_hz) > 1e-3 * export_rate_hz) {
    return InvalidInput(table.path,
                        "the metadata says " + FormatDouble(export_rate_hz) +
                            " frames per second but 'Time (Seconds)' advances at " +
                            FormatDouble(from_times) + " Hz",
                        "check the export; --declared-rate-hz overrides both");
  }
  return export_rate_hz > 0 ? export_rate_hz : from_times;
}

// One marker coordinate: an empty field or NaN is a dropped marker.
Result<std::optional<double>> MarkerField(const CsvTable& t, size_t row, int col) {
  if (static_cast<size_t>(col) < t.rows[row].size()) {
    std::string f = Lower(t.rows[row][col]);
    while (!f.empty() && (f.back() == ' ' || f.back() == '\r')) f.pop_back();
    while (!f.empty() && f.front() == ' ') f.erase(f.begin());
    if (f.empty() || f == "nan") return std::optional<double>();
  }
  HW_ASSIGN_OR_RETURN(double v, t.Number(row, col));
  return std::optional<double>(v);
}

Result<RotationCurve> ParseMarkerCsv(std::string_view bytes, const std::string& name,
                                     const MotionReadOptions& options) {
  const bool motive = IsMotiveCsv(bytes);
  if (options.head_markers.size() < 3 || options.body_markers.size() < 3) {
    std::string fix = "pass --head-markers A,B,C and --body-markers D,E,F";
    if (motive) {
      // Name the markers the export holds, so the user can pick them.
      HW_ASSIGN_OR_RETURN(MotiveTake take, ParseMotiveCsv(bytes, name, {}));
      std::string list;
      for (const auto& m : take.marker_names) list += (list.empty() ? "" : ",") + m;
      fix += "; markers in this Motive export: " + list;
    }
    return InvalidInput(name, "a marker capture needs >= 3 head and >= 3 body markers named", fix);
  }
  HW_ASSIGN_OR_RETURN(Mat3 axes, SourceToProject(options.source_forward));
  CsvTable table;
  double rate = 0;
  double metres_per_unit = 1;  // Kabsch is scale-free; metres keep positions comparable
  if (motive) {
    std::vector<std::string> all = options.head_markers;
    all.insert(all.end(), options.body_markers.begin(), options.body_markers.end());
    HW_ASSIGN_OR_RETURN(MotiveTake take, ParseMotiveCsv(bytes, name, all));
    table = std::move(take.table);
    if (table.rows.empty()) return InvalidInput(name, "no data rows after the Motive header");
    HW_ASSIGN_OR_RETURN(rate, MotiveRate(table, take.export_rate_hz, options));
    metres_per_unit = take.metres_per_unit;
  } else {
    HW_ASSIGN_OR_RETURN(table, ParseCsv(bytes, name));
    HW_RETURN_IF_ERROR(table.CheckUniqueColumns());
    if (table.rows.empty()) return InvalidInput(name, "no data rows");
    HW_ASSIGN_OR_RETURN(rate, CsvRate(table, options));
  }
  struct Set {
    std::vector<std::array<int, 3>> cols;
  };
  auto columns = [&](const std::vector<std::string>& markers) -> Result<Set> {
    Set s;
    for (const std::string& m : markers) {
      std::array<int, 3> c{};
      for (int k = 0; k < 3; ++k) {
        const std::string col = m + std::array<const char*, 3>{"_x", "_y", "_z"}[k];
        HW_ASSIGN_OR_RETURN(c[k], table.RequireColumn(col));
      }
      s.cols.push_back(c);
    }
    return s;
  };
  HW_ASSIGN_OR_RETURN(Set head, columns(options.head_markers));
  HW_ASSIGN_OR_RETURN(Set body, columns(options.body_markers));
  const size_t n = table.rows.size();
  auto positions = [&](const Set& s, size_t row) -> Result<std::vector<std::optional<Vec3>>> {
    std::vector<std::optional<Vec3>> p(s.cols.size());
    for (size_t m = 0; m < s.cols.size(); ++m) {
      Vec3 v;
      bool present = true;
      for (int k = 0; k < 3; ++k) {
        HW_ASSIGN_OR_RETURN(std::optional<double> f, MarkerField(table, row, s.cols[m][k]));
        if (!f)
          present = false;
        else
          v[k] = metres_per_unit * *f;
      }
      if (present) p[m] = v;
    }
    return p;
  };
  std::vector<std::vector<std::optional<Vec3>>> hp(n), bp(n);
  std::optional<size_t> ref;
  for (size_t i = 0; i < n; ++i) {
    HW_ASSIGN_OR_RETURN(hp[i], positions(head, i));
    HW_ASSIGN_OR_RETURN(bp[i], positions(body, i));
    auto all = [](const std::vector<std::optional<Vec3>>& v) {
      return std::all_of(v.begin(), v.end(), [](const auto& o) { return o.has_value(); });
    };
    if (!ref && all(hp[i]) && all(bp[i])) ref = i;
  }
  if (!ref) {
    return InvalidInput(name, "no frame has every head and body marker",
                        "the first complete frame is the neutral pose; check the marker names");
  }
  // The first complete frame is the neutral pose: rotations are relative to it.
  std::vector<std::optional<Vec3>> rotvec(n);
  int64_t missing = 0;
  for (size_t i = 0; i < n; ++i) {
    const auto rh = KabschRotation(hp[*ref], hp[i]);
    const auto rb = KabschRotation(bp[*ref], bp[i]);
    if (rh && rb) {
      rotvec[i] = ToProject(axes, rb->transpose() * *rh);  // head relative to body
    } else {
      ++missing;
    }
  }
  // Frames with < 3 usable markers on a segment: slerp between the nearest good frames.
  RotationCurve curve;
  curve.rate_hz = rate;
  curve.r.resize(n);
  std::optional<size_t> last;
  for (size_t i = 0; i < n; ++i) {
    if (rotvec[i]) {
      curve.r[i] = *rotvec[i];
      last = i;
      continue;
    }
    size_t j = i + 1;
    while (j < n && !rotvec[j]) ++j;
    if (!last && j == n) return Internal("no good frame although a reference frame exists");
    if (!last)
      curve.r[i] = *rotvec[j];
    else if (j == n)
      curve.r[i] = *rotvec[*last];
    else {
      const double f = static_cast<double>(i - *last) / static_cast<double>(j - *last);
      curve.r[i] = SlerpRotVec(*rotvec[*last], *rotvec[j], f);
    }
  }
  if (missing > 0) {
    LogWarning(name + ": " + std::to_string(missing) +
               " frames have fewer than 3 usable head or body markers; interpolated by slerp");
  }
  return curve;
}

std::string JointList(const BvhFile& bvh) {
  std::string s;
  for (const auto& j : bvh.joints) {
    if (!j.end_site) s += (s.empty() ? "" : ", ") + j.name;
  }
  return s;
}

Result<RotationCurve> ParseBvhMotion(std::string_view bytes, const std::string& name,
                                     const MotionReadOptions& options) {
  HW_ASSIGN_OR_RETURN(Mat3 axes, SourceToProject(options.source_forward));
  HW_ASSIGN_OR_RETURN(BvhFile bvh, ParseBvh(bytes, name));
  const std::string head_name = options.head_joint.empty() ? "Head" : options.head_joint;
  const int head = bvh.FindJoint(head_name);
  if (head < 0) {
    return NotFound(name, "no joint '" + head_name + "'",
                    "pick the head with --head-joint; joints: " + JointList(bvh));
  }
  int ref = -1;
  if (!options.ref_joint.empty()) {
    ref = bvh.FindJoint(options.ref_joint);
    if (ref < 0) {
      return NotFound(name, "no joint '" + options.ref_joint + "'",
                      "pick the torso with --ref-joint; joints: " + JointList(bvh));
    }
  } else {
    for (int j = bvh.joints[head].parent; j >= 0; j = bvh.joints[j].parent) {
      const std::string n = Lower(bvh.joints[j].name);
      if (n.find("neck") != std::string::npos || n.find("head") != std::string::npos) continue;
      if (n.find("spine") != std::string::npos || n.find("chest") != std::string::npos ||
          n.find("torso") != std::string::npos) {
        ref = j;
        break;
      }
    }
    if (ref < 0) ref = 0;  // the root
  }
  if (ref == head) return InvalidInput(name, "the head and reference joints are the same");
  HW_ASSIGN_OR_RETURN(std::vector<int> chain, BvhChain(bvh, ref, head, name));
  RotationCurve curve;
  curve.rate_hz = 1.0 / bvh.frame_time_s;
  curve.r.resize(bvh.frames.size());
  for (size_t f = 0; f < bvh.frames.size(); ++f) {
    curve.r[f] = ToProject(axes, BvhRelativeRotation(bvh, chain, f));
  }
  return curve;
}

// SMPL / SMPL-H / SMPL-X share the first 22 body joints; the head chain is
// pelvis 0 -> spine1 3 -> spine2 6 -> spine3 9 -> neck 12 -> head 15.
constexpr std::array<std::pair<const char*, int>, 6> kSmplChain = {
    {{"pelvis", 0}, {"spine1", 3}, {"spine2", 6}, {"spine3", 9}, {"neck", 12}, {"head", 15}}};

Result<RotationCurve> ParseNpzMotion(std::string_view bytes, const std::string& name,
                                     const MotionReadOptions& options) {
  // Only the first 16 joints (48 columns) are on the head chain: convert just those.
  HW_ASSIGN_OR_RETURN(NpyArray poses, ReadNpzArrayFromMemory(bytes, name, "poses", false, 48));
  const std::vector<int64_t>& fs = poses.file_shape;
  if (fs.size() != 2 || fs[1] % 3 != 0 || fs[1] < 48) {
    std::string shape;
    for (int64_t d : fs) shape += (shape.empty() ? "" : ", ") + std::to_string(d);
    return InvalidInput(
        name, "'poses' has shape (" + shape + "); expected (frames, 3 x joints) with >= 16 joints",
        "SMPL-X poses are (N, 165), SMPL (N, 72)");
  }
  if (poses.shape[0] < 1) return InvalidInput(name, "'poses' has zero frames");
  double rate = options.declared_rate_hz;
  if (!(rate > 0)) {
    auto fr = ReadNpzArrayFromMemory(bytes, name, "mocap_frame_rate", true);
    if (!fr.ok()) {
      if (fr.status().code() == StatusCode::kNotFound) {
        return NotFound(name, "no 'mocap_frame_rate' in the archive",
                        "declare the rate (--declared-rate-hz)");
      }
      return fr.status();
    }
    if (fr->size() != 1 || !(fr->data[0] > 0) || !std::isfinite(fr->data[0])) {
      return InvalidInput(name, "'mocap_frame_rate' must be one positive number");
    }
    rate = fr->data[0];
  }
  auto index_of = [&](const std::string& joint) -> int {
    for (size_t k = 0; k < kSmplChain.size(); ++k) {
      if (Lower(joint) == kSmplChain[k].first) return static_cast<int>(k);
    }
    if (Lower(joint) == "world" || Lower(joint) == "global") return -1;
    return -2;
  };
  const std::string head_name = options.head_joint.empty() ? "head" : options.head_joint;
  const std::string ref_name = options.ref_joint.empty() ? "spine3" : options.ref_joint;
  const int h = index_of(head_name);
  const int r = index_of(ref_name);
  if (h < 0 || r == -2) {
    return NotFound(
        name, "SMPL-X joint '" + (h < 0 ? head_name : ref_name) + "' is not on the head chain",
        "use head/neck for the head and world, pelvis, spine1, spine2, spine3 or neck "
        "for the reference");
  }
  if (r >= h) {
    return InvalidInput(name,
                        "reference joint '" + ref_name + "' is not above '" + head_name + "'");
  }
  const int64_t frames = poses.shape[0];
  const int64_t cols = poses.shape[1];
  RotationCurve curve;
  curve.rate_hz = rate;
  curve.r.resize(static_cast<size_t>(frames));
  for (int64_t f = 0; f < frames; ++f) {
    Quat q = Quat::Identity();
    for (int k = r + 1; k <= h; ++k) {  // e.g. spine3 -> R_neck * R_head
      const int64_t c = f * cols + 3 * kSmplChain[k].second;
      const Vec3 v(poses.data[c], poses.data[c + 1], poses.data[c + 2]);
      if (!v.allFinite()) {
        return InvalidInput(name, "'poses' frame " + std::to_string(f) + " joint " +
                                      kSmplChain[k].first + " is not finite");
      }
      q = q * QuatFromRotVec(v);
    }
    // SMPL-X axes are the project's: Y up, the body faces +Z, +X is the subject's left.
    curve.r[static_cast<size_t>(f)] = RotVecFromQuat(q);
  }
  return curve;
}

MotionFormat DetectFormat(std::string_view bytes, const std::string& name,
                          const MotionReadOptions& options) {
  if (options.format != MotionFormat::kAuto) return options.format;
  const std::string ext = Extension(name);
  if (ext == ".bvh") return MotionFormat::kBvh;
  if (ext == ".npz") return MotionFormat::kNpz;
  if (ext == ".csv") {
    if (IsMotiveCsv(bytes)) return MotionFormat::kMarkerCsv;  // Motive exports only markers here
    return options.head_markers.empty() ? MotionFormat::kRotationCsv : MotionFormat::kMarkerCsv;
  }
  if (bytes.substr(0, 4) == std::string_view("PK\x03\x04", 4)) return MotionFormat::kNpz;
  if (bytes.find("HIERARCHY") != std::string_view::npos && bytes.find("HIERARCHY") < 64) {
    return MotionFormat::kBvh;
  }
  return options.head_markers.empty() ? MotionFormat::kRotationCsv : MotionFormat::kMarkerCsv;
}

}  // namespace

Result<Mat3> SourceToProject(const std::string& forward) {
  Mat3 c;
  if (forward == "+Z" || forward == "Z" || forward == "+z") {
    c = Mat3::Identity();
  } else if (forward == "-Z" || forward == "-z") {
    c << -1, 0, 0, 0, 1, 0, 0, 0, -1;  // left = up x forward = -X
  } else if (forward == "+X" || forward == "X" || forward == "+x") {
    c << 0, 0, -1, 0, 1, 0, 1, 0, 0;  // left = Y x X = -Z
  } else if (forward == "-X" || forward == "-x") {
    c << 0, 0, 1, 0, 1, 0, -1, 0, 0;  // left = Y x -X = +Z
  } else {
    return InvalidInput({}, "source forward axis '" + forward + "' is not one of +Z, -Z, +X, -X",
                        "give the axis the subject faces in the rest pose (Y is up)");
  }
  return c;
}

RotationCurve ResampleMotion(const RotationCurve& curve, double rate_hz) {
  if (curve.empty() || rate_hz <= 0 || rate_hz == curve.rate_hz) return curve;
  return Resample(curve, rate_hz);
}

RotationCurve LowpassMotion(const RotationCurve& curve, double cutoff_hz) {
  HW_CHECK(cutoff_hz > 0 && cutoff_hz < 0.5 * curve.rate_hz)
      << "cutoff " << cutoff_hz << " Hz at rate " << curve.rate_hz << " Hz";
  const auto n = static_cast<int64_t>(curve.r.size());
  if (n < 3) return curve;
  // 2nd-order Butterworth by the bilinear transform with prewarping.
  const double k = std::tan(kPi * cutoff_hz / curve.rate_hz);
  const double norm = 1.0 / (1.0 + std::sqrt(2.0) * k + k * k);
  const double b0 = k * k * norm, b1 = 2.0 * b0, b2 = b0;
  const double a1 = 2.0 * (k * k - 1.0) * norm;
  const double a2 = (1.0 - std::sqrt(2.0) * k + k * k) * norm;
  const int64_t pad =
      std::min<int64_t>(n - 1, static_cast<int64_t>(std::ceil(3.0 * curve.rate_hz / cutoff_hz)));
  RotationCurve out = curve;
  std::vector<double> x(static_cast<size_t>(n + 2 * pad));
  auto run = [&](std::vector<double>& v) {
    // Start in the steady state of the first value, so a constant passes unchanged.
    double x1 = v[0], x2 = v[0], y1 = v[0], y2 = v[0];
    for (double& s : v) {
      const double in = s;
      const double y = b0 * in + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2;
      x2 = x1;
      x1 = in;
      y2 = y1;
      y1 = y;
      s = y;
    }
  };
  for (int c = 0; c < 3; ++c) {
    // Odd reflection at both ends (2 x0 - x[k]) keeps the value and slope at the ends.
    for (int64_t i = 0; i < pad; ++i) {
      x[i] = 2.0 * curve.r[0][c] - curve.r[pad - i][c];
      x[pad + n + i] = 2.0 * curve.r[n - 1][c] - curve.r[n - 2 - i][c];
    }
    for (int64_t i = 0; i < n; ++i) x[pad + i] = curve.r[i][c];
    run(x);
    std::reverse(x.begin(), x.end());
    run(x);
    std::reverse(x.begin(), x.end());
    for (int64_t i = 0; i < n; ++i) out.r[i][c] = x[pad + i];
  }
  return out;
}

namespace {

Result<RotationCurve> ParseMotionUnguarded(std::string_view bytes, const std::string& name,
                                           const MotionReadOptions& options) {
  if (options.rate_hz < 0 || !std::isfinite(options.rate_hz)) {
    return InvalidInput(name, "output rate must be >= 0 Hz (0 keeps the source rate)");
  }
  if (options.declared_rate_hz < 0 || !std::isfinite(options.declared_rate_hz)) {
    return InvalidInput(name, "declared rate must be > 0 Hz");
  }
  Result<RotationCurve> curve = InvalidInput(name, "unreadable");
  switch (DetectFormat(bytes, name, options)) {
    case MotionFormat::kBvh:
      curve = ParseBvhMotion(bytes, name, options);
      break;
    case MotionFormat::kNpz:
      curve = ParseNpzMotion(bytes, name, options);
      break;
    case MotionFormat::kMarkerCsv:
      curve = ParseMarkerCsv(bytes, name, options);
      break;
    case MotionFormat::kRotationCsv:
    case MotionFormat::kAuto:
      curve = ParseRotationCsv(bytes, name, options);
      break;
  }
  if (!curve.ok()) return curve.status();
  RotationCurve c = std::move(curve).value();
  if (c.empty()) return InvalidInput(name, "no frames of motion");
  HW_RETURN_IF_ERROR(ValidateCurve(c, name));
  if (!(c.rate_hz >= 1.0 / limits::kMaxFrameTimeS && c.rate_hz <= 1.0 / limits::kMinFrameTimeS)) {
    return InvalidInput(name,
                        "the frame rate " + FormatDouble(c.rate_hz) + " Hz (a step of " +
                            FormatDouble(1.0 / c.rate_hz) + " s) is outside " +
                            FormatDouble(1.0 / limits::kMaxFrameTimeS) + " to " +
                            FormatDouble(1.0 / limits::kMinFrameTimeS) + " Hz",
                        "check the time column's unit (seconds) or the declared rate");
  }
  // Before resampling allocates: the duration, and the frames it becomes at the output rate.
  HW_RETURN_IF_ERROR(CheckCap(name, "the motion's duration (s)", c.duration_s(),
                              limits::kMaxMotionDurationS, "split the recording"));
  if (options.rate_hz > 0) {
    HW_RETURN_IF_ERROR(CheckCap(name, "the frame count at " + FormatDouble(options.rate_hz) + " Hz",
                                c.duration_s() * options.rate_hz,
                                static_cast<double>(limits::kMaxMotionFrames),
                                "choose a lower --rate-hz"));
  }
  c = ResampleMotion(c, options.rate_hz);
  if (options.lowpass) {
    if (!(options.lowpass_cutoff_hz > 0 && options.lowpass_cutoff_hz < 0.5 * c.rate_hz)) {
      return InvalidInput(name, "low-pass cutoff " + FormatDouble(options.lowpass_cutoff_hz) +
                                    " Hz must be in (0, " + FormatDouble(0.5 * c.rate_hz) + ") Hz");
    }
    c = LowpassMotion(c, options.lowpass_cutoff_hz);
  }
  return c;
}

}  // namespace

Result<RotationCurve> ParseMotion(std::string_view bytes, const std::string& name,
                                  const MotionReadOptions& options) {
  return GuardParser(name, [&] { return ParseMotionUnguarded(bytes, name, options); });
}

Result<RotationCurve> ReadMotion(const std::filesystem::path& path,
                                 const MotionReadOptions& options) {
  HW_ASSIGN_OR_RETURN(std::string bytes, ReadFile(path));
  return ParseMotion(bytes, path.string(), options);
}

Result<std::string> FormatMotion(const RotationCurve& curve, const std::string& format_ext) {
  HW_RETURN_IF_ERROR(ValidateCurve(curve, "motion to write"));
  if (curve.empty()) return InvalidInput({}, "no frames to write");
  std::string ext = Lower(format_ext);
  if (!ext.empty() && ext[0] == '.') ext.erase(ext.begin());
  std::string out;
  if (ext == "csv") {
    out.reserve(curve.r.size() * 64);
    out += "time_s,rx,ry,rz\n";
    for (int64_t i = 0; i < curve.size(); ++i) {
      const Vec3& r = curve.r[i];
      out += FormatDouble(curve.time_s(i)) + "," + FormatDouble(r.x()) + "," + FormatDouble(r.y()) +
             "," + FormatDouble(r.z()) + "\n";
    }
    return out;
  }
  if (ext == "bvh") {
    // Project axes are the BVH convention of Blender's importer defaults (Y up, facing +Z),
    // so no axis change. Euler "ZXY" intrinsic = the channel order Zrotation Xrotation Yrotation.
    out +=
        "HIERARCHY\n"
        "ROOT Hips\n"
        "{\n"
        "\tOFFSET 0 0 0\n"
        "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "\tJOINT Neck\n"
        "\t{\n"
        "\t\tOFFSET 0 50 0\n"
        "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
        "\t\tJOINT Head\n"
        "\t\t{\n"
        "\t\t\tOFFSET 0 10 0\n"
        "\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
        "\t\t\tEnd Site\n"
        "\t\t\t{\n"
        "\t\t\t\tOFFSET 0 20 0\n"
        "\t\t\t}\n"
        "\t\t}\n"
        "\t}\n"
        "}\n"
        "MOTION\n";
    out += "Frames: " + std::to_string(curve.size()) + "\n";
    out += "Frame Time: " + FormatDouble(1.0 / curve.rate_hz) + "\n";
    const EulerOrder zxy{{Axis::kZ, Axis::kX, Axis::kY}, true};
    for (int64_t i = 0; i < curve.size(); ++i) {
      const Vec3 e = EulerFromMatrix(MatrixFromRotVec(curve.r[i]), zxy);
      out += "0 100 0 0 0 0 0 0 0 " + FormatDouble(RadToDeg(e[0])) + " " +
             FormatDouble(RadToDeg(e[1])) + " " + FormatDouble(RadToDeg(e[2])) + "\n";
    }
    return out;
  }
  return Unsupported({}, "motion output format '" + format_ext + "'", "write .csv or .bvh");
}

Status WriteMotion(const std::filesystem::path& path, const RotationCurve& curve) {
  auto text = FormatMotion(curve, path.extension().string());
  if (!text.ok()) return text.status().WithContext(path.string());
  return WriteFileAtomic(path, *text);
}

}  // namespace headwarp::motion
