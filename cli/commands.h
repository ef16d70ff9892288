// The subcommands of `headwarp`. Each Add*Command registers one CLI11 subcommand whose
// callback parses its options, calls one library entry point and returns a Status; main()
// maps that Status to the exit code (cli/exit_codes.h) and prints its message.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

#include "core/status.h"

namespace headwarp::motion {
struct MotionReadOptions;
}  // namespace headwarp::motion

namespace headwarp::cli {

// Set by a subcommand's callback; main() reports it after parsing.
using CommandAction = std::function<Status()>;
void SetAction(CommandAction action);

// A check of a flag's value by the library function that interprets it, which does not know
// where the value came from. After parsing, when the flag was given, RunApp runs the check
// before the command's action; a failure is exit 2 naming the flag:
//   headwarp: error: invalid input: --tracker: unknown F0 tracker 'x'; use 'default' ...
// Returns `option`, so it chains like CLI11's own ->check().
CLI::Option* CheckFlag(CLI::Option* option, std::function<Status()> check);

void AddAudioInfoCommand(CLI::App& app);
// Speech features (synth/features, docs/features.md).
void AddFeaturesCommand(CLI::App& app);
// The template-warping model (synth/model): train, synth, evaluate.
void AddTrainCommand(CLI::App& app);
void AddSynthCommand(CLI::App& app);
void AddEvaluateCommand(CLI::App& app);
// Adapting a template model to one speaker (synth/model/adapt.h).
void AddAdaptCommand(CLI::App& app);
void AddRenderCommand(CLI::App& app);
void AddRenderCompareCommand(CLI::App& app);
// Perception study: `stimuli plan|render` and `analyze` (study/, docs/study.md).
void AddStimuliCommand(CLI::App& app);
void AddAnalyzeCommand(CLI::App& app);
// The render-compare options on any CLI11 app (the subcommand and the standalone executable).
void AddRenderCompareOptions(CLI::App& cmd);

void AddConvertMotionCommand(CLI::App& app);
void AddAnalyzeMotionCommand(CLI::App& app);
// The motion-import options (joints, rate, CSV Euler order, markers, low-pass) on a command;
// without `with_rate` the rate is the caller's (render-compare resamples to its own clock).
void AddMotionReadOptions(CLI::App& cmd, motion::MotionReadOptions& options, bool with_rate = true);

// The frame-wise baseline (synth/baseline, cli/framewise_command.cpp): train-framewise,
// evaluate-motion (one recording's natural and synthesised curves through the side-by-side
// measures of `evaluate`, synth/eval/systems.h).
void AddTrainFramewiseCommand(CLI::App& app);
void AddEvaluateMotionCommand(CLI::App& app);

}  // namespace headwarp::cli
