// gpos/stages/hands/torch_hand_nets.cc: see the header.
#include "gpos/stages/hands/torch_hand_nets.h"

#include <torch/torch.h>

#include "gpos/nn/detector_net.h"
#include "gpos/nn/landmark_net.h"
#include "gpos/nn/pose_net.h"

namespace gpos::hands {

struct TorchHandNets {
  nn::LandmarkNet landmarks{nullptr};
  nn::PoseNet pose{nullptr};
  int threads = 1;
};

void TorchHandNetsDeleter::operator()(TorchHandNets* p) const { delete p; }

namespace {

torch::Tensor FromMat(const cv::Mat& m) {
  std::vector<int64_t> dims(m.size.p, m.size.p + m.dims);
  return torch::from_blob(const_cast<float*>(m.ptr<float>()), dims, torch::kFloat).clone();
}

cv::Mat ToMat(const torch::Tensor& t) {
  torch::Tensor c = t.contiguous().to(torch::kFloat);
  std::vector<int> dims(c.sizes().begin(), c.sizes().end());
  cv::Mat m(static_cast<int>(dims.size()), dims.data(), CV_32F);
  std::memcpy(m.ptr<float>(), c.data_ptr<float>(), c.numel() * sizeof(float));
  return m;
}

}  // namespace

StatusOr<TorchHandNetsPtr> LoadTorchHandNets(const std::string& lm_pt, const std::string& lm_sha,
                                             const std::string& pose_pt, const std::string& pose_sha, int threads,
                                             TorchHandNetsInfo* info) {
  GPOS_ASSIGN_OR_RETURN(nn::LoadedLandmarkNet lm, nn::LoadLandmarkCheckpoint(lm_pt, lm_sha));
  GPOS_ASSIGN_OR_RETURN(nn::LoadedPoseNet pose, nn::LoadPoseCheckpoint(pose_pt, pose_sha));
  if (lm.net_options.input_size != pose.net_options.input_size)
    return InvalidArgumentError("hand models: " + lm_pt + " takes " + std::to_string(lm.net_options.input_size) +
                                " px crops, " + pose_pt + " takes " + std::to_string(pose.net_options.input_size) + " px");
  TorchHandNetsPtr p(new TorchHandNets);
  p->landmarks = lm.net;
  p->pose = pose.net;
  p->landmarks->eval();
  p->pose->eval();
  p->threads = threads;
  info->input_size = lm.net_options.input_size;
  info->heatmap_size = lm.net_options.heatmap_size();
  info->landmarks_meta = lm.meta;
  info->pose_meta = pose.meta;
  info->landmarks_sha256 = lm.sha256;
  info->pose_sha256 = pose.sha256;
  return p;
}

Status RunTorchLandmarks(TorchHandNets& n, const cv::Mat& blob, cv::Mat* heat) {
  try {
    if (n.threads > 0) torch::set_num_threads(n.threads);
    torch::NoGradGuard g;
    *heat = ToMat(n.landmarks->forward(FromMat(blob)));
    return OkStatus();
  } catch (...) {
    return nn::StatusFromTorchException().WithContext("hand models: landmark network (LibTorch)");
  }
}

Status RunTorchPose(TorchHandNets& n, const cv::Mat& blob, const cv::Mat& heat, std::vector<cv::Mat>* outs) {
  try {
    if (n.threads > 0) torch::set_num_threads(n.threads);
    torch::NoGradGuard g;
    nn::PoseNetOutput o = n.pose->forward(FromMat(blob), FromMat(heat));
    outs->clear();
    outs->push_back(ToMat(o.pose_mm));
    outs->push_back(ToMat(o.ok_logit.reshape({-1, 1})));
    outs->push_back(ToMat(o.hagrid_logits));
    outs->push_back(ToMat(o.cam_t));
    return OkStatus();
  } catch (...) {
    return nn::StatusFromTorchException().WithContext("hand models: pose network (LibTorch)");
  }
}

}  // namespace gpos::hands
