#include "synth/motion/analysis.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/csv.h"
#include "core/file_util.h"

namespace headwarp::motion {

namespace {

double QuantileOf(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto i = static_cast<size_t>(std::floor(pos));
  const double f = pos - static_cast<double>(i);
  if (i + 1 >= v.size()) return v.back();
  return v[i] + f * (v[i + 1] - v[i]);
}

// Accumulates one angle's (or the pooled) statistics over curves.
struct Accumulator {
  std::vector<double> freq, amp_deg, dur;
  int64_t boundary = 0;
  double frames = 0;
  std::array<double, 3> norm_sum{};  // sum over segments of per-segment normalised RMS
  std::array<int64_t, 3> norm_count{};
  std::array<double, 3> sq_deg_sum{};  // sum over frames of squared reconstruction error
  double sq_frames = 0;
};

void Finish(const Accumulator& acc, const AnalysisOptions& options, AngleSummary& s) {
  s.segments = static_cast<int64_t>(acc.freq.size());
  s.boundary = acc.boundary;
  s.frames = acc.frames;
  for (size_t q = 0; q < kQuantileLevels.size(); ++q) {
    s.frequency_quantiles_hz[q] = QuantileOf(acc.freq, kQuantileLevels[q]);
    s.amplitude_quantiles_deg[q] = QuantileOf(acc.amp_deg, kQuantileLevels[q]);
    s.duration_quantiles_s[q] = QuantileOf(acc.dur, kQuantileLevels[q]);
  }
  for (size_t k = 0; k < kAllTemplateShapes.size(); ++k) {
    ShapeFit& f = s.fits[k];
    f.shape = kAllTemplateShapes[k];
    f.segments = acc.norm_count[k];
    f.normalised_rms =
        acc.norm_count[k] > 0 ? acc.norm_sum[k] / static_cast<double>(acc.norm_count[k]) : 0.0;
    f.reconstruction_rms_deg =
        acc.sq_frames > 0 ? std::sqrt(acc.sq_deg_sum[k] / acc.sq_frames) : 0.0;
  }
  auto mix = FitLogFrequencyMixture(acc.freq, options.mixture);
  if (mix.ok()) {
    s.mixture = *mix;
    s.fitted = ThresholdsFromMixture(*mix);
    s.counts_fitted = CountStates(acc.freq, *s.fitted);
  }
  s.counts_hadar = CountStates(acc.freq, s.hadar);
}

}  // namespace

MotionAnalysis AnalyzeMotion(const std::vector<NamedCurve>& curves,
                             const AnalysisOptions& options) {
  MotionAnalysis a;
  a.options = options;
  std::array<Accumulator, 3> acc;
  Accumulator pooled;
  for (size_t ci = 0; ci < curves.size(); ++ci) {
    const RotationCurve& curve = curves[ci].curve;
    CurveTemplates ct{curves[ci].name, curve.rate_hz, SegmentCurve(curve, options.segmentation)};
    for (int axis = 0; axis < 3; ++axis) {
      const std::vector<double> x = Component(curve, axis);
      const auto& templates = ct.templates[axis];
      for (Accumulator* target : {&acc[axis], &pooled}) {
        target->frames += static_cast<double>(x.size());
        target->sq_frames += static_cast<double>(x.size());
      }
      for (size_t ti = 0; ti < templates.size(); ++ti) {
        const Template& t = templates[ti];
        for (Accumulator* target : {&acc[axis], &pooled}) {
          if (t.boundary) {
            ++target->boundary;
            continue;
          }
          target->freq.push_back(TemplateFrequencyHz(t, options.shape));
          target->amp_deg.push_back(RadToDeg(t.amplitude));
          target->dur.push_back(t.duration_s);
        }
        if (!t.boundary) {
          a.normalised.push_back({static_cast<int>(ci), axis, static_cast<int>(ti),
                                  NormalisedSegment(x, curve.rate_hz, t, 21)});
        }
      }
      for (size_t k = 0; k < kAllTemplateShapes.size(); ++k) {
        const ShapeFit fit = FitShape(x, curve.rate_hz, templates, kAllTemplateShapes[k]);
        const double sq =
            fit.reconstruction_rms_deg * fit.reconstruction_rms_deg * static_cast<double>(x.size());
        for (Accumulator* target : {&acc[axis], &pooled}) {
          target->norm_sum[k] += fit.normalised_rms * static_cast<double>(fit.segments);
          target->norm_count[k] += fit.segments;
          target->sq_deg_sum[k] += sq;
        }
      }
    }
    a.curves.push_back(std::move(ct));
  }
  for (int axis = 0; axis < 3; ++axis) {
    a.angles[axis].angle = kAngleNames[axis];
    Finish(acc[axis], options, a.angles[axis]);
  }
  a.pooled.angle = "all";
  Finish(pooled, options, a.pooled);
  return a;
}

namespace {

std::string Num(double v) { return std::isfinite(v) ? FormatDouble(v) : "null"; }

std::string Quote(std::string_view s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

template <size_t N>
std::string Array(const std::array<double, N>& v) {
  std::string s = "[";
  for (size_t i = 0; i < N; ++i) s += (i ? ", " : "") + Num(v[i]);
  return s + "]";
}

std::string Counts(const std::array<int64_t, 3>& c) {
  return "{\"slow\": " + std::to_string(c[0]) + ", \"medium\": " + std::to_string(c[1]) +
         ", \"fast\": " + std::to_string(c[2]) + "}";
}

std::string SummaryOf(const AngleSummary& s, const std::string& ind) {
  std::ostringstream o;
  o << "{\n";
  o << ind << "  \"angle\": " << Quote(s.angle) << ",\n";
  o << ind << "  \"segments\": " << s.segments << ",\n";
  o << ind << "  \"boundary_segments\": " << s.boundary << ",\n";
  o << ind << "  \"frames\": " << Num(s.frames) << ",\n";
  o << ind << "  \"frequency_quantiles_hz\": " << Array(s.frequency_quantiles_hz) << ",\n";
  o << ind << "  \"amplitude_quantiles_deg\": " << Array(s.amplitude_quantiles_deg) << ",\n";
  o << ind << "  \"duration_quantiles_s\": " << Array(s.duration_quantiles_s) << ",\n";
  o << ind << "  \"fits\": {";
  for (size_t k = 0; k < s.fits.size(); ++k) {
    o << (k ? ", " : "") << "\n"
      << ind << "    " << Quote(TemplateShapeName(s.fits[k].shape))
      << ": {\"normalised_rms\": " << Num(s.fits[k].normalised_rms)
      << ", \"reconstruction_rms_deg\": " << Num(s.fits[k].reconstruction_rms_deg)
      << ", \"segments\": " << s.fits[k].segments << "}";
  }
  o << "\n" << ind << "  },\n";
  o << ind << "  \"thresholds_hadar_hz\": [" << Num(s.hadar.slow_medium_hz) << ", "
    << Num(s.hadar.medium_fast_hz) << "],\n";
  o << ind << "  \"counts_hadar\": " << Counts(s.counts_hadar) << ",\n";
  if (s.fitted) {
    o << ind << "  \"thresholds_fitted_hz\": [" << Num(s.fitted->slow_medium_hz) << ", "
      << Num(s.fitted->medium_fast_hz) << "],\n";
    o << ind << "  \"counts_fitted\": " << Counts(s.counts_fitted) << ",\n";
    std::array<double, 3> centre{};
    for (int k = 0; k < 3; ++k) centre[k] = std::exp(s.mixture->mean_log_hz[k]);
    o << ind << "  \"mixture\": {\"weight\": " << Array(s.mixture->weight)
      << ", \"centre_hz\": " << Array(centre) << ", \"sd_log_hz\": " << Array(s.mixture->sd_log_hz)
      << ", \"iterations\": " << s.mixture->iterations << "}\n";
  } else {
    o << ind << "  \"thresholds_fitted_hz\": null\n";
  }
  o << ind << "}";
  return o.str();
}

}  // namespace

std::string SummaryJson(const MotionAnalysis& a) {
  std::ostringstream o;
  const TemplateShape shape = a.options.shape;
  o << "{\n";
  o << "  \"schema\": \"headwarp.motion_analysis.v1\",\n";
  o << "  \"frequency_shape\": " << Quote(TemplateShapeName(shape)) << ",\n";
  o << "  \"frequency_definition\": "
    << Quote(shape == TemplateShape::kQuarterCosine ? "1/(4d)" : "1/(2d)") << ",\n";
  o << "  \"segmentation\": {\"min_excursion_rad\": "
    << Num(a.options.segmentation.min_excursion_rad)
    << ", \"min_duration_s\": " << Num(a.options.segmentation.min_duration_s) << "},\n";
  o << "  \"curves\": [";
  for (size_t i = 0; i < a.curves.size(); ++i) {
    o << (i ? ", " : "") << Quote(a.curves[i].name);
  }
  o << "],\n";
  o << "  \"angles\": [";
  for (size_t k = 0; k < a.angles.size(); ++k) o << (k ? ", " : "") << SummaryOf(a.angles[k], "  ");
  o << "],\n";
  o << "  \"pooled\": " << SummaryOf(a.pooled, "  ") << "\n";
  o << "}\n";
  return o.str();
}

Status WriteAnalysis(const MotionAnalysis& a, const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return IoError(dir.string(), "cannot create the output directory: " + ec.message());
  const StateThresholds pooled_states = a.pooled.fitted.value_or(a.pooled.hadar);
  std::string seg =
      "curve,angle,index,start_s,duration_s,amplitude_rad,amplitude_deg,offset_rad,"
      "start_value_rad,end_value_rad,direction,boundary,frequency_hz,state_fitted,state_hadar\n";
  for (const CurveTemplates& c : a.curves) {
    for (int axis = 0; axis < 3; ++axis) {
      const auto& ts = c.templates[axis];
      for (size_t i = 0; i < ts.size(); ++i) {
        const Template& t = ts[i];
        const double f = TemplateFrequencyHz(t, a.options.shape);
        seg += CsvField(c.name) + "," + kAngleNames[axis] + "," + std::to_string(i) + "," +
               FormatDouble(t.start_s) + "," + FormatDouble(t.duration_s) + "," +
               FormatDouble(t.amplitude) + "," + FormatDouble(RadToDeg(t.amplitude)) + "," +
               FormatDouble(t.offset) + "," + FormatDouble(t.start_value) + "," +
               FormatDouble(t.end_value) + "," + std::to_string(t.direction) + "," +
               (t.boundary ? "1" : "0") + "," + FormatDouble(f) + "," +
               std::string(MotionStateName(StateOf(f, pooled_states))) + "," +
               std::string(MotionStateName(StateOf(f, a.pooled.hadar))) + "\n";
      }
    }
  }
  std::string norm = "curve,angle,index";
  for (int k = 0; k < 21; ++k) norm += ",u" + std::to_string(k);
  norm += "\n";
  for (const auto& n : a.normalised) {
    norm += CsvField(a.curves[n.curve].name) + "," + kAngleNames[n.angle] + "," +
            std::to_string(n.index);
    for (double v : n.values) norm += "," + FormatDouble(v);
    norm += "\n";
  }
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "segments.csv", seg));
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "normalised_segments.csv", norm));
  HW_RETURN_IF_ERROR(WriteFileAtomic(dir / "summary.json", SummaryJson(a)));
  return Status::Ok();
}

}  // namespace headwarp::motion
