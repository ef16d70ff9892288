// Conservative image regions for incremental frames: which 4x4 pixel blocks a moving head
// can change (render/incremental.h).
//
//   mask.Clear();
//   MarkTriangleBoxes(head_vertices_in_pixels, head_indices, 4, 0.5f, &mask);  // camera rays
//   CoverageGrid shadow;                               // the head seen from the key light
//   shadow.Build(head_vertices_in_light_plane, head_indices, 128, margin, /*parts=*/2);
//   if (shadow.AnyInBox(block_points_in_light_plane)) mask.Set(bx, by);
//   mask.Dilate(2);                                    // the later stages' pixel reach
//
// Every test errs on the side of marking: a block left unmarked is provably untouched.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

namespace headwarp::render {

// One flag per block of a w x h grid.
class BlockMask {
 public:
  BlockMask() = default;
  BlockMask(int w, int h) : w_(w), h_(h), bits_(size_t(w) * h, 0) {}
  int width() const { return w_; }
  int height() const { return h_; }
  bool Get(int x, int y) const { return bits_[size_t(y) * w_ + x] != 0; }
  void Set(int x, int y) { bits_[size_t(y) * w_ + x] = 1; }
  void SetAll() { std::fill(bits_.begin(), bits_.end(), uint8_t{1}); }
  void Clear() { std::fill(bits_.begin(), bits_.end(), uint8_t{0}); }
  int64_t Count() const;
  // Marks every block within Chebyshev distance k of a marked one.
  void Dilate(int k);
  // Blocks marked here and not in `other`.
  BlockMask Minus(const BlockMask& other) const;
  // Marks the blocks marked in `other` too (same size).
  void Add(const BlockMask& other);
  const std::vector<uint8_t>& bits() const { return bits_; }
  uint8_t* data() { return bits_.data(); }  // row-major, width() per row

 private:
  int w_ = 0, h_ = 0;
  std::vector<uint8_t> bits_;
};

// Marks the blocks (`block_px` pixels square) that any triangle, grown by `margin_px` (the
// block grown by it, tested against the triangle's bounding box and its edges), overlaps. `pixels`
// holds each vertex's image position. A ray through an image point can only hit a triangle (all of
// whose vertices are in front of a pinhole camera) when the point lies in the triangle's
// projection. `indices` may be a slice of a mesh's (whole triangles): slices marked into separate
// masks and added give the same mask as the whole list. With `near` (per vertex, a lower bound on
// the camera distance of its triangles' points) and `block_far` (per block, the farthest static hit
// of any ray cast through it), a block where the triangle lies wholly behind the static scene is
// not marked.
void MarkTriangleBoxes(const std::vector<Eigen::Vector2f>& pixels,
                       std::span<const uint32_t> indices, int block_px, float margin_px,
                       BlockMask* mask, const float* near = nullptr,
                       const float* block_far = nullptr);

// Which cells of a plane the triangles' 2-D bounding boxes cover, with a summed-area table
// for box queries: the head's footprint as seen along a directional light. With heights
// (each point's coordinate along the light, towards it), each cell also keeps the highest
// vertex of the triangles covering it: a point lower than that minus the margin may be
// shadowed there, a point above every covering triangle cannot be (a shadow ray only rises).
class CoverageGrid {
 public:
  // The grid spans the points' bounding box (grown by `margin`) with about `cells` cells
  // along its longer side. With `parts` > 1 the triangles are covered in that many slices
  // at once (TBB, in the caller's arena); the grid is the same. `heights` is empty or one
  // per point.
  void Build(const std::vector<Eigen::Vector2f>& points, const std::vector<uint32_t>& indices,
             int cells, float margin, int parts = 1, const std::vector<float>& heights = {});
  // Whether any covered cell overlaps the box [lo, hi] (with heights: and holds a triangle
  // vertex at or above `min_height` - margin).
  bool AnyInBox(const Eigen::Vector2f& lo, const Eigen::Vector2f& hi,
                float min_height = -std::numeric_limits<float>::infinity()) const;
  bool empty() const { return nx_ == 0; }

 private:
  Eigen::Vector2f origin_ = Eigen::Vector2f::Zero();
  float cell_ = 1, inv_cell_ = 1;
  int nx_ = 0, ny_ = 0;
  float margin_ = 0;
  std::vector<uint8_t> covered_;
  std::vector<std::vector<uint8_t>> part_covered_;  // parts 1.. of a sliced Build
  std::vector<float> top_;                          // per cell: the highest vertex (heights)
  std::vector<std::vector<float>> part_top_;
  std::vector<int32_t> sat_;  // (nx + 1) x (ny + 1)
};

}  // namespace headwarp::render
