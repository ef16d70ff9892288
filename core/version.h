// The release and the source revision this build was made from, for --version and for the
// provenance that model, synthesis and study files record.
#pragma once

namespace headwarp {

// CMake's project version, e.g. "0.4.0".
extern const char* const kVersion;
// `git describe --always --dirty --abbrev=12` when CMake configured the build, or "unknown"
// outside a git checkout. Defined in the generated version.cpp (core/version.cpp.in), so a
// new revision recompiles that one file rather than every file that reports it.
extern const char* const kGitRevision;

}  // namespace headwarp
