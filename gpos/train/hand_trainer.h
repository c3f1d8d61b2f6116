// gpos/train/hand_trainer.h: `gpos train landmarks | pose | gesture` — the paper's hand models,
// trained on aligned hand crops (hand_crops.h: twin hands sets, HanCo, HaGRID).
//
//   landmarks  the HRNet-style heatmap network (nn/landmark_net.h): MSE to Gaussian targets of the
//              shared codec (stages/hands/heatmap_codec.h), per-keypoint target weights; the
//              paper's augmentations (train/hand_augment.h): rotation after alignment, glove
//              colouring, low resolution / low light, each switchable (ablation).
//   pose       stage 1 of the dual-modality network (nn/pose_net.h): crop + heatmaps PREDICTED by a
//              trained landmark model (--landmarks; heatmaps "truth" = the codec's targets, the
//              paper's Table 2 variant) -> root-relative 3D keypoints (L1, mm / 10) and the
//              camera-translation term (L1), trunk + pose + cam MLPs trained.
//   gesture    stage 2: the stage-1 network (--pose) frozen, the OK MLP on F_l trained with binary
//              cross-entropy (positives weighted by the negative / positive ratio unless
//              --pos-weight is given) and the 18-class HaGRID MLP on F_l with cross-entropy on the
//              crops that have a HaGRID class. --gesture-input kp2d | kp3d trains instead the
//              paper's ablation classifiers: a two-layer MLP on the predicted 2D keypoints (42
//              values, crop px / S - 0.5) or on the predicted 3D keypoints (63 values, mm / 100).
//
// Each epoch visits every crop once in an order drawn from (seed, epoch); each crop is augmented
// with an RNG drawn from (seed, epoch, index): a run is reproducible from its options. AdamW,
// linear warm-up then cosine decay. Files: `out` (model + meta, written atomically after every
// epoch), `out` + ".log.jsonl" (one line per log_every steps, per epoch, per validation).
// Validation (every epoch, on --val): landmarks PCK@0.05/0.1/0.2 and EPE in frame px; pose MPJPE
// and PA-MPJPE mm; gesture AUC, TP and TN at 0.5, HaGRID F1.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/train/hand_augment.h"

namespace gpos::train {

enum class HandModel { kLandmarks, kPose, kGesture };
const char* HandModelName(HandModel m);

struct TrainHandsOptions {
  HandModel model = HandModel::kLandmarks;
  std::vector<std::string> data;  // LoadHandSamples specs (hand_crops.h)
  std::string val;                // "" = no validation
  std::string out;                // checkpoint path
  std::string init;               // landmarks / pose: start from these weights ("" = random)
  std::string landmarks;          // pose, gesture: the landmark checkpoint that predicts heatmaps
  std::string pose;               // gesture: the stage-1 pose checkpoint (frozen)
  std::string heatmaps = "predicted";     // pose: predicted | truth
  std::string gesture_input = "f_local";  // gesture: f_local | kp2d | kp3d
  bool hagrid18 = true;           // gesture f_local: also train the 18-class HaGRID MLP
  double pos_weight = 0;          // gesture: BCE weight of OK crops, 0 = n_negative / n_positive
  // gesture f_local: also train the pose trunk with the gesture loss (not the paper's frozen stage
  // 2), keeping its 3D pose with pose_loss_weight x the stage-1 loss on the same crops. For
  // gestures that differ in a detail the pose loss alone does not teach F_l to see (the open ring
  // of an almost-OK).
  bool train_trunk = false;
  double pose_loss_weight = 1.0;
  int epochs = 0;                 // 0 = the model's default (DefaultEpochs)
  int batch = 32;
  double lr = 0;                  // 0 = the model's default (DefaultLr)
  double weight_decay = 1e-4;
  double warmup_frac = 0.03;
  uint64_t seed = 0;
  int threads = 2;
  int input_size = 96;            // crop side S (landmark input; pose input)
  int width = 16;                 // landmarks: stride-4 branch width
  int feature_dim = 256;          // pose: F_l / F_g size
  bool augment = true;
  HandAugmentOptions augmentation;
  // A `gpos eval detector --crop-errors` file: loaded into augmentation.crop_errors (rotated
  // crops then also get a measured detector error). "" = none.
  std::string crop_errors;
  int log_every_steps = 20;
  int64_t max_steps = -1;         // stop after this many steps (smoke tests), -1 = no limit
  double max_minutes = 0;         // stop (and save) after this wall time, 0 = no limit
  int max_train_items = -1;       // use only the first N crops, -1 = all
  int max_val_items = 2000;
  bool quiet = false;
  Status Validate() const;
};

int DefaultEpochs(HandModel m);
double DefaultLr(HandModel m);

struct TrainHandsResult {
  int64_t steps = 0;
  int epochs_done = 0;
  std::vector<double> step_losses;
  double seconds = 0;
  Json last_val;  // the last validation's metrics, null when none
};

StatusOr<TrainHandsResult> TrainHands(const TrainHandsOptions& options);

}  // namespace gpos::train
