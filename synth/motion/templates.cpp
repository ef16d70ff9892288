#include "synth/motion/templates.h"

#include <algorithm>
#include <cmath>
#include <queue>
#include <tuple>

#include "core/check.h"

namespace headwarp::motion {

std::string_view TemplateShapeName(TemplateShape shape) {
  switch (shape) {
    case TemplateShape::kQuarterCosine:
      return "quarter_cosine";
    case TemplateShape::kHalfCosine:
      return "half_cosine";
    case TemplateShape::kMinimumJerk:
      return "minimum_jerk";
  }
  return "?";
}

Result<TemplateShape> ParseTemplateShape(std::string_view name) {
  for (TemplateShape s : kAllTemplateShapes) {
    if (TemplateShapeName(s) == name) return s;
  }
  return InvalidInput({}, "unknown template shape '" + std::string(name) + "'",
                      "use quarter_cosine (the paper's Eq. 18), half_cosine or minimum_jerk");
}

TemplateShape DefaultTemplateShape() { return TemplateShape::kHalfCosine; }

double ShapeProfile(TemplateShape shape, double u) {
  u = std::clamp(u, 0.0, 1.0);
  switch (shape) {
    case TemplateShape::kQuarterCosine:
      return 1.0 - std::cos(0.5 * kPi * u);  // Eq. 18
    case TemplateShape::kHalfCosine:
      return 0.5 * (1.0 - std::cos(kPi * u));
    case TemplateShape::kMinimumJerk: {
      const double u3 = u * u * u;
      return u3 * (10.0 - 15.0 * u + 6.0 * u * u);
    }
  }
  return u;
}

double TemplateValue(const Template& tmpl, TemplateShape shape, double t_in_template_s) {
  if (!(tmpl.duration_s > 0)) return tmpl.end_value;
  const double u = t_in_template_s / tmpl.duration_s;
  return tmpl.start_value + (tmpl.end_value - tmpl.start_value) * ShapeProfile(shape, u);
}

double FrequencyHzForDuration(double duration_s, TemplateShape shape) {
  // Eq. 18 is a quarter of a cosine period: f = 1 / (4d). The other shapes are half cycles.
  return shape == TemplateShape::kQuarterCosine ? 1.0 / (4.0 * duration_s)
                                                : 1.0 / (2.0 * duration_s);
}

double DurationForFrequencyHz(double frequency_hz, TemplateShape shape) {
  return shape == TemplateShape::kQuarterCosine ? 1.0 / (4.0 * frequency_hz)
                                                : 1.0 / (2.0 * frequency_hz);
}

double TemplateFrequencyHz(const Template& tmpl, TemplateShape shape) {
  return FrequencyHzForDuration(tmpl.duration_s, shape);
}

Template NextTemplate(const Template& previous, double duration_s, double amplitude) {
  Template t;
  t.start_s = previous.start_s + previous.duration_s;  // Eq. 3
  t.duration_s = duration_s;
  t.amplitude = std::abs(amplitude);
  t.direction = previous.direction > 0 ? -1 : 1;
  t.start_value = previous.end_value;  // Eq. 4: continuous at the junction
  t.end_value = t.start_value + t.direction * t.amplitude;
  t.offset = t.end_value;
  return t;
}

namespace {

// Node of the extremum list: frame index and type (+1 maximum, -1 minimum, 0 curve end).
struct Node {
  int64_t frame;
  int type;
};

// Pass 1: hysteresis on excursion. A candidate extremum is confirmed when the signal has come
// back from it by at least h; so every confirmed pair differs by >= h and noise below h never
// makes a segment.
std::vector<Node> HysteresisExtrema(const std::vector<double>& x, double h) {
  const int64_t n = static_cast<int64_t>(x.size());
  std::vector<Node> nodes;
  nodes.push_back({0, 0});
  int dir = 0;  // +1 looking for a maximum, -1 for a minimum, 0 not yet moving
  int64_t cand = 0;
  for (int64_t i = 1; i < n; ++i) {
    const double v = x[i];
    if (dir == 0) {
      if (v >= x[0] + h) {
        dir = 1;
        cand = i;
      } else if (v <= x[0] - h) {
        dir = -1;
        cand = i;
      }
      continue;
    }
    if (dir > 0) {
      if (v > x[cand]) {
        cand = i;
      } else if (x[cand] - v >= h) {
        nodes.push_back({cand, 1});
        dir = -1;
        cand = i;
      }
    } else {
      if (v < x[cand]) {
        cand = i;
      } else if (v - x[cand] >= h) {
        nodes.push_back({cand, -1});
        dir = 1;
        cand = i;
      }
    }
  }
  // The last, unconfirmed candidate still ends a real movement: keep it, so only the short
  // tail after it is a partial (boundary) segment.
  if (dir != 0 && cand > nodes.back().frame && cand < n - 1) nodes.push_back({cand, dir});
  if (n > 1 && nodes.back().frame != n - 1) nodes.push_back({n - 1, 0});
  return nodes;
}

// Pass 2: segments shorter than min_frames are merged by removing a pair of adjacent extrema,
// smallest excursion first. The pair is chosen so that the remaining extrema are the more
// extreme ones (a maximum is only dropped for a higher one, a minimum for a lower one); when no
// pair qualifies the short segment is a real fast swing and stays.
std::vector<Node> MergeShortSegments(const std::vector<double>& x, std::vector<Node> nodes,
                                     int64_t min_frames) {
  const int m = static_cast<int>(nodes.size());
  if (m < 3 || min_frames <= 1) return nodes;
  std::vector<int> prev(m), next(m);
  std::vector<bool> alive(m, true);
  for (int i = 0; i < m; ++i) {
    prev[i] = i - 1;
    next[i] = i + 1 < m ? i + 1 : -1;
  }
  // Node a is at least as extreme as extremum b in b's sense (higher than a maximum, lower
  // than a minimum). `a` may be a curve end, which then has to beat b by its value too.
  auto dominates = [&](int a, int b) {
    return nodes[b].type > 0 ? x[nodes[a].frame] >= x[nodes[b].frame]
                             : x[nodes[a].frame] <= x[nodes[b].frame];
  };
  using Item = std::tuple<double, int64_t, int, int>;  // excursion, frame, left, right
  std::priority_queue<Item, std::vector<Item>, std::greater<>> queue;
  std::vector<bool> kept(m, false);  // left node of a short segment accepted as real
  auto consider = [&](int left) {
    if (left < 0) return;
    const int right = next[left];
    if (right < 0) return;
    if (nodes[right].frame - nodes[left].frame >= min_frames) return;
    kept[left] = false;  // a changed segment is judged again
    queue.emplace(std::abs(x[nodes[right].frame] - x[nodes[left].frame]), nodes[left].frame, left,
                  right);
  };
  for (int i = 0; i + 1 < m; ++i) consider(i);
  auto remove = [&](int i) {
    alive[i] = false;
    if (prev[i] >= 0) next[prev[i]] = next[i];
    if (next[i] >= 0) prev[next[i]] = prev[i];
  };
  while (!queue.empty()) {
    const auto [exc, frame, left, right] = queue.top();
    queue.pop();
    if (!alive[left] || !alive[right] || next[left] != right || kept[left]) continue;
    const bool left_end = nodes[left].type == 0;
    const bool right_end = nodes[right].type == 0;
    if (left_end && right_end) continue;
    int survivor = -1;  // a node whose following segment changed
    if (left_end) {
      survivor = left;
      remove(right);
    } else if (right_end) {
      survivor = prev[left];
      remove(left);
    } else {
      const int pl = prev[left];   // same type as right
      const int nr = next[right];  // same type as left
      const bool pl_end = nodes[pl].type == 0;
      const bool nr_end = nodes[nr].type == 0;
      // B: drop (left, right) when the outer neighbours are at least as extreme.
      if (dominates(pl, right) && dominates(nr, left)) {
        survivor = pl;
        remove(left);
        remove(right);
      } else if (!pl_end && dominates(right, pl) && dominates(prev[pl], left)) {
        // A: drop (pl, left); prev[pl] -> right becomes one segment.
        survivor = prev[pl];
        remove(pl);
        remove(left);
      } else if (!nr_end && dominates(left, nr) && dominates(next[nr], right)) {
        // C: drop (right, nr); left -> next[nr] becomes one segment.
        survivor = left;
        remove(right);
        remove(nr);
      } else {
        kept[left] = true;
        continue;
      }
    }
    consider(prev[survivor]);
    consider(survivor);
    if (next[survivor] >= 0) consider(next[survivor]);
  }
  std::vector<Node> out;
  for (int i = 0; i >= 0; i = next[i]) out.push_back(nodes[i]);
  return out;
}

}  // namespace

std::vector<Template> SegmentAngle(const std::vector<double>& x, double rate_hz,
                                   const SegmentationOptions& options) {
  HW_CHECK(rate_hz > 0) << "rate_hz " << rate_hz;
  std::vector<Template> out;
  if (x.size() < 2) return out;
  std::vector<Node> nodes = HysteresisExtrema(x, std::max(options.min_excursion_rad, 0.0));
  // A minimum longer than the curve merges everything; clamping before the cast keeps an
  // infinite or huge --min-duration-s defined (NaN counts as no minimum).
  const double min_frames_f = std::ceil(options.min_duration_s * rate_hz - 1e-9);
  const auto min_frames = static_cast<int64_t>(
      std::isnan(min_frames_f) ? 0.0
                               : std::clamp(min_frames_f, 0.0, static_cast<double>(x.size())));
  nodes = MergeShortSegments(x, std::move(nodes), min_frames);
  out.reserve(nodes.size());
  for (size_t k = 0; k + 1 < nodes.size(); ++k) {
    Template t;
    const int64_t a = nodes[k].frame;
    const int64_t b = nodes[k + 1].frame;
    t.start_s = FrameTime(a, rate_hz);
    t.duration_s = static_cast<double>(b - a) / rate_hz;
    t.start_value = x[a];
    t.end_value = x[b];
    t.amplitude = std::abs(t.end_value - t.start_value);
    t.offset = t.end_value;
    t.direction = t.end_value >= t.start_value ? 1 : -1;
    // A segment between two extrema has the direction their types imply; at the curve's
    // ends the type of the one extremum decides.
    if (nodes[k + 1].type != 0)
      t.direction = nodes[k + 1].type;
    else if (nodes[k].type != 0)
      t.direction = -nodes[k].type;
    t.boundary = nodes[k].type == 0 || nodes[k + 1].type == 0;
    out.push_back(t);
  }
  return out;
}

std::vector<double> Component(const RotationCurve& curve, int axis) {
  std::vector<double> v(curve.r.size());
  for (size_t i = 0; i < v.size(); ++i) v[i] = curve.r[i][axis];
  return v;
}

std::array<std::vector<Template>, 3> SegmentCurve(const RotationCurve& curve,
                                                  const SegmentationOptions& options) {
  std::array<std::vector<Template>, 3> out;
  for (int axis = 0; axis < 3; ++axis) {
    out[axis] = SegmentAngle(Component(curve, axis), curve.rate_hz, options);
  }
  return out;
}

std::vector<double> Reconstruct(const std::vector<Template>& templates, TemplateShape shape,
                                double rate_hz, int64_t num_frames) {
  HW_CHECK(rate_hz > 0) << "rate_hz " << rate_hz;
  std::vector<double> y(static_cast<size_t>(std::max<int64_t>(num_frames, 0)), 0.0);
  if (templates.empty()) return y;
  size_t k = 0;
  for (int64_t i = 0; i < num_frames; ++i) {
    const double t = FrameTime(i, rate_hz);
    // Frame-aligned chains meet exactly at frames; allow for rounding in start + d.
    const double eps = 1e-9 / rate_hz;
    while (k + 1 < templates.size() && t >= templates[k + 1].start_s - eps) ++k;
    const Template& tm = templates[k];
    if (t < tm.start_s - eps) {
      y[i] = tm.start_value;
    } else {
      y[i] = TemplateValue(tm, shape, t - tm.start_s);
    }
  }
  return y;
}

namespace {
double Lerp(const std::vector<double>& x, double pos) {
  const auto n = static_cast<int64_t>(x.size());
  if (pos <= 0) return x.front();
  if (pos >= static_cast<double>(n - 1)) return x.back();
  const auto i = static_cast<int64_t>(std::floor(pos));
  const double f = pos - static_cast<double>(i);
  return x[i] + f * (x[i + 1] - x[i]);
}
}  // namespace

std::vector<double> NormalisedSegment(const std::vector<double>& x, double rate_hz,
                                      const Template& tmpl, int samples) {
  std::vector<double> out(static_cast<size_t>(std::max(samples, 2)));
  const double range = tmpl.start_value - tmpl.end_value;
  const double p0 = FramePosition(tmpl.start_s, rate_hz);
  const double len = tmpl.duration_s * rate_hz;
  for (size_t k = 0; k < out.size(); ++k) {
    const double u = static_cast<double>(k) / static_cast<double>(out.size() - 1);
    const double v = Lerp(x, p0 + u * len);
    out[k] = range != 0 ? (v - tmpl.end_value) / range : 0.0;
  }
  return out;
}

ShapeFit FitShape(const std::vector<double>& x, double rate_hz,
                  const std::vector<Template>& templates, TemplateShape shape) {
  ShapeFit fit;
  fit.shape = shape;
  double sum_seg = 0;
  for (const Template& t : templates) {
    if (t.boundary || t.amplitude <= 0) continue;
    const int64_t a = NearestFrame(t.start_s, rate_hz);
    const int64_t b = NearestFrame(t.start_s + t.duration_s, rate_hz);
    if (b <= a || b >= static_cast<int64_t>(x.size())) continue;
    const double range = t.start_value - t.end_value;
    double ss = 0;
    for (int64_t i = a; i <= b; ++i) {
      const double u = static_cast<double>(i - a) / static_cast<double>(b - a);
      const double y = (x[i] - t.end_value) / range;  // Fig. 1: from 1 down to 0
      const double d = y - (1.0 - ShapeProfile(shape, u));
      ss += d * d;
    }
    sum_seg += std::sqrt(ss / static_cast<double>(b - a + 1));
    ++fit.segments;
  }
  fit.normalised_rms = fit.segments > 0 ? sum_seg / static_cast<double>(fit.segments) : 0.0;
  const auto n = static_cast<int64_t>(x.size());
  const std::vector<double> y = Reconstruct(templates, shape, rate_hz, n);
  double ss = 0;
  for (int64_t i = 0; i < n; ++i) ss += (y[i] - x[i]) * (y[i] - x[i]);
  fit.reconstruction_rms_deg = n > 0 ? RadToDeg(std::sqrt(ss / static_cast<double>(n))) : 0.0;
  return fit;
}

}  // namespace headwarp::motion
