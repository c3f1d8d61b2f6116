// gpos/nn/landmark_net.cc: the HRNet-style landmark network, checkpoints, ONNX (see the header).
#include "gpos/nn/landmark_net.h"

#include <set>
#include <stdexcept>

#include "gpos/nn/checkpoint.h"
#include "gpos/nn/detector_net.h"  // StatusFromTorchException
#include "gpos/nn/onnx_graph.h"

namespace gpos::nn {

namespace {
constexpr int kLandmarkVersion = 1;
constexpr const char* kArch = "gpos-hrnet-lite-v1";

torch::Tensor UpNearest(const torch::Tensor& x, int factor) {
  if (factor == 1) return x;
  const double f = factor;
  return torch::nn::functional::interpolate(
      x, torch::nn::functional::InterpolateFuncOptions().scale_factor(std::vector<double>{f, f}).mode(torch::kNearest));
}
}  // namespace

Status LandmarkNetOptions::Validate() const {
  if (input_size < 32 || input_size > 512 || input_size % 16 != 0)
    return InvalidArgumentError("landmark net: input_size must be a multiple of 16 in [32, 512], got " +
                                std::to_string(input_size));
  if (width < 4 || width > 128 || width % 2 != 0)
    return InvalidArgumentError("landmark net: width must be even in [4, 128], got " + std::to_string(width));
  if (num_modules < 1 || num_modules > 8)
    return InvalidArgumentError("landmark net: num_modules must be in [1, 8], got " + std::to_string(num_modules));
  if (blocks_per_module < 1 || blocks_per_module > 4)
    return InvalidArgumentError("landmark net: blocks_per_module must be in [1, 4], got " +
                                std::to_string(blocks_per_module));
  if (num_keypoints < 1 || num_keypoints > 256)
    return InvalidArgumentError("landmark net: num_keypoints must be in [1, 256], got " +
                                std::to_string(num_keypoints));
  return OkStatus();
}

Json LandmarkNetOptions::ToJson() const {
  return Json{{"arch", kArch},
              {"input_size", input_size},
              {"width", width},
              {"num_modules", num_modules},
              {"blocks_per_module", blocks_per_module},
              {"num_keypoints", num_keypoints}};
}

StatusOr<LandmarkNetOptions> LandmarkNetOptions::FromJson(const Json& j) {
  if (!j.is_object()) return InvalidArgumentError("landmark net options: not a JSON object");
  LandmarkNetOptions o;
  const std::set<std::string> known = {"arch", "input_size", "width", "num_modules", "blocks_per_module",
                                       "num_keypoints"};
  for (const auto& [k, v] : j.items()) {
    if (!known.count(k)) return InvalidArgumentError("landmark net options: unknown key '" + k + "'");
    if (k == "arch") {
      if (!v.is_string() || v.get<std::string>() != kArch)
        return InvalidArgumentError(std::string("landmark net options: arch must be ") + kArch + ", got " + v.dump());
      continue;
    }
    if (!v.is_number_integer())
      return InvalidArgumentError("landmark net options: " + k + " must be an integer, got " + v.dump());
    const int x = v.get<int>();
    if (k == "input_size") o.input_size = x;
    else if (k == "width") o.width = x;
    else if (k == "num_modules") o.num_modules = x;
    else if (k == "blocks_per_module") o.blocks_per_module = x;
    else if (k == "num_keypoints") o.num_keypoints = x;
  }
  GPOS_RETURN_IF_ERROR(o.Validate());
  return o;
}

// ---- blocks ----

BasicBlockImpl::BasicBlockImpl(int c) {
  c1 = register_module("c1", ConvBn(c, c, 3));
  c2 = register_module("c2", ConvBn(c, c, 3));
}

torch::Tensor BasicBlockImpl::forward(torch::Tensor x) {
  return torch::relu(c2->forward(torch::relu(c1->forward(x))) + x);
}

std::string BasicBlockImpl::ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix) const {
  const std::string y = c2->ToOnnx(g, c1->ToOnnx(g, x, prefix + ".c1", true), prefix + ".c2", false);
  return g.Relu(g.Add(y, x));
}

ExchangeModuleImpl::ExchangeModuleImpl(const std::vector<int>& widths, int blocks) : widths_(widths) {
  const int n = static_cast<int>(widths.size());
  for (int i = 0; i < n; ++i) {
    torch::nn::Sequential s;
    for (int b = 0; b < blocks; ++b) s->push_back(BasicBlock(widths[i]));
    blocks_.push_back(register_module("branch" + std::to_string(i), s));
  }
  fuse_.resize(n);
  for (int i = 0; i < n; ++i) {
    fuse_[i].resize(n);
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      torch::nn::Sequential s;
      if (j > i) {
        s->push_back(ConvBn(widths[j], widths[i], 1));
      } else {
        for (int k = 0; k < i - j; ++k) {
          const bool last = k == i - j - 1;
          s->push_back(ConvBn(widths[j], last ? widths[i] : widths[j], 3, 2));
        }
      }
      fuse_[i][j] = register_module("fuse" + std::to_string(i) + "_" + std::to_string(j), s);
    }
  }
}

std::vector<torch::Tensor> ExchangeModuleImpl::forward(std::vector<torch::Tensor> xs) {
  const int n = static_cast<int>(widths_.size());
  for (int i = 0; i < n; ++i) xs[i] = blocks_[i]->forward(xs[i]);
  std::vector<torch::Tensor> out(n);
  for (int i = 0; i < n; ++i) {
    torch::Tensor sum = xs[i];
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      torch::Tensor y = xs[j];
      if (j > i) {
        y = UpNearest(fuse_[i][j]->ptr<ConvBnImpl>(0)->forward(y), 1 << (j - i));
      } else {
        const int steps = static_cast<int>(fuse_[i][j]->size());
        for (int k = 0; k < steps; ++k) {
          y = fuse_[i][j]->ptr<ConvBnImpl>(k)->forward(y);
          if (k + 1 < steps) y = torch::relu(y);
        }
      }
      sum = sum + y;
    }
    out[i] = torch::relu(sum);
  }
  return out;
}

std::vector<std::string> ExchangeModuleImpl::ToOnnx(OnnxGraph& g, const std::vector<std::string>& in,
                                                    const std::string& prefix) const {
  const int n = static_cast<int>(widths_.size());
  std::vector<std::string> xs = in;
  for (int i = 0; i < n; ++i)
    for (size_t b = 0; b < blocks_[i]->size(); ++b)
      xs[i] = blocks_[i]->ptr<BasicBlockImpl>(b)->ToOnnx(
          g, xs[i], prefix + ".branch" + std::to_string(i) + "." + std::to_string(b));
  std::vector<std::string> out(n);
  for (int i = 0; i < n; ++i) {
    std::string sum = xs[i];
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      const std::string p = prefix + ".fuse" + std::to_string(i) + "_" + std::to_string(j);
      std::string y = xs[j];
      if (j > i) {
        y = g.ResizeNearest(fuse_[i][j]->ptr<ConvBnImpl>(0)->ToOnnx(g, y, p, false), 1 << (j - i));
      } else {
        const int steps = static_cast<int>(fuse_[i][j]->size());
        for (int k = 0; k < steps; ++k)
          y = fuse_[i][j]->ptr<ConvBnImpl>(k)->ToOnnx(g, y, p + "." + std::to_string(k), k + 1 < steps);
      }
      sum = g.Add(sum, y);
    }
    out[i] = g.Relu(sum);
  }
  return out;
}

// ---- network ----

LandmarkNetImpl::LandmarkNetImpl(const LandmarkNetOptions& o) : options_(o) {
  const Status s = o.Validate();
  if (!s.ok()) throw std::invalid_argument(s.message());
  const int w = o.width;
  stem1_ = register_module("stem1", ConvBn(3, w, 3, 2));
  stem3_ = register_module("stem3", ConvBn(w, 2 * w, 3, 2));
  t1_b0_ = register_module("t1_b0", ConvBn(2 * w, w, 3));
  t1_b1_ = register_module("t1_b1", ConvBn(2 * w, 2 * w, 3, 2));
  stage2_ = register_module("stage2", ExchangeModule(std::vector<int>{w, 2 * w}, o.blocks_per_module));
  t2_b2_ = register_module("t2_b2", ConvBn(2 * w, 4 * w, 3, 2));
  for (int m = 0; m < o.num_modules; ++m)
    stage3_.push_back(register_module("stage3_" + std::to_string(m),
                                      ExchangeModule(std::vector<int>{w, 2 * w, 4 * w}, o.blocks_per_module)));
  up1_ = register_module("up1", ConvBn(2 * w, w, 1));
  up2_ = register_module("up2", ConvBn(4 * w, w, 1));
  fuse4_ = register_module("fuse4", ConvBn(w, w, 3));
  out_ = register_module("out", torch::nn::Conv2d(torch::nn::Conv2dOptions(w, o.num_keypoints, 1)));
  torch::NoGradGuard no_grad;
  out_->weight.normal_(0.0, 0.01);  // HRNet's final layer init
  out_->bias.zero_();
}

torch::Tensor LandmarkNetImpl::forward(torch::Tensor x) {
  x = (x - 110.0) * (1.0 / 64.0);
  torch::Tensor skip = torch::relu(stem1_->forward(x));
  torch::Tensor s4 = torch::relu(stem3_->forward(skip));
  std::vector<torch::Tensor> b = {torch::relu(t1_b0_->forward(s4)), torch::relu(t1_b1_->forward(s4))};
  b = stage2_->forward(b);
  b.push_back(torch::relu(t2_b2_->forward(b[1])));
  for (auto& m : stage3_) b = m->forward(b);
  torch::Tensor f4 = torch::relu(b[0] + UpNearest(up1_->forward(b[1]), 2) + UpNearest(up2_->forward(b[2]), 4));
  f4 = torch::relu(fuse4_->forward(f4));
  torch::Tensor f2 = torch::relu(UpNearest(f4, 2) + skip);
  return out_->forward(f2);
}

std::string LandmarkNetImpl::ToOnnx(OnnxGraph& g, const std::string& crop) const {
  const std::string x = g.Mul(g.Sub(crop, g.Scalar("norm_mean", 110.0f)), g.Scalar("norm_scale", 1.0f / 64.0f));
  const std::string skip = stem1_->ToOnnx(g, x, "stem1", true);
  const std::string s4 = stem3_->ToOnnx(g, skip, "stem3", true);
  std::vector<std::string> b = {t1_b0_->ToOnnx(g, s4, "t1_b0", true), t1_b1_->ToOnnx(g, s4, "t1_b1", true)};
  b = stage2_->ToOnnx(g, b, "stage2");
  b.push_back(t2_b2_->ToOnnx(g, b[1], "t2_b2", true));
  for (size_t m = 0; m < stage3_.size(); ++m) b = stage3_[m]->ToOnnx(g, b, "stage3_" + std::to_string(m));
  std::string f4 = g.Add(g.Add(b[0], g.ResizeNearest(up1_->ToOnnx(g, b[1], "up1", false), 2)),
                         g.ResizeNearest(up2_->ToOnnx(g, b[2], "up2", false), 4));
  f4 = fuse4_->ToOnnx(g, g.Relu(f4), "fuse4", true);
  const std::string f2 = g.Relu(g.Add(g.ResizeNearest(f4, 2), skip));
  return g.Conv(f2, out_->weight, out_->bias, "out");
}

// ---- checkpoints and export ----

Status SaveLandmarkCheckpoint(const std::string& path, LandmarkNet& net, Json meta,
                              torch::optim::Optimizer* optimizer) {
  if (!meta.is_object()) meta = Json::object();
  meta["net"] = net->options().ToJson();
  return SaveModuleCheckpoint(path, *net, std::move(meta), kLandmarkFormat, kLandmarkVersion, optimizer,
                              "landmark model");
}

StatusOr<LoadedLandmarkNet> LoadLandmarkCheckpoint(const std::string& path, const std::string& expected_sha256) {
  return LoadTypedCheckpoint<LoadedLandmarkNet>(path, kLandmarkFormat, kLandmarkVersion, "landmark model", expected_sha256);
}

StatusOr<Json> LoadLandmarkTrainingState(const std::string& path, LandmarkNet& net,
                                         torch::optim::Optimizer& optimizer) {
  return LoadTypedTrainingState<LandmarkNetOptions>(path, net, optimizer, kLandmarkFormat, kLandmarkVersion,
                                                    "landmark model");
}

StatusOr<std::string> ExportLandmarkOnnx(const LoadedLandmarkNet& model) {
  if (!model.net) return InvalidArgumentError("ONNX export: no landmark network loaded");
  try {
    torch::NoGradGuard no_grad;
    const LandmarkNetOptions& o = model.net->options();
    const int64_t S = o.input_size, H = o.heatmap_size();
    OnnxGraph g("gpos_landmarks");
    g.SetDocString("gpos 2D hand landmark net (gpos/nn/landmark_net.h); input crop N x 3 x S x S float BGR 0..255; "
                   "output heatmaps N x K x S/2 x S/2, linear, Gaussian peak ~1 at each keypoint");
    g.AddMetadata("gpos_meta", model.meta.dump());
    g.AddMetadata("gpos_source_sha256", model.sha256);
    g.AddInput(kLandmarkOnnxInput, {1, 3, S, S});
    const std::string heat = model.net->ToOnnx(g, kLandmarkOnnxInput);
    g.Output(heat, kLandmarkOnnxOutput, {1, o.num_keypoints, H, H});
    return g.Serialize();
  } catch (...) {
    return StatusFromTorchException().WithContext("ONNX export of the landmark net");
  }
}

}  // namespace gpos::nn
