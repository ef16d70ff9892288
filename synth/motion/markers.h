// Rigid-body rotations from marker positions (paper §3.1.1): Kabsch by SVD.
//
// KabschRotation(reference, current) -> the rotation R minimising sum |R (p_ref - c_ref) -
// (p_cur - c_cur)|^2 over the markers present in both (centroids removed), with the
// determinant fixed to +1 (no reflection). Needs >= 3 non-collinear markers.
#pragma once

#include <optional>
#include <vector>

#include "core/rotation.h"

namespace headwarp::motion {

// `reference` and `current` are matched by index; std::nullopt marks a dropped marker.
// Returns nullopt when fewer than 3 markers are present in both or they are (nearly) collinear.
std::optional<Mat3> KabschRotation(const std::vector<std::optional<Vec3>>& reference,
                                   const std::vector<std::optional<Vec3>>& current);

}  // namespace headwarp::motion
