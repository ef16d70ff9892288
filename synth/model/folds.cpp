#include "synth/model/folds.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "core/csv.h"
#include "core/limits.h"
#include "core/log.h"

namespace headwarp::model {
namespace {

template <typename T>
std::vector<T> SliceVector(const std::vector<T>& v, int64_t begin, int64_t end) {
  if (v.empty()) return {};
  const auto n = static_cast<int64_t>(v.size());
  const int64_t b = std::clamp<int64_t>(begin, 0, n), e = std::clamp<int64_t>(end, b, n);
  return std::vector<T>(v.begin() + b, v.begin() + e);
}

int64_t CommonFrames(const TrainingClip& c) {
  return std::min<int64_t>(c.features.size(), c.motion.size());
}

}  // namespace

std::string_view FoldKindName(FoldKind kind) {
  return kind == FoldKind::kSpeaker ? "speaker" : "clip";
}

Result<FoldKind> ParseFoldKind(std::string_view name) {
  if (name == "clip") return FoldKind::kClip;
  if (name == "speaker") return FoldKind::kSpeaker;
  return InvalidInput("--folds", "unknown fold kind '" + std::string(name) + "'",
                      "use clip or speaker");
}

TrainingClip SliceClip(const TrainingClip& clip, int64_t begin, int64_t end) {
  end = std::min(end, CommonFrames(clip));
  TrainingClip out;
  const features::FeatureTrack& f = clip.features;
  features::FeatureTrack& g = out.features;
  g.rate_hz = f.rate_hz;
  g.f0_hz = SliceVector(f.f0_hz, begin, end);
  g.voicing_prob = SliceVector(f.voicing_prob, begin, end);
  g.log_energy = SliceVector(f.log_energy, begin, end);
  g.d_log_energy = SliceVector(f.d_log_energy, begin, end);
  g.loudness = SliceVector(f.loudness, begin, end);
  g.log_energy_smooth = SliceVector(f.log_energy_smooth, begin, end);
  g.d_log_energy_smooth = SliceVector(f.d_log_energy_smooth, begin, end);
  g.loudness_smooth = SliceVector(f.loudness_smooth, begin, end);
  g.log_f0_interp = SliceVector(f.log_f0_interp, begin, end);
  g.voiced = SliceVector(f.voiced, begin, end);
  out.motion.rate_hz = clip.motion.rate_hz;
  out.motion.r = SliceVector(clip.motion.r, begin, end);
  char span[64];
  std::snprintf(span, sizeof span, "[%.2f-%.2f s]", static_cast<double>(begin) / f.rate_hz,
                static_cast<double>(end) / f.rate_hz);
  out.id = clip.id + span;
  return out;
}

Result<std::vector<Fold>> MakeFolds(const std::vector<TrainingClip>& clips,
                                    const std::vector<std::string>& speakers, FoldKind kind,
                                    double adaptation_fraction, double adaptation_seconds,
                                    bool adaptation_per_clip) {
  if (!(adaptation_seconds >= 0.0 && adaptation_seconds <= limits::kMaxMotionDurationS)) {
    return InvalidInput("--adapt-seconds", FormatDouble(adaptation_seconds) + " s is out of range",
                        "give 0 (use --adapt-fraction) or seconds up to " +
                            FormatDouble(limits::kMaxMotionDurationS) + " (24 h)");
  }
  if (adaptation_per_clip && adaptation_seconds > 0) {
    return InvalidInput("--adapt-per-clip", "cuts a fraction of each clip, not seconds",
                        "use it with --adapt-fraction");
  }
  if (!(adaptation_fraction >= 0.0 && adaptation_fraction < 1.0)) {
    return InvalidInput("--adapt-fraction",
                        "must be in [0, 1), got " + FormatDouble(adaptation_fraction));
  }
  std::vector<std::string> group(clips.size());
  for (size_t c = 0; c < clips.size(); ++c) {
    if (kind == FoldKind::kClip) {
      group[c] = clips[c].id;
      continue;
    }
    if (c >= speakers.size() || speakers[c].empty()) {
      return InvalidInput(clips[c].id, "has no speaker, which --folds speaker needs",
                          "give every corpus item a \"speaker\"");
    }
    group[c] = speakers[c];
  }
  std::vector<Fold> folds;
  for (size_t c = 0; c < clips.size(); ++c) {
    auto it =
        std::find_if(folds.begin(), folds.end(), [&](const Fold& f) { return f.name == group[c]; });
    if (it == folds.end()) {
      folds.push_back(Fold{});
      folds.back().kind = kind;
      folds.back().name = group[c];
      it = folds.end() - 1;
    }
    it->held_out.push_back(static_cast<int>(c));
  }
  if (folds.size() < 2) {
    return InvalidInput("", "leave one " + std::string(FoldKindName(kind)) +
                                " out needs at least 2 " + std::string(FoldKindName(kind)) +
                                "s, got " + std::to_string(folds.size()));
  }
  std::vector<Fold> kept;
  for (Fold& f : folds) {
    for (size_t c = 0; c < clips.size(); ++c) {
      if (group[c] != f.name) f.train.push_back(static_cast<int>(c));
    }
    int64_t total = 0;
    for (int c : f.held_out) total += CommonFrames(clips[static_cast<size_t>(c)]);
    const double rate = clips[static_cast<size_t>(f.held_out.front())].features.rate_hz;
    // In frames, compared in double before the conversion: a sample longer than the held-out
    // material takes all of it.
    const double cut_frames = adaptation_seconds > 0
                                  ? std::round(adaptation_seconds * rate)
                                  : std::floor(adaptation_fraction * static_cast<double>(total));
    const int64_t cut =
        !(cut_frames < static_cast<double>(total)) ? total : static_cast<int64_t>(cut_frames);
    int64_t start = 0;  // frames of the held-out clips before this one
    for (int c : f.held_out) {
      const TrainingClip& clip = clips[static_cast<size_t>(c)];
      const int64_t n = CommonFrames(clip);
      int64_t local =
          adaptation_per_clip
              ? static_cast<int64_t>(std::floor(adaptation_fraction * static_cast<double>(n)))
              : std::clamp<int64_t>(cut - start, 0, n);
      if (local < kMinPieceFrames) local = 0;
      if (n - local < kMinPieceFrames) local = n;
      if (local > 0) f.adaptation.push_back(local == n ? clip : SliceClip(clip, 0, local));
      if (local < n) f.scored.push_back(local == 0 ? clip : SliceClip(clip, local, n));
      start += n;
    }
    if (f.scored.empty() && adaptation_seconds > 0) {
      // A fixed-length sample longer than a speaker's recording: that speaker is not scored.
      LogWarning(f.name + ": " + FormatDouble(static_cast<double>(total) / rate) +
                 " s held out, not more than the " + FormatDouble(adaptation_seconds) +
                 " s adaptation sample; fold left out");
      continue;
    }
    if (f.scored.empty()) {
      return InvalidInput(f.name, "nothing left to score after the adaptation sample",
                          "use a smaller --adapt-fraction or --adapt-seconds");
    }
    for (const TrainingClip& a : f.adaptation) f.adaptation_seconds += a.features.duration_s();
    for (const TrainingClip& s : f.scored) f.scored_seconds += s.features.duration_s();
    kept.push_back(std::move(f));
  }
  if (kept.size() < 2) return InvalidInput("", "fewer than 2 folds left to score");
  return kept;
}

}  // namespace headwarp::model
