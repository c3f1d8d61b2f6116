// gpos/nn/pose_net.h: the dual-modality 3D hand pose + gesture network of the paper ("Dual-modality
// 3D Pose Estimation for Gesture", ../shared/seed/paper.tex), built from MobileOne units
// (gpos/nn/mobileone.h), its checkpoint format and its ONNX export.
// Includes <torch/torch.h>: include only from training / export code.
//
// Inputs:  crop,     N x 3 x S x S float, BGR, 0..255: the same rotation-aligned hand crop the
//                    landmark net sees (S = input_size); normalised inside as (x - 110) / 64.
//          heatmaps, N x 21 x S/2 x S/2 float: the landmark net's output for that crop (the paper
//                    trains on predicted, not ground-truth, heatmaps: Table "heatmap").
// Outputs (PoseNetOutput):
//          pose_mm       N x 21 x 3, millimetres, root-relative (keypoint 0, the wrist, is the
//                        origin), axes of the training targets' frame (the camera frame for
//                        HanCo: x right, y down, z forward); the MLP
//                        regresses pose_mm / pose_scale_mm so its raw output is O(1)
//          ok_logit      N, the "okay" gesture logit (sigmoid -> probability), from F_l only
//          hagrid_logits N x 18, the HaGRID gesture classes, from F_l
//          cam_t         N x 3, raw camera-translation regression (units set by the trainer's
//                        target; not scaled here), from F_g
//          f_local, f_global  N x feature_dim latent features F_l, F_g
//
// Network (the paper: MobileOne split after its second stage and before its last into head,
// middle and tail; head duplicated per input, tail per output group). c_i = stage widths
// (MobileOne: 64, 128, 256 times width_multipliers; stem = min(64, c_1)), k = branches:
//
//   crop  ─ stem block 3x3/2 (3->c0) ─ stage1: blocks[0] units (/2, ->c1) ─ X_rgb (c1, /4) ─┐
//   heat  ─ stem block 3x3/1 (21->c0) ─ stage1: blocks[0] units (/2, ->c1) ─ X_lmk (c1, /4) ┤ concat 2c1
//   Hadamard fusion: X = f_v(X_rgb || X_lmk) ⊙ f_w(X_rgb || X_lmk), f_* = MobileOne unit 2c1 -> c1
//   middle: stage2 blocks[1] units (/8, ->c2), stage3 blocks[2] units (/16, ->c3)
//   tail_local, tail_global: one MobileOne unit each (/32, -> feature_dim), GAP: F_l, F_g
//   MLPs [feature_dim, 96, out]: pose (F_l, 63), ok (F_l, 1), cam (F_g, 3), hagrid (F_l, 18)
//
// Choices (documented, not in the paper):
//   - f_v, f_w are MobileOne units (depthwise 3x3 + pointwise 1x1 blocks, each with its ReLU), so
//     V, W >= 0. The paper's equation X_att = f_v(X) ⊙ f_w(X) has no sigmoid; fusion_sigmoid =
//     true applies one to W (a gate in (0, 1)), off by default to follow the paper.
//   - feature_dim is the width of the last stage (MobileOne-S1's 512 x 2.5 = 1280 in the paper);
//     256 by default for the 96 px crop.
//   - k = 1 by default (MobileOne-S1..S4; S0 uses 4).
//   - the stem of the heatmap head has stride 1 (its input is already at half resolution), so
//     both heads reach stride 4 with c1 channels.
//
// Training (paper, Sec. Training): stage 1 trains trunk + pose + cam MLPs (TrunkParameters());
// stage 2 freezes the trunk (SetTrunkFrozen(true): no gradients, BN statistics fixed even in
// train()) and trains the ok MLP (GestureParameters()); the HaGRID MLP (HagridParameters()) is
// trained the same way on HaGRID crops.
//
// Measured (gpos/nn/mobileone_bench.cc, shared 2-core machine, default options): OpenCV DNN
// 1 thread batch 1 ~1.9 ms (re-parameterised ONNX); LibTorch eager 1 thread: re-parameterisation
// 7.9 -> 5.1 ms at batch 1, 52 -> 36 ms at batch 8; training (batch 32, 2 threads) ~115 crops/s
// in NCHW. Train in NCHW: channels_last makes LibTorch's depthwise convolutions ~10x slower.
//
// Checkpoint: torch::serialize archive, "model" in the training form, optionally "optimizer",
// "meta" {"format": "gpos-pose", "version": 1, "net": PoseNetOptions::ToJson(), ...}; the ONNX
// export re-parameterises (MobileOne) and folds BN.
//
//   PoseNet net(PoseNetOptions{});
//   PoseNetOutput out = net->forward(crops, heatmaps);
//   GPOS_RETURN_IF_ERROR(SavePoseCheckpoint("pose.pt", net, Json::object()));
//   GPOS_ASSIGN_OR_RETURN(LoadedPoseNet m, LoadPoseCheckpoint("pose.pt"));
//   GPOS_ASSIGN_OR_RETURN(std::string onnx, ExportPoseOnnx(m));
#pragma once

#include <torch/torch.h>

#include <array>
#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/nn/mobileone.h"

namespace gpos::nn {

inline constexpr const char* kPoseFormat = "gpos-pose";
inline constexpr int kNumHagridClasses = 18;
// ONNX value names.
inline constexpr const char* kPoseOnnxCrop = "crop";
inline constexpr const char* kPoseOnnxHeatmaps = "heatmaps";
inline constexpr const char* kPoseOnnxPose = "pose_mm";          // N x 21 x 3
inline constexpr const char* kPoseOnnxOk = "ok_logit";           // N x 1
inline constexpr const char* kPoseOnnxHagrid = "hagrid_logits";  // N x 18
inline constexpr const char* kPoseOnnxCamT = "cam_t";            // N x 3

struct PoseNetOptions {
  int input_size = 96;                     // S, px: crop side (multiple of 32, 64..512)
  int heatmap_channels = 21;               // heatmap input channels (the landmark net's keypoints)
  std::array<double, 3> width_multipliers = {0.5, 0.5, 0.5};  // stages 1..3 over 64, 128, 256 ch
  std::array<int, 3> blocks = {1, 3, 4};   // MobileOne units in stages 1 (head), 2, 3 (middle);
                                           // MobileOne itself: {2, 8, 10} (over the 2 ms budget)
  int branches = 1;                        // k, over-parameterisation branches (1..8)
  int feature_dim = 256;                   // F_l, F_g size = last-stage width (paper: 1280)
  int mlp_hidden = 96;                     // hidden width of every MLP (paper: 96)
  double pose_scale_mm = 100.0;            // pose_mm = raw regression x this
  bool fusion_sigmoid = false;             // sigmoid on the fusion weight W (paper: none)

  // Channels: stem, stage 1, 2, 3.
  std::array<int, 4> channels() const;
  Status Validate() const;
  Json ToJson() const;
  // Rejects unknown keys and values out of range; missing keys keep their defaults.
  static StatusOr<PoseNetOptions> FromJson(const Json& j);
};

// Two-layer MLP [in, hidden, out] with ReLU between (the paper's heads, and the ablation gesture
// classifiers on 2D keypoints (42-d) or 3D keypoints (63-d)). Input N x in, output N x out.
class MlpClassifierImpl : public torch::nn::Module {
 public:
  MlpClassifierImpl(int in, int hidden = 96, int out = 1);
  torch::Tensor forward(torch::Tensor x);
  std::string ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix) const;
  torch::nn::Linear fc1{nullptr}, fc2{nullptr};
};
TORCH_MODULE(MlpClassifier);

struct PoseNetOutput {
  torch::Tensor pose_mm;        // N x 21 x 3, mm, root-relative
  torch::Tensor ok_logit;       // N
  torch::Tensor hagrid_logits;  // N x 18
  torch::Tensor cam_t;          // N x 3, raw
  torch::Tensor f_local;        // N x feature_dim
  torch::Tensor f_global;       // N x feature_dim
};

class PoseNetImpl : public torch::nn::Module {
 public:
  // Throws std::invalid_argument on invalid options (call options.Validate() first).
  explicit PoseNetImpl(const PoseNetOptions& options = {});
  PoseNetOutput forward(torch::Tensor crop, torch::Tensor heatmaps);
  const PoseNetOptions& options() const { return options_; }

  // Parameter groups for the two training stages (disjoint; together all parameters).
  std::vector<torch::Tensor> TrunkParameters();    // heads, fusion, middle, tails, pose + cam MLPs
  std::vector<torch::Tensor> GestureParameters();  // the ok MLP
  std::vector<torch::Tensor> HagridParameters();   // the HaGRID MLP
  // Frozen: trunk parameters get requires_grad = false and the trunk stays in eval mode (BN
  // statistics fixed) whatever train() is called with.
  void SetTrunkFrozen(bool frozen);
  bool trunk_frozen() const { return trunk_frozen_; }
  void train(bool on = true) override;

  // Writes the inference form (re-parameterised, BN folded) into g from values crop, heatmaps;
  // returns {pose_mm N x 21 x 3, ok_logit N x 1, hagrid_logits N x 18, cam_t N x 3}.
  std::array<std::string, 4> ToOnnx(OnnxGraph& g, const std::string& crop, const std::string& heatmaps) const;

 private:
  std::vector<torch::nn::Module*> TrunkModules();

  PoseNetOptions options_;
  bool trunk_frozen_ = false;
  MobileOneBlock rgb_stem_{nullptr}, lmk_stem_{nullptr};
  torch::nn::Sequential rgb_stage1_{nullptr}, lmk_stage1_{nullptr}, stage2_{nullptr}, stage3_{nullptr};
  MobileOneUnit fuse_value_{nullptr}, fuse_weight_{nullptr}, tail_local_{nullptr}, tail_global_{nullptr};
  MlpClassifier pose_mlp_{nullptr}, ok_mlp_{nullptr}, cam_mlp_{nullptr}, hagrid_mlp_{nullptr};
};
TORCH_MODULE(PoseNet);

struct LoadedPoseNet {
  PoseNet net{nullptr};  // training form, in eval mode
  PoseNetOptions net_options;
  Json meta;
  std::string sha256;    // of the file
};

// Writes path atomically; meta gets "format", "version" and "net". optimizer may be null.
Status SavePoseCheckpoint(const std::string& path, PoseNet& net, Json meta,
                          torch::optim::Optimizer* optimizer = nullptr);
// Errors name the file: kNotFound, kDataLoss (sha256), kInvalidArgument (not a gpos-pose
// checkpoint, bad options, weights that do not fit).
StatusOr<LoadedPoseNet> LoadPoseCheckpoint(const std::string& path, const std::string& expected_sha256 = "");
StatusOr<Json> LoadPoseTrainingState(const std::string& path, PoseNet& net, torch::optim::Optimizer& optimizer);

// ONNX (opset 11, checked): the re-parameterised, BN-folded network (the loaded net is not
// modified: the fused kernels are computed from its branches). Inputs "crop" N x 3 x S x S and
// "heatmaps" N x 21 x S/2 x S/2; outputs "pose_mm" N x 21 x 3, "ok_logit" N x 1 (a 2-D tensor:
// OpenCV DNN has no 1-D blobs), "hagrid_logits" N x 18, "cam_t" N x 3. Metadata "gpos_meta",
// "gpos_source_sha256".
StatusOr<std::string> ExportPoseOnnx(const LoadedPoseNet& model);

}  // namespace gpos::nn
