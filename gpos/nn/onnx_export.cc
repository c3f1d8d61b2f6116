// gpos/nn/onnx_export.cc: ONNX graphs written node by node from LibTorch weights (see the header).
#include "gpos/nn/onnx_export.h"

#include <cmath>
#include <map>

#include "gpos/core/json.h"
#include "gpos/nn/checkpoint.h"
#include "gpos/nn/landmark_net.h"
#include "gpos/nn/onnx_graph.h"
#include "gpos/nn/pose_net.h"

namespace gpos::nn {

namespace {

struct DetectorWeights {
  std::map<std::string, torch::Tensor> t;
  StatusOr<torch::Tensor> Get(const std::string& name) const {
    auto it = t.find(name);
    if (it == t.end()) return InternalError("ONNX export: the detector has no tensor " + name);
    return it->second;
  }
};

}  // namespace

StatusOr<std::string> ExportDetectorOnnx(const LoadedDetector& model) {
  if (!model.net) return InvalidArgumentError("ONNX export: no network loaded");
  const Json codec = model.meta.value("codec", Json());
  if (!codec.is_object() || !codec.contains("input_width_px") || !codec.contains("input_height_px"))
    return InvalidArgumentError("ONNX export: the checkpoint's meta has no codec input size");
  const int64_t W = codec["input_width_px"].get<int64_t>(), H = codec["input_height_px"].get<int64_t>();
  try {
    torch::NoGradGuard no_grad;
    DetectorWeights w;
    for (const auto& p : model.net->named_parameters()) w.t[p.key()] = p.value().contiguous();
    for (const auto& b : model.net->named_buffers()) w.t[b.key()] = b.value().contiguous();

    OnnxGraph gw("gpos_detector", kOnnxOpset);
    gw.SetDocString("gpos hand/body/bed detector (docs/detector.md); input N x 3 x H x W float BGR 0..255; "
                    "output N x 19 x H/stride x W/stride, layout of gpos/stages/detector/detector_codec.h");
    gw.AddMetadata("gpos_meta", model.meta.dump());
    gw.AddMetadata("gpos_source_sha256", model.sha256);
    gw.AddInput(kOnnxInputName, {1, 3, H, W}, "batch");

    // A ConvBnRelu's conv with its BN folded in (FoldBatchNorm), no ReLU.
    auto conv_bn = [&](const std::string& mod, const std::string& x, int stride, int dilation) -> StatusOr<std::string> {
      GPOS_ASSIGN_OR_RETURN(torch::Tensor cw, w.Get(mod + ".conv.weight"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor gamma, w.Get(mod + ".bn.weight"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor beta, w.Get(mod + ".bn.bias"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor mean, w.Get(mod + ".bn.running_mean"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor var, w.Get(mod + ".bn.running_var"));
      const double eps = 1e-5;  // torch::nn::BatchNorm2dOptions default, used by ConvBnRelu
      auto [fw, fb] = FoldBatchNorm(cw, torch::Tensor(), gamma, beta, mean, var, eps);
      const std::string conv_out = gw.Fresh(mod + "_conv");
      gw.Conv(x, fw, fb, mod, {stride, dilation, dilation, 1}, mod + "/conv", conv_out);
      return conv_out;
    };
    // The whole ConvBnRelu.
    auto cbr = [&](const std::string& mod, const std::string& x, int stride, int dilation) -> StatusOr<std::string> {
      GPOS_ASSIGN_OR_RETURN(std::string conv_out, conv_bn(mod, x, stride, dilation));
      return gw.Relu(conv_out, mod + "/relu", gw.Fresh(mod));
    };
    auto conv1 = [&](const std::string& mod, const std::string& x) -> StatusOr<std::string> {
      GPOS_ASSIGN_OR_RETURN(torch::Tensor cw, w.Get(mod + ".weight"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor cb, w.Get(mod + ".bias"));
      OnnxConvSpec spec;
      spec.write_default_attrs = false;
      return gw.Conv(x, cw, cb, mod, spec, mod);
    };
    gw.DeclareResize(2);
    auto up2 = [&](const std::string& x) { return gw.ResizeNearest(x, 2); };
    auto add = [&](const std::string& a, const std::string& b) { return gw.Add(a, b); };

    gw.Node("Sub", {kOnnxInputName, gw.Scalar("norm_mean", 110.0f)}, "centred", "norm/sub");
    gw.Node("Mul", {"centred", gw.Scalar("norm_scale", static_cast<float>(1.0 / 64.0))}, "normalised", "norm/mul");
    std::string stem = "normalised";
    if (model.net_options.stride == 8) {
      GPOS_ASSIGN_OR_RETURN(stem, cbr("c0", "normalised", 2, 1));
    }
    GPOS_ASSIGN_OR_RETURN(std::string f1, cbr("c1", stem, 2, 1));
    GPOS_ASSIGN_OR_RETURN(std::string f2a, cbr("c2a", f1, 2, 1));
    GPOS_ASSIGN_OR_RETURN(std::string f2, cbr("c2b", f2a, 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string f3a, cbr("c3a", f2, 2, 1));
    GPOS_ASSIGN_OR_RETURN(std::string f3, cbr("c3b", f3a, 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string f4a, cbr("c4a", f3, 2, 1));
    GPOS_ASSIGN_OR_RETURN(std::string f4b, cbr("c4b", f4a, 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string f4c, cbr("c4c", f4b, 1, 2));
    GPOS_ASSIGN_OR_RETURN(std::string f4, cbr("c4d", f4c, 1, 2));
    for (int i = 0; i < model.net_options.context; ++i) {  // relu(x + bn(conv(x)))
      const std::string mod = "ctx" + std::to_string(i);
      GPOS_ASSIGN_OR_RETURN(std::string conv_out, conv_bn(mod, f4, 1, 4 << i));
      f4 = gw.Relu(add(f4, conv_out), mod + "/relu", gw.Fresh(mod));
    }
    GPOS_ASSIGN_OR_RETURN(std::string p4, conv1("lat4", f4));
    GPOS_ASSIGN_OR_RETURN(std::string l3, conv1("lat3", f3));
    const std::string p3 = add(l3, up2(p4));
    GPOS_ASSIGN_OR_RETURN(std::string l2, conv1("lat2", f2));
    GPOS_ASSIGN_OR_RETURN(std::string p2, cbr("p2", add(l2, up2(p3)), 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string hc, cbr("heat_conv", p2, 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string heat, conv1("heat_out", hc));
    GPOS_ASSIGN_OR_RETURN(std::string rc, cbr("reg_conv", p2, 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string reg, conv1("reg_out", rc));
    OnnxGraph::Int(gw.Node("Concat", {heat, reg}, kOnnxOutputName, "concat"), "axis", 1);
    const int64_t st = model.net_options.stride;
    gw.AddOutput(kOnnxOutputName, {1, 19, H / st, W / st}, "batch");
    return gw.Serialize();
  } catch (...) {
    return StatusFromTorchException().WithContext("ONNX export");
  }
}

Status ExportModelFile(const std::string& pt, const std::string& onnx_path) {
  GPOS_ASSIGN_OR_RETURN(CheckpointMeta cm, ReadCheckpointMeta(pt, "", 0, "model"));
  const std::string format = cm.meta.value("format", std::string("<missing>"));
  std::string bytes;
  if (format == "gpos-detector") {
    GPOS_ASSIGN_OR_RETURN(LoadedDetector m, LoadDetectorCheckpoint(pt));
    GPOS_ASSIGN_OR_RETURN(bytes, ExportDetectorOnnx(m));
  } else if (format == kLandmarkFormat) {
    GPOS_ASSIGN_OR_RETURN(LoadedLandmarkNet m, LoadLandmarkCheckpoint(pt));
    GPOS_ASSIGN_OR_RETURN(bytes, ExportLandmarkOnnx(m));
  } else if (format == kPoseFormat) {
    GPOS_ASSIGN_OR_RETURN(LoadedPoseNet m, LoadPoseCheckpoint(pt));
    GPOS_ASSIGN_OR_RETURN(bytes, ExportPoseOnnx(m));
  } else {
    return InvalidArgumentError("model " + pt + ": meta.format must be gpos-detector, gpos-landmarks or gpos-pose, got " +
                                format);
  }
  return WriteTextFileAtomic(onnx_path, bytes).WithContext("writing " + onnx_path);
}

}  // namespace gpos::nn
