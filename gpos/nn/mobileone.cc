// gpos/nn/mobileone.cc: MobileOne blocks and their re-parameterisation (see the header).
#include "gpos/nn/mobileone.h"

#include <memory>
#include <stdexcept>

#include "gpos/nn/onnx_graph.h"

namespace gpos::nn {

ConvBnImpl::ConvBnImpl(int in, int out, int kernel, int stride_, int groups_, int dilation_)
    : stride(stride_), padding(dilation_ * (kernel / 2)), groups(groups_), dilation(dilation_) {
  conv = register_module("conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, kernel)
                                                       .stride(stride)
                                                       .padding(padding)
                                                       .dilation(dilation)
                                                       .groups(groups)
                                                       .bias(false)));
  bn = register_module("bn", torch::nn::BatchNorm2d(torch::nn::BatchNorm2dOptions(out)));
}

torch::Tensor ConvBnImpl::forward(torch::Tensor x) { return bn->forward(conv->forward(x)); }

std::pair<torch::Tensor, torch::Tensor> ConvBnImpl::Fused() const {
  return FoldBatchNorm(conv->weight, torch::Tensor(), *bn);
}

std::string ConvBnImpl::ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix, bool relu) const {
  auto [w, b] = Fused();
  const std::string y = g.Conv(x, w, b, prefix, {stride, padding, dilation, groups});
  return relu ? g.Relu(y) : y;
}

MobileOneBlockImpl::MobileOneBlockImpl(int in, int out, int kernel, int stride, int groups, int branches)
    : in_(in), out_(out), kernel_(kernel), stride_(stride), groups_(groups), branches_(branches) {
  if (kernel % 2 != 1 || branches < 1 || in % groups != 0 || out % groups != 0)
    throw std::invalid_argument("MobileOneBlock: kernel must be odd, branches >= 1, groups must divide in and out");
  rbr_conv = register_module("rbr_conv", torch::nn::ModuleList());
  for (int i = 0; i < branches; ++i) rbr_conv->push_back(ConvBn(in, out, kernel, stride, groups));
  if (kernel > 1) rbr_scale = register_module("rbr_scale", ConvBn(in, out, 1, stride, groups));
  if (in == out && stride == 1)
    rbr_skip = register_module("rbr_skip", torch::nn::BatchNorm2d(torch::nn::BatchNorm2dOptions(in)));
}

torch::Tensor MobileOneBlockImpl::forward(torch::Tensor x) {
  if (reparameterized()) return torch::relu(reparam_conv->forward(x));
  torch::Tensor out = rbr_conv->ptr<ConvBnImpl>(0)->forward(x);
  for (int i = 1; i < branches_; ++i) out = out + rbr_conv->ptr<ConvBnImpl>(i)->forward(x);
  if (!rbr_scale.is_empty()) out = out + rbr_scale->forward(x);
  if (!rbr_skip.is_empty()) out = out + rbr_skip->forward(x);
  return torch::relu(out);
}

std::pair<torch::Tensor, torch::Tensor> MobileOneBlockImpl::FusedKernelBias() const {
  torch::NoGradGuard no_grad;
  if (reparameterized())
    return {reparam_conv->weight.detach().clone(), reparam_conv->bias.detach().clone()};
  const auto dopt = torch::TensorOptions().dtype(torch::kDouble);
  torch::Tensor w = torch::zeros({out_, in_ / groups_, kernel_, kernel_}, dopt);
  torch::Tensor b = torch::zeros({out_}, dopt);
  for (int i = 0; i < branches_; ++i) {
    auto [wi, bi] = rbr_conv->ptr<ConvBnImpl>(i)->Fused();
    w += wi.to(torch::kDouble);
    b += bi.to(torch::kDouble);
  }
  const int c = kernel_ / 2;
  if (!rbr_scale.is_empty()) {
    auto [ws, bs] = rbr_scale->Fused();  // 1x1, zero-padded to KxK at the centre
    w.slice(2, c, c + 1).slice(3, c, c + 1) += ws.to(torch::kDouble);
    b += bs.to(torch::kDouble);
  }
  if (!rbr_skip.is_empty()) {
    // Identity as a conv kernel: output channel i reads input channel i, which is channel
    // i % (in / groups) of its group.
    const int per_group = in_ / groups_;
    torch::Tensor id = torch::zeros({out_, per_group, kernel_, kernel_}, dopt);
    auto acc = id.accessor<double, 4>();
    for (int i = 0; i < out_; ++i) acc[i][i % per_group][c][c] = 1.0;
    auto [wk, bk] = FoldBatchNorm(id, torch::Tensor(), *rbr_skip);
    w += wk.to(torch::kDouble);
    b += bk.to(torch::kDouble);
  }
  return {w.to(torch::kFloat), b.to(torch::kFloat)};
}

void MobileOneBlockImpl::Reparameterize() {
  if (reparameterized()) return;
  auto [w, b] = FusedKernelBias();
  reparam_conv = register_module("reparam_conv", torch::nn::Conv2d(torch::nn::Conv2dOptions(in_, out_, kernel_)
                                                                       .stride(stride_)
                                                                       .padding(kernel_ / 2)
                                                                       .groups(groups_)
                                                                       .bias(true)));
  {
    torch::NoGradGuard no_grad;
    reparam_conv->weight.copy_(w);
    reparam_conv->bias.copy_(b);
  }
  // The conv lives where the branches did (e.g. channels_last stays channels_last).
  const auto& ref = rbr_conv->ptr<ConvBnImpl>(0)->conv->weight;
  reparam_conv->to(ref.device());
  if (ref.is_contiguous(torch::MemoryFormat::ChannelsLast) && !ref.is_contiguous()) {
    torch::NoGradGuard no_grad;
    reparam_conv->weight.set_data(reparam_conv->weight.data().contiguous(torch::MemoryFormat::ChannelsLast));
  }
  reparam_conv->train(is_training());
  unregister_module("rbr_conv");
  rbr_conv = torch::nn::ModuleList(nullptr);
  if (!rbr_scale.is_empty()) {
    unregister_module("rbr_scale");
    rbr_scale = ConvBn(nullptr);
  }
  if (!rbr_skip.is_empty()) {
    unregister_module("rbr_skip");
    rbr_skip = torch::nn::BatchNorm2d(nullptr);
  }
}

std::string MobileOneBlockImpl::ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix) const {
  auto [w, b] = FusedKernelBias();
  return g.Relu(g.Conv(x, w, b, prefix, {stride_, kernel_ / 2, 1, groups_}));
}

MobileOneUnitImpl::MobileOneUnitImpl(int in, int out, int stride, int branches) {
  dw = register_module("dw", MobileOneBlock(in, in, 3, stride, in, branches));
  pw = register_module("pw", MobileOneBlock(in, out, 1, 1, 1, branches));
}

torch::Tensor MobileOneUnitImpl::forward(torch::Tensor x) { return pw->forward(dw->forward(x)); }

std::string MobileOneUnitImpl::ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix) const {
  return pw->ToOnnx(g, dw->ToOnnx(g, x, prefix + ".dw"), prefix + ".pw");
}

torch::nn::Sequential MakeMobileOneStage(int in, int out, int count, int stride, int branches) {
  torch::nn::Sequential s;
  for (int i = 0; i < count; ++i) s->push_back(MobileOneUnit(i == 0 ? in : out, out, i == 0 ? stride : 1, branches));
  return s;
}

std::string MobileOneStageToOnnx(const torch::nn::Sequential& stage, OnnxGraph& g, const std::string& x,
                                 const std::string& prefix) {
  std::string y = x;
  for (size_t i = 0; i < stage->size(); ++i)
    y = stage->ptr<MobileOneUnitImpl>(i)->ToOnnx(g, y, prefix + "." + std::to_string(i));
  return y;
}

int ReparameterizeMobileOne(torch::nn::Module& m) {
  int n = 0;
  if (auto* self = dynamic_cast<MobileOneBlockImpl*>(&m)) {
    self->Reparameterize();
    return 1;
  }
  for (const auto& child : m.modules(/*include_self=*/false)) {
    if (auto* b = dynamic_cast<MobileOneBlockImpl*>(child.get())) {
      b->Reparameterize();
      ++n;
    }
  }
  return n;
}

}  // namespace gpos::nn
