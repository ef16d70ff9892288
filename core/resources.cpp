#include "core/resources.h"

#include <cstdlib>
#include <system_error>

namespace headwarp {

namespace fs = std::filesystem;

fs::path CurrentExecutable() {
  std::error_code ec;
  fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path() : exe;
}

fs::path ResourceRoot() {
  if (const char* home = std::getenv("HEADWARP_HOME"); home != nullptr && *home != '\0') {
    return home;
  }
  const fs::path exe = CurrentExecutable();
  if (!exe.empty()) {
    const fs::path installed = (exe.parent_path() / ".." / "share" / "headwarp").lexically_normal();
    std::error_code ec;
    if (fs::is_directory(installed / "models", ec)) return installed;
  }
  return HEADWARP_SOURCE_ROOT;
}

fs::path DefaultModelPath(SystemSource source) {
  switch (source) {
    case SystemSource::kTemplate:
      return ResourceRoot() / "models" / "default.json";
    case SystemSource::kFramewise:
      return ResourceRoot() / "models" / "framewise.json";
    case SystemSource::kNatural:
    case SystemSource::kFiles:
      break;
  }
  return {};
}

fs::path DefaultScenePath() { return ResourceRoot() / "scenes" / "default.json"; }

}  // namespace headwarp
