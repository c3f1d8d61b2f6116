#include "gpos/eval/keypoints3d.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "gpos/testing/status_matchers.h"

namespace gpos::eval {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kGoldenTol = 1e-6;  // goldens are printed with 6 decimals

// DATASETS.md §5.4 ground-truth tetrahedron.
std::vector<Vec3d> Tetrahedron() { return {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {0, 0, 3}}; }

double MeanError(const std::vector<Vec3d>& a, const std::vector<Vec3d>& b) {
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).norm();
  return sum / static_cast<double>(a.size());
}

StatusOr<double> PaError(const std::vector<Vec3d>& gt, const std::vector<Vec3d>& pred,
                         Alignment a) {
  Keypoints3dOptions o;
  o.alignment = a;
  GPOS_ASSIGN_OR_RETURN(Keypoints3dMetrics m, EvaluateKeypoints3d({{gt, pred, {}}}, o));
  return m.mpjpe_m;
}

TEST(Keypoints3dGoldenTest, RotatedScaledTranslatedAlignsToZero) {
  const std::vector<Vec3d> gt = Tetrahedron();
  const Eigen::Matrix3d rz90 = Eigen::AngleAxisd(M_PI / 2, Vec3d::UnitZ()).toRotationMatrix();
  std::vector<Vec3d> pred;
  for (const Vec3d& p : gt) pred.push_back(2.0 * rz90 * p + Vec3d(5, 5, 5));
  GPOS_ASSERT_OK_AND_ASSIGN(double freihand, PaError(gt, pred, Alignment::kFreiHand));
  EXPECT_NEAR(freihand, 0.0, 1e-7);  // FreiHAND gives ~4.7e-9 because of the 1e-8 eps
  GPOS_ASSERT_OK_AND_ASSIGN(double mmpose, PaError(gt, pred, Alignment::kMmposeProcrustes));
  EXPECT_NEAR(mmpose, 0.0, 1e-9);
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<Vec3d> aligned, AlignWithScaleFreiHand(gt, pred));
  for (size_t i = 0; i < gt.size(); ++i) EXPECT_LT((aligned[i] - gt[i]).norm(), 1e-7) << i;
}

TEST(Keypoints3dGoldenTest, MirroredHandFreiHandAllowsReflectionMmposeDoesNot) {
  const std::vector<Vec3d> gt = Tetrahedron();
  std::vector<Vec3d> pred = gt;
  for (Vec3d& p : pred) p.x() = -p.x();
  GPOS_ASSERT_OK_AND_ASSIGN(double freihand, PaError(gt, pred, Alignment::kFreiHand));
  EXPECT_NEAR(freihand, 0.000000, kGoldenTol);
  GPOS_ASSERT_OK_AND_ASSIGN(double mmpose, PaError(gt, pred, Alignment::kMmposeProcrustes));
  EXPECT_NEAR(mmpose, 0.550938, kGoldenTol);
}

TEST(Keypoints3dGoldenTest, AllZeroPredictionFreiHandGivesCentroidDistance) {
  const std::vector<Vec3d> gt = Tetrahedron();
  const std::vector<Vec3d> zeros(gt.size(), Vec3d::Zero());
  GPOS_ASSERT_OK_AND_ASSIGN(double freihand, PaError(gt, zeros, Alignment::kFreiHand));
  EXPECT_NEAR(freihand, 1.530501, kGoldenTol);
  const Vec3d centroid(0.25, 0.5, 0.75);
  double mean_dist = 0;
  for (const Vec3d& p : gt) mean_dist += (p - centroid).norm() / 4.0;
  EXPECT_NEAR(freihand, mean_dist, 1e-9);
  // mmpose divides by the prediction's zero variance: reported, not NaN.
  EXPECT_THAT(
      PaError(gt, zeros, Alignment::kMmposeProcrustes),
      StatusIs(StatusCode::kFailedPrecondition, HasSubstr("samples[0]: mmpose Procrustes")));
}

TEST(Keypoints3dGoldenTest, TwentyMillimetreErrorEpeAndAuc) {
  Keypoints3dSample s;
  s.gt_m = {{0.1, 0.2, 0.5}};
  s.pred_m = {{0.1, 0.2, 0.52}};
  GPOS_ASSERT_OK_AND_ASSIGN(Keypoints3dMetrics m, EvaluateKeypoints3d({s}));
  EXPECT_NEAR(m.mpjpe_m, 0.0200, 1e-12);
  EXPECT_NEAR(m.mpjpe_mm(), 20.0, 1e-9);
  EXPECT_NEAR(m.auc, 0.601010, kGoldenTol);  // 59.5 / 99, not 0.6
  EXPECT_NEAR(m.auc, 59.5 / 99.0, 1e-12);
  ASSERT_EQ(m.thresholds_m.size(), 100u);
  EXPECT_EQ(m.thresholds_m.front(), 0.0);
  EXPECT_EQ(m.thresholds_m.back(), 0.05);
  EXPECT_EQ(m.pck_curve[39], 0.0);  // t = 19.7 mm
  EXPECT_EQ(m.pck_curve[40], 1.0);  // t = 20.2 mm
}

TEST(Keypoints3dTest, PckUsesLessOrEqual) {
  Keypoints3dSample s;
  s.gt_m = {{0, 0, 0}};
  s.pred_m = {{0, 0, 0}};
  GPOS_ASSERT_OK_AND_ASSIGN(Keypoints3dMetrics m, EvaluateKeypoints3d({s}));
  EXPECT_EQ(m.pck_curve[0], 1.0);  // error 0 <= threshold 0
  EXPECT_NEAR(m.auc, 1.0, 1e-12);
}

// FreiHAND MPJPE is the mean of per-keypoint means; mmpose pools all (n, k).
TEST(Keypoints3dTest, PerKeypointMeanVersusPooled) {
  Keypoints3dSample a{{{0, 0, 0}, {1, 0, 0}}, {{0.01, 0, 0}, {1.03, 0, 0}}, {}};
  Keypoints3dSample b{{{0, 0, 0}, {1, 0, 0}}, {{0, 0.02, 0}, {5, 5, 5}}, {true, false}};
  GPOS_ASSERT_OK_AND_ASSIGN(Keypoints3dMetrics m, EvaluateKeypoints3d({a, b}));
  ASSERT_TRUE(m.per_keypoint_mean_m[0].has_value());
  EXPECT_NEAR(*m.per_keypoint_mean_m[0], 0.015, 1e-12);
  EXPECT_NEAR(*m.per_keypoint_mean_m[1], 0.03, 1e-12);
  EXPECT_NEAR(m.mpjpe_m, 0.0225, 1e-12);
  EXPECT_NEAR(m.pooled_mpjpe_m, 0.02, 1e-12);
  EXPECT_NEAR(m.median_epe_m, 0.0225, 1e-12);
  EXPECT_EQ(m.num_samples, 2);
  EXPECT_EQ(m.num_keypoints_evaluated, 2);
}

TEST(Keypoints3dTest, NeverVisibleKeypointIsSkipped) {
  Keypoints3dSample s{{{0, 0, 0}, {1, 0, 0}}, {{0.01, 0, 0}, {9, 9, 9}}, {true, false}};
  GPOS_ASSERT_OK_AND_ASSIGN(Keypoints3dMetrics m, EvaluateKeypoints3d({s}));
  EXPECT_FALSE(m.per_keypoint_mean_m[1].has_value());
  EXPECT_EQ(m.num_keypoints_evaluated, 1);
  EXPECT_NEAR(m.mpjpe_m, 0.01, 1e-12);
  s.visible = {false, false};
  EXPECT_THAT(EvaluateKeypoints3d({s}),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("no keypoint is visible")));
}

// Property sweep: for a similarity transform of noisy points without reflection, the two
// alignments agree; PA error does not change when the prediction is rotated, scaled, moved.
TEST(Keypoints3dTest, AlignmentsAgreeAndAreSimilarityInvariant) {
  std::mt19937 rng(7767517);
  std::normal_distribution<double> noise(0.0, 0.003);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  for (int trial = 0; trial < 20; ++trial) {
    const int k = 3 + trial;  // odd and even sizes
    std::vector<Vec3d> gt, pred;
    for (int i = 0; i < k; ++i) {
      gt.emplace_back(0.1 * uni(rng), 0.1 * uni(rng), 0.5 + 0.1 * uni(rng));
      pred.push_back(gt.back() + Vec3d(noise(rng), noise(rng), noise(rng)));
    }
    const Eigen::Matrix3d rot =
        Eigen::AngleAxisd(3.0 * uni(rng), Vec3d(uni(rng), uni(rng), uni(rng)).normalized())
            .toRotationMatrix();
    std::vector<Vec3d> moved;
    for (const Vec3d& p : pred) moved.push_back(1.7 * rot * p + Vec3d(0.3, -0.2, 1.0));

    GPOS_ASSERT_OK_AND_ASSIGN(auto fh, AlignWithScaleFreiHand(gt, pred));
    GPOS_ASSERT_OK_AND_ASSIGN(auto fh_moved, AlignWithScaleFreiHand(gt, moved));
    GPOS_ASSERT_OK_AND_ASSIGN(auto mm, AlignSimilarityMmpose(gt, moved));
    EXPECT_NEAR(MeanError(gt, fh), MeanError(gt, fh_moved), 1e-7) << "trial " << trial;
    EXPECT_NEAR(MeanError(gt, fh_moved), MeanError(gt, mm), 1e-7) << "trial " << trial;
    EXPECT_LE(MeanError(gt, fh), MeanError(gt, pred) + 1e-9) << "trial " << trial;
  }
}

TEST(Keypoints3dTest, EvaluateFreiHandReportsBothAndFormatsMillimetres) {
  const std::vector<Vec3d> gt = {{0, 0, 0.5}, {0.02, 0, 0.5}, {0, 0.04, 0.5}, {0, 0, 0.56}};
  std::vector<Vec3d> pred;
  for (const Vec3d& p : gt)
    pred.push_back(p + Vec3d(0.01, 0, 0));  // pure 10 mm shift; AUC = 79.5 / 99
  GPOS_ASSERT_OK_AND_ASSIGN(FreiHandResult r, EvaluateFreiHand({{gt, pred, {}}}));
  EXPECT_NEAR(r.unaligned.mpjpe_mm(), 10.0, 1e-9);
  EXPECT_NEAR(r.aligned.mpjpe_mm(), 0.0, 1e-4);
  EXPECT_EQ(r.aligned.alignment, Alignment::kFreiHand);
  EXPECT_EQ(FormatKeypoints3dReport(r.unaligned),
            "MPJPE 10.00 mm, median 10.00 mm, AUC(0-50 mm) 0.803, 1 samples");
  EXPECT_THAT(FormatKeypoints3dReport(r.aligned), HasSubstr("PA-MPJPE 0.00 mm"));
}

TEST(Keypoints3dTest, RejectsBadInput) {
  const std::vector<Vec3d> gt = Tetrahedron();
  std::vector<Vec3d> short_pred = gt;
  short_pred.pop_back();
  EXPECT_THAT(
      AlignWithScaleFreiHand(gt, short_pred),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("pred_m has 3 entries but gt_m has 4")));
  std::vector<Vec3d> nan_pred = gt;
  nan_pred[2].z() = std::nan("");
  EXPECT_THAT(
      EvaluateKeypoints3d({{gt, nan_pred, {}}}),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("samples[0]: pred_m[2] is not finite")));
  EXPECT_THAT(EvaluateKeypoints3d({}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("samples is empty")));
  EXPECT_THAT(EvaluateKeypoints3d({{gt, gt, {}}, {short_pred, short_pred, {}}}),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("samples[1].gt_m has 3 keypoints but samples[0].gt_m has 4")));
  EXPECT_THAT(
      EvaluateKeypoints3d({{gt, gt, {true}}}),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("samples[0].visible has 1 entries")));
  Keypoints3dOptions bad;
  bad.pck_max_m = 0.0;
  EXPECT_THAT(EvaluateKeypoints3d({{gt, gt, {}}}, bad),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("0 <= pck_min_m < pck_max_m")));
  bad = {};
  bad.pck_steps = 1;
  EXPECT_THAT(EvaluateKeypoints3d({{gt, gt, {}}}, bad),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("pck_steps must be >= 2")));
}

}  // namespace
}  // namespace gpos::eval
