#include "core/system.h"

#include <cctype>

namespace headwarp {

std::string_view SourceName(SystemSource source) {
  switch (source) {
    case SystemSource::kTemplate:
      return "template";
    case SystemSource::kFramewise:
      return "framewise";
    case SystemSource::kNatural:
      return kNaturalSystem;
    case SystemSource::kFiles:
      return "files";
  }
  return "?";
}

Result<SystemSource> ParseSource(std::string_view name) {
  for (SystemSource s : {SystemSource::kTemplate, SystemSource::kFramewise, SystemSource::kNatural,
                         SystemSource::kFiles}) {
    if (name == SourceName(s)) return s;
  }
  if (name == "mocap") return SystemSource::kNatural;
  return InvalidInput({}, "unknown system source '" + std::string(name) + "'",
                      "use template, framewise, natural (or mocap) or files");
}

bool SynthesisesFromModel(SystemSource source) {
  return source == SystemSource::kTemplate || source == SystemSource::kFramewise;
}

System BuiltinSystem(SystemSource source) {
  System s;
  s.name = std::string(SourceName(source));
  s.source = source;
  return s;
}

bool IsValidId(std::string_view id) {
  if (id.empty() || id.size() > 64) return false;
  for (const char c : id) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return false;
  }
  return true;
}

Status CheckFilesSystemName(std::string_view name) {
  if (!IsValidId(name)) {
    return InvalidInput({}, "system name '" + std::string(name) + "' is not a valid id",
                        "use letters, digits, '_' and '-' only (at most 64)");
  }
  if (ParseSource(name).ok()) {
    return InvalidInput({}, "'" + std::string(name) + "' names a built-in system",
                        "give the system from a file another name, e.g. mysys");
  }
  return Status::Ok();
}

}  // namespace headwarp
