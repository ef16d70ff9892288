// Shared by the libFuzzer targets (tests/fuzz/, docs/reliability.md): a parser given any
// bytes returns a value or a Status. A crash, a sanitizer report, an escaping exception or a
// leak is a finding; so is a Status of kInternal, which the contract keeps for real bugs.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <unistd.h>

#include "core/status.h"

namespace headwarp::fuzz {

inline std::string_view Bytes(const uint8_t* data, size_t size) {
  return {reinterpret_cast<const char*>(data), size};
}

// Aborts (a libFuzzer finding, with the input saved) when `s` is an internal error.
inline void RequireNotInternal(const Status& s) {
  if (s.code() == StatusCode::kInternal) {
    std::fprintf(stderr, "internal error on fuzz input: %s\n", s.ToString().c_str());
    std::abort();
  }
}
template <typename T>
void RequireNotInternal(const Result<T>& r) {
  if (!r.ok()) RequireNotInternal(r.status());
}

// Opens `bytes` as audio (media::AudioReader::OpenMemory, passed in as `open` so this header
// needs no media) and reads it to its end, at most 64 blocks of 65,536 samples.
template <typename Open>
void DecodeAll(const Open& open) {
  auto reader = open();
  RequireNotInternal(reader);
  if (!reader.ok()) return;
  std::vector<float> out;
  for (int i = 0; i < 64; ++i) {
    out.clear();
    auto got = reader->Read(1 << 16, out);
    RequireNotInternal(got);
    if (!got.ok() || *got == 0) break;
  }
}

// A file holding the input, for the parsers whose public entry point takes a path (and reads
// files next to it): one per process under the temp dir, rewritten for each input.
inline std::filesystem::path InputFile(std::string_view bytes, const std::string& filename) {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() /
             ("headwarp-fuzz-" + std::to_string(static_cast<long long>(getpid())));
    std::filesystem::create_directories(d);
    return d;
  }();
  const auto path = dir / filename;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) std::abort();
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), f) != bytes.size()) std::abort();
  std::fclose(f);
  return path;
}

}  // namespace headwarp::fuzz
