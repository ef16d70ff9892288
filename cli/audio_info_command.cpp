// headwarp audio-info FILE: placeholder until media/ lands (issue 2).
#include "cli/commands.h"

namespace headwarp::cli {

void AddAudioInfoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("audio-info", "Describe an audio file");
  static std::string path;
  cmd->add_option("FILE", path, "Audio file")->required();
  cmd->callback([] { SetAction([] { return Unsupported(path, "audio-info is not built yet"); }); });
}

}  // namespace headwarp::cli
