#include "gpos/eval/keypoints2d.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "gpos/testing/status_matchers.h"

namespace gpos::eval {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

constexpr double kTol = 1e-12;

Keypoints2dInstance GoldenInstance() {
  Keypoints2dInstance in;
  in.gt_px = {{10, 10}, {20, 20}};
  in.pred_px = {{14, 10}, {20, 33}};             // errors 4 px and 13 px
  in.gt_box_px = Box2d::FromXywh(5, 5, 50, 30);  // max side 50
  return in;
}

// DATASETS.md §5.3 golden.
TEST(Keypoints2dTest, GoldenPckAucEpe) {
  GPOS_ASSERT_OK_AND_ASSIGN(Keypoints2dMetrics m, EvaluateKeypoints2d({GoldenInstance()}));
  EXPECT_NEAR(m.epe.mean_px, 8.5, kTol);
  EXPECT_EQ(m.epe.num_valid, 2);
  EXPECT_NEAR(m.pck.mean, 0.5, kTol);
  EXPECT_THAT(m.pck.per_keypoint, ElementsAre(1.0, 0.0));
  EXPECT_EQ(m.pck.num_valid_keypoints, 2);
  EXPECT_NEAR(m.auc, 0.7, kTol);
}

TEST(Keypoints2dTest, PckUsesStrictLessThan) {
  Keypoints2dInstance in = GoldenInstance();
  in.pred_px = {{20, 10}, {20, 20}};  // 10 px = exactly 0.2 * 50
  GPOS_ASSERT_OK_AND_ASSIGN(PckResult pck, PckAccuracy({in}, 0.2));
  EXPECT_THAT(pck.per_keypoint, ElementsAre(0.0, 1.0));
  GPOS_ASSERT_OK_AND_ASSIGN(PckResult looser, PckAccuracy({in}, 0.21));
  EXPECT_THAT(looser.per_keypoint, ElementsAre(1.0, 1.0));
}

// PCK is the mean of per-keypoint accuracies, not pooled over (n, k).
TEST(Keypoints2dTest, PckIsMeanOfPerKeypointAccuracies) {
  Keypoints2dInstance a;
  a.gt_px = {{0, 0}, {10, 0}};
  a.pred_px = {{1, 0}, {11, 0}};
  a.gt_box_px = Box2d::FromXywh(0, 0, 100, 100);
  Keypoints2dInstance b = a;
  b.pred_px = {{50, 0}, {10, 0}};
  b.gt_visible = {1.0, 0.0};  // keypoint 1 not labeled
  GPOS_ASSERT_OK_AND_ASSIGN(PckResult pck, PckAccuracy({a, b}, 0.2));
  EXPECT_THAT(pck.per_keypoint, ElementsAre(0.5, 1.0));
  EXPECT_NEAR(pck.mean, 0.75, kTol);  // pooled would be 2/3
  GPOS_ASSERT_OK_AND_ASSIGN(EpeResult epe, KeypointEpe({a, b}));
  EXPECT_EQ(epe.num_valid, 3);
  EXPECT_NEAR(epe.mean_px, (1.0 + 1.0 + 50.0) / 3.0, kTol);
}

TEST(Keypoints2dTest, FractionalVisibilityCountsAsLabeled) {
  Keypoints2dInstance in = GoldenInstance();
  in.gt_visible = {0.31, 0.0};
  GPOS_ASSERT_OK_AND_ASSIGN(Keypoints2dMetrics m, EvaluateKeypoints2d({in}));
  EXPECT_THAT(m.pck.per_keypoint, ElementsAre(1.0, -1.0));
  EXPECT_EQ(m.pck.num_valid_keypoints, 1);
  EXPECT_NEAR(m.pck.mean, 1.0, kTol);
  EXPECT_NEAR(m.epe.mean_px, 4.0, kTol);
  // 4/30 = 0.133 < i/20 for i >= 3: 17 of 20 thresholds.
  EXPECT_NEAR(m.auc, 17.0 / 20.0, kTol);
}

// An instance whose box has zero size is masked from PCK (mmpose _calc_distances) but still
// counts in EPE, which is not normalised.
TEST(Keypoints2dTest, ZeroSizeBoxMasksInstanceFromPck) {
  Keypoints2dInstance good = GoldenInstance();
  Keypoints2dInstance degenerate = GoldenInstance();
  degenerate.gt_box_px = Box2d::FromXywh(3, 3, 0, 0);
  degenerate.pred_px = degenerate.gt_px;
  GPOS_ASSERT_OK_AND_ASSIGN(PckResult pck, PckAccuracy({good, degenerate}));
  EXPECT_THAT(pck.per_keypoint, ElementsAre(1.0, 0.0));
  GPOS_ASSERT_OK_AND_ASSIGN(EpeResult epe, KeypointEpe({good, degenerate}));
  EXPECT_EQ(epe.num_valid, 4);
  EXPECT_NEAR(epe.mean_px, 17.0 / 4.0, kTol);
  GPOS_ASSERT_OK_AND_ASSIGN(PckResult only_degenerate, PckAccuracy({degenerate}));
  EXPECT_EQ(only_degenerate.num_valid_keypoints, 0);
  EXPECT_EQ(only_degenerate.mean, 0.0);
  EXPECT_THAT(only_degenerate.per_keypoint, ElementsAre(-1.0, -1.0));
}

TEST(Keypoints2dTest, NothingVisibleGivesZeroWithCounts) {
  Keypoints2dInstance in = GoldenInstance();
  in.gt_visible = {0.0, 0.0};
  GPOS_ASSERT_OK_AND_ASSIGN(Keypoints2dMetrics m, EvaluateKeypoints2d({in}));
  EXPECT_EQ(m.epe.num_valid, 0);
  EXPECT_EQ(m.epe.mean_px, 0.0);
  EXPECT_EQ(m.pck.num_valid_keypoints, 0);
  EXPECT_EQ(m.auc, 0.0);
}

TEST(Keypoints2dTest, AucThresholdCountAndNorm) {
  // One threshold (0) can never be beaten with a strict <.
  GPOS_ASSERT_OK_AND_ASSIGN(double auc1, PckAuc({GoldenInstance()}, 30.0, 1));
  EXPECT_EQ(auc1, 0.0);
  // Perfect predictions: every threshold but 0 hits, (n - 1) / n.
  Keypoints2dInstance perfect = GoldenInstance();
  perfect.pred_px = perfect.gt_px;
  GPOS_ASSERT_OK_AND_ASSIGN(double auc20, PckAuc({perfect}));
  EXPECT_NEAR(auc20, 19.0 / 20.0, kTol);
  GPOS_ASSERT_OK_AND_ASSIGN(PckResult fixed, PckAccuracyFixedNorm({GoldenInstance()}, 0.5, 30.0));
  EXPECT_THAT(fixed.per_keypoint, ElementsAre(1.0, 1.0));  // 13/30 < 0.5
}

TEST(Keypoints2dTest, RejectsBadInput) {
  Keypoints2dInstance in = GoldenInstance();
  EXPECT_THAT(PckAccuracy({}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("instances is empty")));

  Keypoints2dInstance short_pred = in;
  short_pred.pred_px.pop_back();
  EXPECT_THAT(KeypointEpe({in, short_pred}),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("instances[1].pred_px has 1 keypoints but gt_px has 2")));

  Keypoints2dInstance other_k = in;
  other_k.gt_px.push_back({0, 0});
  other_k.pred_px.push_back({0, 0});
  EXPECT_THAT(
      KeypointEpe({in, other_k}),
      StatusIs(StatusCode::kInvalidArgument,
               HasSubstr("instances[1].gt_px has 3 keypoints but instances[0].gt_px has 2")));

  Keypoints2dInstance nan_pred = in;
  nan_pred.pred_px[1].x() = std::nan("");
  EXPECT_THAT(
      PckAccuracy({nan_pred}),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("instances[0].pred_px[1] is not finite")));

  Keypoints2dInstance bad_vis = in;
  bad_vis.gt_visible = {1.0, -1.0};
  EXPECT_THAT(PckAccuracy({bad_vis}),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("instances[0].gt_visible[1] must be finite and >= 0")));
  bad_vis.gt_visible = {1.0};
  EXPECT_THAT(PckAccuracy({bad_vis}),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("gt_visible has 1 entries but gt_px has 2")));

  Keypoints2dInstance bad_box = in;
  bad_box.gt_box_px = {10, 10, 5, 20};
  EXPECT_THAT(PckAccuracy({bad_box}),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("instances[0].gt_box_px has negative size")));

  EXPECT_THAT(PckAccuracy({in}, 0.0),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("thr must be finite and > 0")));
  EXPECT_THAT(PckAuc({in}, 0.0),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("norm_px must be")));
  EXPECT_THAT(PckAuc({in}, 30.0, 0),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("num_thresholds must be >= 1")));
}

}  // namespace
}  // namespace gpos::eval
