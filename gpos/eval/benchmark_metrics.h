// gpos/eval/benchmark_metrics.h: the paper's Table 1 metrics for the whole pipeline on a benchmark
// set (one record per frame), plus the 3D error of the target in scanner mm.
//
// Definitions ("Evaluation of the Proposed Method", paper.tex; threshold T = 0.5):
//   det_rate     frames with at least one hand detected / all frames (image level: any hand).
//   tp_rate      okay frames whose image-level score >= T / okay frames.
//   tn_rate      non-okay frames whose image-level score < T / non-okay frames.
//   image-level score: the highest OK score of any technician hand in the frame (0 without one).
//   rmse_px      sqrt(mean |ring_px - truth_px|^2) over the okay frames found (score >= T) that
//                have a truth centre: the ring centre of the best-scoring technician hand.
//   n_okay_localized  the number of frames in that mean.
//   ring_error_median_px / _p95_px: the same errors' median and 95th percentile (the RMSE is
//                dominated by the few frames where a wrong hand scored highest).
//   auc          ROC AUC of the image-level score against the okay label (eval/roc.h).
//   target_error_median_mm / _p95_mm: |target - truth surface point| in scanner mm over the okay
//                frames found that have a target from depth and a truth point (n_target_evaluated);
//                n_no_target counts okay frames found whose best hand had no target.
//   misses       why each okay frame was missed (score < T), from the hand detection whose box holds
//                the truth ring centre: "not_detected" (none), "marked_patient" (it is the
//                patient's by the association + bed rule), "gesture" (a technician hand whose OK
//                score is under T), "not_estimated" (beyond max_hands).
// Rates are null (std::nullopt) where their denominator is zero.
//
//   std::vector<BenchmarkRecord> recs = ...;  // one per frame
//   GPOS_ASSIGN_OR_RETURN(BenchmarkMetrics m, ComputeBenchmarkMetrics(recs, 0.5));
//   Json j = m.ToJson();  // det_rate, tp_rate, ..., as `gpos eval benchmark` writes them
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/eval/roc.h"

namespace gpos::eval {

struct BenchmarkRecord {
  bool okay = false;                   // truth label
  bool any_hand_detected = false;
  double score = 0;                    // image-level OK score in [0, 1]
  std::optional<Vec2d> ring_px;        // predicted, best technician hand
  std::optional<Vec2d> truth_px;       // truth ring centre
  std::optional<Vec3d> target_mm;      // predicted target from depth, scanner frame
  std::optional<Vec3d> truth_target_mm;  // truth surface point through the ring, scanner frame
  std::string group;                   // e.g. lighting "dim" / gloves: per-group breakdown
  // The hand detection at the truth ring centre (okay frames): whether there is one, and if so
  // whether it is the patient's and whether it went through the hand models.
  bool truth_hand_detected = false, truth_hand_patient = false, truth_hand_estimated = false;
};

struct BenchmarkMetrics {
  int n_frames = 0, n_okay = 0, n_non_okay = 0;
  std::optional<double> det_rate, tp_rate, tn_rate, auc;
  std::optional<double> rmse_px, ring_error_median_px, ring_error_p95_px;
  int n_okay_localized = 0;
  std::optional<double> target_error_median_mm, target_error_p95_mm, target_error_max_mm;
  int n_target_evaluated = 0, n_no_target = 0;
  int miss_not_detected = 0, miss_marked_patient = 0, miss_gesture = 0, miss_not_estimated = 0;
  std::optional<RocCurve> roc;  // when both classes are present
  Json ToJson() const;          // without the curve
};

// threshold in (0, 1); every score must be finite. An empty set is kInvalidArgument.
StatusOr<BenchmarkMetrics> ComputeBenchmarkMetrics(const std::vector<BenchmarkRecord>& records,
                                                   double threshold = 0.5);

// The ROC curve as a PNG plot (axes, diagonal, the curve, the operating point at the threshold and
// the AUC in the legend). kUnavailable when the file cannot be written.
Status WriteRocPng(const std::string& path, const RocCurve& curve, const std::string& title,
                   std::optional<double> operating_threshold = 0.5);

}  // namespace gpos::eval
