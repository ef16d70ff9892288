// Refinement (pass 2): anti-aliasing where it shows. After pass 1 and the shadow filter, the
// pixels on an edge (another object or the background in the 3x3 neighbourhood, or a colour
// step above the quality's threshold in sqrt space, roughly perceptual) get a fixed pattern
// of extra samples (the R2 low-discrepancy sequence), adaptively: the first half everywhere,
// the second half only where those disagree with the pixel's centre.
//
//   Quality -> SettingsFor (samples, threshold)
//   per frame (refine.cpp): Combine (the filtered shadow applied, coverage, the edge measure)
//     -> MarkEdges -> RefineTile per tile (the extra samples, averaged with the centre)
//
// The extra samples take the soft light's visibility from the filtered centre value when
// they hit the pixel's object (no shadow rays of their own), so shadow edges stay noise-free.
#pragma once

#include <array>
#include <cmath>

#include "render/scene_config.h"

namespace headwarp::render {

struct QualitySettings {
  int extra_samples = 0;        // per refined pixel, beside the centre; 0: no pass 2
  float edge_threshold = 1.0f;  // on approximately perceptual (sqrt) values
};

// On a textured surface a neighbour (or an extra sample) farther or nearer than this
// fraction of the pixel's depth is an edge (another part of the surface in front).
inline constexpr float kDepthStep = 0.01f;

// draft: no refinement; default: 8 samples, threshold 0.045; high: 24, 0.02.
QualitySettings SettingsFor(Quality q);

// Sub-pixel offset (in [0, 1)^2 from the pixel's corner) of refinement sample k: the R2
// sequence (a fixed, well-spread pattern; the pixel centre is sample 0 of pass 1).
inline std::array<float, 2> SubpixelOffset(int k) {
  const double a1 = 0.7548776662466927, a2 = 0.5698402909980532;
  double x = 0.5 + a1 * (k + 1), y = 0.5 + a2 * (k + 1);
  x -= std::floor(x);
  y -= std::floor(y);
  return {static_cast<float>(x), static_cast<float>(y)};
}

}  // namespace headwarp::render
