// gpos/core/status.h: error values that cannot be ignored.
//
// Status and StatusOr<T> follow abseil's names and canonical codes (Debian's absl Status is not
// [[nodiscard]]). Exceptions never cross gpos APIs: wrap third-party calls and convert with
// StatusFromCurrentException().
//
//   StatusOr<Recording> r = Recording::Open(dir);
//   if (!r.ok()) return r.status();
//   GPOS_ASSIGN_OR_RETURN(auto frame, reader.Read(i));
//   GPOS_RET_CHECK(depth.type() == CV_16UC1) << "depth must be CV_16UC1, got " << TypeName(depth);
#pragma once

#include <cassert>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <sstream>
#include <string>
#include <utility>

namespace gpos {

enum class StatusCode {
  kOk = 0,
  kCancelled = 1,
  kUnknown = 2,
  kInvalidArgument = 3,
  kDeadlineExceeded = 4,
  kNotFound = 5,
  kAlreadyExists = 6,
  kPermissionDenied = 7,
  kResourceExhausted = 8,
  kFailedPrecondition = 9,
  kAborted = 10,
  kOutOfRange = 11,
  kUnimplemented = 12,
  kInternal = 13,
  kUnavailable = 14,
  kDataLoss = 15,
  kUnauthenticated = 16,
};

const char* StatusCodeName(StatusCode code);

class [[nodiscard]] Status {
 public:
  Status() = default;
  Status(StatusCode code, std::string message) : code_(code), message_(std::move(message)) {}

  bool ok() const { return code_ == StatusCode::kOk; }
  StatusCode code() const { return code_; }
  const std::string& message() const { return message_; }
  // "INVALID_ARGUMENT: depth must be CV_16UC1, got CV_32FC1"
  std::string ToString() const;
  // Returns a copy with "context: " prepended to the message.
  Status WithContext(const std::string& context) const;
  void IgnoreError() const {}

 private:
  StatusCode code_ = StatusCode::kOk;
  std::string message_;
};

inline Status OkStatus() { return Status(); }
Status InvalidArgumentError(std::string msg);
Status NotFoundError(std::string msg);
Status FailedPreconditionError(std::string msg);
Status DeadlineExceededError(std::string msg);
Status UnavailableError(std::string msg);
Status DataLossError(std::string msg);
Status InternalError(std::string msg);
Status OutOfRangeError(std::string msg);
Status UnimplementedError(std::string msg);
Status AlreadyExistsError(std::string msg);
Status UnauthenticatedError(std::string msg);

// Converts the exception being handled (std, cv::Exception, c10::Error all derive from
// std::exception) into a Status with the given code. Call only inside a catch block.
Status StatusFromCurrentException(StatusCode code = StatusCode::kInternal);

template <typename T>
class [[nodiscard]] StatusOr {
 public:
  StatusOr(const Status& status) : status_(status) {  // NOLINT: implicit as in absl
    if (status_.ok()) status_ = InternalError("StatusOr constructed from an OK status");
  }
  StatusOr(T value) : value_(std::move(value)) {}  // NOLINT: implicit as in absl

  bool ok() const { return status_.ok(); }
  const Status& status() const { return status_; }
  T& value() & { CheckOk(); return *value_; }
  const T& value() const& { CheckOk(); return *value_; }
  T&& value() && { CheckOk(); return std::move(*value_); }
  T& operator*() & { return value(); }
  const T& operator*() const& { return value(); }
  T&& operator*() && { return std::move(*this).value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }

 private:
  void CheckOk() const {
    if (!status_.ok()) {
      std::fprintf(stderr, "StatusOr::value() on error: %s\n", status_.ToString().c_str());
      std::abort();
    }
  }
  Status status_;
  std::optional<T> value_;
};

namespace internal {
// Builds a Status message with operator<< (GPOS_RET_CHECK).
class StatusBuilder {
 public:
  StatusBuilder(StatusCode code, const char* file, int line, const char* condition)
      : code_(code) {
    stream_ << "check failed: " << condition << " (" << file << ":" << line << ") ";
  }
  template <typename V>
  StatusBuilder& operator<<(const V& v) {
    stream_ << v;
    return *this;
  }
  operator Status() const { return Status(code_, stream_.str()); }  // NOLINT
  template <typename T>
  operator StatusOr<T>() const {  // NOLINT
    return StatusOr<T>(Status(code_, stream_.str()));
  }

 private:
  StatusCode code_;
  std::ostringstream stream_;
};
inline const Status& GetStatus(const Status& s) { return s; }
template <typename T>
const Status& GetStatus(const StatusOr<T>& s) { return s.status(); }
}  // namespace internal

}  // namespace gpos

#define GPOS_CONCAT_INNER(a, b) a##b
#define GPOS_CONCAT(a, b) GPOS_CONCAT_INNER(a, b)

#define GPOS_RETURN_IF_ERROR(expr)                                  \
  do {                                                              \
    const ::gpos::Status gpos_status_ = ::gpos::internal::GetStatus(expr); \
    if (!gpos_status_.ok()) return gpos_status_;                    \
  } while (0)

#define GPOS_ASSIGN_OR_RETURN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                               \
  if (!tmp.ok()) return tmp.status();              \
  lhs = std::move(tmp).value()

#define GPOS_ASSIGN_OR_RETURN(lhs, expr) \
  GPOS_ASSIGN_OR_RETURN_IMPL(GPOS_CONCAT(gpos_statusor_, __LINE__), lhs, expr)

// Returns kInternal with a streamed message when cond is false:
//   GPOS_RET_CHECK(n > 0) << "need at least one frame";
#define GPOS_RET_CHECK(cond) \
  if (cond) {                \
  } else                     \
    return ::gpos::internal::StatusBuilder(::gpos::StatusCode::kInternal, __FILE__, __LINE__, #cond)

// Programmer errors only (aborts). GPOS_DCHECK compiles away in release builds.
#define GPOS_CHECK(cond)                                                              \
  do {                                                                                \
    if (!(cond)) {                                                                    \
      std::fprintf(stderr, "GPOS_CHECK failed: %s at %s:%d\n", #cond, __FILE__, __LINE__); \
      std::abort();                                                                   \
    }                                                                                 \
  } while (0)
#ifdef NDEBUG
#define GPOS_DCHECK(cond) \
  do {                    \
  } while (0)
#else
#define GPOS_DCHECK(cond) GPOS_CHECK(cond)
#endif
