// libFuzzer target: any bytes as an audio file -> media::AudioReader::OpenMemory (FFmpeg's
// demuxers and decoders through a custom AVIO, the rate and channel checks, mono mixing,
// resampling to 16 kHz or the source rate; the first byte picks which), read to its end.
#include <vector>

#include "media/audio.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const double rate = (data[0] & 1) ? 16000.0 : 0.0;
  auto reader = media::AudioReader::OpenMemory(std::string(fuzz::Bytes(data + 1, size - 1)),
                                               "fuzz.audio", rate);
  fuzz::RequireNotInternal(reader);
  if (!reader.ok()) return 0;
  std::vector<float> out;
  for (int i = 0; i < 64; ++i) {
    out.clear();
    auto got = reader->Read(1 << 16, out);
    fuzz::RequireNotInternal(got);
    if (!got.ok() || *got == 0) break;
  }
  return 0;
}
