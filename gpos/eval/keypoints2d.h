// gpos/eval/keypoints2d.h: 2D keypoint PCK, PCK-AUC and EPE as mmpose computes them for
// COCO-WholeBody-Hand.
//
// Definitions (DATASETS.md §5.3; MMP mmpose/evaluation/functional/keypoint_eval.py and
// mmpose/evaluation/metrics/keypoint_2d_metrics.py: PCKAccuracy, AUC, EPE):
//   mask_nk   = gt_visible[n][k] > 0 (fractional COCO-WholeBody weights count as labeled).
//   PCK@thr   d_nk = |pred - gt| / s_n with s_n = max(width, height) of the GT hand box.
//             acc_k = fraction of valid n with d_nk < thr (STRICT).
//             PCK = mean of acc_k over keypoints with at least one valid instance (a mean of
//             per-keypoint accuracies, not pooled). An instance whose box has s_n = 0 is masked
//             out entirely. thr = 0.2 for the hand benchmark.
//   AUC       PCK with a fixed norm of 30 px at thresholds i/20, i = 0..19 (0 .. 0.95),
//             AUC = (1/20) * sum_i PCK(i/20): a left Riemann sum, not the trapezoid rule.
//   EPE       mean Euclidean pixel error pooled over all valid (n, k).
// As in mmpose, normalised distances are stored as float32 and the strict comparison is done in
// float32 (numpy casts the Python threshold to the array dtype), so boundary cases round the
// same way. EPE is accumulated in double (mmpose sums float32; differences ~1e-7 relative).
// As in mmpose, a metric with nothing valid is 0 (PCK/AUC) and the counts say so; check
// num_valid_keypoints / num_valid before trusting a 0.
// All coordinates are in original-image pixels.
//
//   std::vector<eval::Keypoints2dInstance> hands(1);
//   hands[0].gt_px = {{10, 10}, {20, 20}};
//   hands[0].pred_px = {{14, 10}, {20, 33}};
//   hands[0].gt_box_px = Box2d::FromXywh(0, 0, 50, 40);
//   GPOS_ASSIGN_OR_RETURN(eval::Keypoints2dMetrics m, eval::EvaluateKeypoints2d(hands));
//   // m.pck.mean == 0.5, m.auc == 0.7, m.epe.mean_px == 8.5
#pragma once

#include <cstdint>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"

namespace gpos::eval {

// One annotated hand instance with its prediction.
struct Keypoints2dInstance {
  std::vector<Vec2d> pred_px;      // K predicted keypoints, image pixels
  std::vector<Vec2d> gt_px;        // K ground-truth keypoints, image pixels
  std::vector<double> gt_visible;  // K weights >= 0 (> 0 = labeled); empty: all labeled
  Box2d gt_box_px;                 // GT hand box (xyxy); PCK norm = max(width, height)
};

struct PckResult {
  std::vector<double> per_keypoint;  // acc_k, or -1 when keypoint k has no valid instance
  double mean = 0;              // mean of acc_k over keypoints with a valid instance; 0 if none
  int num_valid_keypoints = 0;  // keypoints that entered the mean
};

struct EpeResult {
  double mean_px = 0;     // pooled mean error; 0 if nothing is valid (mmpose)
  int64_t num_valid = 0;  // valid (instance, keypoint) pairs
};

// PCK normalised by the GT box (mmpose PCKAccuracy, norm_item='bbox'). thr > 0, finite.
StatusOr<PckResult> PckAccuracy(const std::vector<Keypoints2dInstance>& instances,
                                double thr = 0.2);
// PCK normalised by a fixed norm_px for every instance (mmpose keypoint_pck_accuracy with a
// constant norm_factor). norm_px > 0.
StatusOr<PckResult> PckAccuracyFixedNorm(const std::vector<Keypoints2dInstance>& instances,
                                         double thr, double norm_px);
// mmpose keypoint_auc: left Riemann sum of PCK(norm_px) at thresholds i / num_thresholds.
StatusOr<double> PckAuc(const std::vector<Keypoints2dInstance>& instances, double norm_px = 30.0,
                        int num_thresholds = 20);
// mmpose keypoint_epe.
StatusOr<EpeResult> KeypointEpe(const std::vector<Keypoints2dInstance>& instances);

struct Keypoints2dOptions {
  double pck_thr = 0.2;         // fraction of the GT box's longer side
  double auc_norm_px = 30.0;    // fixed AUC normaliser
  int auc_num_thresholds = 20;  // thresholds i / n, i = 0..n-1
};

struct Keypoints2dMetrics {
  PckResult pck;
  double auc = 0;
  EpeResult epe;
};

// All three metrics of the COCO-WholeBody-Hand benchmark in one call.
StatusOr<Keypoints2dMetrics> EvaluateKeypoints2d(const std::vector<Keypoints2dInstance>& instances,
                                                 const Keypoints2dOptions& options = {});

}  // namespace gpos::eval
