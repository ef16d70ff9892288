// Input limits: the caps every parser and flag checks a count or size against before memory is
// reserved or a loop starts, and the parser-boundary guard that turns a stray exception into a
// Status naming the file (docs/reliability.md lists both).
//
// A cap is far above any real recording, scene or study and far below what would exhaust a
// workstation; a value over it is InvalidInput naming the field, the value and the cap:
//
//   HW_RETURN_IF_ERROR(CheckCap(path, "'Frames:'", frames, limits::kMaxMotionFrames));
//   -> "a.bvh: 'Frames:' is 99999999999; the limit is 100000000"
#pragma once

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

#include "core/status.h"

namespace headwarp {

namespace limits {

// Motion: 24 hours at 100 Hz after resampling; a sampling interval of at most one second
// (1 Hz) and at least one microsecond (1 MHz).
inline constexpr double kMaxMotionDurationS = 24 * 3600.0;
inline constexpr double kMaxFrameTimeS = 1.0;
inline constexpr double kMinFrameTimeS = 1e-6;
inline constexpr int64_t kMaxMotionFrames = 100'000'000;
inline constexpr int64_t kMaxBvhChannels = 10'000;

// Audio: sample rates FFmpeg's speech and music codecs use; 24 hours of speech.
inline constexpr int kMinAudioRateHz = 4000;
inline constexpr int kMaxAudioRateHz = 768000;
inline constexpr double kMaxAudioDurationS = 24 * 3600.0;
// Channels of an audio stream: FFmpeg's resampler mixes at most 64.
inline constexpr int kMaxAudioChannels = 64;

// Arrays in .npy / .npz files: one gibibyte of elements, 8 dimensions.
inline constexpr int64_t kMaxArrayElements = int64_t{1} << 27;
inline constexpr int kMaxArrayDims = 8;

// Images and rendering: 8 to 8192 pixels a side, 16.8 megapixels (4096 x 4096) a frame.
inline constexpr int kMinImageSidePx = 8;
inline constexpr int kMaxImageSidePx = 8192;
inline constexpr int64_t kMaxImagePixels = int64_t{4096} * 4096;
// Textures of a model: 16384 x 16384.
inline constexpr int64_t kMaxTexturePixels = int64_t{16384} * 16384;

// Scene geometry: camera and lights within 1e6 m of the origin; head rotations within
// 1000 radians (rotation vectors wrap every 2 pi, so this only rejects garbage).
inline constexpr double kMaxSceneCoordinateM = 1e6;
inline constexpr double kMaxRotationRad = 1000.0;

// Studies: participants, comparisons per participant, trials in one plan, bootstrap resamples.
inline constexpr int kMaxParticipants = 10'000;
inline constexpr int kMaxComparisonsPerParticipant = 1'000;
inline constexpr int64_t kMaxPlanTrials = 200'000;
inline constexpr int kMaxBootstrapSamples = 1'000'000;

}  // namespace limits

// InvalidInput "<file>: <field> is <value>; the limit is <cap>" unless value <= cap.
template <typename T, typename C>
Status CheckCap(std::string_view file, std::string_view field, T value, C cap,
                std::string_view fix = {}) {
  if (value <= static_cast<T>(cap)) return Status::Ok();
  auto text = [](auto v) {
    if constexpr (std::is_floating_point_v<decltype(v)>) {
      char buf[40];
      std::snprintf(buf, sizeof(buf), "%.9g", static_cast<double>(v));
      return std::string(buf);
    } else {
      return std::to_string(v);
    }
  };
  return InvalidInput(
      file, std::string(field) + " is " + text(value) + "; the limit is " + text(cap), fix);
}

// Runs `parse` (returning Status or Result<T>) and turns an exception that escapes it into
// InvalidInput naming `file`: the parser boundary of docs/reliability.md. Exhausted memory
// and length errors come from a size the input asked for; anything else from malformed input
// a library (nlohmann-json, tinygltf, FFmpeg wrappers) rejected by throwing.
template <typename F>
auto GuardParser(std::string_view file, F&& parse) -> decltype(parse()) {
  try {
    return parse();
  } catch (const std::bad_alloc&) {
    return InvalidInput(file, "asks for more memory than is available",
                        "check the counts and sizes in the file");
  } catch (const std::length_error& e) {
    return InvalidInput(file, std::string("a size in the file is too large (") + e.what() + ")",
                        "check the counts and sizes in the file");
  } catch (const std::exception& e) {
    return InvalidInput(file, std::string("cannot be read: ") + e.what());
  }
}

}  // namespace headwarp
