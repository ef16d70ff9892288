// Interrupts: what a command does when the user stops it with SIGINT (Ctrl-C) or SIGTERM.
//
// InstallInterruptHandlers() runs once in main(). Then, on the first signal:
//   - immediate mode (the default): every registered part file (`name.part`, see
//     RegisterPartFile) is removed and the process ends at once with exit status 128 + signal
//     (130 for SIGINT, 143 for SIGTERM);
//   - cooperative mode (SetInterruptCooperative(true), for the long commands render-compare
//     and stimuli render): InterruptRequested() becomes true, the command's loops stop at
//     their next frame and unwind (their writers remove their part files, finished files stay),
//     and the CLI exits with 128 + signal. A watchdog ends the process as in immediate mode
//     if it has not exited kInterruptGraceS seconds later, or at a second signal, so no
//     computation (not even one stuck inside a library) outlives an interrupt.
// A part file is never renamed onto its final name after an interrupt; SIGKILL cannot be
// caught and leaves at most part files, which the next run overwrites (docs/reliability.md).
#pragma once

#include <filesystem>

namespace headwarp {

inline constexpr int kInterruptGraceS = 10;

void InstallInterruptHandlers();
void SetInterruptCooperative(bool cooperative);

// True once SIGINT or SIGTERM arrived; InterruptSignal() is that signal (0 before).
bool InterruptRequested();
int InterruptSignal();
// 128 + InterruptSignal(): the exit status of an interrupted command.
int InterruptExitCode();

// Part files that an interrupt removes (AtomicFile and the MP4 writer register theirs between
// creating and renaming them). At most a few hundred at a time are tracked; beyond that a part
// file is removed only by its writer's destructor or overwritten by the next run.
void RegisterPartFile(const std::filesystem::path& part);
void UnregisterPartFile(const std::filesystem::path& part);

// For tests: behaves as if `signal` had arrived (cooperative mode only sets the flag).
void SimulateInterruptForTesting(int signal);
void ResetInterruptForTesting();

}  // namespace headwarp
