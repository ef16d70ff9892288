// libFuzzer target: marker CSV and OptiTrack Motive exports -> ParseMotiveCsv and ParseMotion
// (per-frame Kabsch fits of three head and three body markers).
#include "synth/motion/motion_io.h"
#include "synth/motion/motive_csv.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string_view bytes = fuzz::Bytes(data, size);
  const std::vector<std::string> head = {"h1", "h2", "h3"}, body = {"b1", "b2", "b3"};
  std::vector<std::string> all = head;
  all.insert(all.end(), body.begin(), body.end());
  fuzz::RequireNotInternal(motion::ParseMotiveCsv(bytes, "fuzz.csv", all));
  motion::MotionReadOptions options;
  options.format = motion::MotionFormat::kMarkerCsv;
  options.head_markers = head;
  options.body_markers = body;
  fuzz::RequireNotInternal(motion::ParseMotion(bytes, "fuzz.csv", options));
  return 0;
}
