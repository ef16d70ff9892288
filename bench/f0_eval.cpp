// f0_eval: F0 accuracy of the feature extractor's trackers on FDA-UE (laryngograph reference).
//
//   f0_eval [--data DIR] [--tracker default|acf|all] [--f0-min-hz 50] [--f0-max-hz 500]
//           [--slack 1] [--external DIR] [--per-file out.csv]
//
// For every <name>.wav with a <name>.f0ref in DIR (default: $HEADWARP_DATA_DIR or
// ../shared/data, then f0_reference_fda_ue), runs features::ExtractFromFile with ONE fixed
// F0 range for all speakers, scores f0_hz against the reference (f0_scoring.h: 15 ms
// reference frames, +-1 frame slack, gross = > 20 %, VDE over all frames) and prints GPE,
// VDE and fine error (mean / s.d. in cents) per speaker (first two letters of the name) and
// overall. --external scores <name>.csv tracks (columns time_s, f0_hz at 100 Hz) from another
// tracker instead, e.g. Praat's, with exactly the same scoring.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "core/csv.h"
#include "core/file_util.h"
#include "core/log.h"
#include "synth/features/extract.h"
#include "synth/features/f0_scoring.h"

namespace fs = std::filesystem;
using namespace headwarp;
using namespace headwarp::features;

namespace {

fs::path DefaultDataDir() {
  const char* env = std::getenv("HEADWARP_DATA_DIR");
  fs::path base = env != nullptr && *env != '\0' ? fs::path(env) : fs::path("../shared/data");
  return base / "f0_reference_fda_ue";
}

Result<std::vector<double>> ReadExternal(const fs::path& path) {
  HW_ASSIGN_OR_RETURN(CsvTable table, ReadCsv(path));
  HW_ASSIGN_OR_RETURN(int col, table.RequireColumn("f0_hz"));
  std::vector<double> f0(table.rows.size());
  for (size_t r = 0; r < table.rows.size(); ++r) {
    HW_ASSIGN_OR_RETURN(f0[r], table.Number(r, col));
  }
  return f0;
}

void PrintRow(const std::string& tracker, const std::string& who, const F0Score& s) {
  std::printf(
      "%-10s %-8s %7lld %7lld  GPE %6.2f %%  VDE %6.2f %% (V->U %5.2f, U->V %5.2f)  "
      "fine %6.2f +- %6.2f cents\n",
      tracker.c_str(), who.c_str(), static_cast<long long>(s.frames),
      static_cast<long long>(s.both_voiced), s.gpe_percent(), s.vde_percent(),
      s.frames ? 100.0 * static_cast<double>(s.voiced_as_unvoiced) / static_cast<double>(s.frames)
               : 0.0,
      s.frames ? 100.0 * static_cast<double>(s.unvoiced_as_voiced) / static_cast<double>(s.frames)
               : 0.0,
      s.fine_mean_cents(), s.fine_sd_cents());
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"F0 accuracy (GPE, VDE, fine error) of the headwarp trackers on FDA-UE"};
  std::string data_dir = DefaultDataDir().string();
  std::string tracker_name = "all";
  std::string external_dir;
  std::string per_file_csv;
  std::string tracks_dir;
  FeatureOptions options;
  F0ScoreOptions score_options;
  app.add_option("--data", data_dir, "Folder with <name>.wav and <name>.f0ref");
  app.add_option("--tracker", tracker_name, "default, acf or all");
  app.add_option("--f0-min-hz", options.f0_min_hz, "Lower end of the one F0 range");
  app.add_option("--f0-max-hz", options.f0_max_hz, "Upper end of the one F0 range");
  app.add_option("--slack", score_options.slack_frames, "Alignment slack, reference frames");
  bool per_frame_slack = false;
  app.add_flag("--per-frame-slack", per_frame_slack,
               "Let each frame pick its own shift (lenient; for comparison only)");
  app.add_option("--external", external_dir, "Score <name>.csv tracks (time_s, f0_hz) instead");
  app.add_option("--per-file", per_file_csv, "Write per-file scores to this CSV");
  app.add_option("--write-tracks", tracks_dir,
                 "Write each file's track as DIR/<tracker>/<name>.csv (time_s, f0_hz)");
  // The default tracker's costs, for the sensitivity figures in docs/features.md.
  app.add_option("--window-s", options.nccf.window_s);
  app.add_option("--lag-weight", options.nccf.lag_weight);
  app.add_option("--frequency-weight", options.nccf.frequency_weight);
  app.add_option("--transition-cost", options.nccf.transition_cost);
  app.add_option("--voicing-bias", options.nccf.voicing_bias);
  app.add_option("--energy-weight", options.nccf.energy_weight);
  app.add_option("--energy-range-db", options.nccf.energy_range_db);
  app.add_option("--candidate-threshold", options.nccf.candidate_threshold);
  app.add_option("--min-candidate-nccf", options.nccf.min_candidate_nccf);
  app.add_option("--extend-frames", options.nccf.extend_frames);
  app.add_option("--transition-floor", options.nccf.transition_floor);
  app.add_option("--transition-change-db", options.nccf.transition_change_db);
  app.add_option("--extend-nccf", options.nccf.extend_nccf);
  app.add_option("--max-candidates", options.nccf.max_candidates);
  CLI11_PARSE(app, argc, argv);
  SetLogLevel(LogLevel::kWarning);
  if (per_frame_slack) score_options.slack = F0ScoreOptions::Slack::kPerFrame;

  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(data_dir, ec)) {
    if (entry.path().extension() == ".f0ref") names.push_back(entry.path().stem().string());
  }
  if (ec || names.empty()) {
    std::fprintf(stderr, "f0_eval: no .f0ref files in %s\n", data_dir.c_str());
    return 2;
  }
  std::sort(names.begin(), names.end());

  std::vector<std::string> trackers;
  if (!external_dir.empty()) {
    trackers = {"external"};
  } else if (tracker_name == "all") {
    trackers = {"default", "acf"};
  } else {
    trackers = {tracker_name};
  }
  std::string per_file =
      "tracker,file,frames,both_voiced,gpe_percent,vde_percent,fine_mean_cents\n";
  std::printf("%-10s %-8s %7s %7s\n", "tracker", "speaker", "frames", "voiced");
  for (const std::string& tracker : trackers) {
    FeatureOptions o = options;
    if (tracker != "external") {
      Result<PitchTracker> parsed = ParsePitchTracker(tracker);
      if (!parsed.ok()) {
        std::fprintf(stderr, "f0_eval: %s\n", parsed.status().ToString().c_str());
        return 1;
      }
      o.tracker = *parsed;
    }
    std::map<std::string, F0Score> by_speaker;
    F0Score total;
    double audio_s = 0.0, compute_s = 0.0;
    for (const std::string& name : names) {
      const fs::path dir(data_dir);
      Result<std::vector<double>> ref = ReadF0Reference(dir / (name + ".f0ref"));
      if (!ref.ok()) {
        std::fprintf(stderr, "f0_eval: %s\n", ref.status().ToString().c_str());
        return 2;
      }
      std::vector<double> f0;
      if (tracker == "external") {
        Result<std::vector<double>> ext = ReadExternal(fs::path(external_dir) / (name + ".csv"));
        if (!ext.ok()) {
          std::fprintf(stderr, "f0_eval: %s\n", ext.status().ToString().c_str());
          return 2;
        }
        f0 = std::move(*ext);
      } else {
        const auto start = std::chrono::steady_clock::now();
        Result<FeatureTrack> track = ExtractFromFile(dir / (name + ".wav"), o);
        compute_s +=
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (!track.ok()) {
          std::fprintf(stderr, "f0_eval: %s\n", track.status().ToString().c_str());
          return 2;
        }
        audio_s += track->duration_s();
        f0 = track->f0_hz;
        if (!tracks_dir.empty()) {
          std::string text = "time_s,f0_hz\n";
          for (size_t i = 0; i < f0.size(); ++i) {
            text += FormatDouble(static_cast<double>(i) / track->rate_hz) + "," +
                    FormatDouble(f0[i]) + "\n";
          }
          const Status st = WriteFileAtomic(fs::path(tracks_dir) / tracker / (name + ".csv"), text);
          if (!st.ok()) {
            std::fprintf(stderr, "f0_eval: %s\n", st.ToString().c_str());
            return 2;
          }
        }
      }
      const F0Score s = ScoreF0(*ref, f0, score_options);
      by_speaker[name.substr(0, 2)].Add(s);
      total.Add(s);
      per_file += tracker + "," + name + "," + std::to_string(s.frames) + "," +
                  std::to_string(s.both_voiced) + "," + FormatDouble(s.gpe_percent()) + "," +
                  FormatDouble(s.vde_percent()) + "," + FormatDouble(s.fine_mean_cents()) + "\n";
    }
    for (const auto& [speaker, s] : by_speaker) PrintRow(tracker, speaker, s);
    PrintRow(tracker, "all", total);
    if (tracker != "external") {
      std::printf("%-10s (decode + extract %.2f s for %.1f s of audio)\n", tracker.c_str(),
                  compute_s, audio_s);
    }
  }
  if (!per_file_csv.empty()) {
    const Status st = WriteFileAtomic(per_file_csv, per_file);
    if (!st.ok()) {
      std::fprintf(stderr, "f0_eval: %s\n", st.ToString().c_str());
      return 2;
    }
  }
  return 0;
}
