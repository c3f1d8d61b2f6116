// gpos/stages/hands/torch_hand_nets.h (internal to stages/hands): the LibTorch backend of
// HandModels — the training checkpoints (.pt) run eagerly, for debugging and for checking the
// ONNX path against. Opaque here so that <torch/torch.h> stays in torch_hand_nets.cc.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::hands {

struct TorchHandNets;
struct TorchHandNetsDeleter {
  void operator()(TorchHandNets* p) const;
};
using TorchHandNetsPtr = std::unique_ptr<TorchHandNets, TorchHandNetsDeleter>;

struct TorchHandNetsInfo {
  int input_size = 0, heatmap_size = 0;
  Json landmarks_meta, pose_meta;
  std::string landmarks_sha256, pose_sha256;
};

StatusOr<TorchHandNetsPtr> LoadTorchHandNets(const std::string& landmarks_pt, const std::string& landmarks_sha256,
                                             const std::string& pose_pt, const std::string& pose_sha256, int threads,
                                             TorchHandNetsInfo* info);
// blob: N x 3 x S x S float (cv::dnn::blobFromImages). heat: N x 21 x H x H float.
Status RunTorchLandmarks(TorchHandNets& nets, const cv::Mat& blob, cv::Mat* heat);
// outs: pose_mm (N x 21 x 3), ok_logit (N x 1), hagrid_logits (N x 18), cam_t (N x 3), as the ONNX model.
Status RunTorchPose(TorchHandNets& nets, const cv::Mat& blob, const cv::Mat& heat, std::vector<cv::Mat>* outs);

}  // namespace gpos::hands
