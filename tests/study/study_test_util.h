// Helpers for the study tests: a study folder with (empty) story files and a spec around it.
#pragma once

#include <filesystem>
#include <string>

#include "study/study_spec.h"
#include "tests/common/test_support.h"

namespace headwarp::study::testing {

// Writes `n` stories (dummy audio + mocap files; plans never decode them) into `dir` and
// returns the JSON array text for "stories", each with `segments` segments of 60 s.
inline std::string WriteStories(const std::filesystem::path& dir, int n, int segments) {
  std::string json = "[";
  for (int i = 0; i < n; ++i) {
    const std::string id = "s" + std::to_string(i);
    headwarp::testing::WriteText(dir / (id + ".wav"), "RIFF");
    headwarp::testing::WriteText(dir / (id + ".bvh"), "HIERARCHY");
    json += std::string(i ? "," : "") + "{\"id\":\"" + id + "\",\"audio\":\"" + id +
            ".wav\",\"mocap\":\"" + id + ".bvh\",\"duration_s\":" + std::to_string(60 * segments) +
            "}";
  }
  return json + "]";
}

inline const char* kThreeSystems =
    "[{\"id\":\"natural\",\"source\":\"mocap\",\"label\":\"Motion capture\"},"
    "{\"id\":\"template\",\"label\":\"Template\"},{\"id\":\"framewise\",\"label\":\"Frame-wise\"}]";

}  // namespace headwarp::study::testing
