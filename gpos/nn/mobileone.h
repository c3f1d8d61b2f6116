// gpos/nn/mobileone.h: MobileOne blocks (Vasu et al., "MobileOne: An Improved One millisecond
// Mobile Backbone", CVPR 2023) with structural re-parameterisation, as in Apple's reference
// implementation (ml-mobileone, MobileOneBlock): the same names (rbr_conv, rbr_scale, rbr_skip,
// reparam_conv) so weights can be compared with it.
//
// Training form of one block (K x K kernel, groups g, stride s, k over-parameterisation branches):
//
//        x ─┬─ conv KxK /s (g) ─ BN ─┐   ┐
//           ├─ ...  (k branches) ... ─┤   ┘ rbr_conv[0..k-1]
//           ├─ conv 1x1 /s (g) ─ BN ──┤     rbr_scale   (only when K > 1)
//           └─ BN ────────────────────┤     rbr_skip    (only when in == out and s == 1)
//                                     Σ ─ ReLU
//
// Inference form after Reparameterize(): x ─ conv KxK /s (g), with bias ─ ReLU (reparam_conv):
// every branch is linear in x in eval mode, so the BN-folded kernels are summed (the 1x1 kernel
// zero-padded to KxK at the centre, the identity as a KxK kernel with a 1 at the centre of its own
// channel). Re-parameterise only a network in eval mode whose BN statistics are final; the
// training branches are dropped (unregistered), so the module then holds reparam_conv alone.
//
// A MobileOne unit (the paper's building block of stages 1..4) is a depthwise 3x3 block
// (groups = in, stride s) followed by a pointwise 1x1 block (in -> out).
//
// Also here: ConvBn (conv without bias + BN, MobileOne's conv_bn), used by the landmark net too.
//
// Includes <torch/torch.h>: include only from training / export code.
//
//   MobileOneUnit unit(32, 64, /*stride=*/2, /*branches=*/4);
//   ...train...
//   net->eval();
//   int n = ReparameterizeMobileOne(*net);  // every MobileOneBlock below net, in place
#pragma once

#include <torch/torch.h>

#include <string>
#include <utility>

namespace gpos::nn {

class OnnxGraph;

// conv (no bias) + BatchNorm2d; padding dilation * (kernel / 2) ("same" for odd kernels).
class ConvBnImpl : public torch::nn::Module {
 public:
  ConvBnImpl(int in, int out, int kernel, int stride = 1, int groups = 1, int dilation = 1);
  torch::Tensor forward(torch::Tensor x);
  // The BN-folded kernel (out x in/groups x K x K) and bias (out), float, from running stats.
  std::pair<torch::Tensor, torch::Tensor> Fused() const;
  // Writes the folded Conv (and a ReLU when relu) into g; returns the output value name.
  std::string ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix, bool relu) const;

  torch::nn::Conv2d conv{nullptr};
  torch::nn::BatchNorm2d bn{nullptr};
  int stride = 1, padding = 0, groups = 1, dilation = 1;
};
TORCH_MODULE(ConvBn);

class MobileOneBlockImpl : public torch::nn::Module {
 public:
  // kernel: K (odd); groups: 1 (full), in (depthwise); branches: k >= 1.
  MobileOneBlockImpl(int in, int out, int kernel, int stride, int groups, int branches);
  torch::Tensor forward(torch::Tensor x);

  // Folds every branch into one KxK conv with bias (eval-mode BN statistics, double precision)
  // and switches forward to it. Idempotent.
  void Reparameterize();
  bool reparameterized() const { return !reparam_conv.is_empty(); }
  // The single conv's kernel and bias (computed from the branches unless re-parameterised).
  std::pair<torch::Tensor, torch::Tensor> FusedKernelBias() const;
  // Writes the inference form (Conv with bias + ReLU) into g; returns the output value name.
  std::string ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix) const;

  int in_channels() const { return in_; }
  int out_channels() const { return out_; }

 private:
  int in_, out_, kernel_, stride_, groups_, branches_;
  torch::nn::ModuleList rbr_conv{nullptr};
  ConvBn rbr_scale{nullptr};
  torch::nn::BatchNorm2d rbr_skip{nullptr};
  torch::nn::Conv2d reparam_conv{nullptr};
};
TORCH_MODULE(MobileOneBlock);

// Depthwise 3x3 MobileOne block (stride s) then pointwise 1x1 MobileOne block (in -> out).
class MobileOneUnitImpl : public torch::nn::Module {
 public:
  MobileOneUnitImpl(int in, int out, int stride, int branches);
  torch::Tensor forward(torch::Tensor x);
  std::string ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix) const;

  MobileOneBlock dw{nullptr}, pw{nullptr};
};
TORCH_MODULE(MobileOneUnit);

// A stage: `count` units, the first in -> out with stride s, the rest out -> out, stride 1.
torch::nn::Sequential MakeMobileOneStage(int in, int out, int count, int stride, int branches);
// Writes a stage made by MakeMobileOneStage into g.
std::string MobileOneStageToOnnx(const torch::nn::Sequential& stage, OnnxGraph& g, const std::string& x,
                                 const std::string& prefix);

// Re-parameterises every MobileOneBlock in the module tree rooted at m (m included); returns how
// many were converted (already re-parameterised blocks are counted too).
int ReparameterizeMobileOne(torch::nn::Module& m);

}  // namespace gpos::nn
