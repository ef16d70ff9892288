// Corpus files: the list of (audio, motion) pairs a model is trained and evaluated on.
//
// corpus.json (paths relative to the corpus file; docs/model.md):
//   {
//     "format": "headwarp-corpus", "version": 1, "name": "shared",
//     "items": [
//       {"id": "beat2_scott", "audio": "../data/a.wav", "motion": "../data/a.npz",
//        "speaker": "scott", "split": "train",
//        "motion_options": {"lowpass": false}},            // optional, see below
//       ...
//     ]
//   }
// motion_options keys (motion::MotionReadOptions): format ("auto", "csv", "marker_csv",
// "bvh", "npz"), euler_order, angle_unit, column_prefix, head_joint, ref_joint,
// source_forward, declared_rate_hz, lowpass, lowpass_cutoff_hz. Unknown keys are errors.
//
// LoadCorpus parses and checks the file (ids unique, files readable); LoadClips then decodes
// every item: features::ExtractFromFile (100 Hz) and motion::ReadMotion (100 Hz), trims both
// to the shorter, and hashes both files (SHA-256) for the model's provenance.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/status.h"
#include "synth/features/extract.h"
#include "synth/model/template_model.h"
#include "synth/motion/motion_io.h"

namespace headwarp::model {

struct CorpusItem {
  std::string id;
  std::filesystem::path audio;   // resolved against the corpus file's directory
  std::filesystem::path motion;  // resolved
  std::string audio_as_written;  // as in the corpus file (for provenance)
  std::string motion_as_written;
  std::string speaker;
  std::string split = "train";
  motion::MotionReadOptions motion_options;
};

struct Corpus {
  std::filesystem::path path;
  std::string name;
  std::vector<CorpusItem> items;
};

Result<Corpus> LoadCorpus(const std::filesystem::path& path);
// `path` resolves relative item paths and names the file in messages.
Result<Corpus> ParseCorpus(std::string_view text, const std::filesystem::path& path);

struct LoadedClip {
  TrainingClip clip;
  ProvenanceItem provenance;
  std::string speaker;
  std::string split;
};

// Decodes every item (in parallel on `threads`; the result does not depend on it).
Result<std::vector<LoadedClip>> LoadClips(const Corpus& corpus,
                                          const features::FeatureOptions& feature_options,
                                          int threads = 1);

}  // namespace headwarp::model
