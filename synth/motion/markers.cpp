#include "synth/motion/markers.h"

#include <Eigen/SVD>

namespace headwarp::motion {

std::optional<Mat3> KabschRotation(const std::vector<std::optional<Vec3>>& reference,
                                   const std::vector<std::optional<Vec3>>& current) {
  std::vector<std::pair<Vec3, Vec3>> pairs;
  const size_t n = std::min(reference.size(), current.size());
  for (size_t i = 0; i < n; ++i) {
    if (reference[i] && current[i]) pairs.emplace_back(*reference[i], *current[i]);
  }
  if (pairs.size() < 3) return std::nullopt;
  Vec3 cr = Vec3::Zero(), cc = Vec3::Zero();
  for (const auto& [r, c] : pairs) {
    cr += r;
    cc += c;
  }
  cr /= static_cast<double>(pairs.size());
  cc /= static_cast<double>(pairs.size());
  // Cross-covariance H = sum (c - cc)(r - cr)^T; R = U diag(1, 1, det) V^T maps reference to
  // current (Kabsch 1976), with the sign fix that excludes reflections.
  Mat3 h = Mat3::Zero();
  double scale = 0;
  for (const auto& [r, c] : pairs) {
    h += (c - cc) * (r - cr).transpose();
    scale += (r - cr).squaredNorm();
  }
  Eigen::JacobiSVD<Mat3> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Vec3 s = svd.singularValues();
  // Collinear markers leave the rotation about their line undetermined: the second singular
  // value is (close to) zero.
  if (!(scale > 0) || s[1] <= 1e-9 * scale) return std::nullopt;
  const double det = (svd.matrixU() * svd.matrixV().transpose()).determinant();
  Mat3 d = Mat3::Identity();
  d(2, 2) = det < 0 ? -1.0 : 1.0;
  return Mat3(svd.matrixU() * d * svd.matrixV().transpose());
}

}  // namespace headwarp::motion
