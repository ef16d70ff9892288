#include "core/status.h"

#include <cstdio>
#include <cstdlib>

namespace headwarp {

std::string_view StatusCodeName(StatusCode code) {
  switch (code) {
    case StatusCode::kOk:
      return "ok";
    case StatusCode::kInvalidInput:
      return "invalid input";
    case StatusCode::kNotFound:
      return "not found";
    case StatusCode::kUnsupported:
      return "unsupported";
    case StatusCode::kIo:
      return "I/O error";
    case StatusCode::kInternal:
      return "internal error";
  }
  return "unknown";
}

std::string Status::ToString() const {
  if (ok()) return "ok";
  std::string s(StatusCodeName(code_));
  s += ": ";
  s += message_;
  return s;
}

Status Status::WithContext(std::string_view context) const {
  if (ok()) return *this;
  std::string m(context);
  m += ": ";
  m += message_;
  return Status(code_, std::move(m));
}

namespace {
Status Make(StatusCode code, std::string_view file, std::string_view problem,
            std::string_view fix) {
  std::string m;
  if (!file.empty()) {
    m += file;
    m += ": ";
  }
  m += problem;
  if (!fix.empty()) {
    m += "; ";
    m += fix;
  }
  return Status(code, std::move(m));
}
}  // namespace

Status InvalidInput(std::string_view file, std::string_view problem, std::string_view fix) {
  return Make(StatusCode::kInvalidInput, file, problem, fix);
}
Status NotFound(std::string_view file, std::string_view problem, std::string_view fix) {
  return Make(StatusCode::kNotFound, file, problem, fix);
}
Status Unsupported(std::string_view file, std::string_view problem, std::string_view fix) {
  return Make(StatusCode::kUnsupported, file, problem, fix);
}
Status IoError(std::string_view file, std::string_view problem, std::string_view fix) {
  return Make(StatusCode::kIo, file, problem, fix);
}
Status Internal(std::string_view problem) { return Make(StatusCode::kInternal, {}, problem, {}); }

namespace internal {

CheckFailure::CheckFailure(const char* file, int line, const std::string& what) {
  stream_ << file << ":" << line << ": " << what << " ";
}

CheckFailure::~CheckFailure() {
  std::fprintf(stderr, "%s\n", stream_.str().c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace internal
}  // namespace headwarp
