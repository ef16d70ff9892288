#include "synth/motion/markers.h"

#include <gtest/gtest.h>

#include <random>
#include <sstream>

#include "core/log.h"
#include "synth/motion/motion_io.h"

namespace headwarp::motion {
namespace {

Mat3 RandomRotation(std::mt19937& rng, double max_angle) {
  std::normal_distribution<double> n(0, 1);
  std::uniform_real_distribution<double> u(-max_angle, max_angle);
  const Vec3 axis = Vec3(n(rng), n(rng), n(rng)).normalized();
  return Eigen::AngleAxisd(u(rng), axis).toRotationMatrix();
}

TEST(Kabsch, RecoversRotationAndIgnoresTranslation) {
  std::mt19937 rng(1);
  const std::vector<Vec3> base = {
      {0.08, 0.1, 0.02}, {-0.08, 0.1, 0.02}, {0, 0.18, -0.05}, {0, 0.05, 0.1}};
  for (int trial = 0; trial < 20; ++trial) {
    const Mat3 r = RandomRotation(rng, 3.0);
    const Vec3 t(0.3 * trial, -1, 2);
    std::vector<std::optional<Vec3>> ref, cur;
    for (const Vec3& p : base) {
      ref.emplace_back(p);
      cur.emplace_back(r * p + t);
    }
    auto got = KabschRotation(ref, cur);
    ASSERT_TRUE(got.has_value());
    EXPECT_TRUE(got->isApprox(r, 1e-10)) << trial;
    EXPECT_NEAR(got->determinant(), 1.0, 1e-12);
  }
}

TEST(Kabsch, NeedsThreeNonCollinearMarkers) {
  std::vector<std::optional<Vec3>> ref = {Vec3(0, 0, 0), Vec3(1, 0, 0), std::nullopt,
                                          Vec3(0, 1, 0)};
  std::vector<std::optional<Vec3>> cur = ref;
  EXPECT_TRUE(KabschRotation(ref, cur).has_value());
  cur[3].reset();
  EXPECT_FALSE(KabschRotation(ref, cur).has_value()) << "only two markers in common";
  std::vector<std::optional<Vec3>> line = {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(2, 0, 0)};
  EXPECT_FALSE(KabschRotation(line, line).has_value()) << "collinear";
}

// A marker CSV of a head and a body moving with known rotations, with noise and a dropped
// marker; the importer must give head relative to body.
struct MarkerData {
  std::string csv;
  std::vector<Mat3> rel;
};

MarkerData MakeMarkers(double noise_m) {
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0, noise_m);
  const std::vector<Vec3> head = {
      {0.07, 1.70, 0.05}, {-0.07, 1.70, 0.05}, {0, 1.80, 0.0}, {0, 1.72, 0.10}};
  const std::vector<Vec3> body = {
      {0.15, 1.40, 0.08}, {-0.15, 1.40, 0.08}, {0, 1.10, 0.1}, {0.0, 1.30, -0.1}, {0.1, 1.2, 0.1}};
  const Vec3 neck(0, 1.55, 0);
  const int frames = 60;
  std::vector<Mat3> rel(frames), torso(frames);
  std::ostringstream o;
  o.precision(10);
  o << "time_s";
  for (const char* m : {"HeadFL", "HeadFR", "HeadTop", "HeadFront"})
    o << "," << m << "_x," << m << "_y," << m << "_z";
  for (const char* m : {"ShoulderL", "ShoulderR", "Belly", "Back", "Chest"})
    o << "," << m << "_x," << m << "_y," << m << "_z";
  o << "\n";
  for (int f = 0; f < frames; ++f) {
    const double t = f / 100.0;
    torso[f] = Eigen::AngleAxisd(0.3 * std::sin(2 * t), Vec3::UnitY()).toRotationMatrix() *
               Eigen::AngleAxisd(0.1 * t, Vec3::UnitX()).toRotationMatrix();
    rel[f] = Eigen::AngleAxisd(0.4 * std::sin(5 * t), Vec3::UnitY()).toRotationMatrix() *
             Eigen::AngleAxisd(0.2 * std::cos(3 * t) - 0.2, Vec3::UnitX()).toRotationMatrix();
    if (f == 0) rel[f] = Mat3::Identity(), torso[f] = Mat3::Identity();
    const Vec3 root(0.01 * f, 0, 0);
    o << t;
    for (size_t m = 0; m < head.size(); ++m) {
      // Head: rotates about the neck with torso * rel.
      const Vec3 p = root + torso[f] * (neck + rel[f] * (head[m] - neck));
      if (m == 2 && f >= 20 && f < 30) {
        o << ",,,";  // HeadTop dropped for 10 frames
      } else {
        o << "," << p.x() + noise(rng) << "," << p.y() + noise(rng) << "," << p.z() + noise(rng);
      }
    }
    for (const Vec3& b : body) {
      const Vec3 p = root + torso[f] * b;
      o << "," << p.x() + noise(rng) << "," << p.y() + noise(rng) << "," << p.z() + noise(rng);
    }
    o << "\n";
  }
  return {o.str(), rel};
}

TEST(MarkerCsv, HeadRelativeToBodyWithNoiseAndDroppedMarker) {
  const int frames = 60;
  MotionReadOptions opt;
  opt.rate_hz = 0;
  opt.head_markers = {"HeadFL", "HeadFR", "HeadTop", "HeadFront"};
  opt.body_markers = {"ShoulderL", "ShoulderR", "Belly", "Back", "Chest"};
  for (double noise_m : {0.0, 0.0002}) {
    const MarkerData data = MakeMarkers(noise_m);
    auto c = ParseMotion(data.csv, "markers.csv", opt);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    EXPECT_NEAR(c->rate_hz, 100, 1e-6);
    ASSERT_EQ(c->size(), frames);
    double worst = 0;
    for (int f = 0; f < frames; ++f) {
      const Mat3 got = MatrixFromRotVec(c->r[f]);
      worst = std::max(worst, RotVecFromMatrix(got.transpose() * data.rel[f]).norm());
    }
    // Exact without noise (the CSV has 10 digits); with 0.2 mm of noise on markers 7-15 cm
    // apart, head and body and the reference frame each add ~0.1-0.2 deg.
    EXPECT_LT(RadToDeg(worst), noise_m == 0 ? 1e-5 : 1.0) << noise_m;
  }

  // Three head markers only, one of them dropped for 10 frames: interpolated, with a warning.
  const std::string text = MakeMarkers(0.0002).csv;
  MotionReadOptions strict = opt;
  strict.head_markers = {"HeadFL", "HeadFR", "HeadTop"};
  {
    ScopedLogCapture log;
    auto c3 = ParseMotion(text, "markers.csv", strict);
    ASSERT_TRUE(c3.ok()) << c3.status().ToString();
    EXPECT_TRUE(log.Contains(LogLevel::kWarning, "10 frames have fewer than 3"));
  }
  MotionReadOptions missing = opt;
  missing.body_markers = {"ShoulderL", "ShoulderR", "Hip"};
  auto m = ParseMotion(text, "markers.csv", missing);
  ASSERT_FALSE(m.ok());
  EXPECT_NE(m.status().ToString().find("missing column 'Hip_x'"), std::string::npos)
      << m.status().ToString();
  MotionReadOptions two = opt;
  two.head_markers = {"HeadFL", "HeadFR"};
  EXPECT_FALSE(ParseMotion(text, "markers.csv", two).ok());
}

}  // namespace
}  // namespace headwarp::motion
