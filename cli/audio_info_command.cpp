// headwarp audio-info FILE: what an audio file holds (container, codec, rate, channels,
// sample format, exact sample count, duration), as text or JSON. Decodes the whole stream,
// so a file that cannot be decoded fails here (exit 2) rather than later in a pipeline.
#include <cstdio>
#include <string>

#include "cli/commands.h"
#include "media/audio.h"

namespace headwarp::cli {
namespace {

std::string JsonString(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    switch (c) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned char>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

Status RunAudioInfo(const std::string& path, bool json) {
  HW_ASSIGN_OR_RETURN(const media::AudioInfo info, media::ProbeAudio(path));
  if (json) {
    std::printf(
        "{\"path\": %s, \"container\": %s, \"codec\": %s, \"sample_format\": %s, "
        "\"sample_rate_hz\": %.17g, \"channels\": %d, \"bits_per_sample\": %d, "
        "\"samples\": %lld, \"duration_s\": %.17g}\n",
        JsonString(info.path).c_str(), JsonString(info.container).c_str(),
        JsonString(info.codec).c_str(), JsonString(info.sample_format).c_str(), info.source_rate_hz,
        info.channels, info.bits_per_sample, static_cast<long long>(info.source_samples),
        info.duration_s);
  } else {
    std::printf("path:            %s\n", info.path.c_str());
    std::printf("container:       %s\n", info.container.c_str());
    std::printf("codec:           %s\n", info.codec.c_str());
    std::printf("sample format:   %s\n", info.sample_format.c_str());
    std::printf("sample rate:     %g Hz\n", info.source_rate_hz);
    std::printf("channels:        %d\n", info.channels);
    if (info.bits_per_sample > 0) {
      std::printf("bits per sample: %d\n", info.bits_per_sample);
    } else {
      std::printf("bits per sample: - (lossy codec)\n");
    }
    std::printf("samples:         %lld (per channel)\n",
                static_cast<long long>(info.source_samples));
    std::printf("duration:        %.6f s\n", info.duration_s);
  }
  return Status::Ok();
}

}  // namespace

void AddAudioInfoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "audio-info", "Describe an audio file: container, codec, rate, channels, exact length");
  static std::string path;
  static bool json = false;
  cmd->add_option("FILE", path, "Audio (or video) file in any format FFmpeg reads")->required();
  cmd->add_flag("--json", json, "Print one JSON object instead of text");
  cmd->callback([] { SetAction([] { return RunAudioInfo(path, json); }); });
}

}  // namespace headwarp::cli
