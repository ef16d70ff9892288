#include "render/region.h"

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

namespace {

// Marks the blocks that [x0, x1] x [y0, y1] (pixels) overlaps; an empty or NaN box marks none.
void MarkPixelBox(float x0, float x1, float y0, float y1, int block_px, BlockMask* mask) {
  const int w = mask->width(), h = mask->height();
  if (!(x1 >= x0 && y1 >= y0 && x1 >= 0 && y1 >= 0 && x0 < w * block_px && y0 < h * block_px))
    return;
  const float inv = 1.0f / block_px;
  const int bx0 = std::max(0, static_cast<int>(std::floor(x0 * inv)));
  const int bx1 = std::min(w - 1, static_cast<int>(std::floor(x1 * inv)));
  const int by0 = std::max(0, static_cast<int>(std::floor(y0 * inv)));
  const int by1 = std::min(h - 1, static_cast<int>(std::floor(y1 * inv)));
  for (int by = by0; by <= by1; ++by)
    for (int bx = bx0; bx <= bx1; ++bx) mask->Set(bx, by);
}

}  // namespace

void MarkTriangleBoxes(const std::vector<Eigen::Vector2f>& pixels,
                       const std::vector<uint32_t>& indices, int block_px, float margin_px,
                       BlockMask* mask) {
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    const Eigen::Vector2f& a = pixels[indices[t]];
    const Eigen::Vector2f& b = pixels[indices[t + 1]];
    const Eigen::Vector2f& c = pixels[indices[t + 2]];
    MarkPixelBox(std::min({a.x(), b.x(), c.x()}) - margin_px,
                 std::max({a.x(), b.x(), c.x()}) + margin_px,
                 std::min({a.y(), b.y(), c.y()}) - margin_px,
                 std::max({a.y(), b.y(), c.y()}) + margin_px, block_px, mask);
  }
}

void MarkBoxes(const std::vector<Eigen::AlignedBox2f>& boxes, int block_px, float margin_px,
               BlockMask* mask) {
  for (const Eigen::AlignedBox2f& b : boxes)
    MarkPixelBox(b.min().x() - margin_px, b.max().x() + margin_px, b.min().y() - margin_px,
                 b.max().y() + margin_px, block_px, mask);
}

namespace {

// Interleaves the low 10 bits of x, y and z (a 30-bit Morton code).
uint32_t Morton3(uint32_t x, uint32_t y, uint32_t z) {
  auto spread = [](uint32_t v) {
    v &= 0x3FFu;
    v = (v | (v << 16)) & 0x030000FFu;
    v = (v | (v << 8)) & 0x0300F00Fu;
    v = (v | (v << 4)) & 0x030C30C3u;
    v = (v | (v << 2)) & 0x09249249u;
    return v;
  };
  return spread(x) | (spread(y) << 1) | (spread(z) << 2);
}

}  // namespace

void TriangleClusters::Build(const std::vector<Eigen::Vector3f>& vertices,
                             const std::vector<uint32_t>& indices, int triangles_per_cluster) {
  offsets_.clear();
  vertices_.clear();
  const size_t nt = indices.size() / 3;
  if (nt == 0 || vertices.empty()) return;
  Eigen::AlignedBox3f box;
  for (const Eigen::Vector3f& v : vertices) box.extend(v);
  const Eigen::Vector3f scale =
      (1023.0f / box.sizes().array().max(1e-12f)).matrix();  // to 10 bits per axis
  std::vector<std::pair<uint32_t, uint32_t>> order(nt);      // (code, triangle)
  for (size_t t = 0; t < nt; ++t) {
    const Eigen::Vector3f c =
        (vertices[indices[3 * t]] + vertices[indices[3 * t + 1]] + vertices[indices[3 * t + 2]]) /
        3.0f;
    const Eigen::Vector3f q = (c - box.min()).cwiseProduct(scale);
    order[t] = {Morton3(static_cast<uint32_t>(q.x()), static_cast<uint32_t>(q.y()),
                        static_cast<uint32_t>(q.z())),
                static_cast<uint32_t>(t)};
  }
  std::sort(order.begin(), order.end());  // ties by triangle index: a fixed order
  const size_t per = static_cast<size_t>(std::max(1, triangles_per_cluster));
  std::vector<uint32_t> used;
  for (size_t a = 0; a < nt; a += per) {
    used.clear();
    for (size_t k = a; k < std::min(nt, a + per); ++k)
      for (int j = 0; j < 3; ++j) used.push_back(indices[3 * order[k].second + j]);
    std::sort(used.begin(), used.end());
    used.erase(std::unique(used.begin(), used.end()), used.end());
    offsets_.push_back(static_cast<uint32_t>(vertices_.size()));
    vertices_.insert(vertices_.end(), used.begin(), used.end());
  }
  offsets_.push_back(static_cast<uint32_t>(vertices_.size()));
}

void TriangleClusters::Boxes(const std::vector<Eigen::Vector2f>& points,
                             std::vector<Eigen::AlignedBox2f>* boxes) const {
  boxes->resize(size());
  for (size_t c = 0; c + 1 < offsets_.size(); ++c) {
    Eigen::AlignedBox2f b;
    for (uint32_t k = offsets_[c]; k < offsets_[c + 1]; ++k) b.extend(points[vertices_[k]]);
    (*boxes)[c] = b;
  }
}

int CoverageGrid::Cell(float v, float origin, int n) const {
  const float c = (v - origin) * inv_cell_;
  if (!(c > 0)) return 0;
  return c >= float(n - 1) ? n - 1 : static_cast<int>(c);
}

void CoverageGrid::Build(const std::vector<Eigen::Vector2f>& points,
                         const std::vector<uint32_t>& indices, int cells, float margin) {
  std::vector<Eigen::AlignedBox2f> boxes;
  boxes.reserve(indices.size() / 3);
  for (size_t t = 0; t + 2 < indices.size(); t += 3) {
    Eigen::AlignedBox2f b(points[indices[t]]);
    b.extend(points[indices[t + 1]]);
    b.extend(points[indices[t + 2]]);
    boxes.push_back(b);
  }
  Build(boxes, cells, margin);
}

void CoverageGrid::Build(const std::vector<Eigen::AlignedBox2f>& boxes, int cells, float margin) {
  nx_ = ny_ = 0;
  Eigen::AlignedBox2f all;
  for (const Eigen::AlignedBox2f& b : boxes) all.extend(b);
  if (all.isEmpty()) return;
  Eigen::Vector2f lo = all.min(), hi = all.max();
  lo.array() -= margin;
  hi.array() += margin;
  const Eigen::Vector2f size = hi - lo;
  cell_ = std::max(size.maxCoeff() / std::max(1, cells), 1e-12f);
  inv_cell_ = 1.0f / cell_;
  origin_ = lo;
  nx_ = static_cast<int>(std::ceil(size.x() / cell_)) + 1;
  ny_ = static_cast<int>(std::ceil(size.y() / cell_)) + 1;
  covered_.assign(size_t(nx_) * ny_, 0);
  for (const Eigen::AlignedBox2f& b : boxes) {
    if (b.isEmpty()) continue;
    const int x0 = Cell(b.min().x() - margin, origin_.x(), nx_);
    const int x1 = Cell(b.max().x() + margin, origin_.x(), nx_);
    const int y0 = Cell(b.min().y() - margin, origin_.y(), ny_);
    const int y1 = Cell(b.max().y() + margin, origin_.y(), ny_);
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) covered_[size_t(y) * nx_ + x] = 1;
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
  const int x0 = Cell(lo.x(), origin_.x(), nx_), x1 = Cell(hi.x(), origin_.x(), nx_);
  const int y0 = Cell(lo.y(), origin_.y(), ny_), y1 = Cell(hi.y(), origin_.y(), ny_);
  const size_t W = nx_ + 1;
  const int32_t n = sat_[(y1 + 1) * W + x1 + 1] - sat_[y0 * W + x1 + 1] - sat_[(y1 + 1) * W + x0] +
                    sat_[y0 * W + x0];
  return n > 0;
}

}  // namespace headwarp::render
