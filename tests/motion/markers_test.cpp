#include "synth/motion/markers.h"

#include <gtest/gtest.h>

#include <random>

#include "core/log.h"
#include "synth/motion/motion_io.h"
#include "tests/motion/marker_take.h"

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

TEST(MarkerCsv, HeadRelativeToBodyWithNoiseAndDroppedMarker) {
  const int frames = 60;
  MotionReadOptions opt;
  opt.rate_hz = 0;
  opt.head_markers = {"HeadFL", "HeadFR", "HeadTop", "HeadFront"};
  opt.body_markers = {"ShoulderL", "ShoulderR", "Belly", "Back", "Chest"};
  for (double noise_m : {0.0, 0.0002}) {
    const testing::MarkerTake take = testing::MakeMarkerTake(noise_m);
    auto c = ParseMotion(testing::FlatMarkerCsv(take), "markers.csv", opt);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    EXPECT_NEAR(c->rate_hz, 100, 1e-6);
    ASSERT_EQ(c->size(), frames);
    const double worst = testing::WorstAngleRad(*c, take);
    // Exact without noise (the CSV has 10 digits); with 0.2 mm of noise on markers 7-15 cm
    // apart, head and body and the reference frame each add ~0.1-0.2 deg.
    EXPECT_LT(RadToDeg(worst), noise_m == 0 ? 1e-5 : 1.0) << noise_m;
  }

  // Three head markers only, one of them dropped for 10 frames: interpolated, with a warning.
  const std::string text = testing::FlatMarkerCsv(testing::MakeMarkerTake(0.0002));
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
