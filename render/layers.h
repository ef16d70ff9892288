// The per-pixel layers of a frame (internal to render/, frame.h): what pass 1 writes per
// pixel-centre sample and what the later stages derive from it, on the kBlock grid that
// incremental frames and the tiles use.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "render/embree_scene.h"

namespace headwarp::render {

using V3 = Eigen::Vector3f;
inline constexpr int kTile = 32;
inline constexpr int kBlock = 4;  // pixels per side of a block: one 16-ray packet in pass 1
inline constexpr uint32_t kMissKey = 0xFFFFFFFFu;
// Relative distance within which a head hit and the cache's static hit count as a tie
// (Embree's distance test rounds at about 1e-7; see EmbreeScene::ResolveTies).
inline constexpr float kTieTolerance = 4e-6f;

// Every per-pixel value of a frame. Pass 1 writes the first group for each traced block;
// the later stages (the shadow filter, edge marks, refinement) derive the second.
struct Layers {
  // Pass 1.
  std::vector<float> color1;     // rgb of the pixel-centre sample (unfiltered shadow)
  std::vector<float> key_light;  // rgb: the soft-shadowed light's term if unshadowed
  std::vector<float> normal;     // xyz: world shading normal at the centre, 0 on a miss
  std::vector<uint32_t> key;     // object key of the centre sample
  std::vector<float> depth;      // hit distance of the centre sample
  std::vector<float> vis;        // the soft-shadowed light's visibility at the centre
  std::vector<uint8_t> head_flag;
  std::vector<uint8_t> cast;      // the soft light's shadow ray is needed at the centre
  std::vector<float> shadow_org;  // xyz: where it starts (written by pass 1 only)
  // Later stages.
  std::vector<float> vis_tmp, vis_blur;  // the visibility filtered along rows, then columns
  std::vector<float> luma;               // sqrt of luminance after the filter (edge measure)
  std::vector<uint8_t> flags;            // pixels marked for refinement
  std::vector<float> color;              // final linear rgb
  std::vector<float> coverage;           // fraction of the pixel's samples that hit
  std::vector<uint8_t> refined;

  void Resize(size_t np) {
    color1.assign(np * 3, 0);
    key_light.assign(np * 3, 0);
    normal.assign(np * 3, 0);
    key.assign(np, kMissKey);
    depth.assign(np, kRayInf);
    vis.assign(np, 1);
    head_flag.assign(np, 0);
    cast.assign(np, 0);
    shadow_org.assign(np * 3, 0);
    vis_tmp.assign(np, 1);
    vis_blur.assign(np, 1);
    luma.assign(np, 0);
    flags.assign(np, 0);
    color.assign(np * 3, 0);
    coverage.assign(np, 0);
    refined.assign(np, 0);
  }
};

}  // namespace headwarp::render
