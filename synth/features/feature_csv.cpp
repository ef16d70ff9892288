// WriteFeatureCsv / ReadFeatureCsv (declared in extract.h).
#include <cmath>
#include <string>

#include "core/csv.h"
#include "core/file_util.h"
#include "synth/features/extract.h"

namespace headwarp::features {
namespace {

struct Column {
  const char* name;
  std::vector<double> FeatureTrack::*field;
};

constexpr Column kColumns[] = {
    {"f0_hz", &FeatureTrack::f0_hz},
    {"voicing_prob", &FeatureTrack::voicing_prob},
    {"log_energy", &FeatureTrack::log_energy},
    {"d_log_energy", &FeatureTrack::d_log_energy},
    {"loudness", &FeatureTrack::loudness},
    {"log_energy_smooth", &FeatureTrack::log_energy_smooth},
    {"d_log_energy_smooth", &FeatureTrack::d_log_energy_smooth},
    {"loudness_smooth", &FeatureTrack::loudness_smooth},
    {"log_f0_interp", &FeatureTrack::log_f0_interp},
};

}  // namespace

Status WriteFeatureCsv(const std::filesystem::path& path, const FeatureTrack& track) {
  const size_t n = track.f0_hz.size();
  for (const Column& c : kColumns) {
    if ((track.*c.field).size() != n) {
      return Internal(std::string("feature track channel ") + c.name + " has " +
                      std::to_string((track.*c.field).size()) + " frames, f0_hz has " +
                      std::to_string(n));
    }
  }
  if (track.voiced.size() != n) return Internal("feature track channel voiced has wrong length");
  std::string text = "time_s";
  for (const Column& c : kColumns) text += std::string(",") + c.name;
  text += ",voiced\n";
  for (size_t i = 0; i < n; ++i) {
    text += FormatDouble(static_cast<double>(i) / track.rate_hz);
    for (const Column& c : kColumns) {
      text += ',';
      text += FormatDouble((track.*c.field)[i]);
    }
    text += track.voiced[i] ? ",1\n" : ",0\n";
  }
  return WriteFileAtomic(path, text);
}

Result<FeatureTrack> ReadFeatureCsv(const std::filesystem::path& path) {
  HW_ASSIGN_OR_RETURN(CsvTable table, ReadCsv(path));
  HW_ASSIGN_OR_RETURN(int time_col, table.RequireColumn("time_s"));
  HW_ASSIGN_OR_RETURN(int voiced_col, table.RequireColumn("voiced"));
  FeatureTrack track;
  const size_t n = table.rows.size();
  if (n >= 2) {
    HW_ASSIGN_OR_RETURN(double t0, table.Number(0, time_col));
    HW_ASSIGN_OR_RETURN(double t1, table.Number(1, time_col));
    if (!(t1 > t0)) {
      return InvalidInput(path.string(), "time_s does not increase between the first two rows",
                          "write the file with `headwarp features`");
    }
    track.rate_hz = std::round(1.0 / (t1 - t0) * 1e6) / 1e6;
  }
  for (const Column& c : kColumns) {
    HW_ASSIGN_OR_RETURN(int col, table.RequireColumn(c.name));
    std::vector<double>& v = track.*c.field;
    v.resize(n);
    for (size_t r = 0; r < n; ++r) {
      HW_ASSIGN_OR_RETURN(v[r], table.Number(r, col));
    }
  }
  track.voiced.resize(n);
  for (size_t r = 0; r < n; ++r) {
    HW_ASSIGN_OR_RETURN(double t, table.Number(r, time_col));
    const double expected = static_cast<double>(r) / track.rate_hz;
    if (std::abs(t - expected) > 1e-6) {
      return InvalidInput(path.string(),
                          "line " + std::to_string(table.line_numbers[r]) + ": time_s " +
                              std::to_string(t) + " is not frame " + std::to_string(r) + " of a " +
                              std::to_string(track.rate_hz) + " Hz track",
                          "frames must be consecutive from t = 0");
    }
    HW_ASSIGN_OR_RETURN(double v, table.Number(r, voiced_col));
    if (v != 0.0 && v != 1.0) {
      return InvalidInput(
          path.string(),
          "line " + std::to_string(table.line_numbers[r]) + ": voiced must be 0 or 1", "");
    }
    track.voiced[r] = v != 0.0 ? 1 : 0;
  }
  return track;
}

}  // namespace headwarp::features
