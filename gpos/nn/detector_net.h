// gpos/nn/detector_net.h: the hand/body/bed detector network (LibTorch C++ frontend) and its
// checkpoint format. Includes <torch/torch.h>: include it only from the few .cc files that run or
// train the network (gpos/stages/detector/hand_detector.cc, gpos/train/).
//
// Network: plain 3x3 conv + BN + ReLU only (ONNX / OpenCV DNN friendly, PERF-NOTES.md), input
// N x 3 x H x W float BGR in [0, 255] (H, W multiples of 16; normalised inside), output
// N x 19 x H/4 x W/4 in the layout of gpos/stages/detector/detector_codec.h.
//
//   input 3      stride 1
//  (c0   8       /2  conv3x3 s2, stride-8 models only: every stride below doubles)
//   c1   16      /2  conv3x3 s2
//   c2   w       /4  conv3x3 s2, conv3x3            ─ lat2 1x1 ─┐
//   c3   1.5w    /8  conv3x3 s2, conv3x3            ─ lat3 1x1 ─┤ top-down, nearest x2, add
//   c4   2w      /16 conv3x3 s2, conv3x3, 2 x conv3x3 dilation 2 ─ lat4 1x1 ─┘
//  (ctx  2w      /16 context blocks, residual conv3x3 dilation 4, 8: DetectorNetOptions::context)
//   p2   w       /4  conv3x3 -> heat head (conv3x3, 1x1 -> 3) and box head (conv3x3, 1x1 -> 16)
//
// Checkpoint (torch::serialize archive): "model" (parameters and buffers), optionally
// "optimizer", and "meta", a JSON string {"format": "gpos-detector", "version": 1, "net": {...},
// "codec": {...}, "epoch", "step", ...}.
//
//   GPOS_ASSIGN_OR_RETURN(LoadedDetector m, LoadDetectorCheckpoint("models/detector.pt"));
//   torch::Tensor out = m.net->forward(images);
#pragma once

#include <torch/torch.h>

#include <optional>
#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::nn {

struct DetectorNetOptions {
  int width = 32;   // channels at the output stride; 1.5x at 2x that, 2x at 4x that
  int stride = 4;   // output stride: 4, or 8 (an extra stride-2 stem conv first: full-resolution
                    // input at the cost of a stride-4 model at half resolution)
  // Context blocks after c4 (0-2): residual conv3x3 + BN blocks of dilation 4, then 8, on the
  // coarsest map, y = relu(x + bn(conv(x))), so a hand's association vector can reach a body
  // across the frame (the receptive field grows from about 430 px to about 1200 px at stride 8).
  // Their BN scale starts at 0: a net with context blocks starts as the one without (--init).
  int context = 0;
  Json ToJson() const;
  static StatusOr<DetectorNetOptions> FromJson(const Json& j);
};

class ConvBnReluImpl : public torch::nn::Module {
 public:
  ConvBnReluImpl(int in, int out, int stride = 1, int dilation = 1);
  torch::Tensor forward(torch::Tensor x);
  torch::Tensor pre_relu(torch::Tensor x);  // bn(conv(x))

 private:
  torch::nn::Conv2d conv_{nullptr};
  torch::nn::BatchNorm2d bn_{nullptr};
};
TORCH_MODULE(ConvBnRelu);

class DetectorNetImpl : public torch::nn::Module {
 public:
  explicit DetectorNetImpl(const DetectorNetOptions& options = {});
  // x: N x 3 x H x W float BGR 0..255. Returns N x 19 x H/4 x W/4 (heat as logits).
  torch::Tensor forward(torch::Tensor x);
  const DetectorNetOptions& options() const { return options_; }

 private:
  DetectorNetOptions options_;
  ConvBnRelu c0_{nullptr}, c1_{nullptr}, c2a_{nullptr}, c2b_{nullptr}, c3a_{nullptr}, c3b_{nullptr},
      c4a_{nullptr}, c4b_{nullptr}, c4c_{nullptr}, c4d_{nullptr}, p2_{nullptr}, heat_conv_{nullptr},
      reg_conv_{nullptr};
  torch::nn::Conv2d lat2_{nullptr}, lat3_{nullptr}, lat4_{nullptr}, heat_out_{nullptr},
      reg_out_{nullptr};
  std::vector<ConvBnRelu> ctx_;  // options.context residual blocks (pre_relu, then add and ReLU)
};
TORCH_MODULE(DetectorNet);

struct LoadedDetector {
  DetectorNet net{nullptr};
  DetectorNetOptions net_options;
  Json meta;             // the whole meta JSON (meta["codec"]: the target layout, set by the caller)
  std::string sha256;    // of the file
};

// Writes path atomically (path.partial, then rename). optimizer may be null (shipped weights).
// meta gets "format", "version" and "net" filled in.
Status SaveDetectorCheckpoint(const std::string& path, DetectorNet& net, Json meta,
                              torch::optim::Optimizer* optimizer = nullptr);
// Loads a checkpoint; errors name the file (kNotFound when missing, kDataLoss when the sha256 does
// not match expected_sha256, kInvalidArgument for a file that is not a gpos detector checkpoint).
StatusOr<LoadedDetector> LoadDetectorCheckpoint(const std::string& path,
                                                const std::string& expected_sha256 = "");
// Resume: loads the weights into an existing net (same options) and the optimizer state (the file
// must have one), and returns the meta.
StatusOr<Json> LoadDetectorTrainingState(const std::string& path, DetectorNet& net,
                                         torch::optim::Optimizer& optimizer);

// Call inside a catch block: the current exception as a Status. LibTorch's c10::Error carries its
// message without the C++ backtrace that what() appends (a user sees the problem, not 20 frames);
// anything else as StatusFromCurrentException.
Status StatusFromTorchException(StatusCode code = StatusCode::kInternal);

// Puts every 4-D parameter and buffer of a module in channels_last memory format (faster plain
// convolutions on this CPU, PERF-NOTES.md). Feed it channels_last inputs too.
void ToChannelsLast(torch::nn::Module& m);


}  // namespace gpos::nn
