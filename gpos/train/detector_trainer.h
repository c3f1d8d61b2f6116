// gpos/train/detector_trainer.h: `gpos train detector` — trains the detector of gpos/nn on twin
// detect sets (gpos simulate dataset --task detect).
//
// Each epoch visits every training image once in an order drawn from (seed, epoch); each image is
// augmented (detector_augment.h) with an RNG drawn from (seed, epoch, index), so a run is
// reproducible from its seed and a resumed run continues exactly where it stopped. Loss: CenterNet
// focal loss on the class heat + L1 on offset, log size, (sin, cos) and the association vector
// (normalised, hands with a labelled owner), optionally + giou_weight x (1 - GIoU) of the boxes. AdamW, linear warm-up then cosine decay.
//
// Files: `out` is the training checkpoint (model + optimizer + meta, written atomically after every
// epoch and at the end), `out` with ".weights.pt" appended holds the model and meta only (what we
// ship), and the JSON-lines log (default `out` + ".log.jsonl") gets one line per `log_every` steps,
// per epoch and per validation.
//
//   TrainDetectorOptions o;
//   o.data_dirs = {"data/det_train"};
//   o.val_dir = "data/det_val";
//   o.out = "runs/det/detector.ckpt";
//   GPOS_ASSIGN_OR_RETURN(TrainDetectorResult r, TrainDetector(o));
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/status.h"
#include "gpos/data/samples.h"
#include "gpos/train/detector_metrics.h"

namespace gpos::train {

struct TrainDetectorOptions {
  std::vector<std::string> data_dirs;  // twin detect sets
  std::string val_dir;                 // "" = no validation
  std::string out;                     // training checkpoint path
  std::string resume;                  // checkpoint to continue from, "" = fresh
  std::string init;                    // start from these weights (fine-tuning: new optimizer and
                                       // schedule), "" = random; not with resume
  std::string log_path;                // "" = out + ".log.jsonl"
  int epochs = 20;
  int batch = 16;
  double lr = 2e-3;
  double weight_decay = 1e-4;
  double warmup_frac = 0.03;  // share of the steps with a linear warm-up
  uint64_t seed = 0;
  int threads = 2;
  int input_width_px = 640, input_height_px = 480;  // defaults: the shipped recipe (models/detector.md)
  int net_width = 24;
  double giou_weight = 0;      // weight of a (1 - GIoU) box term beside the L1 terms (TTFNet-style), 0 = off
  double assoc_weight = 1;     // weight of the association-vector L1 term (the others weigh 1)
  int net_stride = 8;          // 4, or 8 (full-resolution input through a stride-2 stem)
  int net_context = 0;         // residual context blocks after c4, 0-2 (nn::DetectorNetOptions::context)
  int val_every_epochs = 1;
  int max_val_images = 300;
  int log_every_steps = 10;
  int64_t max_steps = -1;      // stop after this many steps in total (smoke tests), -1 = no limit
  double max_minutes = 0;      // stop (and save) after this wall time, 0 = no limit
  int max_train_images = -1;   // use only the first N training images, -1 = all
  bool augment = true;
  bool quiet = false;          // no progress bar
  Status Validate() const;
};

struct TrainDetectorResult {
  int64_t steps = 0;
  int epochs_done = 0;
  std::vector<double> step_losses;  // total loss of every step of this run
  double seconds = 0;
  std::optional<DetectorMetrics> last_val;
};

StatusOr<TrainDetectorResult> TrainDetector(const TrainDetectorOptions& options);

// A detection data set by its spec: a twin detect folder, or coco-wholebody:ANNOTATIONS.json@IMAGE_ROOT.
StatusOr<std::vector<data::DetectionSample>> LoadDetectionSamples(const std::string& spec);

}  // namespace gpos::train
