// HW_CHECK: invariants inside headwarp. A failed check is a bug, not bad input: it prints
// the condition, both sides for the comparison forms, the place and a message, then aborts.
// Input problems are reported through Status instead (core/status.h).
//
//   HW_CHECK(rate_hz > 0) << "rate of " << name;
//   HW_CHECK_EQ(a.rows(), b.rows());
#pragma once

#include <sstream>
#include <string>

namespace headwarp::internal {

class CheckFailure {
 public:
  CheckFailure(const char* file, int line, const std::string& what);
  [[noreturn]] ~CheckFailure();
  template <typename T>
  CheckFailure& operator<<(const T& v) {
    stream_ << v;
    return *this;
  }

 private:
  std::ostringstream stream_;
};

template <typename A, typename B>
std::string CheckOpMessage(const char* expr, const A& a, const B& b) {
  std::ostringstream s;
  s << expr << " (" << a << " vs " << b << ")";
  return s.str();
}

// Lets `HW_CHECK(x) << ...` be a statement whose stream part runs only on failure.
struct Voidify {
  void operator&(const CheckFailure&) {}
};

}  // namespace headwarp::internal

#define HW_CHECK(cond)                       \
  (cond) ? (void)0                           \
         : ::headwarp::internal::Voidify() & \
               ::headwarp::internal::CheckFailure(__FILE__, __LINE__, "check failed: " #cond)

#define HW_CHECK_OP_(a, b, op)                                                       \
  ((a)op(b))                                                                         \
      ? (void)0                                                                      \
      : ::headwarp::internal::Voidify() &                                            \
            ::headwarp::internal::CheckFailure(__FILE__, __LINE__,                   \
                                               ::headwarp::internal::CheckOpMessage( \
                                                   "check failed: " #a " " #op " " #b, (a), (b)))

#define HW_CHECK_EQ(a, b) HW_CHECK_OP_(a, b, ==)
#define HW_CHECK_NE(a, b) HW_CHECK_OP_(a, b, !=)
#define HW_CHECK_LT(a, b) HW_CHECK_OP_(a, b, <)
#define HW_CHECK_LE(a, b) HW_CHECK_OP_(a, b, <=)
#define HW_CHECK_GT(a, b) HW_CHECK_OP_(a, b, >)
#define HW_CHECK_GE(a, b) HW_CHECK_OP_(a, b, >=)
