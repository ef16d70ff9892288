// Conservative image regions for incremental frames: which 4x4 pixel blocks a moving head
// can change (render/renderer.cpp, "Incremental frames").
//
//   TriangleClusters clusters;                         // once: groups of nearby triangles
//   clusters.Build(head_rest_vertices, head_indices, 8);
//   mask.Clear();                                      // per frame:
//   clusters.Boxes(head_vertices_in_pixels, &boxes);
//   MarkBoxes(boxes, 4, 1.0f, &mask);                  // camera rays
//   clusters.Boxes(head_vertices_in_light_plane, &light_boxes);
//   CoverageGrid shadow;                               // the head seen from the key light
//   shadow.Build(light_boxes, 256, margin);
//   if (shadow.AnyInBox(block_points_in_light_plane)) mask.Set(bx, by);
//   mask.Dilate(2);                                    // the later stages' pixel reach
//
// Every test errs on the side of marking: a block left unmarked is provably untouched.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cstdint>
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
  const std::vector<uint8_t>& bits() const { return bits_; }

 private:
  int w_ = 0, h_ = 0;
  std::vector<uint8_t> bits_;
};

// Marks the blocks (`block_px` pixels square) that the pixel-space bounding box of any
// triangle, grown by `margin_px`, overlaps. `pixels` holds each vertex's image position.
// A ray through an image point can only hit a triangle (all of whose vertices are in front
// of a pinhole camera) when the point lies in the triangle's projection.
void MarkTriangleBoxes(const std::vector<Eigen::Vector2f>& pixels,
                       const std::vector<uint32_t>& indices, int block_px, float margin_px,
                       BlockMask* mask);
// The same for boxes in pixels (grown by `margin_px`); empty or non-finite boxes mark nothing.
void MarkBoxes(const std::vector<Eigen::AlignedBox2f>& boxes, int block_px, float margin_px,
               BlockMask* mask);

// Groups of nearby triangles, in the order of a Morton curve over their centroids, with the
// vertices each group uses. The 2-D box of a group's projected vertices contains the boxes of
// all its triangles, so a frame marks one box per group instead of one per triangle (a few
// pixels looser, the same guarantee).
class TriangleClusters {
 public:
  void Build(const std::vector<Eigen::Vector3f>& vertices, const std::vector<uint32_t>& indices,
             int triangles_per_cluster);
  size_t size() const { return offsets_.empty() ? 0 : offsets_.size() - 1; }
  // boxes[c]: the bounding box of cluster c's vertices under `points` (one per vertex).
  void Boxes(const std::vector<Eigen::Vector2f>& points,
             std::vector<Eigen::AlignedBox2f>* boxes) const;

 private:
  std::vector<uint32_t> offsets_;   // cluster c uses vertices_[offsets_[c], offsets_[c + 1])
  std::vector<uint32_t> vertices_;  // each cluster's distinct vertices
};

// Which cells of a plane the triangles' 2-D bounding boxes cover, with a summed-area table
// for box queries: the head's footprint as seen along a directional light.
class CoverageGrid {
 public:
  // The grid spans the points' bounding box (grown by `margin`) with about `cells` cells
  // along its longer side.
  void Build(const std::vector<Eigen::Vector2f>& points, const std::vector<uint32_t>& indices,
             int cells, float margin);
  // The same from boxes that each bound some of the triangles (TriangleClusters::Boxes).
  void Build(const std::vector<Eigen::AlignedBox2f>& boxes, int cells, float margin);
  // Whether any covered cell overlaps the box [lo, hi].
  bool AnyInBox(const Eigen::Vector2f& lo, const Eigen::Vector2f& hi) const;
  bool empty() const { return nx_ == 0; }

 private:
  int Cell(float v, float origin, int n) const;
  Eigen::Vector2f origin_ = Eigen::Vector2f::Zero();
  float cell_ = 1, inv_cell_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<uint8_t> covered_;
  std::vector<int32_t> sat_;  // (nx + 1) x (ny + 1)
};

}  // namespace headwarp::render
