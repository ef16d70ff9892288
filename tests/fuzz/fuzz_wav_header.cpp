// libFuzzer target: WAV header fields. The input's first 16 bytes become the fmt chunk's
// fields (format tag, channels, sample rate, byte rate, block align, bits per sample) and the
// data chunk's declared size; the rest is the sample data. The file goes through
// media::AudioReader::OpenMemory (the rate and channel checks of docs/reliability.md) and is
// read to its end at 16 kHz.
#include <cstring>

#include "media/audio.h"
#include "tests/fuzz/fuzz_util.h"

using namespace headwarp;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 18) return 0;
  uint16_t tag, channels, align, bits;
  uint32_t rate, data_size;
  std::memcpy(&tag, data, 2);
  std::memcpy(&channels, data + 2, 2);
  std::memcpy(&rate, data + 4, 4);
  std::memcpy(&align, data + 8, 2);
  std::memcpy(&bits, data + 10, 2);
  std::memcpy(&data_size, data + 12, 4);
  const bool resample = data[16] & 1;
  const std::string_view payload = fuzz::Bytes(data + 17, size - 17);
  std::string b = "RIFF";
  auto u32 = [&](uint32_t v) { b.append(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { b.append(reinterpret_cast<const char*>(&v), 2); };
  u32(static_cast<uint32_t>(36 + payload.size()));
  b += "WAVEfmt ";
  u32(16);
  u16(tag);
  u16(channels);
  u32(rate);
  u32(rate * align);
  u16(align);
  u16(bits);
  b += "data";
  u32(data_size);
  b += payload;
  fuzz::DecodeAll([&] {
    return media::AudioReader::OpenMemory(std::move(b), "fuzz.wav", resample ? 16000.0 : 0.0);
  });
  return 0;
}
