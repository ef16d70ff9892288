// Exit codes of every headwarp executable: 0 ok, 1 usage, 2 bad input, 3 internal error;
// 130 / 143 after SIGINT / SIGTERM (128 + the signal, core/interrupt.h). docs/reliability.md.
#pragma once

#include "core/status.h"

namespace headwarp::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitUsage = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitInternal = 3;

inline int ExitCodeFor(const Status& s) {
  switch (s.code()) {
    case StatusCode::kOk:
      return kExitOk;
    case StatusCode::kInvalidInput:
    case StatusCode::kNotFound:
    case StatusCode::kUnsupported:
    case StatusCode::kIo:
      return kExitBadInput;
    case StatusCode::kInternal:
      return kExitInternal;
  }
  return kExitInternal;
}

}  // namespace headwarp::cli
