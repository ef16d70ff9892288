#include "synth/motion/analysis.h"

namespace headwarp::motion {

MotionAnalysis AnalyzeMotion(const std::vector<NamedCurve>& curves,
                             const AnalysisOptions& options) {
  MotionAnalysis a;
  a.options = options;
  for (const NamedCurve& c : curves) {
    a.curves.push_back({c.name, c.curve.rate_hz, SegmentCurve(c.curve, options.segmentation)});
  }
  return a;
}

std::string SummaryJson(const MotionAnalysis&) { return "{}\n"; }

Status WriteAnalysis(const MotionAnalysis&, const std::filesystem::path& dir) {
  return Unsupported(dir.string(), "analysis output is not written yet");
}

}  // namespace headwarp::motion
