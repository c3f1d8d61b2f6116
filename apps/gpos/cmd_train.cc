// apps/gpos/cmd_train.cc: `gpos train detector` (gpos/train/detector_trainer.h).
#include <iostream>
#include <map>
#include <tuple>

#include "apps/gpos/commands.h"
#include "gpos/sim/twin.h"
#include "gpos/train/detector_trainer.h"
#include "gpos/train/hand_trainer.h"

namespace gpos::cli {

namespace {

// `gpos train landmarks | pose | gesture`: one option set, the model picks what applies.
void AddHandTrainCommand(CLI::App* train, train::HandModel model, const std::string& help, const std::string& footer) {
  auto* cmd = train->add_subcommand(train::HandModelName(model), help);
  static std::map<train::HandModel, train::TrainHandsOptions> all;
  train::TrainHandsOptions& o = all[model];
  o.model = model;
  auto& a = o.augmentation;
  cmd->add_option("--data", o.data, "training set (repeatable): a `gpos simulate dataset --task hands` folder, "
                  "hanco:ROOT or hagrid:ANNOTATIONS_DIR@IMAGES_DIR")->required();
  cmd->add_option("--out", o.out, "checkpoint written after every epoch (log: OUT.log.jsonl)")->required();
  cmd->add_option("--val", o.val, "validation set (same forms as --data), evaluated every epoch")->capture_default_str();
  if (model != train::HandModel::kLandmarks)
    cmd->add_option("--landmarks", o.landmarks, "trained landmark checkpoint: predicts the heatmaps")->required();
  if (model == train::HandModel::kPose) {
    cmd->add_option("--heatmaps", o.heatmaps, "predicted (by --landmarks, the paper) | truth (codec targets)")
        ->capture_default_str();
    cmd->add_option("--feature-dim", o.feature_dim, "size of F_l and F_g")->capture_default_str();
  }
  if (model == train::HandModel::kGesture) {
    cmd->add_option("--pose", o.pose, "stage-1 pose checkpoint, frozen (not needed for --gesture-input kp2d)")
        ->capture_default_str();
    cmd->add_option("--gesture-input", o.gesture_input,
                    "f_local (the paper: MLP on F_l, writes a pose checkpoint with trained gesture heads) | kp2d | kp3d "
                    "(ablation MLPs on predicted 2D / 3D keypoints)")->capture_default_str();
    cmd->add_flag("--no-hagrid18", [&o](int64_t) { o.hagrid18 = false; }, "do not train the 18-class HaGRID head");
    cmd->add_option("--pos-weight", o.pos_weight, "BCE weight of OK crops (0: negatives / positives)")
        ->capture_default_str();
    cmd->add_flag("--train-trunk", o.train_trunk,
                  "f_local: train the pose trunk too, with the gesture loss plus --pose-loss-weight x the stage-1 pose loss "
                  "(not the paper's frozen stage 2; writes the whole pose checkpoint)");
    cmd->add_option("--pose-loss-weight", o.pose_loss_weight, "with --train-trunk: weight of the pose + camera L1 loss")
        ->capture_default_str();
  }
  if (model != train::HandModel::kGesture)
    cmd->add_option("--init", o.init, "start from these weights (fine-tuning)")->capture_default_str();
  if (model == train::HandModel::kLandmarks)
    cmd->add_option("--width", o.width, "channels of the stride-4 branch (2x, 4x below)")->capture_default_str();
  cmd->add_option("--epochs", o.epochs, "epochs (0: " + std::to_string(train::DefaultEpochs(model)) + ")")
      ->capture_default_str();
  cmd->add_option("--batch", o.batch, "crops per step")->capture_default_str();
  cmd->add_option("--lr", o.lr, "peak learning rate, AdamW with warm-up and cosine decay (0: " +
                  std::to_string(train::DefaultLr(model)) + ")")->capture_default_str();
  cmd->add_option("--weight-decay", o.weight_decay, "AdamW weight decay")->capture_default_str();
  cmd->add_option("--seed", o.seed, "seed of weights, data order and augmentation")->capture_default_str();
  cmd->add_option("--threads", o.threads, "LibTorch and loader threads")->capture_default_str();
  cmd->add_option("--input-size", o.input_size, "crop side in px (multiple of 32)")->capture_default_str();
  cmd->add_option("--max-steps", o.max_steps, "stop after this many steps (-1: none)")->capture_default_str();
  cmd->add_option("--max-minutes", o.max_minutes, "stop and save after this wall time (0: none)")->capture_default_str();
  cmd->add_option("--max-items", o.max_train_items, "use only the first N training crops (-1: all)")
      ->capture_default_str();
  cmd->add_option("--max-val-items", o.max_val_items, "validation crops used")->capture_default_str();
  cmd->add_flag("--quiet", o.quiet, "no progress bars");
  cmd->add_flag("--no-augment", [&o](int64_t) { o.augment = false; }, "train without any augmentation");
  cmd->add_flag("--no-low-res-low-light", [&a](int64_t) { a.low_res_low_light = false; },
                "ablation: no low-resolution / low-light augmentation");
  cmd->add_flag("--no-rotation", [&a](int64_t) { a.rotation = false; }, "ablation: no rotation after alignment");
  cmd->add_flag("--no-gloves", [&a](int64_t) { a.gloves = false; }, "ablation: no glove colouring");
  cmd->add_option("--rotation-deg", a.rotation_max_deg,
                  "rotation after alignment ~ U(-R, R) degrees (paper: 5; wider covers detector angle errors)")
      ->capture_default_str()
      ->each([&a](const std::string&) { a.rotation_min_deg = -a.rotation_max_deg; });
  cmd->add_option("--scale-jitter", a.scale_jitter, "crop zoom ~ U(1 - J, 1 + J) (detector box errors)")
      ->capture_default_str();
  cmd->add_option("--shift-jitter", a.shift_jitter_frac, "crop shift ~ U(-J, J) x crop side")->capture_default_str();
  cmd->add_option("--glove-prob", a.glove_prob, "share of crops gloved")->capture_default_str();
  cmd->add_option("--crop-errors", o.crop_errors,
                  "detector crop errors (`gpos eval detector --crop-errors`): each rotated crop also gets one, "
                  "drawn at random, on top of the uniform rotation / scale / shift")
      ->capture_default_str();
  cmd->footer(footer);
  cmd->callback([&o, model] {
    auto r = train::TrainHands(o);
    if (!r.ok()) return Fail(r.status());
    std::cout << "trained " << train::HandModelName(model) << ": " << r->steps << " steps (" << r->epochs_done
              << " epochs) in " << r->seconds << " s; checkpoint " << o.out << "\n";
    if (!r->last_val.is_null()) std::cout << r->last_val.dump(2) << "\n";
  });
}

}  // namespace


void AddTrainCommand(CLI::App& app) {
  auto* train = app.add_subcommand("train", "Train the networks");
  train->require_subcommand(1);
  train->footer("Examples:\n  gpos train detector --data data/det_train --val data/det_val --out runs/det/detector.ckpt\n"
                "  gpos train landmarks --data data/hands_train --val data/hands_val --out runs/hands/landmarks.pt");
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
  cmd->add_option("--assoc-weight", o.assoc_weight, "weight of the association-vector loss (the other terms weigh 1)")
      ->capture_default_str();
  cmd->add_option("--stride", o.net_stride, "output stride: 4, or 8 (a stride-2 stem takes full-resolution input)")
      ->capture_default_str();
  cmd->add_option("--context", o.net_context,
                  "residual context blocks (dilation 4, 8) on the coarsest map, 0-2; with --init from a net with fewer, "
                  "the new blocks start as the identity (detector_net.h)")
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
      "  gpos train detector --data data/det_train --val data/det_val --out runs/det/ctx.ckpt \\\n"
      "      --init models/detector.pt --context 2 --epochs 10 --lr 5e-4 --giou-weight 2 --assoc-weight 2\n"
      "  gpos train detector --data coco-wholebody:coco_wholebody_train_v1.0.json@train2017 --out runs/det/cwb.ckpt\n"
      "  gpos train detector --data data/det_train --out runs/det/detector.ckpt --resume runs/det/detector.ckpt");
  AddHandTrainCommand(
      train, train::HandModel::kLandmarks,
      "Train the 2D hand landmark heatmap network on aligned hand crops",
      "Examples:\n"
      "  gpos simulate dataset --task hands --count 24000 --seed 301 --out data/hands_train\n"
      "  gpos simulate dataset --task hands --count 2000 --seed 302 --out data/hands_val\n"
      "  gpos train landmarks --data data/hands_train --val data/hands_val --out runs/hands/landmarks.pt\n"
      "  gpos train landmarks --data data/hands_train --out runs/abl/no_lowres.pt --no-low-res-low-light");
  AddHandTrainCommand(
      train, train::HandModel::kPose,
      "Stage 1: train the dual-modality 3D pose network (crop + predicted heatmaps)",
      "Examples:\n"
      "  gpos train pose --data data/hands_train --val data/hands_val --landmarks runs/hands/landmarks.pt \\\n"
      "      --out runs/hands/pose_stage1.pt\n"
      "  gpos train pose --data hanco:/data/HanCo --landmarks models/landmarks.pt --out runs/hanco/pose.pt\n"
      "  gpos train pose ... --heatmaps truth      # Table 2: ground-truth heatmaps instead of predicted");
  AddHandTrainCommand(
      train, train::HandModel::kGesture,
      "Stage 2: train the OK / not-OK and 18-class gesture MLPs on the frozen pose network's F_l",
      "Examples:\n"
      "  gpos train gesture --data data/hands_train --val data/hands_val --landmarks runs/hands/landmarks.pt \\\n"
      "      --pose runs/hands/pose_stage1.pt --out runs/hands/pose.pt\n"
      "  gpos train gesture ... --gesture-input kp2d --out runs/abl/gesture_kp2d.pt   # ablation: MLP on 2D keypoints\n"
      "  gpos train gesture --data hagrid:hagrid/annotations/train@hagrid/images --landmarks models/landmarks.pt \\\n"
      "      --pose models/pose.pt --out runs/hagrid/pose.pt");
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
