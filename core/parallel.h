// ParallelFor: body(i) for every i in [0, n) on TBB, in a task arena of at most `threads`
// workers (1: in the caller's thread, in index order). Each index writes only its own result
// slot, so results never depend on the thread count or the schedule.
//
// Errors are values: the Status of the lowest failing index is returned (the others are still
// run). An exception thrown by `body` -- std::bad_alloc or std::length_error from a size that
// hostile input made absurd -- propagates out of tbb::parallel_for to this caller and comes
// back as a Status (InvalidInput for allocation failures, naming `what`; Internal for
// anything else), never as a crashed process.
//
//   std::vector<Fit> fits(n);
//   HW_RETURN_IF_ERROR(ParallelFor(n, threads, "corpus.json", [&](int64_t i) -> Status {
//     HW_ASSIGN_OR_RETURN(fits[i], FitOne(i));
//     return Status::Ok();
//   }));
#pragma once

#include <cstdint>
#include <functional>
#include <string_view>

#include "core/status.h"

namespace headwarp {

Status ParallelFor(int64_t n, int threads, std::string_view what,
                   const std::function<Status(int64_t)>& body);

}  // namespace headwarp
