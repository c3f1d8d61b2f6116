#include "gpos/eval/roc.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "gpos/testing/status_matchers.h"

namespace gpos::eval {
namespace {

using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

// Slow, obvious reference: P(s+ > s-) + 0.5 P(s+ == s-) over all pairs.
double PairwiseAuc(const std::vector<int>& labels, const std::vector<double>& scores) {
  double wins = 0;
  int64_t pairs = 0;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] != 1) continue;
    for (size_t j = 0; j < labels.size(); ++j) {
      if (labels[j] != 0) continue;
      ++pairs;
      if (scores[i] > scores[j]) wins += 1;
      if (scores[i] == scores[j]) wins += 0.5;
    }
  }
  return wins / static_cast<double>(pairs);
}

// DATASETS.md §5.2 golden (the sklearn example).
TEST(RocTest, GoldenSklearnExample) {
  const std::vector<int> labels = {0, 0, 1, 1};
  const std::vector<double> scores = {0.1, 0.4, 0.35, 0.8};
  GPOS_ASSERT_OK_AND_ASSIGN(RocCurve c, ComputeRocCurve(labels, scores));
  EXPECT_DOUBLE_EQ(c.auc, 0.75);
  EXPECT_EQ(c.num_positives, 2);
  EXPECT_EQ(c.num_negatives, 2);
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THAT(c.thresholds, ElementsAre(inf, 0.8, 0.4, 0.35, 0.1));
  EXPECT_THAT(c.fpr, ElementsAre(0.0, 0.0, 0.5, 0.5, 1.0));
  EXPECT_THAT(c.tpr, ElementsAre(0.0, 0.5, 0.5, 1.0, 1.0));
  GPOS_ASSERT_OK_AND_ASSIGN(double auc, RocAuc(labels, scores));
  EXPECT_DOUBLE_EQ(auc, 0.75);
}

TEST(RocTest, TiedScoresCountHalfAndFormOnePoint) {
  GPOS_ASSERT_OK_AND_ASSIGN(RocCurve all_tied, ComputeRocCurve({0, 1}, {0.5, 0.5}));
  EXPECT_DOUBLE_EQ(all_tied.auc, 0.5);
  EXPECT_EQ(all_tied.thresholds.size(), 2u);  // +inf and 0.5: the diagonal in one step
  // Positive 0.5 beats 0.2 and ties 0.5; positive 0.9 beats both: (1 + 0.5 + 2) / 4.
  GPOS_ASSERT_OK_AND_ASSIGN(double auc, RocAuc({0, 0, 1, 1}, {0.2, 0.5, 0.5, 0.9}));
  EXPECT_DOUBLE_EQ(auc, 0.875);
}

TEST(RocTest, PerfectAndInvertedRankings) {
  GPOS_ASSERT_OK_AND_ASSIGN(double perfect, RocAuc({0, 0, 1}, {0.1, 0.2, 0.3}));
  EXPECT_DOUBLE_EQ(perfect, 1.0);
  GPOS_ASSERT_OK_AND_ASSIGN(double inverted, RocAuc({1, 1, 0}, {0.1, 0.2, 0.3}));
  EXPECT_DOUBLE_EQ(inverted, 0.0);
}

// Reference vs optimized on seeded random data with many ties and odd sizes.
TEST(RocTest, MatchesPairwiseReferenceOnRandomData) {
  std::mt19937 rng(7767517);
  for (int trial = 0; trial < 50; ++trial) {
    const int n = 2 + trial * 3;
    std::vector<int> labels(n);
    std::vector<double> scores(n);
    for (int i = 0; i < n; ++i) {
      labels[i] = static_cast<int>(rng() % 2);
      scores[i] = static_cast<double>(rng() % 7) / 7.0;  // coarse: lots of ties
    }
    labels[0] = 0;
    labels[1] = 1;
    GPOS_ASSERT_OK_AND_ASSIGN(RocCurve c, ComputeRocCurve(labels, scores));
    EXPECT_NEAR(c.auc, PairwiseAuc(labels, scores), 1e-12) << "trial " << trial;
    EXPECT_DOUBLE_EQ(c.fpr.back(), 1.0);
    EXPECT_DOUBLE_EQ(c.tpr.back(), 1.0);
    for (size_t i = 1; i < c.thresholds.size(); ++i) {
      EXPECT_LT(c.thresholds[i], c.thresholds[i - 1]);
      EXPECT_GE(c.fpr[i], c.fpr[i - 1]);
      EXPECT_GE(c.tpr[i], c.tpr[i - 1]);
    }
  }
}

TEST(RocTest, UndefinedWithoutPositivesOrNegatives) {
  EXPECT_THAT(ComputeRocCurve({0, 0}, {0.1, 0.2}),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("no positives")));
  EXPECT_THAT(ComputeRocCurve({1, 1, 1}, {0.1, 0.2, 0.3}),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("no negatives")));
}

TEST(RocTest, RejectsBadInput) {
  EXPECT_THAT(
      ComputeRocCurve({0, 1, 1}, {0.1, 0.2, 0.3, 0.4}),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("scores has 4 entries but labels has 3")));
  EXPECT_THAT(
      ComputeRocCurve({0, 2}, {0.1, 0.2}),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("labels[1] = 2 is not a binary label")));
  EXPECT_THAT(ComputeRocCurve({0, 1}, {0.1, std::nan("")}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("scores[1] is not finite")));
  EXPECT_THAT(ComputeRocCurve({}, {}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("labels is empty")));
}

// Hand-computed one-vs-rest example:
//   class 0: positives score 0.7, 0.4 vs negatives 0.5, 0.1 -> 3/4
//   class 1: positive 0.3 vs 0.2, 0.5, 0.6 -> 1/3
//   class 2: positive 0.3 vs 0.1, 0.1, 0.2 -> 1
TEST(OneVsRestAucTest, HandComputedMacroAndWeighted) {
  const std::vector<int> labels = {0, 0, 1, 2};
  const std::vector<std::vector<double>> scores = {
      {0.7, 0.2, 0.1}, {0.4, 0.5, 0.1}, {0.5, 0.3, 0.2}, {0.1, 0.6, 0.3}};
  GPOS_ASSERT_OK_AND_ASSIGN(OneVsRestAuc r, ComputeOneVsRestAuc(labels, scores));
  ASSERT_EQ(r.per_class_auc.size(), 3u);
  EXPECT_DOUBLE_EQ(*r.per_class_auc[0], 0.75);
  EXPECT_DOUBLE_EQ(*r.per_class_auc[1], 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(*r.per_class_auc[2], 1.0);
  EXPECT_THAT(r.support, ElementsAre(2, 1, 1));
  EXPECT_EQ(r.num_included_classes, 3);
  EXPECT_DOUBLE_EQ(r.macro_auc, (0.75 + 1.0 / 3.0 + 1.0) / 3.0);
  EXPECT_DOUBLE_EQ(r.weighted_auc, (2 * 0.75 + 1.0 / 3.0 + 1.0) / 4.0);
}

TEST(OneVsRestAucTest, ClassWithoutPositivesIsExcluded) {
  const std::vector<int> labels = {0, 0, 1, 2};
  const std::vector<std::vector<double>> scores = {
      {0.7, 0.2, 0.1, 0.0}, {0.4, 0.5, 0.1, 0.0}, {0.5, 0.3, 0.2, 0.0}, {0.1, 0.6, 0.3, 0.0}};
  GPOS_ASSERT_OK_AND_ASSIGN(OneVsRestAuc r, ComputeOneVsRestAuc(labels, scores));
  EXPECT_FALSE(r.per_class_auc[3].has_value());
  EXPECT_EQ(r.num_included_classes, 3);
  EXPECT_DOUBLE_EQ(r.macro_auc, (0.75 + 1.0 / 3.0 + 1.0) / 3.0);
  EXPECT_DOUBLE_EQ(r.weighted_auc, (2 * 0.75 + 1.0 / 3.0 + 1.0) / 4.0);
}

TEST(OneVsRestAucTest, Errors) {
  EXPECT_THAT(ComputeOneVsRestAuc({0, 0}, {{0.1, 0.9}, {0.2, 0.8}}),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("single class")));
  EXPECT_THAT(ComputeOneVsRestAuc({0, 1}, {{0.1, 0.9}, {0.2}}),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("scores[1] has 1 class columns but scores[0] has 2")));
  EXPECT_THAT(ComputeOneVsRestAuc({0, 2}, {{0.1, 0.9}, {0.2, 0.8}}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("labels[1] = 2")));
  EXPECT_THAT(
      ComputeOneVsRestAuc({0, 1}, {{0.1, 0.9}}),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("scores has 1 entries but labels has 2")));
  EXPECT_THAT(ComputeOneVsRestAuc({0}, {{1.0}}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("at least 2 class columns")));
  EXPECT_THAT(ComputeOneVsRestAuc({0, 1}, {{0.1, 0.9}, {INFINITY, 0.8}}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("scores[1][0] is not finite")));
}

TEST(RatesAtThresholdTest, ScoreEqualToThresholdIsPositive) {
  GPOS_ASSERT_OK_AND_ASSIGN(BinaryRates r,
                            RatesAtThreshold({0, 0, 1, 1}, {0.1, 0.4, 0.35, 0.8}, 0.35));
  EXPECT_EQ(r.tp, 2);
  EXPECT_EQ(r.fn, 0);
  EXPECT_EQ(r.fp, 1);
  EXPECT_EQ(r.tn, 1);
  EXPECT_DOUBLE_EQ(*r.tpr, 1.0);
  EXPECT_DOUBLE_EQ(*r.tnr, 0.5);
  GPOS_ASSERT_OK_AND_ASSIGN(BinaryRates high,
                            RatesAtThreshold({0, 0, 1, 1}, {0.1, 0.4, 0.35, 0.8}, 0.5));
  EXPECT_DOUBLE_EQ(*high.tpr, 0.5);
  EXPECT_DOUBLE_EQ(*high.tnr, 1.0);
}

TEST(RatesAtThresholdTest, UndefinedRatesAreNullopt) {
  GPOS_ASSERT_OK_AND_ASSIGN(BinaryRates r, RatesAtThreshold({0, 0}, {0.1, 0.9}, 0.5));
  EXPECT_FALSE(r.tpr.has_value());
  ASSERT_TRUE(r.tnr.has_value());
  EXPECT_DOUBLE_EQ(*r.tnr, 0.5);
  EXPECT_THAT(RatesAtThreshold({0, 1}, {0.1, 0.9}, std::nan("")),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("threshold is NaN")));
}

TEST(WriteRocCsvTest, WritesHeaderAndPoints) {
  TempDir dir;
  GPOS_ASSERT_OK_AND_ASSIGN(RocCurve c, ComputeRocCurve({0, 0, 1, 1}, {0.1, 0.4, 0.35, 0.8}));
  const std::string path = dir.str() + "/roc.csv";
  GPOS_ASSERT_OK(WriteRocCsv(path, c));
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  EXPECT_EQ(text.str(),
            "threshold,fpr,tpr\n"
            "inf,0,0\n"
            "0.8,0,0.5\n"
            "0.4,0.5,0.5\n"
            "0.35,0.5,1\n"
            "0.1,1,1\n");
}

TEST(WriteRocCsvTest, ReportsUnwritablePath) {
  TempDir dir;
  GPOS_ASSERT_OK_AND_ASSIGN(RocCurve c, ComputeRocCurve({0, 1}, {0.1, 0.4}));
  EXPECT_THAT(WriteRocCsv(dir.str() + "/missing/roc.csv", c),
              StatusIs(StatusCode::kUnavailable, HasSubstr("cannot open for writing")));
  c.tpr.pop_back();
  EXPECT_THAT(WriteRocCsv(dir.str() + "/roc.csv", c),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("curve is inconsistent")));
}

}  // namespace
}  // namespace gpos::eval
