#include "core/rotation.h"

#include <gtest/gtest.h>

#include <random>

namespace headwarp {
namespace {

Vec3 RandomRotVec(std::mt19937_64& rng, double max_angle = kPi) {
  std::normal_distribution<double> n(0.0, 1.0);
  std::uniform_real_distribution<double> u(0.0, max_angle);
  Vec3 axis(n(rng), n(rng), n(rng));
  axis.normalize();
  return axis * u(rng);
}

// Rotations equal up to rounding (matrices, so the q / -q ambiguity does not matter).
void ExpectSameRotation(const Mat3& a, const Mat3& b, double tol) {
  EXPECT_LT((a - b).cwiseAbs().maxCoeff(), tol) << "\n" << a << "\nvs\n" << b;
}

TEST(RotationTest, RotVecQuatRoundTripOverThousandsOfRotations) {
  std::mt19937_64 rng(1);
  for (int i = 0; i < 5000; ++i) {
    const Vec3 r = RandomRotVec(rng, kPi - 1e-6);
    const Vec3 back = RotVecFromQuat(QuatFromRotVec(r));
    EXPECT_LT((back - r).norm(), 1e-12) << r.transpose();
    const Vec3 via_matrix = RotVecFromMatrix(MatrixFromRotVec(r));
    EXPECT_LT((via_matrix - r).norm(), 1e-9) << r.transpose();
  }
}

TEST(RotationTest, SmallAnglesAreExactTo1e12) {
  for (double theta : {0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-4, 1e-3}) {
    const Vec3 r = Vec3(0.3, -0.5, 0.8).normalized() * theta;
    const Vec3 back = RotVecFromQuat(QuatFromRotVec(r));
    EXPECT_LE((back - r).norm(), 1e-12 * std::max(theta, 1e-3)) << theta;
    // Against the first-order rotation matrix I + [r]x for tiny angles.
    if (theta <= 1e-9) {
      Mat3 expect = Mat3::Identity();
      expect(0, 1) = -r.z();
      expect(0, 2) = r.y();
      expect(1, 0) = r.z();
      expect(1, 2) = -r.x();
      expect(2, 0) = -r.y();
      expect(2, 1) = r.x();
      ExpectSameRotation(MatrixFromRotVec(r), expect, 1e-17 + theta * theta);
    }
  }
  EXPECT_EQ(RotVecFromQuat(Quat::Identity()), Vec3::Zero());
}

TEST(RotationTest, NearPiTheAxisAndAngleSurvive) {
  for (double eps : {0.0, 1e-12, 1e-9, 1e-6, 1e-3}) {
    const Vec3 axis = Vec3(1, 2, -2).normalized();
    const Vec3 r = axis * (kPi - eps);
    const Vec3 back = RotVecFromMatrix(MatrixFromRotVec(r));
    // Near pi, r and -r (the same rotation at exactly pi) are both right.
    const double err = std::min((back - r).norm(), (back + r).norm());
    EXPECT_LT(err, 1e-7) << "eps " << eps << " got " << back.transpose();
    EXPECT_NEAR(back.norm(), kPi - eps, 1e-7);
    EXPECT_LE(back.norm(), kPi + 1e-12);
  }
}

TEST(RotationTest, CompositionMatchesMatrixProduct) {
  std::mt19937_64 rng(2);
  for (int i = 0; i < 3000; ++i) {
    const Vec3 a = RandomRotVec(rng), b = RandomRotVec(rng);
    ExpectSameRotation(MatrixFromRotVec(ComposeRotVec(a, b)),
                       MatrixFromRotVec(a) * MatrixFromRotVec(b), 1e-12);
    ExpectSameRotation(MatrixFromRotVec(RelativeRotVec(a, b)),
                       MatrixFromRotVec(a).transpose() * MatrixFromRotVec(b), 1e-12);
  }
}

TEST(RotationTest, SlerpEndPointsAndMidpoints) {
  std::mt19937_64 rng(3);
  for (int i = 0; i < 3000; ++i) {
    const Vec3 a = RandomRotVec(rng), b = RandomRotVec(rng);
    const Mat3 ma = MatrixFromRotVec(a), mb = MatrixFromRotVec(b);
    ExpectSameRotation(MatrixFromRotVec(SlerpRotVec(a, b, 0.0)), ma, 1e-12);
    ExpectSameRotation(MatrixFromRotVec(SlerpRotVec(a, b, 1.0)), mb, 1e-12);
    // The midpoint is halfway along the shortest geodesic: rel = a^-1 b, mid = a * rel / 2.
    const Vec3 rel = RotVecFromMatrix(ma.transpose() * mb);
    const Mat3 expect_mid = ma * MatrixFromRotVec(0.5 * rel);
    ExpectSameRotation(MatrixFromRotVec(SlerpRotVec(a, b, 0.5)), expect_mid, 1e-9);
  }
}

TEST(RotationTest, SlerpTakesTheShortPathAcrossTheQuaternionSign) {
  const Quat q0 = QuatFromRotVec(Vec3(0, 0.1, 0));
  Quat q1 = QuatFromRotVec(Vec3(0, 0.3, 0));
  q1.coeffs() = -q1.coeffs();  // the same rotation, other hemisphere
  const Vec3 mid = RotVecFromQuat(Slerp(q0, q1, 0.5));
  EXPECT_NEAR(mid.y(), 0.2, 1e-12);
}

TEST(RotationTest, EulerRoundTripsInAllTwelveOrdersBothConventions) {
  const char* orders[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX",
                          "XYX", "XZX", "YXY", "YZY", "ZXZ", "ZYZ"};
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-kPi, kPi);
  for (const char* name : orders) {
    for (bool intrinsic : {true, false}) {
      std::string text = name;
      if (!intrinsic) {
        for (char& c : text) c = static_cast<char>(std::tolower(c));
      }
      auto order = EulerOrder::Parse(text);
      ASSERT_TRUE(order.ok()) << text;
      EXPECT_EQ(order->ToString(), text);
      for (int i = 0; i < 500; ++i) {
        const Mat3 m = MatrixFromRotVec(RandomRotVec(rng));
        const Vec3 e = EulerFromMatrix(m, *order);
        ExpectSameRotation(MatrixFromEuler(e, *order), m, 1e-10);
        const bool proper = order->axes[0] == order->axes[2];
        if (proper) {
          EXPECT_GE(e[1], -1e-12);
          EXPECT_LE(e[1], kPi + 1e-12);
        } else {
          EXPECT_LE(std::abs(e[1]), kPi / 2 + 1e-12);
        }
      }
      // Gimbal lock: the middle angle at its limit still round-trips.
      const bool proper = order->axes[0] == order->axes[2];
      const Vec3 locked(0.4, proper ? 0.0 : kPi / 2, -0.3);
      const Mat3 m = MatrixFromEuler(locked, *order);
      ExpectSameRotation(MatrixFromEuler(EulerFromMatrix(m, *order), *order), m, 1e-9);
    }
  }
}

TEST(RotationTest, EulerConventionsMeanWhatTheySay) {
  const Vec3 a(0.1, 0.2, 0.3);
  const Mat3 rx = AxisRotation(Axis::kX, 0.1), ry = AxisRotation(Axis::kY, 0.2),
             rz = AxisRotation(Axis::kZ, 0.3);
  ExpectSameRotation(MatrixFromEuler(a, *EulerOrder::Parse("XYZ")), rx * ry * rz, 1e-15);
  ExpectSameRotation(MatrixFromEuler(a, *EulerOrder::Parse("xyz")), rz * ry * rx, 1e-15);
  // A positive rotation about +Y turns +Z (the face) towards +X (the subject's left).
  const Vec3 face = MatrixFromRotVec(Vec3(0, 0.5, 0)) * Vec3(0, 0, 1);
  EXPECT_GT(face.x(), 0.4);
}

TEST(RotationTest, BadEulerOrdersAreRejected) {
  for (const char* bad : {"", "XY", "XXY", "XyZ", "ABC", "XYZZ", "XYY"}) {
    const auto r = EulerOrder::Parse(bad);
    EXPECT_FALSE(r.ok()) << bad;
    if (!r.ok()) {
      EXPECT_NE(r.status().message().find("Euler order"), std::string::npos);
    }
  }
}

}  // namespace
}  // namespace headwarp
