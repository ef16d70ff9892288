// Head-motion templates (paper §2, Fig. 1): each rotation-vector component is a chain of
// monotone segments between its local extrema; each segment is a template of duration d,
// amplitude a and offset c.
//
// Stages: SegmentAngle (x[] sampled at rate_hz -> extrema with hysteresis on excursion and
// duration -> one Template per segment) -> TemplateValue / Reconstruct (templates -> samples
// for a chosen TemplateShape) -> fit errors (normalised as in Fig. 1, and in degrees RMS).
//
// How (d, a, c) relate to the segment, the same for every shape. A template runs from
// start_value s at its start to end_value e after duration_s = d seconds:
//   amplitude a = |e - s| >= 0,  direction = +1 when rising (e > s), -1 when falling,
//   offset    c = e  (the paper's c: Eq. 18 reaches c at t = d),
//   g(t) = s + (e - s) * phi(t / d),  t in [0, d],  with the shape's profile phi(0) = 0, phi(1) =
//   1:
//     kQuarterCosine (Eq. 18): phi(u) = 1 - cos(pi u / 2), i.e. g = (-1)^(i+1) a cos(2 pi t / (4d))
//     + c
//                              with (-1)^(i+1) = -direction; zero velocity at the start only,
//                              so velocity jumps at every extremum; frequency 1 / (4d).
//     kHalfCosine:             phi(u) = (1 - cos(pi u)) / 2, i.e. g = (s + e)/2 - direction (a/2)
//     cos(pi t/d);
//                              zero velocity at both extrema; frequency 1 / (2d).
//     kMinimumJerk:            phi(u) = 10u^3 - 15u^4 + 6u^5 (Flash & Hogan); zero velocity and
//                              acceleration at both extrema; frequency 1 / (2d).
// Continuity (Eq. 4): template i starts where i-1 ends, s_i = e_{i-1} = c_{i-1}, so
//   c_i = c_{i-1} + direction_i * a_i   and direction alternates (+1, -1, +1, ...);
// only d and a are free, as the paper samples them. NextTemplate() applies this rule.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/curve.h"
#include "core/status.h"

namespace headwarp::motion {

enum class TemplateShape { kQuarterCosine, kHalfCosine, kMinimumJerk };
inline constexpr std::array<TemplateShape, 3> kAllTemplateShapes = {
    TemplateShape::kQuarterCosine, TemplateShape::kHalfCosine, TemplateShape::kMinimumJerk};

// "quarter_cosine", "half_cosine", "minimum_jerk".
std::string_view TemplateShapeName(TemplateShape shape);
Result<TemplateShape> ParseTemplateShape(std::string_view name);

// The shape the project uses by default, chosen on the real data (docs/motion.md): the one
// with the smallest reconstruction error of real segments.
TemplateShape DefaultTemplateShape();

struct Template {
  double start_s = 0;     // time of the start extremum (frame index / rate_hz)
  double duration_s = 0;  // d > 0
  double amplitude = 0;   // a = |end_value - start_value| >= 0 (radians for head angles)
  double offset = 0;      // c = end_value (Eq. 18)
  double start_value = 0;
  double end_value = 0;
  int direction = 1;  // +1 rising, -1 falling
  // True for the first and last template of a curve, which start or end at the curve's ends
  // rather than at extrema: partial movements, left out of statistics.
  bool boundary = false;
};

// The profile phi(u) of a shape, u in [0, 1] (clamped).
double ShapeProfile(TemplateShape shape, double u);
// g(t) of the template at t seconds after its start (clamped to [0, d]).
double TemplateValue(const Template& tmpl, TemplateShape shape, double t_in_template_s);
// 1 / (4d) for kQuarterCosine (Eq. 18), 1 / (2d) for the half-cycle shapes
// (docs/references.md §1.2).
double TemplateFrequencyHz(const Template& tmpl, TemplateShape shape);
double FrequencyHzForDuration(double duration_s, TemplateShape shape);
double DurationForFrequencyHz(double frequency_hz, TemplateShape shape);

// The template after `previous` with duration d and amplitude a (Eq. 4): starts at the
// previous end, direction flipped, offset c = previous.end + direction * a.
Template NextTemplate(const Template& previous, double duration_s, double amplitude);

struct SegmentationOptions {
  // Hysteresis on excursion: an extremum is confirmed only when the angle has moved at least
  // this far back from it, so capture noise below it never makes a segment. 0.3 degrees:
  // above the frame-to-frame jitter of video tracking (a few tenths of a degree, StyleTalk)
  // and the mocap solver noise (BEAT2), below the smallest deliberate nods (docs/motion.md).
  double min_excursion_rad = 0.00524;  // 0.3 deg
  // Segments shorter than this are merged into their neighbours (the pair of extrema with the
  // smaller excursion goes), unless both neighbours are less extreme (a real fast swing).
  // 60 ms: a half cycle at ~8 Hz, above Hadar's fastest head movements (7 Hz).
  double min_duration_s = 0.06;
};

// Templates of one scalar trajectory x (frame i at i / rate_hz), covering [0, last frame]
// contiguously: template k starts where k-1 ends. The first and last are `boundary`.
// Fewer than 2 samples give no templates.
std::vector<Template> SegmentAngle(const std::vector<double>& x, double rate_hz,
                                   const SegmentationOptions& options = {});

// Per rotation-vector component (0 = r.x pitch, 1 = r.y yaw, 2 = r.z roll).
std::array<std::vector<Template>, 3> SegmentCurve(const RotationCurve& curve,
                                                  const SegmentationOptions& options = {});

// One component of a curve as a plain vector.
std::vector<double> Component(const RotationCurve& curve, int axis);

// num_frames samples (frame i at i / rate_hz) of the chain of templates evaluated with
// `shape`; before the first template the first start value is held, after the last the last
// end value.
std::vector<double> Reconstruct(const std::vector<Template>& templates, TemplateShape shape,
                                double rate_hz, int64_t num_frames);

// Fig. 1 normalisation of one segment: time to [0, 1], value to (x - e) / (s - e), so every
// segment falls from 1 to 0 (rising ones are inverted). `samples` points at u = k/(samples-1),
// linearly interpolated from x.
std::vector<double> NormalisedSegment(const std::vector<double>& x, double rate_hz,
                                      const Template& tmpl, int samples = 21);

// Fit of one shape to the segments of x.
struct ShapeFit {
  TemplateShape shape = TemplateShape::kQuarterCosine;
  // RMS over the samples of each non-boundary segment of (normalised x - (1 - phi(u))),
  // averaged over segments (dimensionless; Fig. 1 units).
  double normalised_rms = 0;
  // RMS (degrees) over all frames of Reconstruct(templates, shape) - x.
  double reconstruction_rms_deg = 0;
  int64_t segments = 0;  // non-boundary segments in the normalised average
};
ShapeFit FitShape(const std::vector<double>& x, double rate_hz,
                  const std::vector<Template>& templates, TemplateShape shape);

}  // namespace headwarp::motion
