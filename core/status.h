// Status and Result<T>: how every library function in headwarp reports a problem.
//
// Input problems are values, never exceptions or exit(): a function that can fail returns
// Status (nothing else to return) or Result<T> (a T or the Status saying why not). A message
// names the file, says what is wrong and, where it can, what to do about it:
//
//   return InvalidInput(path, "WAV header is truncated (12 of 44 bytes)",
//                       "re-export the file or convert it with ffmpeg");
//
// The code decides the CLI's exit code (cli/exit_codes.h): kInvalidInput, kNotFound,
// kUnsupported and kIo are the user's to fix (exit 2); kInternal is ours (exit 3).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>

#include "core/check.h"

namespace headwarp {

enum class StatusCode {
  kOk = 0,
  kInvalidInput,  // the input exists but is malformed, inconsistent or out of range
  kNotFound,      // a file, key, joint, node ... that was asked for does not exist
  kUnsupported,   // valid input that this software does not handle (say what would be)
  kIo,            // reading or writing failed (permissions, full disk, ...)
  kInternal,      // a bug or an invariant broken inside headwarp
};

std::string_view StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;  // ok
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  static Status Ok() { return Status(); }
  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "invalid input: story.wav: ..." for logs and the CLI.
  std::string ToString() const;

  // Prefixes context, e.g. Status s = Decode(...); return s.WithContext("corpus item 3").
  Status WithContext(std::string_view context) const;

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

// Constructors that put the file first: "<file>: <problem>[; <fix>]". `file` may be empty
// when no file is involved.
Status InvalidInput(std::string_view file, std::string_view problem, std::string_view fix = {});
Status NotFound(std::string_view file, std::string_view problem, std::string_view fix = {});
Status Unsupported(std::string_view file, std::string_view problem, std::string_view fix = {});
Status IoError(std::string_view file, std::string_view problem, std::string_view fix = {});
Status Internal(std::string_view problem);

template <typename T>
class [[nodiscard]] Result {
 public:
  Result(T value) : value_(std::move(value)) {}         // NOLINT: implicit by design
  Result(Status status) : status_(std::move(status)) {  // NOLINT: implicit by design
    HW_CHECK(!status_.ok()) << "a Result<T> built from a Status must carry an error";
  }

  bool ok() const { return value_.has_value(); }
  const Status& status() const { return status_; }

  const T& value() const& {
    HW_CHECK(ok()) << status_.ToString();
    return *value_;
  }
  T& value() & {
    HW_CHECK(ok()) << status_.ToString();
    return *value_;
  }
  T&& value() && {
    HW_CHECK(ok()) << status_.ToString();
    return std::move(*value_);
  }
  const T& operator*() const& { return value(); }
  T& operator*() & { return value(); }
  const T* operator->() const { return &value(); }
  T* operator->() { return &value(); }

 private:
  std::optional<T> value_;
  Status status_;  // ok exactly when value_ holds a value
};

}  // namespace headwarp

#define HW_CONCAT_INNER_(a, b) a##b
#define HW_CONCAT_(a, b) HW_CONCAT_INNER_(a, b)

// Returns the Status from the enclosing function when `expr` is not ok.
#define HW_RETURN_IF_ERROR(expr)             \
  do {                                       \
    ::headwarp::Status hw_status_ = (expr);  \
    if (!hw_status_.ok()) return hw_status_; \
  } while (false)

// HW_ASSIGN_OR_RETURN(auto wave, DecodeAudio(path, 16000));
#define HW_ASSIGN_OR_RETURN(lhs, expr) \
  HW_ASSIGN_OR_RETURN_IMPL_(HW_CONCAT_(hw_result_, __LINE__), lhs, expr)
#define HW_ASSIGN_OR_RETURN_IMPL_(tmp, lhs, expr) \
  auto tmp = (expr);                              \
  if (!tmp.ok()) return tmp.status();             \
  lhs = std::move(tmp).value()
