// gpos/train/detector_metrics.h: the detector's evaluation (`gpos eval detector`, periodic
// validation during training). Definitions (docs/detector.md):
//   hand_map50, hand_map50_95  COCO box AP of the hand class (gpos::eval::EvaluateCocoBoxes,
//                              pycocotools-exact), every image of the set, all detections given
//   matching                   per image, hand detections with score >= score_threshold, best
//                              first, greedily take the unmatched GT hand of highest IoU >= 0.5
//   angle_mae_deg, angle_p95_deg  mean / p95 (numpy linear) of AngleDiffDeg over matched hands
//                              whose GT angle is known
//   assoc_acc                  matched hands with a labelled owner whose attached body detection
//                              overlaps the owner's GT box best among the GT bodies, with IoU >= 0.5
//   patient_filter_acc         matched hands whose is_patient equals the GT's
//   det_rate                   images with >= 1 GT hand where >= 1 hand is detected (score >= thr)
// GT hands seen less than data::kMinVisibleFraction are ignore regions: iscrowd in the COCO AP
// (detections on them are neither true nor false positives), not counted in det_rate or matching.
// A metric with nothing to average is -1 (e.g. no matched hands).
#pragma once

#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/data/samples.h"
#include "gpos/stages/detector/postprocess.h"
#include "gpos/train/hand_augment.h"

namespace gpos::train {

struct DetectorMetricsOptions {
  float score_threshold = 0.3f;  // operating point for the matched-hand metrics and det_rate
  double match_iou = 0.5;
  double crop_error_min_iou = 0.3;  // see DetectorMetrics::crop_errors
  double crop_scale = 1.4;          // hands::kCropScale, the runtime's crop
};

struct DetectorMetrics {
  double hand_map50 = -1, hand_map50_95 = -1;
  double angle_mae_deg = -1, angle_p95_deg = -1;
  double assoc_acc = -1, patient_filter_acc = -1, det_rate = -1;
  int images = 0, gt_hands = 0, matched_hands = 0, detected_hands = 0;
  int ignored_hands = 0;  // GT hands below data::kMinVisibleFraction (COCO crowd-style ignore)
  double body_map50 = -1, bed_map50 = -1;
  // Diagnostics of the matched hands: median IoU with the truth, and the mean of
  // (detected - true) (w + h) / (2 max(true w, h)) (> 0: boxes too large).
  double matched_iou_median = -1, size_bias = 0;
  // The two directions of patient-filter errors among matched hands: a patient's hand marked as a
  // technician's (unsafe: it would be eligible to move the table) and the reverse (safe: a
  // technician's gesture is ignored).
  int patient_as_technician = 0, technician_as_patient = 0;
  // Per detected hand with a true angle: how its crop differs from the true box's crop
  // (hand_augment.h), for matched hands and for detections overlapping an unmatched hand by
  // crop_error_min_iou..match_iou (the runtime crops those too). Not in ToJson (one per hand).
  std::vector<CropGeometryError> crop_errors;
  // The seven keys of the issue, plus "counts" and body/bed AP under "extra".
  Json ToJson() const;
};

// dets[i] are the detections of gt[i] (image px).
StatusOr<DetectorMetrics> EvaluateDetector(const std::vector<data::DetectionSample>& gt,
                                           const std::vector<std::vector<detector::Detection>>& dets,
                                           const DetectorMetricsOptions& options = {});

}  // namespace gpos::train
