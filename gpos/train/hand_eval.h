// gpos/train/hand_eval.h: `gpos eval hands` — the shipped runtime hand models (ONNX through
// stages/hands/hand_models.h, exactly what the pipeline runs) on a held-out set of hand crops.
//
// Metrics (DATASETS.md §5; the paper's Tables 1, 2, 4):
//   2D   pck_0_05, pck_0_1, pck_0_2: PCK normalised by the longer side of the hand's box in the
//        source frame (mmpose PCKAccuracy, eval/keypoints2d.h), and epe_px, all in source-frame px
//        (predictions mapped back through the alignment)
//   3D   mpjpe_mm (root-relative, camera frame) and pa_mpjpe_mm (FreiHAND align_w_scale
//        Procrustes, eval/keypoints3d.h), over crops with 3D truth
//   OK   gesture_auc (ROC AUC of the OK probability), gesture_tp / gesture_tn at 0.5;
//        ok_rate_by_gesture: per true gesture, n, the share called OK at 0.5 and the mean score
//   18   hagrid18_f1: support-weighted F1 over crops with a HaGRID class (HaGRID v1's "F1
//        Gestures"), hagrid18_macro_f1 beside it
// Counts come with every metric (n_crops, n_3d, n_ok, n_not_ok, n_hagrid); a metric whose set is
// empty is null, never 0.
#pragma once

#include <string>

#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::train {

struct EvalHandsOptions {
  std::string data;     // LoadHandSamples spec (hand_crops.h)
  std::string models;   // folder with landmarks.onnx and pose.onnx (and manifest.json: checksums)
  std::string landmarks_path, pose_path;  // override the folder's files ("" = models/<name>.onnx)
  int threads = 1;
  int batch = 16;
  int limit = -1;       // first N crops, -1 = all
  std::string draw;     // contact sheet PNG of the first crops with predictions, "" = none
  int draw_count = 48;
  std::string scores;   // JSONL, one line per crop: id, gesture, is_ok, ok_score; "" = none
  bool quiet = false;
  // Crops placed as a detector places them: each crop gets one of these measured errors
  // (`gpos eval detector --crop-errors`), drawn with crop_error_seed and the crop's index, so the
  // hand models are measured on the crops the runtime would give them. Empty: true-box crops.
  std::string crop_errors;
  uint64_t crop_error_seed = 1;
};

StatusOr<Json> EvaluateHands(const EvalHandsOptions& options);

}  // namespace gpos::train
