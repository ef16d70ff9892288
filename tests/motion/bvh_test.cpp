#include "synth/motion/bvh.h"

#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "synth/motion/motion_io.h"

namespace headwarp::motion {
namespace {

// Independent of core/rotation: Eigen's AngleAxis about the named axes, degrees.
Mat3 Rot(char axis, double deg) {
  const double a = deg * kPi / 180.0;
  const Vec3 v = axis == 'X' ? Vec3::UnitX() : axis == 'Y' ? Vec3::UnitY() : Vec3::UnitZ();
  return Eigen::AngleAxisd(a, v).toRotationMatrix();
}

struct TestJoint {
  std::string name;
  std::string order;  // rotation channel order, e.g. "ZXY"
  bool position;
};

// Hips(pos + ZXY) > Spine(XYZ) > Chest(YXZ) > Neck(ZXY) > Head(XYZ) > End Site, and a
// LeftShoulder(ZYX) branch off Chest.
const std::vector<TestJoint> kJoints = {{"Hips", "ZXY", true},   {"Spine", "XYZ", false},
                                        {"Chest", "YXZ", false}, {"Neck", "ZXY", false},
                                        {"Head", "XYZ", false},  {"LeftShoulder", "ZYX", false}};

std::string Channels(const TestJoint& j) {
  std::string s = "CHANNELS " + std::to_string(j.position ? 6 : 3);
  if (j.position) s += " Xposition Yposition Zposition";
  for (char c : j.order) s += std::string(" ") + c + "rotation";
  return s + "\n";
}

// angles[frame][joint][k]: degrees of the k-th listed channel.
std::string MakeBvh(const std::vector<std::vector<Vec3>>& angles, double frame_time = 1.0 / 30) {
  std::ostringstream o;
  o.precision(17);
  o << "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n " << Channels(kJoints[0]);
  o << " JOINT Spine\n {\n  OFFSET 0 10 0\n  " << Channels(kJoints[1]);
  o << "  JOINT Chest\n  {\n   OFFSET 0 10 0\n   " << Channels(kJoints[2]);
  o << "   JOINT Neck\n   {\n    OFFSET 0 10 0\n    " << Channels(kJoints[3]);
  o << "    JOINT Head\n    {\n     OFFSET 0 5 0\n     " << Channels(kJoints[4]);
  o << "     End Site\n     {\n      OFFSET 0 10 0\n     }\n    }\n   }\n";
  o << "   JOINT LeftShoulder\n   {\n    OFFSET 5 8 0\n    " << Channels(kJoints[5]);
  o << "    End Site\n    {\n     OFFSET 10 0 0\n    }\n   }\n  }\n }\n}\n";
  o << "MOTION\nFrames: " << angles.size() << "\nFrame Time: " << frame_time << "\n";
  for (const auto& frame : angles) {
    o << "1.5 90.0 -3.0";
    for (const Vec3& a : frame) o << " " << a[0] << " " << a[1] << " " << a[2];
    o << "\n";
  }
  return o.str();
}

std::vector<std::vector<Vec3>> RandomAngles(int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-40, 40);
  std::vector<std::vector<Vec3>> a(frames, std::vector<Vec3>(kJoints.size()));
  for (auto& f : a)
    for (auto& j : f) j = Vec3(u(rng), u(rng), u(rng));
  return a;
}

Mat3 Local(const std::vector<Vec3>& frame, int joint) {
  const std::string& order = kJoints[joint].order;
  return Rot(order[0], frame[joint][0]) * Rot(order[1], frame[joint][1]) *
         Rot(order[2], frame[joint][2]);
}

TEST(Bvh, ParsesHierarchyAndChannelOrders) {
  const auto angles = RandomAngles(3, 1);
  auto bvh = ParseBvh(MakeBvh(angles), "t.bvh");
  ASSERT_TRUE(bvh.ok()) << bvh.status().ToString();
  EXPECT_EQ(bvh->num_channels, 6 + 3 * 5);
  EXPECT_EQ(bvh->frames.size(), 3u);
  EXPECT_NEAR(bvh->frame_time_s, 1.0 / 30, 1e-12);
  const int head = bvh->FindJoint("head");
  ASSERT_GE(head, 0);
  EXPECT_EQ(bvh->joints[head].name, "Head");
  EXPECT_EQ(bvh->joints[bvh->joints[head].parent].name, "Neck");
  EXPECT_EQ(bvh->FindJoint("LeftShoulder"), static_cast<int>(bvh->joints.size()) - 2);
  for (int j = 0; j < 6; ++j) {
    const int idx = bvh->FindJoint(kJoints[j].name);
    EXPECT_TRUE(bvh->LocalRotation(idx, 2).isApprox(Local(angles[2], j), 1e-12)) << kJoints[j].name;
  }
}

TEST(Bvh, HeadRelativeToTorsoComposesTheChain) {
  const auto angles = RandomAngles(20, 2);
  const std::string text = MakeBvh(angles);
  MotionReadOptions keep;
  keep.rate_hz = 0;                                    // no resampling: compare frame by frame
  auto by_default = ParseMotion(text, "t.bvh", keep);  // ref: nearest spine/chest = Chest
  ASSERT_TRUE(by_default.ok()) << by_default.status().ToString();
  EXPECT_NEAR(by_default->rate_hz, 30.0, 1e-9);
  MotionReadOptions from_hips = keep;
  from_hips.ref_joint = "Hips";
  auto hips = ParseMotion(text, "t.bvh", from_hips);
  ASSERT_TRUE(hips.ok()) << hips.status().ToString();
  for (size_t f = 0; f < angles.size(); ++f) {
    const Mat3 neck_head = Local(angles[f], 3) * Local(angles[f], 4);
    EXPECT_TRUE(MatrixFromRotVec(by_default->r[f]).isApprox(neck_head, 1e-10)) << f;
    const Mat3 all = Local(angles[f], 1) * Local(angles[f], 2) * neck_head;
    EXPECT_TRUE(MatrixFromRotVec(hips->r[f]).isApprox(all, 1e-10)) << f;
  }
}

TEST(Bvh, SourceForwardConvertsAxes) {
  auto angles = RandomAngles(1, 3);
  for (auto& j : angles[0]) j.setZero();
  angles[0][4] = Vec3(10, 0, 0);  // Head: X rotation first in its XYZ order
  MotionReadOptions o;
  o.rate_hz = 0;
  auto plus_z = ParseMotion(MakeBvh(angles), "t.bvh", o);
  ASSERT_TRUE(plus_z.ok());
  EXPECT_NEAR(plus_z->r[0].x(), DegToRad(10), 1e-12);
  // Facing -Z, the file's +X is the subject's right: a nod about +X is -10 deg about the
  // project's +X (the subject's left).
  o.source_forward = "-Z";
  auto minus_z = ParseMotion(MakeBvh(angles), "t.bvh", o);
  ASSERT_TRUE(minus_z.ok());
  EXPECT_NEAR(minus_z->r[0].x(), -DegToRad(10), 1e-12);
  EXPECT_NEAR(minus_z->r[0].norm(), DegToRad(10), 1e-12);
  o.source_forward = "up";
  EXPECT_FALSE(ParseMotion(MakeBvh(angles), "t.bvh", o).ok());
}

TEST(Bvh, ExportImportRoundTrip) {
  RotationCurve c;
  c.rate_hz = 100;
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0, 0.3);
  for (int i = 0; i < 50; ++i) c.r.push_back(Vec3(n(rng), n(rng), n(rng)));
  auto text = FormatMotion(c, "bvh");
  ASSERT_TRUE(text.ok()) << text.status().ToString();
  auto back = ParseMotion(*text, "out.bvh");
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), c.size());
  EXPECT_DOUBLE_EQ(back->rate_hz, 100);
  for (int i = 0; i < 50; ++i) {
    EXPECT_TRUE(MatrixFromRotVec(back->r[i]).isApprox(MatrixFromRotVec(c.r[i]), 1e-12)) << i;
  }
}

struct BadCase {
  std::string what;
  std::string text;
  std::string needle;
  MotionReadOptions options;
};

TEST(Bvh, BadInputIsAClearError) {
  const auto angles = RandomAngles(2, 5);
  const std::string good = MakeBvh(angles);
  auto replace = [&](const std::string& from, const std::string& to) {
    std::string s = good;
    const size_t p = s.find(from);
    EXPECT_NE(p, std::string::npos) << from;
    return s.replace(p, from.size(), to);
  };
  auto last_value_replaced = [&](const std::string& v) {
    std::string s = good;
    const size_t end = s.find_last_not_of("\n");
    const size_t start = s.find_last_of(' ', end);
    return s.replace(start + 1, end - start, v);
  };
  MotionReadOptions skull;
  skull.head_joint = "Skull";
  MotionReadOptions arm_ref;
  arm_ref.ref_joint = "LeftShoulder";
  MotionReadOptions nope_ref;
  nope_ref.ref_joint = "Pelvis";
  const std::vector<BadCase> cases = {
      {"missing head joint", good, "no joint 'Skull'", skull},
      {"missing ref joint", good, "no joint 'Pelvis'", nope_ref},
      {"ref not an ancestor", good, "not an ancestor", arm_ref},
      {"too few values", good.substr(0, good.rfind(' ')) + "\n", "has 20 values", {}},
      {"too many values", good.substr(0, good.size() - 1) + " 7\n", "has 22 values", {}},
      {"non-number", last_value_replaced("abc"), "'abc' is not a number", {}},
      {"NaN", last_value_replaced("nan"), "'nan' is not finite", {}},
      {"zero frames", replace("Frames: 2", "Frames: 0"), "positive integer", {}},
      {"frame time zero", MakeBvh(angles, 0.0), "must be > 0", {}},
      {"frame time negative", MakeBvh(angles, -0.01), "must be > 0", {}},
      {"fewer rows than frames", replace("Frames: 2", "Frames: 3"), "3' but 2 frame rows", {}},
      {"no motion", good.substr(0, good.find("MOTION")), "no MOTION section", {}},
      {"unknown channel", replace("Xrotation", "Wrotation"), "unknown channel 'Wrotation'", {}},
      {"missing brace", replace("  }\n }\n}\nMOTION", " }\n}\nMOTION"), "missing '}'", {}},
      {"bad offset", replace("OFFSET 0 10 0", "OFFSET 0 x 0"), "'x' is not a finite number", {}},
  };
  for (const BadCase& c : cases) {
    auto r = ParseMotion(c.text, "bad.bvh", c.options);
    ASSERT_FALSE(r.ok()) << c.what;
    EXPECT_NE(r.status().ToString().find(c.needle), std::string::npos)
        << c.what << ": " << r.status().ToString();
    EXPECT_NE(r.status().ToString().find("bad.bvh"), std::string::npos) << c.what;
  }
  // Errors in the motion section name the line.
  auto r = ParseMotion(last_value_replaced("abc"), "bad.bvh");
  const int lines = static_cast<int>(std::count(good.begin(), good.end(), '\n'));
  EXPECT_NE(r.status().ToString().find("bad.bvh:" + std::to_string(lines)), std::string::npos)
      << r.status().ToString();
}

}  // namespace
}  // namespace headwarp::motion
