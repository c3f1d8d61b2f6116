// apps/gpos/cmd_train.cc: `gpos train detector` (gpos/train/detector_trainer.h).
#include <iostream>
#include <tuple>

#include "apps/gpos/commands.h"
#include "gpos/sim/twin.h"
#include "gpos/train/detector_trainer.h"

namespace gpos::cli {


void AddTrainCommand(CLI::App& app) {
  auto* train = app.add_subcommand("train", "Train the networks");
  train->require_subcommand(1);
  train->footer("Example:\n  gpos train detector --data data/det_train --val data/det_val --out runs/det/detector.ckpt");
  auto* cmd = train->add_subcommand("detector", "Train the hand/body/bed detector on twin detect sets");
  static train::TrainDetectorOptions o;
  static std::string input = "640x480";
  cmd->add_option("--data", o.data_dirs, "training set (repeatable): a `gpos simulate dataset --task detect` folder, or "
                  "coco-wholebody:ANNOTATIONS.json@IMAGE_ROOT")
      ->required();
  cmd->add_option("--out", o.out, "training checkpoint (model + optimizer + meta); OUT.weights.pt = model only")
      ->required();
  cmd->add_option("--val", o.val_dir, "validation set, evaluated every --val-every epochs")->capture_default_str();
  cmd->add_option("--epochs", o.epochs, "epochs")->capture_default_str();
  cmd->add_option("--batch", o.batch, "images per step")->capture_default_str();
  cmd->add_option("--lr", o.lr, "peak learning rate (AdamW, warm-up then cosine)")->capture_default_str();
  cmd->add_option("--weight-decay", o.weight_decay, "AdamW weight decay")->capture_default_str();
  cmd->add_option("--seed", o.seed, "seed of weights, data order and augmentation")->capture_default_str();
  cmd->add_option("--resume", o.resume, "continue from this training checkpoint")->capture_default_str();
  cmd->add_option("--init", o.init, "fine-tune: start from these weights with a new optimizer and schedule")
      ->capture_default_str();
  cmd->add_option("--threads", o.threads, "LibTorch and loader threads")->capture_default_str();
  cmd->add_option("--input", input, "network input size WxH (multiples of 4 x --stride)")->capture_default_str();
  cmd->add_option("--width", o.net_width, "network width (channels at the output stride)")->capture_default_str();
  cmd->add_option("--giou-weight", o.giou_weight, "weight of the (1 - GIoU) box loss beside L1 (0: off)")
      ->capture_default_str();
  cmd->add_option("--stride", o.net_stride, "output stride: 4, or 8 (a stride-2 stem takes full-resolution input)")
      ->capture_default_str();
  cmd->add_option("--val-every", o.val_every_epochs, "validate every N epochs")->capture_default_str();
  cmd->add_option("--max-val-images", o.max_val_images, "validation images used")->capture_default_str();
  cmd->add_option("--max-steps", o.max_steps, "stop after this many steps (-1: none)")->capture_default_str();
  cmd->add_option("--max-minutes", o.max_minutes, "stop and save after this wall time (0: none)")
      ->capture_default_str();
  cmd->add_option("--max-images", o.max_train_images, "use only the first N training images (-1: all)")
      ->capture_default_str();
  cmd->add_option("--log", o.log_path, "JSON-lines log (default OUT.log.jsonl)")->capture_default_str();
  cmd->add_flag("--no-augment", [](int64_t) { o.augment = false; }, "train without augmentation");
  cmd->footer(
      "Examples:\n"
      "  gpos simulate dataset --task detect --count 2000 --seed 101 --out data/det_train\n"
      "  gpos simulate dataset --task detect --count 200 --seed 202 --out data/det_val\n"
      "  gpos train detector --data data/det_train --val data/det_val --out runs/det/detector.ckpt\n"
      "  gpos train detector --data data/det_train --val data/det_val --out runs/det/ft.ckpt \\\n"
      "      --init runs/det/detector.ckpt.weights.pt --epochs 6 --lr 5e-4 --giou-weight 2\n"
      "  gpos train detector --data coco-wholebody:coco_wholebody_train_v1.0.json@train2017 --out runs/det/cwb.ckpt\n"
      "  gpos train detector --data data/det_train --out runs/det/detector.ckpt --resume runs/det/detector.ckpt");
  cmd->callback([] {
    auto wh = sim::ParseResolution(input);
    if (!wh.ok()) return Fail(wh.status().WithContext("--input"));
    std::tie(o.input_width_px, o.input_height_px) = *wh;
    auto r = train::TrainDetector(o);
    if (!r.ok()) return Fail(r.status());
    std::cout << "trained " << r->steps << " steps (" << r->epochs_done << " epochs this run) in " << r->seconds
              << " s; checkpoint " << o.out << ", weights " << o.out << ".weights.pt\n";
    if (r->last_val) std::cout << r->last_val->ToJson().dump(2) << "\n";
  });
}

}  // namespace gpos::cli
