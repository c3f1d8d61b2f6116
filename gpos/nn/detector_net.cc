// gpos/nn/detector_net.cc: detector network and checkpoints (see the header).
#include "gpos/nn/detector_net.h"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "gpos/core/checksum.h"
#include "gpos/nn/checkpoint.h"

namespace gpos::nn {

namespace {
constexpr int kCheckpointVersion = 1;
constexpr const char* kCheckpointFormat = "gpos-detector";
}  // namespace

Json DetectorNetOptions::ToJson() const {
  Json j{{"arch", "gpos-centernet-v2"}, {"width", width}, {"stride", stride}};
  if (context > 0) j["context"] = context;  // absent: 0 (every checkpoint before v5)
  return j;
}

StatusOr<DetectorNetOptions> DetectorNetOptions::FromJson(const Json& j) {
  DetectorNetOptions o;
  if (!j.is_object() || !j.contains("width") || !j["width"].is_number_integer())
    return InvalidArgumentError("detector meta: net.width missing or not an integer");
  const std::string arch = j.value("arch", std::string("<missing>"));
  if (arch == "gpos-centernet-s4-v2") {  // the first v2 checkpoints: stride 4, no field
    o.stride = 4;
  } else if (arch == "gpos-centernet-v2") {
    if (!j.contains("stride") || !j["stride"].is_number_integer())
      return InvalidArgumentError("detector meta: net.stride missing or not an integer");
    o.stride = j["stride"].get<int>();
  } else {
    return InvalidArgumentError("detector meta: net.arch must be gpos-centernet-v2, got " + arch);
  }
  if (o.stride != 4 && o.stride != 8)
    return InvalidArgumentError("detector meta: net.stride must be 4 or 8, got " + std::to_string(o.stride));
  o.width = j["width"].get<int>();
  if (j.contains("context")) {
    if (!j["context"].is_number_integer())
      return InvalidArgumentError("detector meta: net.context is not an integer");
    o.context = j["context"].get<int>();
    if (o.context < 0 || o.context > 2)
      return InvalidArgumentError("detector meta: net.context must be 0, 1 or 2, got " + std::to_string(o.context));
  }
  if (o.width < 4 || o.width > 256 || o.width % 2 != 0)
    return InvalidArgumentError("detector meta: net.width must be even in [4, 256], got " +
                                std::to_string(o.width));
  return o;
}

ConvBnReluImpl::ConvBnReluImpl(int in, int out, int stride, int dilation) {
  conv_ = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 3)
                                                        .stride(stride)
                                                        .padding(dilation)
                                                        .dilation(dilation)
                                                        .bias(false)));
  bn_ = register_module("bn", torch::nn::BatchNorm2d(torch::nn::BatchNorm2dOptions(out)));
}

torch::Tensor ConvBnReluImpl::forward(torch::Tensor x) { return torch::relu(bn_->forward(conv_->forward(x))); }
torch::Tensor ConvBnReluImpl::pre_relu(torch::Tensor x) { return bn_->forward(conv_->forward(x)); }

DetectorNetImpl::DetectorNetImpl(const DetectorNetOptions& o) : options_(o) {
  const int w = o.width, w3 = o.width * 3 / 2, w4 = o.width * 2;
  // Stride 8: a narrow full-resolution stem (8 channels) keeps the cost of the stride-4 model.
  if (o.stride == 8) c0_ = register_module("c0", ConvBnRelu(3, 8, 2));
  c1_ = register_module("c1", ConvBnRelu(o.stride == 8 ? 8 : 3, 16, 2));
  c2a_ = register_module("c2a", ConvBnRelu(16, w, 2));
  c2b_ = register_module("c2b", ConvBnRelu(w, w));
  c3a_ = register_module("c3a", ConvBnRelu(w, w3, 2));
  c3b_ = register_module("c3b", ConvBnRelu(w3, w3));
  c4a_ = register_module("c4a", ConvBnRelu(w3, w4, 2));
  c4b_ = register_module("c4b", ConvBnRelu(w4, w4));
  c4c_ = register_module("c4c", ConvBnRelu(w4, w4, 1, 2));
  c4d_ = register_module("c4d", ConvBnRelu(w4, w4, 1, 2));
  auto one = [](int in, int out) { return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, 1)); };
  lat2_ = register_module("lat2", one(w, w));
  lat3_ = register_module("lat3", one(w3, w));
  lat4_ = register_module("lat4", one(w4, w));
  p2_ = register_module("p2", ConvBnRelu(w, w));
  heat_conv_ = register_module("heat_conv", ConvBnRelu(w, w));
  reg_conv_ = register_module("reg_conv", ConvBnRelu(w, w));
  heat_out_ = register_module("heat_out", one(w, 3));
  reg_out_ = register_module("reg_out", one(w, 16));
  for (int i = 0; i < o.context; ++i)
    ctx_.push_back(register_module("ctx" + std::to_string(i), ConvBnRelu(w4, w4, 1, 4 << i)));
  torch::NoGradGuard no_grad;
  for (auto& c : ctx_) c->named_parameters()["bn.weight"].zero_();  // starts as the identity
  heat_out_->bias.fill_(-2.19f);  // prior 0.1 (CenterNet)
  reg_out_->weight.mul_(0.1f);
  reg_out_->bias.zero_();
}

torch::Tensor DetectorNetImpl::forward(torch::Tensor x) {
  x = (x - 110.0) * (1.0 / 64.0);
  auto up2 = [](const torch::Tensor& t) {
    return torch::nn::functional::interpolate(
        t, torch::nn::functional::InterpolateFuncOptions().scale_factor(std::vector<double>{2.0, 2.0}).mode(
               torch::kNearest));
  };
  if (c0_) x = c0_->forward(x);
  torch::Tensor f1 = c1_->forward(x);
  torch::Tensor f2 = c2b_->forward(c2a_->forward(f1));
  torch::Tensor f3 = c3b_->forward(c3a_->forward(f2));
  torch::Tensor f4 = c4d_->forward(c4c_->forward(c4b_->forward(c4a_->forward(f3))));
  for (auto& c : ctx_) f4 = torch::relu(f4 + c->pre_relu(f4));
  torch::Tensor p4 = lat4_->forward(f4);
  torch::Tensor p3 = lat3_->forward(f3) + up2(p4);
  torch::Tensor p2 = p2_->forward(lat2_->forward(f2) + up2(p3));
  torch::Tensor heat = heat_out_->forward(heat_conv_->forward(p2));
  torch::Tensor reg = reg_out_->forward(reg_conv_->forward(p2));
  return torch::cat({heat, reg}, 1);
}

Status StatusFromTorchException(StatusCode code) {
  try {
    throw;
  } catch (const c10::Error& e) {
    return Status(code, e.what_without_backtrace());
  } catch (...) {
    return StatusFromCurrentException(code);
  }
}

void ToChannelsLast(torch::nn::Module& m) {
  torch::NoGradGuard no_grad;
  for (auto& p : m.parameters())
    if (p.dim() == 4) p.set_data(p.data().contiguous(torch::MemoryFormat::ChannelsLast));
  for (auto& b : m.buffers())
    if (b.dim() == 4) b.set_data(b.data().contiguous(torch::MemoryFormat::ChannelsLast));
}

Status SaveDetectorCheckpoint(const std::string& path, DetectorNet& net, Json meta,
                              torch::optim::Optimizer* optimizer) {
  meta["net"] = net->options().ToJson();
  return SaveModuleCheckpoint(path, *net, std::move(meta), kCheckpointFormat, kCheckpointVersion, optimizer,
                              "detector model");
}

StatusOr<LoadedDetector> LoadDetectorCheckpoint(const std::string& path,
                                                const std::string& expected_sha256) {
  return LoadTypedCheckpoint<LoadedDetector>(path, kCheckpointFormat, kCheckpointVersion, "detector model",
                                             expected_sha256);
}

StatusOr<Json> LoadDetectorTrainingState(const std::string& path, DetectorNet& net,
                                         torch::optim::Optimizer& optimizer) {
  return LoadTypedTrainingState<DetectorNetOptions>(path, net, optimizer, kCheckpointFormat, kCheckpointVersion,
                                                    "detector model");
}

}  // namespace gpos::nn
