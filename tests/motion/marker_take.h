// Synthetic marker captures for the marker importer's tests: a head and a torso moving with
// known rotations (head relative to torso in `rel`), optional noise and a dropped marker.
#pragma once

#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "core/rotation.h"

namespace headwarp::motion::testing {

struct MarkerTake {
  std::vector<std::string> head_names = {"HeadFL", "HeadFR", "HeadTop", "HeadFront"};
  std::vector<std::string> body_names = {"ShoulderL", "ShoulderR", "Belly", "Back", "Chest"};
  double rate_hz = 100;
  std::vector<double> time_s;
  // Per frame, per marker, metres; nullopt: not seen (HeadTop for frames 20..29).
  std::vector<std::vector<std::optional<Vec3>>> head, body;
  std::vector<Mat3> rel;  // head relative to torso, identity at frame 0 (the neutral pose)
};

inline MarkerTake MakeMarkerTake(double noise_m, double rate_hz = 100, int frames = 60) {
  std::mt19937 rng(2);
  std::normal_distribution<double> noise(0, noise_m);
  const std::vector<Vec3> head = {
      {0.07, 1.70, 0.05}, {-0.07, 1.70, 0.05}, {0, 1.80, 0.0}, {0, 1.72, 0.10}};
  const std::vector<Vec3> body = {
      {0.15, 1.40, 0.08}, {-0.15, 1.40, 0.08}, {0, 1.10, 0.1}, {0.0, 1.30, -0.1}, {0.1, 1.2, 0.1}};
  const Vec3 neck(0, 1.55, 0);
  MarkerTake take;
  take.rate_hz = rate_hz;
  auto noisy = [&](const Vec3& p) { return Vec3(p + Vec3(noise(rng), noise(rng), noise(rng))); };
  for (int f = 0; f < frames; ++f) {
    const double t = f / rate_hz;
    Mat3 torso = Eigen::AngleAxisd(0.3 * std::sin(2 * t), Vec3::UnitY()).toRotationMatrix() *
                 Eigen::AngleAxisd(0.1 * t, Vec3::UnitX()).toRotationMatrix();
    Mat3 rel = Eigen::AngleAxisd(0.4 * std::sin(5 * t), Vec3::UnitY()).toRotationMatrix() *
               Eigen::AngleAxisd(0.2 * std::cos(3 * t) - 0.2, Vec3::UnitX()).toRotationMatrix();
    if (f == 0) rel = Mat3::Identity(), torso = Mat3::Identity();
    const Vec3 root(0.01 * f, 0, 0);
    take.time_s.push_back(t);
    take.rel.push_back(rel);
    auto& h = take.head.emplace_back();
    for (size_t m = 0; m < head.size(); ++m) {
      // The head rotates about the neck with torso * rel.
      const Vec3 p = noisy(root + torso * (neck + rel * (head[m] - neck)));
      h.push_back(m == 2 && f >= 20 && f < 30 ? std::nullopt : std::optional<Vec3>(p));
    }
    auto& b = take.body.emplace_back();
    for (const Vec3& p : body) b.emplace_back(noisy(root + torso * p));
  }
  return take;
}

// The flat layout: time_s,<marker>_x,<marker>_y,<marker>_z,... (metres, 10 digits).
inline std::string FlatMarkerCsv(const MarkerTake& take) {
  std::ostringstream o;
  o.precision(10);
  o << "time_s";
  for (const auto* names : {&take.head_names, &take.body_names}) {
    for (const auto& m : *names) o << "," << m << "_x," << m << "_y," << m << "_z";
  }
  o << "\n";
  for (size_t f = 0; f < take.time_s.size(); ++f) {
    o << take.time_s[f];
    for (const auto* set : {&take.head[f], &take.body[f]}) {
      for (const auto& p : *set) {
        if (p) {
          o << "," << p->x() << "," << p->y() << "," << p->z();
        } else {
          o << ",,,";
        }
      }
    }
    o << "\n";
  }
  return o.str();
}

// Largest angle (radians) between a curve's rotations and the take's truth.
template <typename Curve>
double WorstAngleRad(const Curve& c, const MarkerTake& take) {
  double worst = 0;
  for (size_t f = 0; f < take.rel.size(); ++f) {
    const Mat3 got = MatrixFromRotVec(c.r[f]);
    worst = std::max(worst, RotVecFromMatrix(got.transpose() * take.rel[f]).norm());
  }
  return worst;
}

}  // namespace headwarp::motion::testing
