#include "synth/motion/motion_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/file_util.h"
#include "synth/motion/npy.h"
#include "tests/common/test_support.h"

namespace headwarp::motion {
namespace {

using ::headwarp::testing::TempDir;

// SMPL-X-like poses: 55 joints, random small rotations.
std::vector<double> RandomPoses(int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 0.2);
  std::vector<double> p(static_cast<size_t>(frames) * 165);
  for (double& v : p) v = n(rng);
  return p;
}

Vec3 Joint(const std::vector<double>& p, int frame, int joint) {
  const size_t c = static_cast<size_t>(frame) * 165 + 3 * joint;
  return Vec3(p[c], p[c + 1], p[c + 2]);
}

TEST(Npz, SmplxHeadRelativeToSpine3) {
  TempDir dir;
  const auto poses = RandomPoses(12, 1);
  ASSERT_TRUE(WriteNpz(dir / "s.npz", {{"poses", FormatNpyF8({12, 165}, poses)},
                                       {"mocap_frame_rate", FormatNpyF8({}, {30})}})
                  .ok());
  MotionReadOptions o;
  o.rate_hz = 0;
  auto c = ReadMotion(dir / "s.npz", o);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_DOUBLE_EQ(c->rate_hz, 30);
  for (int f = 0; f < 12; ++f) {
    const Mat3 expect =
        Eigen::AngleAxisd(Joint(poses, f, 12).norm(), Joint(poses, f, 12).normalized()) *
        Eigen::AngleAxisd(Joint(poses, f, 15).norm(), Joint(poses, f, 15).normalized())
            .toRotationMatrix();
    EXPECT_TRUE(MatrixFromRotVec(c->r[f]).isApprox(expect, 1e-12)) << f;
  }
  o.ref_joint = "spine1";  // R_spine2 R_spine3 R_neck R_head
  auto s1 = ReadMotion(dir / "s.npz", o);
  ASSERT_TRUE(s1.ok());
  const Mat3 e = MatrixFromRotVec(Joint(poses, 3, 6)) * MatrixFromRotVec(Joint(poses, 3, 9)) *
                 MatrixFromRotVec(Joint(poses, 3, 12)) * MatrixFromRotVec(Joint(poses, 3, 15));
  EXPECT_TRUE(MatrixFromRotVec(s1->r[3]).isApprox(e, 1e-12));
  o.ref_joint = "jaw";
  EXPECT_EQ(ReadMotion(dir / "s.npz", o).status().code(), StatusCode::kNotFound);
  o.ref_joint = "head";
  EXPECT_FALSE(ReadMotion(dir / "s.npz", o).ok());
}

TEST(Npz, BadInputIsAClearError) {
  TempDir dir;
  const auto poses = RandomPoses(4, 2);
  std::vector<float> f32(poses.begin(), poses.end());
  const std::string rate = FormatNpyF8({}, {30});
  struct Case {
    std::string what;
    std::vector<NpzMember> members;
    std::string needle;
  };
  std::string int_raw(4 * 165 * 4, '\0');
  std::string be_raw(4 * 165 * 8, '\0');
  const std::vector<Case> cases = {
      {"no poses",
       {{"trans", FormatNpyF8({4, 3}, std::vector<double>(12, 0))}, {"mocap_frame_rate", rate}},
       "no array 'poses'"},
      {"int poses",
       {{"poses", FormatNpy("<i4", {4, 165}, int_raw)}, {"mocap_frame_rate", rate}},
       "'<i4' is not read"},
      {"big-endian poses",
       {{"poses", FormatNpy(">f8", {4, 165}, be_raw)}, {"mocap_frame_rate", rate}},
       "big-endian"},
      {"fortran poses",
       {{"poses", FormatNpy("<f8", {4, 165}, be_raw, true)}, {"mocap_frame_rate", rate}},
       "Fortran"},
      {"wrong shape",
       {{"poses", FormatNpyF8({4, 10}, std::vector<double>(40, 0))}, {"mocap_frame_rate", rate}},
       "shape (4, 10)"},
      {"no rate", {{"poses", FormatNpyF4({4, 165}, f32)}}, "no 'mocap_frame_rate'"},
      {"zero rate",
       {{"poses", FormatNpyF4({4, 165}, f32)}, {"mocap_frame_rate", FormatNpyF8({}, {0})}},
       "positive"},
  };
  for (const Case& c : cases) {
    const auto path = dir / "bad.npz";
    ASSERT_TRUE(WriteNpz(path, c.members).ok()) << c.what;
    auto r = ReadMotion(path);
    ASSERT_FALSE(r.ok()) << c.what;
    EXPECT_NE(r.status().ToString().find(c.needle), std::string::npos)
        << c.what << ": " << r.status().ToString();
    EXPECT_NE(r.status().ToString().find("bad.npz"), std::string::npos) << c.what;
  }
  // float32 poses are fine.
  ASSERT_TRUE(
      WriteNpz(dir / "ok.npz", {{"poses", FormatNpyF4({4, 165}, f32)}, {"mocap_frame_rate", rate}})
          .ok());
  EXPECT_TRUE(ReadMotion(dir / "ok.npz").ok());
  // Truncated file.
  auto bytes = ReadFile(dir / "ok.npz");
  ASSERT_TRUE(bytes.ok());
  ASSERT_TRUE(WriteFileAtomic(dir / "cut.npz", bytes->substr(0, bytes->size() * 2 / 3)).ok());
  auto cut = ReadMotion(dir / "cut.npz");
  ASSERT_FALSE(cut.ok());
  EXPECT_NE(cut.status().ToString().find("cut.npz"), std::string::npos) << cut.status().ToString();
  // Not a zip at all, named .npz.
  ASSERT_TRUE(WriteFileAtomic(dir / "text.npz", "time_s,rx,ry,rz\n").ok());
  EXPECT_FALSE(ReadMotion(dir / "text.npz").ok());
}

RotationCurve Sine(double rate, int frames, double freq_hz, double amp) {
  RotationCurve c;
  c.rate_hz = rate;
  for (int i = 0; i < frames; ++i) {
    const double t = i / rate;
    c.r.push_back(Vec3(amp * std::sin(2 * kPi * freq_hz * t),
                       0.5 * amp * std::cos(2 * kPi * freq_hz * t), 0.05));
  }
  return c;
}

TEST(Resample, FromCommonCaptureRatesTo100Hz) {
  for (double rate : {30.0, 60.0, 120.0, 25.0}) {
    const RotationCurve src = Sine(rate, static_cast<int>(rate * 2), 0.7, 0.2);
    const RotationCurve out = ResampleMotion(src, 100);
    EXPECT_DOUBLE_EQ(out.rate_hz, 100);
    EXPECT_EQ(out.size(), NumFrames(src.duration_s(), 100)) << rate;
    // Slerp of a smooth 0.7 Hz motion stays within a small fraction of a degree of the truth.
    for (int64_t i = 0; i + 2 < out.size() - static_cast<int64_t>(100 / rate); ++i) {
      const double t = i / 100.0;
      const Vec3 truth(0.2 * std::sin(2 * kPi * 0.7 * t), 0.1 * std::cos(2 * kPi * 0.7 * t), 0.05);
      ASSERT_LT(RadToDeg((out.r[i] - truth).norm()), 0.1) << rate << " " << i;
    }
  }
}

TEST(Lowpass, ZeroPhaseKeepsSlowMotionAndRemovesJitter) {
  RotationCurve slow = Sine(100, 500, 1.0, 0.1);
  const RotationCurve f = LowpassMotion(slow, 8.0);
  double worst = 0;
  for (int i = 0; i < 500; ++i) worst = std::max(worst, (f.r[i] - slow.r[i]).norm());
  EXPECT_LT(RadToDeg(worst), 0.1) << "1 Hz passes (gain ~1, no phase lag)";
  EXPECT_NEAR(f.r[250].z(), 0.05, 1e-9) << "a constant passes unchanged";
  const RotationCurve jitter = Sine(100, 500, 25.0, 0.01);
  const RotationCurve g = LowpassMotion(jitter, 8.0);
  double peak = 0;
  for (int i = 50; i < 450; ++i) peak = std::max(peak, std::abs(g.r[i].x()));
  EXPECT_LT(peak, 0.01 * 0.15) << "25 Hz is attenuated (|H|^2 of 2nd order at 25/8: < 0.1)";
  MotionReadOptions o;
  o.lowpass = true;
  o.lowpass_cutoff_hz = 60;  // above Nyquist of 100 Hz
  EXPECT_FALSE(ParseMotion("time_s,rx,ry,rz\n0,0,0,0\n0.01,0,0,0\n", "a.csv", o).ok());
}

TEST(MotionIo, FormatByContentAndBadOutput) {
  RotationCurve c = Sine(100, 20, 1.0, 0.1);
  auto bvh = FormatMotion(c, "bvh");
  ASSERT_TRUE(bvh.ok());
  MotionReadOptions o;
  o.rate_hz = 0;
  auto sniffed = ParseMotion(*bvh, "motion.txt", o);
  ASSERT_TRUE(sniffed.ok()) << sniffed.status().ToString();
  EXPECT_EQ(sniffed->size(), 20);
  TempDir dir;
  const Status s = WriteMotion(dir / "out.fbx", c);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kUnsupported);
  EXPECT_FALSE(std::filesystem::exists(dir / "out.fbx"));
  RotationCurve bad = c;
  bad.r[3].x() = NAN;
  EXPECT_FALSE(WriteMotion(dir / "out.csv", bad).ok());
  EXPECT_FALSE(std::filesystem::exists(dir / "out.csv"));
  EXPECT_EQ(ReadMotion(dir / "absent.csv").status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace headwarp::motion
