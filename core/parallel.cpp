#include "core/parallel.h"

#include <algorithm>
#include <exception>
#include <new>
#include <stdexcept>
#include <string>
#include <vector>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

namespace headwarp {

Status ParallelFor(int64_t n, int threads, std::string_view what,
                   const std::function<Status(int64_t)>& body) {
  if (n <= 0) return Status::Ok();
  std::vector<Status> errors(static_cast<size_t>(n));
  const int workers = static_cast<int>(std::clamp<int64_t>(threads, 1, n));
  try {
    if (workers == 1) {
      for (int64_t i = 0; i < n; ++i) errors[i] = body(i);
    } else {
      tbb::task_arena arena(workers);
      arena.execute(
          [&] { tbb::parallel_for(int64_t{0}, n, [&](int64_t i) { errors[i] = body(i); }); });
    }
  } catch (const std::bad_alloc&) {
    return InvalidInput(what, "needs more memory than is available",
                        "check the sizes in the input; use a smaller one");
  } catch (const std::length_error& e) {
    return InvalidInput(what, std::string("asks for an impossible size (") + e.what() + ")",
                        "check the sizes in the input");
  } catch (const std::exception& e) {
    return Internal(std::string(what) + ": " + e.what());
  }
  for (const Status& s : errors) HW_RETURN_IF_ERROR(s);
  return Status::Ok();
}

}  // namespace headwarp
