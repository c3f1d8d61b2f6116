// gpos/testing/status_matchers.h: GoogleTest helpers for Status / StatusOr.
//   GPOS_ASSERT_OK(WriteRecording(...));
//   GPOS_ASSERT_OK_AND_ASSIGN(auto rec, Recording::Open(dir));
//   EXPECT_THAT(status, StatusIs(StatusCode::kInvalidArgument, HasSubstr("CV_16UC1")));
#pragma once

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "gpos/core/status.h"

#define GPOS_ASSERT_OK(expr)                                                 \
  do {                                                                       \
    const ::gpos::Status gpos_s_ = ::gpos::internal::GetStatus(expr);        \
    ASSERT_TRUE(gpos_s_.ok()) << gpos_s_.ToString();                         \
  } while (0)
#define GPOS_EXPECT_OK(expr)                                                 \
  do {                                                                       \
    const ::gpos::Status gpos_s_ = ::gpos::internal::GetStatus(expr);        \
    EXPECT_TRUE(gpos_s_.ok()) << gpos_s_.ToString();                         \
  } while (0)
#define GPOS_ASSERT_OK_AND_ASSIGN_IMPL(tmp, lhs, expr) \
  auto tmp = (expr);                                   \
  ASSERT_TRUE(tmp.ok()) << tmp.status().ToString();    \
  lhs = std::move(tmp).value()
#define GPOS_ASSERT_OK_AND_ASSIGN(lhs, expr) \
  GPOS_ASSERT_OK_AND_ASSIGN_IMPL(GPOS_CONCAT(gpos_tmp_, __LINE__), lhs, expr)

namespace gpos::testing {

MATCHER_P2(StatusIs, code, message_matcher, "") {
  const ::gpos::Status& s = ::gpos::internal::GetStatus(arg);
  *result_listener << "status is " << s.ToString();
  return s.code() == code &&
         ::testing::ExplainMatchResult(message_matcher, s.message(), result_listener);
}

// A fresh, empty directory under the system temp dir, removed when the object dies.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::string str() const { return path_.string(); }

 private:
  std::filesystem::path path_;
};

}  // namespace gpos::testing
