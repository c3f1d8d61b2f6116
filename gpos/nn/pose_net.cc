// gpos/nn/pose_net.cc: the dual-modality pose + gesture network, checkpoints, ONNX (see the header).
#include "gpos/nn/pose_net.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "gpos/core/hand.h"
#include "gpos/nn/checkpoint.h"
#include "gpos/nn/detector_net.h"  // StatusFromTorchException
#include "gpos/nn/onnx_graph.h"

namespace gpos::nn {

namespace {
constexpr int kPoseVersion = 1;
constexpr const char* kArch = "gpos-mobileone-dual-v1";
}  // namespace

std::array<int, 4> PoseNetOptions::channels() const {
  const int c1 = static_cast<int>(std::lround(64 * width_multipliers[0]));
  const int c2 = static_cast<int>(std::lround(128 * width_multipliers[1]));
  const int c3 = static_cast<int>(std::lround(256 * width_multipliers[2]));
  return {std::min(64, c1), c1, c2, c3};
}

Status PoseNetOptions::Validate() const {
  if (input_size < 64 || input_size > 512 || input_size % 32 != 0)
    return InvalidArgumentError("pose net: input_size must be a multiple of 32 in [64, 512], got " +
                                std::to_string(input_size));
  if (heatmap_channels < 1 || heatmap_channels > 256)
    return InvalidArgumentError("pose net: heatmap_channels must be in [1, 256], got " +
                                std::to_string(heatmap_channels));
  for (int i = 0; i < 3; ++i) {
    if (!(width_multipliers[i] >= 0.0625 && width_multipliers[i] <= 4.0))
      return InvalidArgumentError("pose net: width_multipliers[" + std::to_string(i) +
                                  "] must be in [0.0625, 4], got " + std::to_string(width_multipliers[i]));
    if (blocks[i] < 1 || blocks[i] > 16)
      return InvalidArgumentError("pose net: blocks[" + std::to_string(i) + "] must be in [1, 16], got " +
                                  std::to_string(blocks[i]));
  }
  if (branches < 1 || branches > 8)
    return InvalidArgumentError("pose net: branches must be in [1, 8], got " + std::to_string(branches));
  if (feature_dim < 8 || feature_dim > 4096)
    return InvalidArgumentError("pose net: feature_dim must be in [8, 4096], got " + std::to_string(feature_dim));
  if (mlp_hidden < 1 || mlp_hidden > 4096)
    return InvalidArgumentError("pose net: mlp_hidden must be in [1, 4096], got " + std::to_string(mlp_hidden));
  if (!(pose_scale_mm > 0.0 && pose_scale_mm < 1e4))
    return InvalidArgumentError("pose net: pose_scale_mm must be in (0, 10000), got " + std::to_string(pose_scale_mm));
  return OkStatus();
}

Json PoseNetOptions::ToJson() const {
  return Json{{"arch", kArch},
              {"input_size", input_size},
              {"heatmap_channels", heatmap_channels},
              {"width_multipliers", width_multipliers},
              {"blocks", blocks},
              {"branches", branches},
              {"feature_dim", feature_dim},
              {"mlp_hidden", mlp_hidden},
              {"pose_scale_mm", pose_scale_mm},
              {"fusion_sigmoid", fusion_sigmoid}};
}

StatusOr<PoseNetOptions> PoseNetOptions::FromJson(const Json& j) {
  if (!j.is_object()) return InvalidArgumentError("pose net options: not a JSON object");
  PoseNetOptions o;
  auto int_of = [](const std::string& k, const Json& v, int& out) -> Status {
    if (!v.is_number_integer())
      return InvalidArgumentError("pose net options: " + k + " must be an integer, got " + v.dump());
    out = v.get<int>();
    return OkStatus();
  };
  for (const auto& [k, v] : j.items()) {
    if (k == "arch") {
      if (!v.is_string() || v.get<std::string>() != kArch)
        return InvalidArgumentError(std::string("pose net options: arch must be ") + kArch + ", got " + v.dump());
    } else if (k == "input_size") {
      GPOS_RETURN_IF_ERROR(int_of(k, v, o.input_size));
    } else if (k == "heatmap_channels") {
      GPOS_RETURN_IF_ERROR(int_of(k, v, o.heatmap_channels));
    } else if (k == "branches") {
      GPOS_RETURN_IF_ERROR(int_of(k, v, o.branches));
    } else if (k == "feature_dim") {
      GPOS_RETURN_IF_ERROR(int_of(k, v, o.feature_dim));
    } else if (k == "mlp_hidden") {
      GPOS_RETURN_IF_ERROR(int_of(k, v, o.mlp_hidden));
    } else if (k == "width_multipliers" || k == "blocks") {
      if (!v.is_array() || v.size() != 3)
        return InvalidArgumentError("pose net options: " + k + " must be a list of 3 numbers, got " + v.dump());
      for (int i = 0; i < 3; ++i) {
        if (k == "blocks") {
          GPOS_RETURN_IF_ERROR(int_of(k + "[" + std::to_string(i) + "]", v[i], o.blocks[i]));
        } else {
          if (!v[i].is_number())
            return InvalidArgumentError("pose net options: width_multipliers must be numbers, got " + v.dump());
          o.width_multipliers[i] = v[i].get<double>();
        }
      }
    } else if (k == "pose_scale_mm") {
      if (!v.is_number()) return InvalidArgumentError("pose net options: pose_scale_mm must be a number, got " + v.dump());
      o.pose_scale_mm = v.get<double>();
    } else if (k == "fusion_sigmoid") {
      if (!v.is_boolean())
        return InvalidArgumentError("pose net options: fusion_sigmoid must be true or false, got " + v.dump());
      o.fusion_sigmoid = v.get<bool>();
    } else {
      return InvalidArgumentError("pose net options: unknown key '" + k + "'");
    }
  }
  GPOS_RETURN_IF_ERROR(o.Validate());
  return o;
}

// ---- MLP ----

MlpClassifierImpl::MlpClassifierImpl(int in, int hidden, int out) {
  fc1 = register_module("fc1", torch::nn::Linear(in, hidden));
  fc2 = register_module("fc2", torch::nn::Linear(hidden, out));
}

torch::Tensor MlpClassifierImpl::forward(torch::Tensor x) { return fc2->forward(torch::relu(fc1->forward(x))); }

std::string MlpClassifierImpl::ToOnnx(OnnxGraph& g, const std::string& x, const std::string& prefix) const {
  const std::string h = g.Relu(g.Gemm(x, fc1->weight, fc1->bias, prefix + ".fc1"));
  return g.Gemm(h, fc2->weight, fc2->bias, prefix + ".fc2");
}

// ---- network ----

PoseNetImpl::PoseNetImpl(const PoseNetOptions& o) : options_(o) {
  const Status s = o.Validate();
  if (!s.ok()) throw std::invalid_argument(s.message());
  const auto c = o.channels();
  const int k = o.branches;
  rgb_stem_ = register_module("rgb_stem", MobileOneBlock(3, c[0], 3, 2, 1, k));
  lmk_stem_ = register_module("lmk_stem", MobileOneBlock(o.heatmap_channels, c[0], 3, 1, 1, k));
  rgb_stage1_ = register_module("rgb_stage1", MakeMobileOneStage(c[0], c[1], o.blocks[0], 2, k));
  lmk_stage1_ = register_module("lmk_stage1", MakeMobileOneStage(c[0], c[1], o.blocks[0], 2, k));
  fuse_value_ = register_module("fuse_value", MobileOneUnit(2 * c[1], c[1], 1, k));
  fuse_weight_ = register_module("fuse_weight", MobileOneUnit(2 * c[1], c[1], 1, k));
  stage2_ = register_module("stage2", MakeMobileOneStage(c[1], c[2], o.blocks[1], 2, k));
  stage3_ = register_module("stage3", MakeMobileOneStage(c[2], c[3], o.blocks[2], 2, k));
  tail_local_ = register_module("tail_local", MobileOneUnit(c[3], o.feature_dim, 2, k));
  tail_global_ = register_module("tail_global", MobileOneUnit(c[3], o.feature_dim, 2, k));
  pose_mlp_ = register_module("pose_mlp", MlpClassifier(o.feature_dim, o.mlp_hidden, kNumHandKeypoints * 3));
  ok_mlp_ = register_module("ok_mlp", MlpClassifier(o.feature_dim, o.mlp_hidden, 1));
  cam_mlp_ = register_module("cam_mlp", MlpClassifier(o.feature_dim, o.mlp_hidden, 3));
  hagrid_mlp_ = register_module("hagrid_mlp", MlpClassifier(o.feature_dim, o.mlp_hidden, kNumHagridClasses));
}

PoseNetOutput PoseNetImpl::forward(torch::Tensor crop, torch::Tensor heatmaps) {
  torch::Tensor x_rgb = rgb_stage1_->forward(rgb_stem_->forward((crop - 110.0) * (1.0 / 64.0)));
  torch::Tensor x_lmk = lmk_stage1_->forward(lmk_stem_->forward(heatmaps));
  torch::Tensor cat = torch::cat({x_rgb, x_lmk}, 1);
  torch::Tensor w = fuse_weight_->forward(cat);
  if (options_.fusion_sigmoid) w = torch::sigmoid(w);
  torch::Tensor x = stage3_->forward(stage2_->forward(fuse_value_->forward(cat) * w));
  PoseNetOutput out;
  out.f_local = tail_local_->forward(x).mean({2, 3});
  out.f_global = tail_global_->forward(x).mean({2, 3});
  const int64_t n = crop.size(0);
  out.pose_mm = pose_mlp_->forward(out.f_local).view({n, kNumHandKeypoints, 3}) * options_.pose_scale_mm;
  out.ok_logit = ok_mlp_->forward(out.f_local).view({n});
  out.hagrid_logits = hagrid_mlp_->forward(out.f_local);
  out.cam_t = cam_mlp_->forward(out.f_global);
  return out;
}

std::vector<torch::nn::Module*> PoseNetImpl::TrunkModules() {
  return {rgb_stem_.get(),  lmk_stem_.get(),   rgb_stage1_.get(), lmk_stage1_.get(),  fuse_value_.get(),
          fuse_weight_.get(), stage2_.get(),   stage3_.get(),     tail_local_.get(),  tail_global_.get(),
          pose_mlp_.get(),  cam_mlp_.get()};
}

std::vector<torch::Tensor> PoseNetImpl::TrunkParameters() {
  std::vector<torch::Tensor> out;
  for (torch::nn::Module* m : TrunkModules())
    for (auto& p : m->parameters()) out.push_back(p);
  return out;
}

std::vector<torch::Tensor> PoseNetImpl::GestureParameters() { return ok_mlp_->parameters(); }
std::vector<torch::Tensor> PoseNetImpl::HagridParameters() { return hagrid_mlp_->parameters(); }

void PoseNetImpl::SetTrunkFrozen(bool frozen) {
  trunk_frozen_ = frozen;
  for (auto& p : TrunkParameters()) p.set_requires_grad(!frozen);
  train(is_training());
}

void PoseNetImpl::train(bool on) {
  torch::nn::Module::train(on);
  if (trunk_frozen_)
    for (torch::nn::Module* m : TrunkModules()) m->eval();
}

std::array<std::string, 4> PoseNetImpl::ToOnnx(OnnxGraph& g, const std::string& crop,
                                               const std::string& heatmaps) const {
  const std::string xn = g.Mul(g.Sub(crop, g.Scalar("norm_mean", 110.0f)), g.Scalar("norm_scale", 1.0f / 64.0f));
  const std::string x_rgb = MobileOneStageToOnnx(rgb_stage1_, g, rgb_stem_->ToOnnx(g, xn, "rgb_stem"), "rgb_stage1");
  const std::string x_lmk =
      MobileOneStageToOnnx(lmk_stage1_, g, lmk_stem_->ToOnnx(g, heatmaps, "lmk_stem"), "lmk_stage1");
  const std::string cat = g.Concat({x_rgb, x_lmk}, 1);
  const std::string v = fuse_value_->ToOnnx(g, cat, "fuse_value");
  std::string w = fuse_weight_->ToOnnx(g, cat, "fuse_weight");
  if (options_.fusion_sigmoid) w = g.Sigmoid(w);
  std::string x = g.Mul(v, w);
  x = MobileOneStageToOnnx(stage3_, g, MobileOneStageToOnnx(stage2_, g, x, "stage2"), "stage3");
  const std::string fl = g.Flatten(g.GlobalAveragePool(tail_local_->ToOnnx(g, x, "tail_local")));
  const std::string fg = g.Flatten(g.GlobalAveragePool(tail_global_->ToOnnx(g, x, "tail_global")));
  const std::string pose_raw = pose_mlp_->ToOnnx(g, fl, "pose_mlp");
  const std::string pose =
      g.Reshape(g.Mul(pose_raw, g.Scalar("pose_scale_mm", static_cast<float>(options_.pose_scale_mm))),
                {-1, kNumHandKeypoints, 3});
  return {pose, ok_mlp_->ToOnnx(g, fl, "ok_mlp"), hagrid_mlp_->ToOnnx(g, fl, "hagrid_mlp"),
          cam_mlp_->ToOnnx(g, fg, "cam_mlp")};
}

// ---- checkpoints and export ----

Status SavePoseCheckpoint(const std::string& path, PoseNet& net, Json meta, torch::optim::Optimizer* optimizer) {
  if (!meta.is_object()) meta = Json::object();
  meta["net"] = net->options().ToJson();
  return SaveModuleCheckpoint(path, *net, std::move(meta), kPoseFormat, kPoseVersion, optimizer, "pose model");
}

StatusOr<LoadedPoseNet> LoadPoseCheckpoint(const std::string& path, const std::string& expected_sha256) {
  return LoadTypedCheckpoint<LoadedPoseNet>(path, kPoseFormat, kPoseVersion, "pose model", expected_sha256);
}

StatusOr<Json> LoadPoseTrainingState(const std::string& path, PoseNet& net, torch::optim::Optimizer& optimizer) {
  return LoadTypedTrainingState<PoseNetOptions>(path, net, optimizer, kPoseFormat, kPoseVersion, "pose model");
}

StatusOr<std::string> ExportPoseOnnx(const LoadedPoseNet& model) {
  if (!model.net) return InvalidArgumentError("ONNX export: no pose network loaded");
  try {
    torch::NoGradGuard no_grad;
    const PoseNetOptions& o = model.net->options();
    const int64_t S = o.input_size, H = S / 2;
    OnnxGraph g("gpos_pose");
    g.SetDocString("gpos dual-modality 3D hand pose + gesture net (gpos/nn/pose_net.h), MobileOne re-parameterised; "
                   "inputs crop N x 3 x S x S float BGR 0..255 and heatmaps N x 21 x S/2 x S/2; outputs pose_mm "
                   "N x 21 x 3 (mm, root-relative), ok_logit N x 1, hagrid_logits N x 18, cam_t N x 3");
    g.AddMetadata("gpos_meta", model.meta.dump());
    g.AddMetadata("gpos_source_sha256", model.sha256);
    g.AddInput(kPoseOnnxCrop, {1, 3, S, S});
    g.AddInput(kPoseOnnxHeatmaps, {1, o.heatmap_channels, H, H});
    const auto outs = model.net->ToOnnx(g, kPoseOnnxCrop, kPoseOnnxHeatmaps);
    g.Output(outs[0], kPoseOnnxPose, {1, kNumHandKeypoints, 3});
    g.Output(outs[1], kPoseOnnxOk, {1, 1});
    g.Output(outs[2], kPoseOnnxHagrid, {1, kNumHagridClasses});
    g.Output(outs[3], kPoseOnnxCamT, {1, 3});
    return g.Serialize();
  } catch (...) {
    return StatusFromTorchException().WithContext("ONNX export of the pose net");
  }
}

}  // namespace gpos::nn
