#include "gpos/eval/stats.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "gpos/testing/status_matchers.h"

namespace gpos::eval {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

TEST(StatsTest, MeanOfSample) {
  GPOS_ASSERT_OK_AND_ASSIGN(double m, Mean({1.0, 2.0, 3.0, 6.0}));
  EXPECT_DOUBLE_EQ(m, 3.0);
}

TEST(StatsTest, MedianOddAndEven) {
  GPOS_ASSERT_OK_AND_ASSIGN(double odd, Median({5.0, 1.0, 3.0}));
  EXPECT_DOUBLE_EQ(odd, 3.0);
  GPOS_ASSERT_OK_AND_ASSIGN(double even, Median({4.0, 1.0, 3.0, 2.0}));
  EXPECT_DOUBLE_EQ(even, 2.5);
  GPOS_ASSERT_OK_AND_ASSIGN(double single, Median({7.0}));
  EXPECT_DOUBLE_EQ(single, 7.0);
}

// Values from np.percentile([1, 2, 3, 4], p) (linear method): virtual index (n-1)*p/100.
TEST(StatsTest, PercentileMatchesNumpyLinear) {
  const std::vector<double> x = {4.0, 1.0, 3.0, 2.0};
  GPOS_ASSERT_OK_AND_ASSIGN(double p0, Percentile(x, 0));
  EXPECT_DOUBLE_EQ(p0, 1.0);
  GPOS_ASSERT_OK_AND_ASSIGN(double p25, Percentile(x, 25));
  EXPECT_DOUBLE_EQ(p25, 1.75);  // index 0.75
  GPOS_ASSERT_OK_AND_ASSIGN(double p50, Percentile(x, 50));
  EXPECT_DOUBLE_EQ(p50, 2.5);
  GPOS_ASSERT_OK_AND_ASSIGN(double p90, Percentile(x, 90));
  EXPECT_DOUBLE_EQ(p90, 3.7);  // index 2.7
  GPOS_ASSERT_OK_AND_ASSIGN(double p100, Percentile(x, 100));
  EXPECT_DOUBLE_EQ(p100, 4.0);
}

TEST(StatsTest, PercentileOfSingleValueIsThatValue) {
  GPOS_ASSERT_OK_AND_ASSIGN(double p, Percentile({2.5}, 99));
  EXPECT_DOUBLE_EQ(p, 2.5);
}

TEST(StatsTest, P99OfHundredLatencies) {
  std::vector<double> latency_ms;
  for (int i = 1; i <= 100; ++i) latency_ms.push_back(i);
  // index 0.99 * 99 = 98.01 -> 99 + 0.01 * (100 - 99).
  GPOS_ASSERT_OK_AND_ASSIGN(double p99, Percentile(latency_ms, 99));
  EXPECT_NEAR(p99, 99.01, 1e-12);
}

TEST(StatsTest, RmseOfResidualsAndPairs) {
  GPOS_ASSERT_OK_AND_ASSIGN(double r, Rmse({3.0, -4.0}));
  EXPECT_DOUBLE_EQ(r, std::sqrt(12.5));
  GPOS_ASSERT_OK_AND_ASSIGN(double r2, Rmse({1.0, 2.0, 3.0}, {1.0, 0.0, 3.0}));
  EXPECT_DOUBLE_EQ(r2, std::sqrt(4.0 / 3.0));
}

TEST(StatsTest, SummarizeReportsAllFields) {
  std::vector<double> x;
  for (int i = 0; i <= 100; ++i) x.push_back(100 - i);  // 100..0, unsorted order
  GPOS_ASSERT_OK_AND_ASSIGN(Summary s, Summarize(x));
  EXPECT_EQ(s.count, 101u);
  EXPECT_DOUBLE_EQ(s.mean, 50.0);
  EXPECT_DOUBLE_EQ(s.min, 0.0);
  EXPECT_DOUBLE_EQ(s.max, 100.0);
  EXPECT_DOUBLE_EQ(s.p50, 50.0);
  EXPECT_DOUBLE_EQ(s.p95, 95.0);
  EXPECT_DOUBLE_EQ(s.p99, 99.0);
}

TEST(StatsTest, RejectsEmptyInput) {
  EXPECT_THAT(Mean({}), StatusIs(StatusCode::kInvalidArgument, HasSubstr("values is empty")));
  EXPECT_THAT(Median({}), StatusIs(StatusCode::kInvalidArgument, HasSubstr("values is empty")));
  EXPECT_THAT(Rmse(std::vector<double>{}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("residuals is empty")));
}

TEST(StatsTest, RejectsNonFiniteValues) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THAT(Percentile({1.0, nan}, 50),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("values[1] is not finite")));
  EXPECT_THAT(Summarize({std::numeric_limits<double>::infinity()}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("values[0] is not finite")));
}

TEST(StatsTest, RejectsPercentOutOfRange) {
  EXPECT_THAT(Percentile({1.0}, 101), StatusIs(StatusCode::kInvalidArgument,
                                               HasSubstr("percent must be in [0, 100], got 101")));
  EXPECT_THAT(Percentile({1.0}, -1), StatusIs(StatusCode::kInvalidArgument, HasSubstr("percent")));
}

TEST(StatsTest, RmseRejectsSizeMismatch) {
  EXPECT_THAT(Rmse({1.0, 2.0}, {1.0}),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("predictions has 2 entries but targets has 1")));
}

}  // namespace
}  // namespace gpos::eval
