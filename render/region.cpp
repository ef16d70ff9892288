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

void MarkTriangleBoxes(const std::vector<Eigen::Vector2f>& pixels,
                       std::span<const uint32_t> indices, int block_px, float margin_px,
                       BlockMask* mask) {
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
    for (int by = by0; by <= by1; ++by)
      for (int bx = bx0; bx <= bx1; ++bx) bits[by * w + bx] = 1;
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
                         const std::vector<uint32_t>& indices, int cells, float margin, int parts) {
  nx_ = ny_ = 0;
  if (points.empty() || indices.size() < 3) return;
  Eigen::Vector2f lo = points[0], hi = points[0];
  for (const Eigen::Vector2f& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  lo.array() -= margin;
  hi.array() += margin;
  const Eigen::Vector2f size = hi - lo;
  cell_ = std::max(size.maxCoeff() / std::max(1, cells), 1e-12f);
  inv_cell_ = 1.0f / cell_;
  origin_ = lo;
  nx_ = static_cast<int>(std::ceil(size.x() / cell_)) + 1;
  ny_ = static_cast<int>(std::ceil(size.y() / cell_)) + 1;
  // Triangle slices of whole triangles; slice 0 covers into covered_, the others into
  // buffers of their own, added below (one writer per byte).
  parts = std::max(1, parts);
  const size_t tris = indices.size() / 3, cells_n = size_t(nx_) * ny_;
  covered_.assign(cells_n, 0);
  part_covered_.resize(parts - 1);
  for (auto& b : part_covered_) b.assign(cells_n, 0);
  const int nx = nx_, ny = ny_;
  const float ox = origin_.x(), oy = origin_.y(), inv = inv_cell_;
  auto cover = [&](int part) {
    uint8_t* const covered = part == 0 ? covered_.data() : part_covered_[part - 1].data();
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
    }
  };
  if (parts == 1) {
    cover(0);
  } else {
    tbb::parallel_for(0, parts, cover);
    for (const auto& b : part_covered_)
      for (size_t i = 0; i < cells_n; ++i) covered_[i] |= b[i];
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

bool CoverageGrid::AnyInBox(const Eigen::Vector2f& lo, const Eigen::Vector2f& hi) const {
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
  return n > 0;
}

}  // namespace headwarp::render
