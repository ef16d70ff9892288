// A structural check of an MP4 file, without decoding: is it complete, and how long is it?
//
// Used by `headwarp stimuli render` to decide whether a video from an earlier run can be kept.
// Stages: walk the top-level ISO-BMFF boxes (32-bit sizes, 64-bit "largesize", size 0 = to the
// end of the file), require that they tile the file exactly (a truncated write fails here),
// that `ftyp` comes first and `moov` and `mdat` are present; then read the movie duration from
// `moov/mvhd` (version 0 or 1) and count the `trak` boxes. ISO/IEC 14496-12 §4.2, §8.2.2.
#pragma once

#include <filesystem>

#include "core/status.h"

namespace headwarp::study {

struct Mp4Info {
  double duration_s = 0;  // mvhd duration / timescale: the longest track
  int num_tracks = 0;
  bool faststart = false;  // moov before mdat (streams in a browser before it is all loaded)
};

// InvalidInput naming the file and the defect for anything but a complete MP4.
Result<Mp4Info> InspectMp4(const std::filesystem::path& path);

}  // namespace headwarp::study
