// Unit tests of render/region.h: the regions behind incremental frames must never leave out
// a block that a triangle covers; they are checked here against brute force.
#include "render/region.h"

#include <gtest/gtest.h>

#include <limits>
#include <random>
#include <span>
#include <vector>

namespace headwarp::render {
namespace {

using V2 = Eigen::Vector2f;
constexpr float kInf = std::numeric_limits<float>::infinity();

TEST(Region, DilateAndMinus) {
  BlockMask m(10, 8);
  m.Set(4, 3);
  m.Dilate(2);
  EXPECT_EQ(m.Count(), 25);
  EXPECT_TRUE(m.Get(2, 1) && m.Get(6, 5));
  EXPECT_FALSE(m.Get(7, 3) || m.Get(4, 6));
  BlockMask e(10, 8);
  e.Set(0, 0);
  e.Dilate(3);  // clipped at the border
  EXPECT_EQ(e.Count(), 16);
  const BlockMask d = m.Minus(e);
  EXPECT_EQ(d.Count(), 25 - 6);  // (2..3, 1..3) are in both
  EXPECT_FALSE(d.Get(2, 1));
  EXPECT_TRUE(d.Get(4, 3));
}

// Random small triangles: every block holding a point of a triangle is marked, and the
// marked area is not much more than the triangles' boxes.
struct Triangles {
  std::vector<V2> pts;
  std::vector<uint32_t> idx;
};
Triangles RandomTriangles(int n, float extent, float size, std::mt19937& rng) {
  std::uniform_real_distribution<float> u(0, 1);
  Triangles t;
  for (int i = 0; i < n; ++i) {
    const V2 c(u(rng) * extent, u(rng) * extent * 0.75f);
    for (int k = 0; k < 3; ++k) {
      t.idx.push_back(static_cast<uint32_t>(t.pts.size()));
      t.pts.push_back(c + size * V2(u(rng) - 0.5f, u(rng) - 0.5f));
    }
  }
  return t;
}

template <typename Fn>
void ForPointsInTriangles(const Triangles& t, Fn fn) {
  for (size_t i = 0; i < t.idx.size(); i += 3)
    for (int a = 0; a <= 10; ++a)
      for (int b = 0; a + b <= 10; ++b) {
        const float wa = a / 10.0f, wb = b / 10.0f;
        fn(wa * t.pts[t.idx[i]] + wb * t.pts[t.idx[i + 1]] + (1 - wa - wb) * t.pts[t.idx[i + 2]]);
      }
}

TEST(Region, TriangleBoxesMarkEveryCoveredBlock) {
  std::mt19937 rng(11);
  const Triangles t = RandomTriangles(40, 160, 10, rng);
  BlockMask m(40, 30);  // 160 x 120 pixels in 4x4 blocks
  MarkTriangleBoxes(t.pts, t.idx, 4, 0.0f, &m);
  int64_t points = 0;
  ForPointsInTriangles(t, [&](const V2& p) {
    // Points off the image (negative coordinates truncate to block 0) belong to no block.
    if (p.x() < 0 || p.y() < 0) return;
    const int bx = static_cast<int>(p.x() / 4), by = static_cast<int>(p.y() / 4);
    if (bx >= 40 || by >= 30) return;
    ++points;
    EXPECT_TRUE(m.Get(bx, by)) << p.transpose();
  });
  EXPECT_GT(points, 1000);
  EXPECT_LT(m.Count(), 40 * 30 / 2);
  // A margin grows the marks; a triangle outside the image marks nothing.
  BlockMask g(40, 30), out(40, 30);
  MarkTriangleBoxes(t.pts, t.idx, 4, 6.0f, &g);
  EXPECT_GT(g.Count(), m.Count());
  const std::vector<uint32_t> one = {0, 1, 2};
  MarkTriangleBoxes({V2(-50, -50), V2(-40, -50), V2(-45, -30)}, one, 4, 1.0f, &out);
  EXPECT_EQ(out.Count(), 0);
}

// The renderer marks two halves of the head's triangles at once and adds the masks.
TEST(Region, TriangleSlicesAddUpToTheWholeMask) {
  std::mt19937 rng(3);
  const Triangles t = RandomTriangles(41, 160, 10, rng);
  BlockMask whole(40, 30), first(40, 30), second(40, 30);
  MarkTriangleBoxes(t.pts, t.idx, 4, 1.0f, &whole);
  const std::span<const uint32_t> idx(t.idx);
  const size_t half = 3 * (idx.size() / 6);
  MarkTriangleBoxes(t.pts, idx.first(half), 4, 1.0f, &first);
  MarkTriangleBoxes(t.pts, idx.subspan(half), 4, 1.0f, &second);
  EXPECT_LT(first.Count(), whole.Count());  // each half alone misses blocks
  EXPECT_LT(second.Count(), whole.Count());
  first.Add(second);
  EXPECT_EQ(first.bits(), whole.bits());
}

TEST(Region, CoverageGridFindsEveryBoxThatOverlapsATriangle) {
  std::mt19937 rng(5);
  const Triangles t = RandomTriangles(30, 1.0f, 0.08f, rng);
  CoverageGrid grid;
  grid.Build(t.pts, t.idx, 128, 1e-4f);
  ASSERT_FALSE(grid.empty());
  // Boxes around points of the triangles always answer yes.
  int checked = 0;
  ForPointsInTriangles(t, [&](const V2& p) {
    if (checked++ % 7) return;
    EXPECT_TRUE(grid.AnyInBox(p - V2(1e-3f, 1e-3f), p + V2(1e-3f, 1e-3f))) << p.transpose();
  });
  // Random boxes: a yes is required whenever the brute force finds a triangle point inside.
  std::uniform_real_distribution<float> u(-0.2f, 1.2f);
  int yes = 0, no = 0;
  for (int k = 0; k < 400; ++k) {
    const V2 lo(u(rng), u(rng)), hi = lo + V2(0.02f, 0.03f);
    bool inside = false;
    ForPointsInTriangles(t, [&](const V2& p) {
      inside |= (p.array() >= lo.array()).all() && (p.array() <= hi.array()).all();
    });
    const bool any = grid.AnyInBox(lo, hi);
    if (inside) {
      EXPECT_TRUE(any) << lo.transpose();
    }
    (any ? yes : no)++;
  }
  EXPECT_GT(no, 100);  // far from every triangle: no
  EXPECT_GT(yes, 10);
  EXPECT_FALSE(grid.AnyInBox(V2(5, 5), V2(6, 6)));
  // Built from several slices of the triangles at once: the same answers.
  for (int parts : {2, 3, 7}) {
    CoverageGrid sliced;
    sliced.Build(t.pts, t.idx, 128, 1e-4f, parts);
    std::mt19937 boxes(17);
    for (int k = 0; k < 2000; ++k) {
      const V2 lo(u(boxes), u(boxes)), hi = lo + V2(0.01f, 0.01f);
      ASSERT_EQ(sliced.AnyInBox(lo, hi), grid.AnyInBox(lo, hi)) << parts << " " << lo.transpose();
    }
  }
  CoverageGrid none;
  none.Build({}, {}, 64, 0);
  EXPECT_TRUE(none.empty());
  EXPECT_FALSE(none.AnyInBox(V2(0, 0), V2(1, 1)));
}

// A long thin diagonal triangle: its box holds many blocks it misses, which stay unmarked,
// while every block holding one of its points (or within the margin of one) is marked.
TEST(Region, ThinTrianglesMarkOnlyTheBlocksTheyCross) {
  const Triangles t{{V2(2, 2), V2(150, 110), V2(153, 108)}, {0, 1, 2}};
  for (const float margin : {0.0f, 1.0f}) {
    BlockMask m(40, 30);
    MarkTriangleBoxes(t.pts, t.idx, 4, margin, &m);
    int64_t points = 0;
    ForPointsInTriangles(t, [&](const V2& p) {
      for (const V2& d : {V2(0, 0), V2(margin, 0), V2(-margin, 0), V2(0, margin), V2(0, -margin)}) {
        const V2 q = p + d;
        ++points;
        EXPECT_TRUE(m.Get(static_cast<int>(q.x() / 4), static_cast<int>(q.y() / 4)))
            << q.transpose() << " margin " << margin;
      }
    });
    EXPECT_GT(points, 60);
    EXPECT_LT(m.Count(), 39 * 28 / 5) << margin;  // the box has 39 x 28 blocks
    EXPECT_FALSE(m.Get(35, 2));                   // far off the diagonal, inside the box
  }
}

// With per-vertex nearest distances and per-block farthest static hits, a block where the
// triangle lies behind the static scene is left out; nearer, or with no static hit, kept.
TEST(Region, TrianglesBehindTheStaticSceneAreHidden) {
  const Triangles t{{V2(1, 1), V2(7, 1), V2(1, 7)}, {0, 1, 2}};  // blocks (0..1, 0..1)
  const std::vector<float> near = {2.0f, 2.5f, 2.2f};            // every point at 2.5 or more
  std::vector<float> far(40 * 30, 3.0f);
  far[0] = 2.4f;   // block (0, 0): the static scene is nearer than the triangle
  far[1] = 2.5f;   // block (1, 0): within the slack
  far[40] = kInf;  // block (0, 1): a ray there misses the static scene
  BlockMask m(40, 30);
  MarkTriangleBoxes(t.pts, t.idx, 4, 1.0f, &m, near.data(), far.data());
  EXPECT_FALSE(m.Get(0, 0));
  EXPECT_TRUE(m.Get(1, 0));
  EXPECT_TRUE(m.Get(0, 1));
  EXPECT_TRUE(m.Get(1, 1));
  BlockMask all(40, 30);
  MarkTriangleBoxes(t.pts, t.idx, 4, 1.0f, &all);
  EXPECT_TRUE(all.Get(0, 0));
}

// With heights along the light, a box whose points all lie above every triangle covering its
// cells (nearer the light) cannot be shadowed: no; at or below the highest vertex: yes.
TEST(Region, CoverageGridHeightsLeaveOutPointsAboveTheTriangles) {
  const std::vector<V2> pts = {V2(0, 0), V2(1, 0), V2(0, 1), V2(2, 2), V2(3, 2), V2(2, 3)};
  const std::vector<uint32_t> idx = {0, 1, 2, 3, 4, 5};
  const std::vector<float> heights = {0.1f, 0.3f, 0.2f, 5.0f, 5.0f, 5.0f};
  for (const int parts : {1, 2}) {
    CoverageGrid g;
    g.Build(pts, idx, 64, 1e-3f, parts, heights);
    const V2 lo(0.2f, 0.2f), hi(0.3f, 0.3f);  // over the first triangle only
    EXPECT_TRUE(g.AnyInBox(lo, hi));
    EXPECT_TRUE(g.AnyInBox(lo, hi, 0.3f));
    EXPECT_TRUE(g.AnyInBox(lo, hi, -1.0f));
    EXPECT_FALSE(g.AnyInBox(lo, hi, 0.31f)) << parts;
    EXPECT_TRUE(g.AnyInBox(V2(2.2f, 2.2f), V2(2.3f, 2.3f), 4.0f));
    EXPECT_FALSE(g.AnyInBox(V2(2.2f, 2.2f), V2(2.3f, 2.3f), 6.0f));
    EXPECT_FALSE(g.AnyInBox(V2(1.5f, 0.1f), V2(1.6f, 0.2f), -1.0f));  // no triangle there
  }
}

}  // namespace
}  // namespace headwarp::render
