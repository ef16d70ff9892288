#include "render/region.h"

#include <tbb/parallel_for.h>

#include <cmath>

namespace headwarp::render {

int64_t BlockMask::Count() const { return std::count(bits_.begin(), bits_.end(), uint8_t{1}); }

void BlockMask::Dilate(int k) {
  if (k <= 0 || bits_.empty()) return;
  // Separable: rows, then columns (a square structuring element).
  std::vector<uint8_t> tmp(bits_.size(), 0);
  for (int y = 0; y < h_; ++y) {
    for (int x = 0; x < w_; ++x) {
      if (!bits_[size_t(y) * w_ + x]) continue;
      for (int xx = std::max(0, x - k); xx <= std::min(w_ - 1, x + k); ++xx)
        tmp[size_t(y) * w_ + xx] = 1;
    }
  }
  std::fill(bits_.begin(), bits_.end(), uint8_t{0});
  for (int y = 0; y < h_; ++y) {
    for (int x = 0; x < w_; ++x) {
      if (!tmp[size_t(y) * w_ + x]) continue;
      for (int yy = std::max(0, y - k); yy <= std::min(h_ - 1, y + k); ++yy)
        bits_[size_t(yy) * w_ + x] = 1;
    }
  }
}

BlockMask BlockMask::Minus(const BlockMask& other) const {
  BlockMask out(w_, h_);
  for (size_t i = 0; i < bits_.size(); ++i) out.bits_[i] = bits_[i] && !other.bits_[i];
  return out;
}

void BlockMask::Add(const BlockMask& other) {
  for (size_t i = 0; i < bits_.size(); ++i) bits_[i] |= other.bits_[i];
}

namespace {

// Whether the rectangle [x0, x1] x [y0, y1] lies wholly outside one edge of triangle abc:
// the separating axes beside the bounding box's. Conservative: a degenerate triangle, or a
// rectangle within rounding of an edge, counts as overlapping.
bool OutsideAnEdge(const Eigen::Vector2f& a, const Eigen::Vector2f& b, const Eigen::Vector2f& c,
                   double x0, double x1, double y0, double y1) {
  const double ax = a.x(), ay = a.y(), bx = b.x(), by = b.y(), cx = c.x(), cy = c.y();
  const double area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  if (!(std::abs(area) > 1e-6)) return false;
  const double s = area > 0 ? 1.0 : -1.0;
  const double px[3] = {ax, bx, cx}, py[3] = {ay, by, cy};
  for (int e = 0; e < 3; ++e) {
    const double ex = px[(e + 1) % 3] - px[e], ey = py[(e + 1) % 3] - py[e];
    // The rectangle's corner farthest inside this edge: inside is s * cross(e, q - p) >= 0.
    const double qx = s * -ey > 0 ? x1 : x0, qy = s * ex > 0 ? y1 : y0;
    const double inside = s * (ex * (qy - py[e]) - ey * (qx - px[e]));
    if (inside < -1e-9 * (std::abs(ex) + std::abs(ey))) return true;
  }
  return false;
}

}  // namespace

void MarkTriangleBoxes(const std::vector<Eigen::Vector2f>& pixels,
                       std::span<const uint32_t> indices, int block_px, float margin_px,
                       BlockMask* mask, const float* near, const float* block_far) {
  const float inv = 1.0f / block_px;
  // Locals: a byte store may alias the mask's own fields, which would be reloaded each time.
  const int w = mask->width(), h = mask->height();
  uint8_t* const bits = mask->data();
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const Eigen::Vector2f& a = pixels[indices[t]];
    const Eigen::Vector2f& b = pixels[indices[t + 1]];
    const Eigen::Vector2f& c = pixels[indices[t + 2]];
    const float x0 = std::min({a.x(), b.x(), c.x()}) - margin_px;
    const float x1 = std::max({a.x(), b.x(), c.x()}) + margin_px;
    const float y0 = std::min({a.y(), b.y(), c.y()}) - margin_px;
    const float y1 = std::max({a.y(), b.y(), c.y()}) + margin_px;
    if (!(x1 >= 0 && y1 >= 0 && x0 < w * block_px && y0 < h * block_px)) continue;  // also NaN
    // Clamped first, then truncated, which is the floor for values >= 0 (std::floor is a
    // library call without SSE4.1, and this runs for every head triangle of every frame).
    const int bx0 = static_cast<int>(std::max(0.0f, x0 * inv));
    const int bx1 = static_cast<int>(std::min(float(w - 1), x1 * inv));
    const int by0 = static_cast<int>(std::max(0.0f, y0 * inv));
    const int by1 = static_cast<int>(std::min(float(h - 1), y1 * inv));
    // The camera distance below which no point of the triangle lies, and a relative slack
    // far above the rounding of distances and of Embree's hit distances.
    const float tri_near =
        near ? std::max({near[indices[t]], near[indices[t + 1]], near[indices[t + 2]]}) : 0.0f;
    auto hidden = [&](int block) { return block_far && tri_near > block_far[block] * (1 + 1e-4f); };
    if (bx0 == bx1 && by0 == by1) {
      if (!hidden(by0 * w + bx0)) bits[by0 * w + bx0] = 1;
      continue;
    }
    // A triangle over several blocks marks those its edges do not separate from it (a long
    // thin triangle's box holds many blocks it misses): each block grown by the margin.
    for (int by = by0; by <= by1; ++by)
      for (int bx = bx0; bx <= bx1; ++bx) {
        if (bits[by * w + bx] || hidden(by * w + bx)) continue;
        if (OutsideAnEdge(a, b, c, double(bx) * block_px - margin_px,
                          double(bx + 1) * block_px + margin_px, double(by) * block_px - margin_px,
                          double(by + 1) * block_px + margin_px))
          continue;
        bits[by * w + bx] = 1;
      }
  }
}

namespace {

// The cell of coordinate v on an axis from `origin` with `n` cells of size 1 / inv_cell,
// clamped to the grid. A free function of plain values: Build calls it between byte stores.
int GridCell(float v, float origin, float inv_cell, int n) {
  const float c = (v - origin) * inv_cell;
  if (!(c > 0)) return 0;
  return c >= float(n - 1) ? n - 1 : static_cast<int>(c);
}

}  // namespace

void CoverageGrid::Build(const std::vector<Eigen::Vector2f>& points,
                         const std::vector<uint32_t>& indices, int cells, float margin, int parts,
                         const std::vector<float>& heights) {
  nx_ = ny_ = 0;
  top_.clear();
  if (points.empty() || indices.size() < 3) return;
  Eigen::Vector2f lo = points[0], hi = points[0];
  for (const Eigen::Vector2f& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  lo.array() -= margin;
  hi.array() += margin;
  margin_ = margin;
  const Eigen::Vector2f size = hi - lo;
  cell_ = std::max(size.maxCoeff() / std::max(1, cells), 1e-12f);
  inv_cell_ = 1.0f / cell_;
  origin_ = lo;
  nx_ = static_cast<int>(std::ceil(size.x() / cell_)) + 1;
  ny_ = static_cast<int>(std::ceil(size.y() / cell_)) + 1;
  // Triangle slices of whole triangles; slice 0 covers into covered_, the others into
  // buffers of their own, added below (one writer per byte).
  parts = std::max(1, parts);
  const bool with_heights = !heights.empty();
  const float kLow = -std::numeric_limits<float>::infinity();
  const size_t tris = indices.size() / 3, cells_n = size_t(nx_) * ny_;
  covered_.assign(cells_n, 0);
  part_covered_.resize(parts - 1);
  for (auto& b : part_covered_) b.assign(cells_n, 0);
  if (with_heights) {
    top_.assign(cells_n, kLow);
    part_top_.resize(parts - 1);
    for (auto& b : part_top_) b.assign(cells_n, kLow);
  }
  const int nx = nx_, ny = ny_;
  const float ox = origin_.x(), oy = origin_.y(), inv = inv_cell_;
  auto cover = [&](int part) {
    uint8_t* const covered = part == 0 ? covered_.data() : part_covered_[part - 1].data();
    float* const top = !with_heights ? nullptr
                       : part == 0   ? top_.data()
                                     : part_top_[part - 1].data();
    const size_t t_end = tris * (part + 1) / parts;
    for (size_t t = 3 * (tris * part / parts); t < 3 * t_end; t += 3) {
      const Eigen::Vector2f& a = points[indices[t]];
      const Eigen::Vector2f& b = points[indices[t + 1]];
      const Eigen::Vector2f& c = points[indices[t + 2]];
      const int x0 = GridCell(std::min({a.x(), b.x(), c.x()}) - margin, ox, inv, nx);
      const int x1 = GridCell(std::max({a.x(), b.x(), c.x()}) + margin, ox, inv, nx);
      const int y0 = GridCell(std::min({a.y(), b.y(), c.y()}) - margin, oy, inv, ny);
      const int y1 = GridCell(std::max({a.y(), b.y(), c.y()}) + margin, oy, inv, ny);
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) covered[size_t(y) * nx + x] = 1;
      if (!top) continue;
      const float h =
          std::max({heights[indices[t]], heights[indices[t + 1]], heights[indices[t + 2]]});
      for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x)
          top[size_t(y) * nx + x] = std::max(top[size_t(y) * nx + x], h);
    }
  };
  if (parts == 1) {
    cover(0);
  } else {
    tbb::parallel_for(0, parts, cover);
    for (const auto& b : part_covered_)
      for (size_t i = 0; i < cells_n; ++i) covered_[i] |= b[i];
    for (const auto& b : part_top_)
      for (size_t i = 0; i < cells_n && with_heights; ++i) top_[i] = std::max(top_[i], b[i]);
  }
  sat_.assign(size_t(nx_ + 1) * (ny_ + 1), 0);
  for (int y = 0; y < ny_; ++y) {
    int32_t row = 0;
    for (int x = 0; x < nx_; ++x) {
      row += covered_[size_t(y) * nx_ + x];
      sat_[size_t(y + 1) * (nx_ + 1) + x + 1] = sat_[size_t(y) * (nx_ + 1) + x + 1] + row;
    }
  }
}

bool CoverageGrid::AnyInBox(const Eigen::Vector2f& lo, const Eigen::Vector2f& hi,
                            float min_height) const {
  if (nx_ == 0) return false;
  const Eigen::Vector2f top = origin_ + cell_ * Eigen::Vector2f(float(nx_), float(ny_));
  if (!(hi.x() >= origin_.x() && hi.y() >= origin_.y() && lo.x() <= top.x() && lo.y() <= top.y()))
    return false;
  const int x0 = GridCell(lo.x(), origin_.x(), inv_cell_, nx_);
  const int x1 = GridCell(hi.x(), origin_.x(), inv_cell_, nx_);
  const int y0 = GridCell(lo.y(), origin_.y(), inv_cell_, ny_);
  const int y1 = GridCell(hi.y(), origin_.y(), inv_cell_, ny_);
  const size_t W = nx_ + 1;
  const int32_t n = sat_[(y1 + 1) * W + x1 + 1] - sat_[y0 * W + x1 + 1] - sat_[(y1 + 1) * W + x0] +
                    sat_[y0 * W + x0];
  if (n == 0) return false;
  if (top_.empty()) return true;
  const float below = min_height - margin_;
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x)
      if (top_[size_t(y) * nx_ + x] >= below) return true;
  return false;
}

}  // namespace headwarp::render
