// Template statistics of real motion (paper Fig. 1, Fig. 2): what `headwarp analyze-motion`
// computes and writes.
//
// AnalyzeMotion(curves) : per curve and rotation-vector component, SegmentAngle -> templates;
// then per angle (and pooled over the three angles, as in Fig. 2): segment counts, quantiles
// of template frequency (for options.shape's definition) and amplitude, the fit of every
// template shape (normalised as in Fig. 1, and reconstruction RMS in degrees), the state
// thresholds from a 3-component mixture on log frequency next to Hadar's bands, and the
// counts per state under each. Boundary (partial) templates are left out of all statistics.
// WriteAnalysis(dir): segments.csv (one row per template), normalised_segments.csv (Fig. 1
// samples), summary.json; all written atomically.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/curve.h"
#include "core/status.h"
#include "synth/motion/states.h"
#include "synth/motion/templates.h"

namespace headwarp::motion {

struct AnalysisOptions {
  SegmentationOptions segmentation;
  // Defines the template frequency (1/(4d) or 1/(2d)) used for quantiles and states.
  TemplateShape shape = DefaultTemplateShape();
  MixtureOptions mixture;
};

struct NamedCurve {
  std::string name;  // e.g. the file name, for the CSV
  RotationCurve curve;
};

inline constexpr std::array<const char*, 3> kAngleNames = {"pitch", "yaw",
                                                           "roll"};  // r.x, r.y, r.z
inline constexpr std::array<double, 5> kQuantileLevels = {0.05, 0.25, 0.5, 0.75, 0.95};

struct AngleSummary {
  std::string angle;                               // "pitch", "yaw", "roll" or "all"
  int64_t segments = 0;                            // non-boundary templates
  int64_t boundary = 0;                            // partial templates at the curves' ends
  double frames = 0;                               // analysed frames (duration = frames / rate)
  std::array<double, 5> frequency_quantiles_hz{};  // at kQuantileLevels
  std::array<double, 5> amplitude_quantiles_deg{};
  std::array<double, 5> duration_quantiles_s{};
  std::array<ShapeFit, 3> fits{};         // in kAllTemplateShapes order
  std::optional<StateThresholds> fitted;  // empty when too few segments
  std::optional<LogFrequencyMixture> mixture;
  StateThresholds hadar = HadarThresholds();
  std::array<int64_t, 3> counts_fitted{};
  std::array<int64_t, 3> counts_hadar{};
};

struct CurveTemplates {
  std::string name;
  double rate_hz = 100;
  std::array<std::vector<Template>, 3> templates;
};

struct MotionAnalysis {
  AnalysisOptions options;
  std::vector<CurveTemplates> curves;
  std::array<AngleSummary, 3> angles;
  AngleSummary pooled;  // all angles together (Fig. 2)
  // Fig. 1 samples of every non-boundary segment: (curve index, angle, template index, 21 values).
  struct Normalised {
    int curve = 0;
    int angle = 0;
    int index = 0;
    std::vector<double> values;
  };
  std::vector<Normalised> normalised;
};

MotionAnalysis AnalyzeMotion(const std::vector<NamedCurve>& curves,
                             const AnalysisOptions& options = {});

// The summary as JSON text (also what WriteAnalysis writes to summary.json).
std::string SummaryJson(const MotionAnalysis& analysis);

// Writes segments.csv, normalised_segments.csv and summary.json into `dir` (created).
Status WriteAnalysis(const MotionAnalysis& analysis, const std::filesystem::path& dir);

}  // namespace headwarp::motion
