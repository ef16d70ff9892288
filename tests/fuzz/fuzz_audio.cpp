// libFuzzer target: any bytes as an audio file -> media::AudioReader::OpenMemory (FFmpeg's
// demuxers and decoders through a custom AVIO, the rate and channel checks, mono mixing,
// resampling to 16 kHz or the source rate; the first byte picks which), read to its end.
#include "media/audio.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const double rate = (data[0] & 1) ? 16000.0 : 0.0;
  fuzz::DecodeAll([&] {
    return media::AudioReader::OpenMemory(std::string(fuzz::Bytes(data + 1, size - 1)),
                                          "fuzz.audio", rate);
  });
  return 0;
}
