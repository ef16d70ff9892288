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
