#include "gpos/core/status.h"

#include <stdexcept>

#include "gpos/testing/status_matchers.h"

namespace gpos {
namespace {
using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

StatusOr<int> Half(int x) {
  if (x % 2) return InvalidArgumentError("odd: " + std::to_string(x));
  return x / 2;
}
StatusOr<int> Quarter(int x) {
  GPOS_ASSIGN_OR_RETURN(int h, Half(x));
  GPOS_ASSIGN_OR_RETURN(int q, Half(h));
  return q;
}
Status Positive(int x) {
  GPOS_RET_CHECK(x > 0) << "x=" << x;
  return OkStatus();
}

TEST(StatusTest, OkAndErrors) {
  EXPECT_TRUE(OkStatus().ok());
  Status s = DataLossError("sha256 mismatch");
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_EQ(s.ToString(), "DATA_LOSS: sha256 mismatch");
  EXPECT_EQ(s.WithContext("models/det.pt").message(), "models/det.pt: sha256 mismatch");
}

TEST(StatusTest, AssignOrReturnPropagates) {
  GPOS_ASSERT_OK_AND_ASSIGN(int q, Quarter(8));
  EXPECT_EQ(q, 2);
  EXPECT_THAT(Quarter(6), StatusIs(StatusCode::kInvalidArgument, HasSubstr("odd: 3")));
}

TEST(StatusTest, RetCheckNamesCondition) {
  GPOS_EXPECT_OK(Positive(1));
  EXPECT_THAT(Positive(-2), StatusIs(StatusCode::kInternal, HasSubstr("x > 0")));
  EXPECT_THAT(Positive(-2), StatusIs(StatusCode::kInternal, HasSubstr("x=-2")));
}

TEST(StatusTest, ExceptionBridge) {
  Status s;
  try {
    throw std::runtime_error("boom");
  } catch (...) {
    s = StatusFromCurrentException(StatusCode::kUnavailable);
  }
  EXPECT_THAT(s, StatusIs(StatusCode::kUnavailable, HasSubstr("boom")));
}

}  // namespace
}  // namespace gpos
