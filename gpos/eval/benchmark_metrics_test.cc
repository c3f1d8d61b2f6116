#include "gpos/eval/benchmark_metrics.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "gpos/testing/status_matchers.h"

namespace gpos::eval {
namespace {

using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::HasSubstr;

BenchmarkRecord Okay(double score, std::optional<Vec2d> px, std::optional<Vec2d> truth) {
  BenchmarkRecord r;
  r.okay = true;
  r.any_hand_detected = true;
  r.score = score;
  r.ring_px = px;
  r.truth_px = truth;
  return r;
}
BenchmarkRecord NonOkay(double score, bool detected = true) {
  BenchmarkRecord r;
  r.okay = false;
  r.any_hand_detected = detected;
  r.score = score;
  return r;
}

TEST(BenchmarkMetricsTest, HandComputedSet) {
  std::vector<BenchmarkRecord> recs = {
      Okay(0.9, Vec2d(10, 10), Vec2d(13, 14)),  // found, error 5 px
      Okay(0.6, Vec2d(0, 0), Vec2d(0, 0)),      // found, error 0
      Okay(0.4, Vec2d(0, 0), Vec2d(100, 0)),    // missed: not in the RMSE
      NonOkay(0.1), NonOkay(0.7), NonOkay(0.2, /*detected=*/false), NonOkay(0.3)};
  GPOS_ASSERT_OK_AND_ASSIGN(BenchmarkMetrics m, ComputeBenchmarkMetrics(recs, 0.5));
  EXPECT_EQ(m.n_frames, 7);
  EXPECT_EQ(m.n_okay, 3);
  EXPECT_EQ(m.n_non_okay, 4);
  EXPECT_DOUBLE_EQ(*m.det_rate, 6.0 / 7.0);
  EXPECT_DOUBLE_EQ(*m.tp_rate, 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(*m.tn_rate, 3.0 / 4.0);
  EXPECT_EQ(m.n_okay_localized, 2);
  EXPECT_NEAR(*m.rmse_px, std::sqrt((25.0 + 0.0) / 2.0), 1e-12);
  EXPECT_NEAR(*m.ring_error_median_px, 2.5, 1e-12);
  // AUC by pairs: positives {.9, .6, .4} vs negatives {.1, .7, .2, .3}: .9 beats 4, .6 beats 3,
  // .4 beats 3 -> 10 / 12.
  EXPECT_NEAR(*m.auc, 10.0 / 12.0, 1e-12);
  EXPECT_FALSE(m.target_error_median_mm.has_value());
  EXPECT_EQ(m.miss_not_detected, 1);  // the missed okay frame's hand was not marked detected
  const Json j = m.ToJson();
  EXPECT_EQ(j["misses"]["not_detected"].get<int>(), 1);
  for (const char* k : {"det_rate", "tp_rate", "tn_rate", "rmse_px", "n_okay_localized", "auc",
                        "target_error_median_mm", "target_error_p95_mm"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_TRUE(j["target_error_median_mm"].is_null());
}

TEST(BenchmarkMetricsTest, TargetErrorOverFoundOkayFramesWithTruth) {
  std::vector<BenchmarkRecord> recs;
  for (int i = 0; i < 21; ++i) {
    BenchmarkRecord r = Okay(0.8, Vec2d(0, 0), Vec2d(0, 0));
    r.truth_target_mm = Vec3d(100, 200, 300);
    r.target_mm = Vec3d(100 + i, 200, 300);  // errors 0..20 mm
    recs.push_back(r);
  }
  BenchmarkRecord no_target = Okay(0.8, Vec2d(0, 0), Vec2d(0, 0));
  no_target.truth_target_mm = Vec3d(0, 0, 0);
  recs.push_back(no_target);
  BenchmarkRecord missed = Okay(0.2, Vec2d(0, 0), Vec2d(0, 0));  // not found: not counted at all
  missed.truth_target_mm = Vec3d(0, 0, 0);
  missed.target_mm = Vec3d(1000, 0, 0);
  recs.push_back(missed);
  GPOS_ASSERT_OK_AND_ASSIGN(BenchmarkMetrics m, ComputeBenchmarkMetrics(recs));
  EXPECT_EQ(m.n_target_evaluated, 21);
  EXPECT_EQ(m.n_no_target, 1);
  EXPECT_DOUBLE_EQ(*m.target_error_median_mm, 10.0);
  EXPECT_DOUBLE_EQ(*m.target_error_p95_mm, 19.0);  // numpy linear: 0.95 * 20
  EXPECT_DOUBLE_EQ(*m.target_error_max_mm, 20.0);
  EXPECT_FALSE(m.auc.has_value());  // one class only
  EXPECT_FALSE(m.tn_rate.has_value());
}

TEST(BenchmarkMetricsTest, MissesAreSplitByCause) {
  std::vector<BenchmarkRecord> recs;
  auto missed = [](bool det, bool patient, bool estimated) {
    BenchmarkRecord r = Okay(0.2, {}, {});
    r.truth_hand_detected = det;
    r.truth_hand_patient = patient;
    r.truth_hand_estimated = estimated;
    return r;
  };
  recs = {missed(false, false, false), missed(true, true, false), missed(true, true, false),
          missed(true, false, true), missed(true, false, false), Okay(0.9, {}, {})};
  GPOS_ASSERT_OK_AND_ASSIGN(BenchmarkMetrics m, ComputeBenchmarkMetrics(recs));
  EXPECT_EQ(m.miss_not_detected, 1);
  EXPECT_EQ(m.miss_marked_patient, 2);
  EXPECT_EQ(m.miss_gesture, 1);
  EXPECT_EQ(m.miss_not_estimated, 1);
}

TEST(BenchmarkMetricsTest, BadInput) {
  EXPECT_THAT(ComputeBenchmarkMetrics({}).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("no frames")));
  EXPECT_THAT(ComputeBenchmarkMetrics({NonOkay(std::numeric_limits<double>::quiet_NaN())}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("frame 0")));
  EXPECT_THAT(ComputeBenchmarkMetrics({NonOkay(0.2)}, 1.5).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("threshold")));
}

TEST(BenchmarkMetricsTest, RocPngIsWritten) {
  std::vector<BenchmarkRecord> recs = {Okay(0.9, {}, {}), Okay(0.3, {}, {}), NonOkay(0.1), NonOkay(0.6)};
  GPOS_ASSERT_OK_AND_ASSIGN(BenchmarkMetrics m, ComputeBenchmarkMetrics(recs));
  ASSERT_TRUE(m.roc.has_value());
  TempDir dir;
  const std::string png = dir.str() + "/roc.png";
  GPOS_ASSERT_OK(WriteRocPng(png, *m.roc, "test"));
  cv::Mat img = cv::imread(png);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 480);
  EXPECT_THAT(WriteRocPng(dir.str() + "/no/such/dir/roc.png", *m.roc, "test"),
              StatusIs(StatusCode::kUnavailable, HasSubstr("roc.png")));
}

}  // namespace
}  // namespace gpos::eval
