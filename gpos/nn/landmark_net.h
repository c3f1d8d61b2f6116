// gpos/nn/landmark_net.h: the 2D hand landmark network (HRNet-style multi-resolution heatmap
// regressor, LibTorch C++ frontend), its checkpoint format and its ONNX export.
// Includes <torch/torch.h>: include only from training / export code.
//
// Inputs:  crop, N x 3 x S x S float, BGR, 0..255: the rotation-aligned hand crop (S =
//          input_size, a multiple of 16). Normalised inside as (x - 110) / 64, as the detector.
// Outputs: heatmaps, N x 21 x S/2 x S/2 float, linear (no sigmoid), one per keypoint in the order
//          of gpos/core/hand.h; heatmap pixel (u, v) covers crop pixels [2u, 2u + 2) x [2v, 2v + 2)
//          (output stride 2). The trainer regresses Gaussian targets of peak 1 with MSE, so a
//          peak value is a confidence in ~[0, 1].
//
// Network (HRNetV2-like, all plain 3x3 / 1x1 conv + BN + ReLU: the blocks that are fast both in
// LibTorch training (channels_last, PERF-NOTES.md) and in OpenCV DNN; depthwise convs would be
// ~10x slower to train in LibTorch eager). w = width; strides relative to the crop:
//
//   crop 3 ─ stem1 3x3/2 ─────────────────────────────────────── skip (w, /2) ─────────┐
//               ─ stem3 3x3/2 (2w, /4)                                                  │
//     transition1: b0 3x3 (w, /4)   b1 3x3/2 (2w, /8)                                   │
//     stage2: 1 exchange module on {b0, b1}                                             │
//     transition2: b2 3x3/2 from b1 (4w, /16)                                           │
//     stage3: num_modules exchange modules on {b0, b1, b2}                              │
//     final fusion at /4: b0 + up2(1x1(b1)) + up4(1x1(b2)), ReLU, 3x3 ─ up2 (nearest) ─ + ┘
//     ─ ReLU ─ 1x1 -> 21 (with bias): heatmaps
//
// Cost at S = 96, w = 16: about 34 M multiply-adds; the /2 path is kept to one conv (stem1) and
// the 1x1 head because convolutions at 48 x 48 dominate both the OpenCV time and training time.
// Measured (gpos/nn/landmark_bench.cc, shared 2-core machine): OpenCV DNN 1 thread batch 1
// ~2.2 ms; training (forward + backward + Adam, batch 32, 2 threads) ~230 crops/s in
// channels_last but ~20 crops/s in NCHW: train with ToChannelsLast(net) and channels_last input.
//
// An exchange module (HRNet): every branch runs blocks_per_module BasicBlocks (3x3-BN-ReLU,
// 3x3-BN, + identity, ReLU), then every output branch i sums all branches j: j == i as is,
// j > i by 1x1 conv-BN then nearest upsampling x 2^(j-i), j < i by (i - j) 3x3 stride-2
// conv-BN (ReLU between); then ReLU. Nearest upsampling keeps LibTorch and OpenCV identical.
//
// Checkpoint: as the detector's (torch::serialize archive: "model", optionally "optimizer",
// "meta" JSON {"format": "gpos-landmarks", "version": 1, "net": LandmarkNetOptions::ToJson(),
// ...caller's fields}), written atomically.
//
//   LandmarkNet net(LandmarkNetOptions{});
//   torch::Tensor heat = net->forward(crops);                  // N x 21 x 48 x 48
//   GPOS_RETURN_IF_ERROR(SaveLandmarkCheckpoint("lmk.pt", net, Json::object()));
//   GPOS_ASSIGN_OR_RETURN(LoadedLandmarkNet m, LoadLandmarkCheckpoint("lmk.pt"));
//   GPOS_ASSIGN_OR_RETURN(std::string onnx, ExportLandmarkOnnx(m));
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/nn/mobileone.h"

namespace gpos::nn {

inline constexpr const char* kLandmarkFormat = "gpos-landmarks";
inline constexpr const char* kLandmarkOnnxInput = "crop";
inline constexpr const char* kLandmarkOnnxOutput = "heatmaps";

struct LandmarkNetOptions {
  int input_size = 96;         // S, px: crop side (multiple of 16, 32..512)
  int width = 16;              // w: channels of the stride-4 branch (2w at /8, 4w at /16); even, 4..128
  int num_modules = 2;         // exchange modules in stage 3 (1..8)
  int blocks_per_module = 1;   // BasicBlocks per branch in each exchange module (1..4)
  int num_keypoints = 21;      // output heatmaps (21 hand keypoints, gpos/core/hand.h)

  int heatmap_size() const { return input_size / 2; }  // px, output stride 2
  Status Validate() const;
  Json ToJson() const;
  // Rejects unknown keys and values out of range; missing keys keep their defaults.
  static StatusOr<LandmarkNetOptions> FromJson(const Json& j);
};

class BasicBlockImpl : public torch::nn::Module {
 public:
  explicit BasicBlockImpl(int c);
  torch::Tensor forward(torch::Tensor x);
  std::string ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix) const;
  ConvBn c1{nullptr}, c2{nullptr};
};
TORCH_MODULE(BasicBlock);

// One HRNet exchange module over branches of the given widths (branch i at stride 4 * 2^i).
class ExchangeModuleImpl : public torch::nn::Module {
 public:
  ExchangeModuleImpl(const std::vector<int>& widths, int blocks);
  std::vector<torch::Tensor> forward(std::vector<torch::Tensor> xs);
  std::vector<std::string> ToOnnx(OnnxGraph& g, const std::vector<std::string>& xs, const std::string& prefix) const;

 private:
  std::vector<int> widths_;
  std::vector<torch::nn::Sequential> blocks_;           // per branch
  std::vector<std::vector<torch::nn::Sequential>> fuse_;  // [i][j], empty for i == j
};
TORCH_MODULE(ExchangeModule);

class LandmarkNetImpl : public torch::nn::Module {
 public:
  // Throws std::invalid_argument on invalid options (call options.Validate() first).
  explicit LandmarkNetImpl(const LandmarkNetOptions& options = {});
  // x: N x 3 x S x S float BGR 0..255 -> N x 21 x S/2 x S/2 heatmaps.
  torch::Tensor forward(torch::Tensor x);
  const LandmarkNetOptions& options() const { return options_; }
  // Writes the eval-mode network (BN folded) into g from value x (the raw crop); returns the
  // heatmap value name.
  std::string ToOnnx(OnnxGraph& g, const std::string& x) const;

 private:
  LandmarkNetOptions options_;
  ConvBn stem1_{nullptr}, stem3_{nullptr}, t1_b0_{nullptr}, t1_b1_{nullptr}, t2_b2_{nullptr},
      up1_{nullptr}, up2_{nullptr}, fuse4_{nullptr};
  ExchangeModule stage2_{nullptr};
  std::vector<ExchangeModule> stage3_;
  torch::nn::Conv2d out_{nullptr};
};
TORCH_MODULE(LandmarkNet);

struct LoadedLandmarkNet {
  LandmarkNet net{nullptr};  // in eval mode
  LandmarkNetOptions net_options;
  Json meta;                 // the whole meta JSON
  std::string sha256;        // of the file
};

// Writes path atomically; meta gets "format", "version" and "net". optimizer may be null.
Status SaveLandmarkCheckpoint(const std::string& path, LandmarkNet& net, Json meta,
                              torch::optim::Optimizer* optimizer = nullptr);
// Errors name the file: kNotFound (missing), kDataLoss (sha256 differs from a non-empty
// expected_sha256), kInvalidArgument (not a gpos-landmarks checkpoint, bad options, weights that
// do not fit).
StatusOr<LoadedLandmarkNet> LoadLandmarkCheckpoint(const std::string& path, const std::string& expected_sha256 = "");
// Resume: weights into an existing net with the same options, and the optimizer state.
StatusOr<Json> LoadLandmarkTrainingState(const std::string& path, LandmarkNet& net,
                                         torch::optim::Optimizer& optimizer);

// ONNX (opset 11, BN folded, checked): input "crop" N x 3 x S x S, output "heatmaps"
// N x 21 x S/2 x S/2 (symbolic batch); metadata "gpos_meta" (the checkpoint meta JSON) and
// "gpos_source_sha256".
StatusOr<std::string> ExportLandmarkOnnx(const LoadedLandmarkNet& model);

}  // namespace gpos::nn
