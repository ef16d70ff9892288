// Systems: the one vocabulary for "whose head motion a stimulus shows".
//
// A system is a named source of a head rotation curve for a story. Its source is one of
//   template   the template-warping model (synth/model), synthesised from the speech;
//   framewise  the frame-wise GMM baseline (synth/baseline), synthesised from the speech;
//   natural    the story's own motion capture (study files may also say "mocap");
//   files      any other system's output, read from one motion file per story (a
//              researcher's own generator, a GENEA-style submission, ...).
// render-compare, the study kit and the evaluation all name systems through these functions,
// so "natural" is spelled once. The built-in systems are named by their source; a `files`
// system carries the researcher's name, which must be a valid id and no source name.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

#include "core/status.h"

namespace headwarp {

enum class SystemSource { kTemplate, kFramewise, kNatural, kFiles };

// "template", "framewise", "natural", "files".
std::string_view SourceName(SystemSource source);
// The inverse of SourceName; "mocap" is accepted for natural (the study file's spelling).
Result<SystemSource> ParseSource(std::string_view name);
// Template and framewise synthesise from a model file; natural and files read motion.
bool SynthesisesFromModel(SystemSource source);

// The name of the natural (motion-capture) system, which every evaluation compares against.
inline constexpr std::string_view kNaturalSystem = "natural";

// One system as the renderers take it.
struct System {
  std::string name;  // built-in: SourceName(source); files: the researcher's id
  SystemSource source = SystemSource::kTemplate;
  std::filesystem::path model;   // template / framewise: model file; empty: the shipped default
  std::filesystem::path motion;  // files: the motion file (natural: the story's mocap, per story)
};
// The built-in system of a source (template, framewise, natural).
System BuiltinSystem(SystemSource source);

// [A-Za-z0-9_-], 1..64 characters: a system, story or study id (it becomes part of file names).
bool IsValidId(std::string_view id);

// Ok when `name` can name a `files` system: a valid id that is not a source name.
Status CheckFilesSystemName(std::string_view name);

}  // namespace headwarp
