// gpos/eval/keypoints3d.h: 3D hand keypoint errors by the FreiHAND protocol: MPJPE (EPE), PCK curve
// and AUC, with optional Procrustes alignment (PA-MPJPE).
//
// Definitions (DATASETS.md §5.4; FH utils/eval_util.py: EvalUtil, FH eval.py: align_w_scale, main;
// MMP mmpose/evaluation/functional/mesh_eval.py + keypoint_eval.py: keypoint_mpjpe):
//   Per keypoint k, collect e_nk = |gt_nk - pred_nk|_2 over the samples n where k is visible.
//   MPJPE (FreiHAND "mean_kp3d_avg") = mean over keypoints of (mean over n of e_nk).
//   median EPE = mean over keypoints of (median over n of e_nk), as FreiHAND reports it.
//   pooled MPJPE = mean of all visible e_nk (mmpose keypoint_mpjpe); equals MPJPE when every
//     keypoint is visible in every sample.
//   PCK curve: thresholds t = linspace(0, 0.05, 100) m; pck_k(t) = fraction of e_nk <= t
//     (non-strict); AUC_k = trapz(pck_k, t) / trapz(1, t); AUC = mean over keypoints. The reported
//     curve is the mean over keypoints. Keypoints never visible are skipped, as in EvalUtil.
//   Alignment (per sample, estimated on ALL keypoints, visible or not, before errors are taken):
//     kFreiHand = align_w_scale(gt, pred): a = gt - mean(gt), b = pred - mean(pred);
//       s1 = |a|_F + 1e-8, s2 = |b|_F + 1e-8; a /= s1, b /= s2; R, s = orthogonal_procrustes(a, b)
//       (U Vt from the SVD U S Vt of a^T b, s = sum of singular values, NO det correction, so a
//       reflection can be used); aligned = (b R^T) s s1 + mean(gt). Never divides by zero.
//     kMmposeProcrustes = compute_similarity_transform(pred -> gt): the same least-squares
//       similarity but with det(R) forced to +1 (Z = diag(1, 1, sign(det(U V^T)))), scale
//       trace(R K) / |pred - mean|^2. Fails (kFailedPrecondition) when the prediction has zero
//       spread, where mmpose divides by 0.
//   The two alignments agree unless the best orthogonal map is a reflection (a mirrored hand).
// Inputs are metres (FreiHAND convention). The *_mm() accessors and FormatKeypoints3dReport give
// millimetres (FreiHAND's own report prints cm).
//
//   std::vector<eval::Keypoints3dSample> samples = ...;  // gt_m, pred_m: 21 points each, metres
//   GPOS_ASSIGN_OR_RETURN(eval::FreiHandResult r, eval::EvaluateFreiHand(samples));
//   std::printf("%s\n", eval::FormatKeypoints3dReport(r.aligned).c_str());
//   // "MPJPE 7.12 mm, median 6.50 mm, AUC(0-50 mm) 0.859, 3960 samples"
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"

namespace gpos::eval {

enum class Alignment {
  kNone,              // raw camera-frame error (FreiHAND "Keypoint error")
  kFreiHand,          // align_w_scale; reflections allowed ("Keypoint error aligned")
  kMmposeProcrustes,  // mmpose/HMR similarity transform with det(R) = +1
};

// FreiHAND align_w_scale(gt, pred): pred mapped onto gt. Sizes must match and be >= 1.
StatusOr<std::vector<Vec3d>> AlignWithScaleFreiHand(const std::vector<Vec3d>& gt_m,
                                                    const std::vector<Vec3d>& pred_m);
// mmpose compute_similarity_transform(source = pred, target = gt).
StatusOr<std::vector<Vec3d>> AlignSimilarityMmpose(const std::vector<Vec3d>& gt_m,
                                                   const std::vector<Vec3d>& pred_m);
// Dispatches on alignment; kNone returns pred_m unchanged.
StatusOr<std::vector<Vec3d>> AlignPrediction(const std::vector<Vec3d>& gt_m,
                                             const std::vector<Vec3d>& pred_m, Alignment alignment);

struct Keypoints3dSample {
  std::vector<Vec3d> gt_m;    // K ground-truth keypoints, metres
  std::vector<Vec3d> pred_m;  // K predicted keypoints, metres, same frame
  std::vector<bool> visible;  // K flags; empty = all visible (FreiHAND evaluation)
};

struct Keypoints3dOptions {
  Alignment alignment = Alignment::kNone;
  double pck_min_m = 0.0;   // FreiHAND: 0
  double pck_max_m = 0.05;  // FreiHAND: 0.05 (50 mm)
  int pck_steps = 100;      // FreiHAND: 100 thresholds (linspace)
};

struct Keypoints3dMetrics {
  double mpjpe_m = 0;                // mean over keypoints of per-keypoint mean error (FreiHAND)
  double median_epe_m = 0;           // mean over keypoints of per-keypoint median error (FreiHAND)
  double pooled_mpjpe_m = 0;         // mean over all visible (sample, keypoint) errors (mmpose)
  double auc = 0;                    // PCK-curve AUC in [0, 1] over [pck_min_m, pck_max_m]
  std::vector<double> thresholds_m;  // PCK thresholds
  std::vector<double> pck_curve;     // mean over keypoints of pck_k(t)
  // Per keypoint mean error; nullopt for a keypoint never visible (skipped, as EvalUtil does).
  std::vector<std::optional<double>> per_keypoint_mean_m;
  int num_samples = 0;
  int num_keypoints_evaluated = 0;
  Alignment alignment = Alignment::kNone;

  double mpjpe_mm() const { return mpjpe_m * 1000.0; }
  double median_epe_mm() const { return median_epe_m * 1000.0; }
  double pooled_mpjpe_mm() const { return pooled_mpjpe_m * 1000.0; }
};

// All samples must have the same K >= 1; coordinates finite; options sane
// (0 <= pck_min_m < pck_max_m, pck_steps >= 2). kFailedPrecondition if no keypoint is visible.
StatusOr<Keypoints3dMetrics> EvaluateKeypoints3d(const std::vector<Keypoints3dSample>& samples,
                                                 const Keypoints3dOptions& options = {});

// The FreiHAND report: unaligned and align_w_scale-aligned metrics with the default thresholds.
struct FreiHandResult {
  Keypoints3dMetrics unaligned;
  Keypoints3dMetrics aligned;  // PA-MPJPE etc.
};
StatusOr<FreiHandResult> EvaluateFreiHand(const std::vector<Keypoints3dSample>& samples);

// One line in millimetres: "PA-MPJPE 7.12 mm, median 6.50 mm, AUC(0-50 mm) 0.859, 3960 samples".
std::string FormatKeypoints3dReport(const Keypoints3dMetrics& metrics);

}  // namespace gpos::eval
