// SoftShadow: the key light's soft shadow edge, and every parameter that shapes it.
//
// What the softness is: an image-space blur, not area-light sampling. Every pixel-centre
// sample casts one shadow ray along the shadowed light's direction (a directional light),
// which gives a binary visibility; that visibility is then filtered in the image with a
// separable Gaussian that mixes only pixels of the same object at similar depth and
// orientation (a cross-bilateral filter), and the colour takes the filtered light term.
// The light's `angular_radius_deg` only sets the filter's radius, scaled with the image
// height (6 degrees -> 6 px at 720 rows); draft quality does not filter.
//
//   SceneConfig's lights + image height + quality -> SoftShadow::Derive (the one place the
//   radius, sigma and the filter's thresholds are set)
//   per frame (soft_shadow.cpp): pass 1 traces the even (x + y) pixels' rays
//     -> ResolveShadows: the checkerboard (odd pixels take their four neighbours'
//        visibility when those agree, else trace) and the filter's row pass
//     -> BlurVisibility: the filter's column pass
//
// Only one light may cast shadows (a config with more is an error naming both).
#pragma once

#include <string>
#include <vector>

#include "core/status.h"
#include "render/scene_config.h"

namespace headwarp::render {

struct SoftShadow {
  int light = -1;              // index of the light whose shadow is softened, or -1 (none casts)
  int radius_px = 0;           // the filter's half-width; 0: no filter (a hard shadow edge)
  float sigma_px = 0.5f;       // the Gaussian's standard deviation: radius / 2, at least 0.5
  std::vector<float> weights;  // the Gaussian's 2 * radius_px + 1 taps, centre at radius_px
  // Pixels mix only when they hit the same object, their depths differ by at most this
  // fraction of the centre pixel's, and their normals' cosine exceeds min_normal_cos.
  float max_depth_difference = 0.02f;
  float min_normal_cos = 0.7f;
  // Shadow rays on a checkerboard (RenderOptions::checkerboard_shadows, only where the
  // shadow is filtered): centre samples with odd x + y take their visibility from their four
  // neighbours when those agree; only where they do not is the ray traced.
  bool checkerboard = false;

  // From the lights of `config` at an image height of `height_px`. The radius is
  // round(angular_radius_deg * height_px / 720); draft quality gives 0.
  static Result<SoftShadow> Derive(const SceneConfig& config, int height_px, Quality quality,
                                   bool checkerboard_option);
  bool Blurs() const { return light >= 0 && radius_px > 0; }
  // How far from a pixel the stage reads: the checkerboard's neighbours and the filter.
  int reach_px() const { return (checkerboard ? 1 : 0) + (radius_px > 0 ? radius_px : 0); }
};

}  // namespace headwarp::render
