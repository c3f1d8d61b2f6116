// gpos/nn/onnx_test_util.h: test-only helpers (header-only, included by gpos/nn/*_test.cc and the
// bench): run ONNX bytes with OpenCV DNN on LibTorch tensors, randomise BN statistics, compare.
#pragma once

#include <opencv2/core.hpp>
#include <opencv2/dnn.hpp>
#include <torch/torch.h>

#include <string>
#include <utility>
#include <vector>

namespace gpos::nn::testing {

// A 4-D (or N-D) float cv::Mat sharing no memory with t.
inline cv::Mat ToBlob(const torch::Tensor& t) {
  torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
  std::vector<int> sizes(c.sizes().begin(), c.sizes().end());
  return cv::Mat(static_cast<int>(sizes.size()), sizes.data(), CV_32F, c.data_ptr<float>()).clone();
}

inline torch::Tensor FromBlob(const cv::Mat& m) {
  std::vector<int64_t> sizes(m.size.p, m.size.p + m.dims);
  return torch::from_blob(const_cast<float*>(m.ptr<float>()), sizes, torch::kFloat).clone();
}

inline cv::dnn::Net ReadOnnx(const std::string& bytes) {
  cv::dnn::Net net = cv::dnn::readNetFromONNX(bytes.data(), bytes.size());
  net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  return net;
}

// Runs net on named inputs, returns the named outputs.
inline std::vector<torch::Tensor> RunOnnx(cv::dnn::Net& net,
                                          const std::vector<std::pair<std::string, torch::Tensor>>& inputs,
                                          const std::vector<std::string>& outputs) {
  for (const auto& [name, t] : inputs) net.setInput(ToBlob(t), name);
  std::vector<cv::Mat> outs;
  std::vector<cv::String> names(outputs.begin(), outputs.end());
  net.forward(outs, names);
  std::vector<torch::Tensor> r;
  for (const auto& m : outs) r.push_back(FromBlob(m));
  return r;
}

// Gives every BatchNorm2d non-trivial statistics and affine parameters (a fresh BN is identity).
inline void RandomizeBatchNorms(torch::nn::Module& m) {
  torch::NoGradGuard no_grad;
  for (const auto& child : m.modules(/*include_self=*/false)) {
    if (auto* bn = dynamic_cast<torch::nn::BatchNorm2dImpl*>(child.get())) {
      bn->weight.uniform_(0.5, 1.5);
      bn->bias.normal_(0.0, 0.3);
      bn->running_mean.normal_(0.0, 0.3);
      bn->running_var.uniform_(0.5, 2.0);
    }
  }
}

inline double MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a.to(torch::kFloat) - b.to(torch::kFloat)).abs().max().item<double>();
}

}  // namespace gpos::nn::testing
