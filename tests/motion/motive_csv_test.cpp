#include "synth/motion/motive_csv.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "core/log.h"
#include "synth/motion/motion_io.h"
#include "tests/motion/marker_take.h"

namespace headwarp::motion {
namespace {

using testing::MarkerTake;

// A Motive 2.x-style export of `take`: the metadata line, a blank line, Type / Name / ID /
// Parent / component / axis rows, then one row per frame in millimetres with 6 decimals.
// Besides the markers it holds what a real export holds around them: a "Head" rigid body
// (quaternion + position + mean marker error) and its "Rigid Body Marker" constraints, named
// like the physical head markers but frozen at the neutral pose (where Motive expects them),
// so an importer that picked them would see no head motion.
std::string MotiveCsv(const MarkerTake& take, const std::string& units = "Millimeters") {
  const double scale = units == "Meters" ? 1.0 : 1000.0;
  std::vector<std::string> type, name, component, axis;
  auto add = [&](const std::string& t, const std::string& n, const std::string& c,
                 const std::string& axes) {
    for (char a : axes) {
      type.push_back(t);
      name.push_back(n);
      component.push_back(c);
      axis.push_back(std::string(1, a));
    }
  };
  add("Rigid Body", "Head", "Rotation", "XYZW");
  add("Rigid Body", "Head", "Position", "XYZ");
  type.push_back("Rigid Body");
  name.push_back("Head");
  component.push_back("Mean Marker Error");
  axis.push_back("");
  for (const auto& m : take.head_names) add("Rigid Body Marker", "Head:" + m, "Position", "XYZ");
  for (const auto& m : take.head_names) add("Marker", "Head:" + m, "Position", "XYZ");
  for (const auto& m : take.body_names) add("Marker", "Torso:" + m, "Position", "XYZ");

  const size_t frames = take.time_s.size();
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6f", take.rate_hz);
  std::string o =
      "Format Version,1.23,Take Name,Take 2026-12-13 09.00.00 AM,Take Notes,,"
      "Capture Frame Rate,240.000000,Export Frame Rate," +
      std::string(buf) +
      ",Capture Start Time,2026-12-13 09.00.00.000 AM,"
      "Capture Start Frame,0,Total Frames in Take," +
      std::to_string(2 * frames) + ",Total Exported Frames," + std::to_string(frames) +
      ",Rotation Type,Quaternion,Length Units," + units + ",Coordinate Space,Global\n\n";
  auto row = [&](const std::string& c0, const std::string& c1, const std::vector<std::string>& v) {
    o += c0 + "," + c1;
    for (const auto& x : v) o += "," + x;
    o += "\n";
  };
  row("", "Type", type);
  row("", "Name", name);
  std::vector<std::string> ids;
  for (size_t i = 0; i < name.size(); ++i) ids.push_back(std::to_string(1 + i / 3));
  row("", "ID", ids);
  row("", "Parent", std::vector<std::string>(name.size(), ""));
  row("", "", component);
  row("Frame", "Time (Seconds)", axis);
  auto mm = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.6f", scale * v);
    return std::string(buf);
  };
  for (size_t f = 0; f < frames; ++f) {
    std::snprintf(buf, sizeof buf, "%zu,%.6f", f, take.time_s[f]);
    o += buf;
    o += ",0,0,0,1," + mm(0.01) + "," + mm(1.7) + "," + mm(0.05) + ",0.000120";
    for (const auto& p : take.head[0]) o += "," + mm(p->x()) + "," + mm(p->y()) + "," + mm(p->z());
    for (const auto* set : {&take.head[f], &take.body[f]}) {
      for (const auto& p : *set) {
        o += p ? "," + mm(p->x()) + "," + mm(p->y()) + "," + mm(p->z()) : std::string(",,,");
      }
    }
    o += "\n";
  }
  return o;
}

MotionReadOptions Options(const MarkerTake& take) {
  MotionReadOptions opt;
  opt.rate_hz = 0;
  opt.head_markers = take.head_names;  // matched by the name after the asset prefix
  for (const auto& m : take.body_names) opt.body_markers.push_back("Torso:" + m);  // exact
  return opt;
}

// 1-based line of the first line of `text` starting with `prefix`.
int LineOf(const std::string& text, const std::string& prefix) {
  const size_t at = text.find("\n" + prefix);
  EXPECT_NE(at, std::string::npos) << prefix;
  return 2 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
}

std::string ErrorOf(const std::string& text, const MotionReadOptions& opt) {
  auto c = ParseMotion(text, "take.csv", opt);
  EXPECT_FALSE(c.ok());
  return c.ok() ? std::string() : c.status().ToString();
}

TEST(MotiveCsv, RecognisedByItsFirstLine) {
  const std::string text = MotiveCsv(testing::MakeMarkerTake(0));
  EXPECT_TRUE(IsMotiveCsv(text));
  EXPECT_TRUE(IsMotiveCsv("\xEF\xBB\xBF" + text));
  EXPECT_FALSE(IsMotiveCsv(testing::FlatMarkerCsv(testing::MakeMarkerTake(0))));
  EXPECT_FALSE(IsMotiveCsv("time_s,Format Version\n"));
}

TEST(MotiveCsv, HeadRelativeToBodyWithNoiseAndDroppedMarker) {
  for (double noise_m : {0.0, 0.0002}) {
    const MarkerTake take = testing::MakeMarkerTake(noise_m, 120.0);
    const MotionReadOptions opt = Options(take);
    auto c = ParseMotion(MotiveCsv(take), "take.csv", opt);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    EXPECT_EQ(c->rate_hz, 120.0) << "from Export Frame Rate";
    ASSERT_EQ(c->size(), static_cast<int64_t>(take.rel.size()));
    // 6 decimals of a millimetre are as good as the flat file's 10 digits of a metre.
    EXPECT_LT(RadToDeg(testing::WorstAngleRad(*c, take)), noise_m == 0 ? 1e-5 : 1.0) << noise_m;
    // The rotation is visible at all: the frozen constraint columns would give none.
    EXPECT_GT(RadToDeg(c->r.back().norm()), 5.0);

    // Same take in metres, and the flat layout: the same rotations.
    auto metres = ParseMotion(MotiveCsv(take, "Meters"), "take.csv", opt);
    ASSERT_TRUE(metres.ok()) << metres.status().ToString();
    MotionReadOptions flat_opt = opt;
    flat_opt.body_markers = take.body_names;
    auto flat = ParseMotion(testing::FlatMarkerCsv(take), "flat.csv", flat_opt);
    ASSERT_TRUE(flat.ok()) << flat.status().ToString();
    for (size_t f = 0; f < take.rel.size(); ++f) {
      // Metres with 6 decimals are micrometres: ~1e-5 rad on markers ~0.1 m apart.
      EXPECT_LT((metres->r[f] - c->r[f]).norm(), 5e-5) << f;
      EXPECT_LT((flat->r[f] - c->r[f]).norm(), 1e-6) << f;
    }
  }
  // Resampled to the project's 100 Hz like every other importer.
  const MarkerTake take = testing::MakeMarkerTake(0, 120.0, 120);
  MotionReadOptions opt = Options(take);
  opt.rate_hz = 100;
  auto c = ParseMotion(MotiveCsv(take), "take.csv", opt);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->rate_hz, 100.0);
  EXPECT_EQ(c->size(), 100);
}

TEST(MotiveCsv, DroppedMarkerOfThreeIsInterpolatedWithWarning) {
  const MarkerTake take = testing::MakeMarkerTake(0.0002, 120.0);
  MotionReadOptions opt = Options(take);
  opt.head_markers = {"HeadFL", "HeadFR", "HeadTop"};
  ScopedLogCapture log;
  auto c = ParseMotion(MotiveCsv(take), "take.csv", opt);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(log.Contains(LogLevel::kWarning, "10 frames have fewer than 3"));
}

TEST(MotiveCsv, DeclaredRateOverridesTheMetadata) {
  const MarkerTake take = testing::MakeMarkerTake(0, 120.0);
  MotionReadOptions opt = Options(take);
  opt.declared_rate_hz = 60;
  auto c = ParseMotion(MotiveCsv(take), "take.csv", opt);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->rate_hz, 60.0);
}

TEST(MotiveCsv, BadInputIsAClearErrorWithFileAndLine) {
  const MarkerTake take = testing::MakeMarkerTake(0, 120.0);
  const MotionReadOptions opt = Options(take);
  const std::string good = MotiveCsv(take);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t at = s.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return s.replace(at, from.size(), to);
  };
  auto expect = [](const std::string& error, const std::string& needle) {
    EXPECT_NE(error.find(needle), std::string::npos) << "want '" << needle << "' in: " << error;
  };

  // No markers named: the error lists what the export holds.
  MotionReadOptions none = opt;
  none.head_markers.clear();
  none.body_markers.clear();
  const std::string unnamed = ErrorOf(good, none);
  expect(unnamed, ">= 3 head and >= 3 body markers");
  expect(unnamed, "Head:HeadFL,Head:HeadFR");

  MotionReadOptions unknown = opt;
  unknown.head_markers[3] = "HeadBack";
  const std::string missing = ErrorOf(good, unknown);
  expect(missing, "take.csv: no marker 'HeadBack'");
  expect(missing, "Torso:Chest");

  MotionReadOptions rigid = opt;
  rigid.head_markers[3] = "Head";
  expect(ErrorOf(good, rigid), "'Head' is a Rigid Body, not a marker");

  // "HeadFL" after an asset prefix in two assets.
  std::string twice = good;
  const size_t name_row = twice.find("\n,Name,");
  const size_t chest = twice.find("Torso:Chest", name_row);
  twice.replace(chest, 11, "Torso:HeadFL");
  expect(ErrorOf(twice, opt), "marker 'HeadFL' matches Head:HeadFL, Torso:HeadFL");

  // A non-number in frame 5's first physical-marker cell (Head:HeadFL X, column 22 after
  // Frame, Time, the rigid body's 8 columns and the 12 constraint columns): its line.
  const int line5 = LineOf(good, "5,");
  std::string bad_cell = good;
  size_t cell = bad_cell.find("\n5,") + 1;
  for (int comma = 0; comma < 22; ++comma) cell = bad_cell.find(',', cell) + 1;
  bad_cell.replace(cell, bad_cell.find(',', cell) - cell, "1.2.3");
  const std::string not_number = ErrorOf(bad_cell, opt);
  expect(not_number, "take.csv:" + std::to_string(line5) + ": column 'HeadFL_x': '1.2.3'");
  expect(not_number, "is not a number");

  // A truncated last line.
  std::string cut = good.substr(0, good.size() - 30);
  expect(ErrorOf(cut, opt), "take.csv:" + std::to_string(LineOf(good, "59,")) + ": row has");

  // Metadata that disagrees with the time column, or cannot be read.
  expect(ErrorOf(replaced("Export Frame Rate,120.000000", "Export Frame Rate,100.000000"), opt),
         "says 100 frames per second but 'Time (Seconds)' advances at 119.9");
  expect(ErrorOf(replaced("Export Frame Rate,120.000000", "Export Frame Rate,fast"), opt),
         "take.csv:1: metadata 'export frame rate' is 'fast'");
  expect(ErrorOf(replaced("Length Units,Millimeters", "Length Units,Furlongs"), opt),
         "take.csv:1: metadata 'Length Units' is 'Furlongs'");

  // Header rows missing.
  const size_t axis_at = good.find("\nFrame,Time");
  std::string no_axis = good;
  no_axis.erase(axis_at, good.find('\n', axis_at + 1) - axis_at);
  expect(ErrorOf(no_axis, opt), "no 'Frame,Time (Seconds),X,Y,Z,...' header row");
  std::string no_name = good;
  no_name.erase(name_row, good.find('\n', name_row + 1) - name_row);
  expect(ErrorOf(no_name, opt), "has no 'Name' row");
  const std::string header_only = good.substr(0, good.find('\n', axis_at + 1) + 1);
  expect(ErrorOf(header_only, opt), "no data rows after the Motive header");

  // Not enough rows to check the time column against an odd rate is fine; a backwards time
  // is not.
  std::string backwards = replaced("\n7,0.058333,", "\n7,0.001000,");
  expect(ErrorOf(backwards, opt), "take.csv:" + std::to_string(LineOf(good, "7,")) + ": time");
}

}  // namespace
}  // namespace headwarp::motion
