// gpos/nn/onnx_graph.h: a small writer for hand-built ONNX graphs (opset 11) from LibTorch
// weights, shared by every exporter in gpos/nn (detector, landmark net, pose net).
//
// Why by hand: LibTorch's C++ frontend has no ONNX exporter, and writing the few operators our
// networks use keeps the graph exactly what OpenCV DNN runs fast (PERF-NOTES.md): folded
// Conv + bias, ReLU, Add/Mul, nearest Resize, GlobalAveragePool, Gemm.
//
// Conventions:
//   - every tensor is float32, initialisers are raw_data, in the order they are added
//   - value names are given, or made unique by Fresh(base) = base + "_" + counter
//   - inputs and outputs declare their full shape, the batch dimension symbolic ("batch");
//     OpenCV 4.6's importer wants the shapes
//   - Serialize() runs onnx::checker::check_model and returns the ModelProto bytes; the same
//     calls in the same order give the same bytes (exports are reproducible)
//
//   OnnxGraph g("gpos_landmarks");
//   g.AddInput("crop", {1, 3, 96, 96});
//   auto [w, b] = FoldBatchNorm(conv->weight, {}, *bn);
//   std::string y = g.Relu(g.Conv("crop", w, b, "stem", {/*stride*/ 2, /*pad*/ 1}));
//   g.Output(y, "heatmaps", {1, 21, 48, 48});
//   GPOS_ASSIGN_OR_RETURN(std::string bytes, g.Serialize());
//
// Include only from .cc files in gpos/nn (it includes <torch/torch.h>); the ONNX protobuf types
// stay inside onnx_graph.cc.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "gpos/core/status.h"

namespace onnx {
class NodeProto;
}  // namespace onnx

namespace gpos::nn {

// Attributes of an ONNX Conv. kernel_shape comes from the weight (out x in/group x kH x kW).
struct OnnxConvSpec {
  int64_t stride = 1;
  int64_t pad = 0;       // the same on every side
  int64_t dilation = 1;
  int64_t group = 1;
  // false: only kernel_shape is written and the rest must be ONNX defaults (stride 1, pad 0,
  // dilation 1, group 1); the detector's 1x1 convolutions were exported that way.
  bool write_default_attrs = true;
};

// Folds inference-mode batch norm into the preceding convolution, in double precision:
//   W' = W * g / sqrt(var + eps)   (per output channel),   b' = beta + (b - mean) * g / sqrt(var + eps)
// conv_b may be undefined (a bias-free convolution). Returns float tensors (W' with W's shape,
// b' of size out). Works for grouped and depthwise weights (the scale is per output channel).
std::pair<torch::Tensor, torch::Tensor> FoldBatchNorm(const torch::Tensor& conv_w, const torch::Tensor& conv_b,
                                                      const torch::Tensor& gamma, const torch::Tensor& beta,
                                                      const torch::Tensor& running_mean,
                                                      const torch::Tensor& running_var, double eps);
std::pair<torch::Tensor, torch::Tensor> FoldBatchNorm(const torch::Tensor& conv_w, const torch::Tensor& conv_b,
                                                      const torch::nn::BatchNorm2dImpl& bn);

class OnnxGraph {
 public:
  // graph_name: GraphProto.name; opset: the default-domain opset import.
  explicit OnnxGraph(const std::string& graph_name, int64_t opset = 11);
  ~OnnxGraph();
  OnnxGraph(const OnnxGraph&) = delete;
  OnnxGraph& operator=(const OnnxGraph&) = delete;

  // Model-level fields.
  void SetDocString(const std::string& doc);
  void AddMetadata(const std::string& key, const std::string& value);

  // Graph inputs and outputs (float). dims[0] is written as the symbolic dimension batch_name
  // (empty batch_name: all dimensions fixed).
  void AddInput(const std::string& name, const std::vector<int64_t>& dims, const std::string& batch_name = "batch");
  void AddOutput(const std::string& name, const std::vector<int64_t>& dims, const std::string& batch_name = "batch");
  // Makes value x the graph output `name`: renames the output of the node that produced x (no
  // Identity node) and declares the output. x must not be consumed by a node yet.
  void Output(const std::string& x, const std::string& name, const std::vector<int64_t>& dims,
              const std::string& batch_name = "batch");

  // Initialisers.
  std::string Initializer(const std::string& name, const torch::Tensor& t);  // float32, raw_data
  std::string Scalar(const std::string& name, float v);                      // shape {1}
  std::string Int64Initializer(const std::string& name, const std::vector<int64_t>& v);

  // A unique value name: base + "_" + counter.
  std::string Fresh(const std::string& base);

  // A raw node (for what the helpers below do not cover) and attribute setters.
  onnx::NodeProto* Node(const std::string& op, const std::vector<std::string>& in, const std::string& out,
                        const std::string& name);
  static void Ints(onnx::NodeProto* n, const std::string& name, const std::vector<int64_t>& v);
  static void Int(onnx::NodeProto* n, const std::string& name, int64_t v);
  static void Float(onnx::NodeProto* n, const std::string& name, float v);
  static void Str(onnx::NodeProto* n, const std::string& name, const std::string& v);

  // Operators. `prefix` names the initialisers (prefix.w, prefix.b) and, when out / node_name
  // are empty, the output (Fresh(prefix)) and the node (= the output name). Each returns the
  // output value name.
  std::string Conv(const std::string& x, const torch::Tensor& w, const torch::Tensor& b, const std::string& prefix,
                   const OnnxConvSpec& spec = {}, const std::string& node_name = "", const std::string& out = "");
  // torch::nn::Linear as Gemm(x, W, b) with transB = 1: x N x in, W out x in, b out.
  std::string Gemm(const std::string& x, const torch::Tensor& w, const torch::Tensor& b, const std::string& prefix);
  std::string Relu(const std::string& x, const std::string& node_name = "", const std::string& out = "");
  std::string Sigmoid(const std::string& x);
  std::string Add(const std::string& a, const std::string& b);
  std::string Sub(const std::string& a, const std::string& b);
  std::string Mul(const std::string& a, const std::string& b);
  std::string Concat(const std::vector<std::string>& xs, int64_t axis);
  // Upsampling by an integer factor: nearest (asymmetric, floor: torch's "nearest") or bilinear
  // (half_pixel: torch's bilinear with align_corners = false).
  // Their roi and scales initialisers ("resize_roi", "resize_scales" for factor 2,
  // "resize_scales_x<f>" otherwise) are shared by the graph and added on first use, or earlier by
  // DeclareResize (fixes their place in the initialiser list).
  void DeclareResize(int64_t factor);
  std::string ResizeNearest(const std::string& x, int64_t factor);
  std::string ResizeBilinear(const std::string& x, int64_t factor);
  std::string GlobalAveragePool(const std::string& x);
  std::string Flatten(const std::string& x, int64_t axis = 1);
  // shape: as ONNX Reshape (0 copies, -1 infers).
  std::string Reshape(const std::string& x, const std::vector<int64_t>& shape);

  // Checks the model (onnx::checker::check_model) and serialises it. Call once, last.
  StatusOr<std::string> Serialize();

 private:
  bool HasInitializer(const std::string& name) const;
  struct Impl;
  std::unique_ptr<Impl> impl_;
  int counter_ = 0;
};

}  // namespace gpos::nn
