#include "gpos/eval/classification.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gpos/testing/status_matchers.h"

namespace gpos::eval {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

TEST(ConfusionMatrixTest, CountsTrueAgainstPredicted) {
  GPOS_ASSERT_OK_AND_ASSIGN(ConfusionMatrix m,
                            ConfusionMatrix::Compute({0, 0, 1, 2, 2}, {0, 1, 1, 2, 0}, 3));
  EXPECT_EQ(m.num_classes(), 3);
  EXPECT_EQ(m.total(), 5);
  EXPECT_EQ(m.count(0, 0), 1);
  EXPECT_EQ(m.count(0, 1), 1);
  EXPECT_EQ(m.count(1, 1), 1);
  EXPECT_EQ(m.count(2, 2), 1);
  EXPECT_EQ(m.count(2, 0), 1);
  EXPECT_EQ(m.count(1, 0), 0);
  EXPECT_EQ(m.counts().size(), 9u);
}

// Hand-computed example, 4 classes, class 3 never appears.
//   true\pred  0  1  2
//   0          2  1  0
//   1          0  1  1
//   2          1  0  2
// F1: class 0 = 4/6, class 1 = 2/4, class 2 = 4/6, class 3 = 0 (absent, not in macro).
TEST(ClassificationTest, HandComputedF1Variants) {
  const std::vector<int> labels = {0, 0, 0, 1, 1, 2, 2, 2};
  const std::vector<int> predicted = {0, 0, 1, 1, 2, 2, 2, 0};
  GPOS_ASSERT_OK_AND_ASSIGN(ClassificationMetrics m, EvaluateClassification(labels, predicted, 4));
  ASSERT_EQ(m.per_class.size(), 4u);
  EXPECT_EQ(m.num_samples, 8);
  EXPECT_EQ(m.per_class[0].tp, 2);
  EXPECT_EQ(m.per_class[0].fp, 1);
  EXPECT_EQ(m.per_class[0].fn, 1);
  EXPECT_EQ(m.per_class[0].support, 3);
  EXPECT_DOUBLE_EQ(m.per_class[0].precision, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.per_class[0].recall, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.per_class[0].f1, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.per_class[1].f1, 0.5);
  EXPECT_DOUBLE_EQ(m.per_class[2].f1, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.per_class[3].f1, 0.0);
  EXPECT_EQ(m.per_class[3].support, 0);
  EXPECT_DOUBLE_EQ(m.accuracy, 5.0 / 8.0);
  EXPECT_DOUBLE_EQ(m.macro_f1, 11.0 / 18.0);
  EXPECT_DOUBLE_EQ(m.weighted_f1, 5.0 / 8.0);
  EXPECT_DOUBLE_EQ(m.micro_f1, m.accuracy);
}

// A class that is predicted but never true has F1 0 and does count in the macro mean.
TEST(ClassificationTest, PredictedOnlyClassCountsInMacroWithZeroF1) {
  GPOS_ASSERT_OK_AND_ASSIGN(ClassificationMetrics m, EvaluateClassification({0, 0}, {0, 1}, 2));
  EXPECT_DOUBLE_EQ(m.per_class[0].f1, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.per_class[1].f1, 0.0);
  EXPECT_DOUBLE_EQ(m.per_class[1].precision, 0.0);  // zero_division = 0
  EXPECT_DOUBLE_EQ(m.per_class[1].recall, 0.0);
  EXPECT_DOUBLE_EQ(m.macro_f1, 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.weighted_f1, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(m.accuracy, 0.5);
  EXPECT_DOUBLE_EQ(m.micro_f1, 0.5);
}

TEST(ClassificationTest, PerfectPredictionsGiveOne) {
  GPOS_ASSERT_OK_AND_ASSIGN(ClassificationMetrics m,
                            EvaluateClassification({2, 0, 1, 1}, {2, 0, 1, 1}, 3));
  EXPECT_DOUBLE_EQ(m.accuracy, 1.0);
  EXPECT_DOUBLE_EQ(m.macro_f1, 1.0);
  EXPECT_DOUBLE_EQ(m.weighted_f1, 1.0);
  EXPECT_DOUBLE_EQ(m.micro_f1, 1.0);
}

TEST(ClassificationTest, RejectsBadInput) {
  EXPECT_THAT(EvaluateClassification({0, 1}, {0}, 2),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("predictions has 1 entries but labels has 2")));
  EXPECT_THAT(EvaluateClassification({0, 3}, {0, 1}, 2),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("labels[1] = 3 is not a class index in [0, 2)")));
  EXPECT_THAT(EvaluateClassification({0, 1}, {-1, 1}, 2),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("predictions[0] = -1")));
  EXPECT_THAT(EvaluateClassification({}, {}, 0),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("num_classes must be >= 1")));
  EXPECT_THAT(EvaluateClassification({}, {}, 3),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("no samples")));
}

}  // namespace
}  // namespace gpos::eval
