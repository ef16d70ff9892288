// Cross-validation folds of a corpus: which clips every system is trained on and which
// held-out material it is scored on (headwarp evaluate --folds, docs/evaluation.md).
//
//   FoldKind::kClip     one fold per clip: train on every other clip (leave one clip out);
//   FoldKind::kSpeaker  one fold per speaker: train on the clips of every OTHER speaker, so no
//                       clip of the held-out speaker's style leaks into training (leave one
//                       speaker out). Speakers come from the corpus (CorpusItem::speaker).
// With an adaptation fraction f > 0 (or a length in seconds) the held-out clips of a fold (in
// corpus order) are cut in two by time: the first f of their frames (or seconds) are the
// adaptation sample (the speaker's
// "short sample of speech and motion", AdaptTemplateModel), the rest is what every system is
// scored on. With `adaptation_per_clip` the first f of EACH held-out clip is the sample and the
// rest of each clip is scored (a speaker whose first clip is unlike the others then adapts to
// all of them). The cut falls inside a clip when it must; a piece shorter than
// kMinPieceFrames goes to the other side, so no system is scored on, or adapted to, a
// fragment. Folds are in first-appearance order of their clip or speaker.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/status.h"
#include "synth/model/template_model.h"

namespace headwarp::model {

enum class FoldKind { kClip, kSpeaker };
std::string_view FoldKindName(FoldKind kind);  // "clip", "speaker"
Result<FoldKind> ParseFoldKind(std::string_view name);

inline constexpr int64_t kMinPieceFrames = 200;  // 2 s at 100 Hz

struct Fold {
  FoldKind kind = FoldKind::kClip;
  std::string name;                      // the held-out clip's id or the speaker
  std::vector<int> train;                // indices of the training clips
  std::vector<int> held_out;             // indices of the held-out clips
  std::vector<TrainingClip> adaptation;  // the first adaptation fraction of the held-out clips
  std::vector<TrainingClip> scored;      // the rest (all of them without adaptation)
  double adaptation_seconds = 0, scored_seconds = 0;
};

// `speakers` has one entry per clip (needed for kSpeaker, where every entry must be non-empty;
// ignored for kClip). adaptation_fraction in [0, 1); adaptation_seconds > 0 replaces it by a
// fixed length. Errors: fewer than 2 folds, a fold whose training set is empty, a missing
// speaker, a fold with nothing left to score, adaptation_per_clip with adaptation_seconds.
Result<std::vector<Fold>> MakeFolds(const std::vector<TrainingClip>& clips,
                                    const std::vector<std::string>& speakers, FoldKind kind,
                                    double adaptation_fraction = 0.0,
                                    double adaptation_seconds = 0.0,
                                    bool adaptation_per_clip = false);

// Frames [begin, end) of a clip (features and motion), re-timed to start at 0; the id gets
// the time span ("id[12.30-40.00 s]"). end is clamped to the clip's common length.
TrainingClip SliceClip(const TrainingClip& clip, int64_t begin, int64_t end);

}  // namespace headwarp::model
