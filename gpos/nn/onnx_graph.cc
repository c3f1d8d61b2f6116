// gpos/nn/onnx_graph.cc: the ONNX graph writer (see the header).
#include "gpos/nn/onnx_graph.h"

#include <onnx/checker.h>
#include <onnx/onnx_pb.h>

#include "gpos/nn/detector_net.h"  // StatusFromTorchException

namespace gpos::nn {

std::pair<torch::Tensor, torch::Tensor> FoldBatchNorm(const torch::Tensor& conv_w, const torch::Tensor& conv_b,
                                                      const torch::Tensor& gamma, const torch::Tensor& beta,
                                                      const torch::Tensor& running_mean,
                                                      const torch::Tensor& running_var, double eps) {
  torch::NoGradGuard no_grad;
  const torch::Tensor scale = gamma.detach().to(torch::kDouble) / torch::sqrt(running_var.detach().to(torch::kDouble) + eps);
  std::vector<int64_t> view(conv_w.dim(), 1);
  view[0] = -1;
  torch::Tensor w = (conv_w.detach().to(torch::kDouble) * scale.view(view)).to(torch::kFloat).contiguous();
  torch::Tensor b = beta.detach().to(torch::kDouble) - running_mean.detach().to(torch::kDouble) * scale;
  if (conv_b.defined()) b = b + conv_b.detach().to(torch::kDouble) * scale;
  return {w, b.to(torch::kFloat).contiguous()};
}

std::pair<torch::Tensor, torch::Tensor> FoldBatchNorm(const torch::Tensor& conv_w, const torch::Tensor& conv_b,
                                                      const torch::nn::BatchNorm2dImpl& bn) {
  return FoldBatchNorm(conv_w, conv_b, bn.weight, bn.bias, bn.running_mean, bn.running_var, bn.options.eps());
}

struct OnnxGraph::Impl {
  onnx::ModelProto model;
  onnx::GraphProto* graph = nullptr;
};

namespace {

void SetTensorType(onnx::ValueInfoProto* v, const std::string& name, const std::vector<int64_t>& dims,
                   const std::string& batch_name) {
  v->set_name(name);
  auto* tt = v->mutable_type()->mutable_tensor_type();
  tt->set_elem_type(onnx::TensorProto::FLOAT);
  auto* shape = tt->mutable_shape();
  for (size_t i = 0; i < dims.size(); ++i) {
    auto* d = shape->add_dim();
    if (i == 0 && !batch_name.empty()) d->set_dim_param(batch_name);
    else d->set_dim_value(dims[i]);
  }
}

}  // namespace

OnnxGraph::OnnxGraph(const std::string& graph_name, int64_t opset) : impl_(std::make_unique<Impl>()) {
  onnx::ModelProto& m = impl_->model;
  m.set_ir_version(7);
  m.set_producer_name("gpos");
  m.set_producer_version("1");
  m.add_opset_import()->set_version(opset);
  impl_->graph = m.mutable_graph();
  impl_->graph->set_name(graph_name);
}

OnnxGraph::~OnnxGraph() = default;

void OnnxGraph::SetDocString(const std::string& doc) { impl_->model.set_doc_string(doc); }

void OnnxGraph::AddMetadata(const std::string& key, const std::string& value) {
  auto* p = impl_->model.add_metadata_props();
  p->set_key(key);
  p->set_value(value);
}

void OnnxGraph::AddInput(const std::string& name, const std::vector<int64_t>& dims, const std::string& batch_name) {
  SetTensorType(impl_->graph->add_input(), name, dims, batch_name);
}

void OnnxGraph::AddOutput(const std::string& name, const std::vector<int64_t>& dims, const std::string& batch_name) {
  SetTensorType(impl_->graph->add_output(), name, dims, batch_name);
}

void OnnxGraph::Output(const std::string& x, const std::string& name, const std::vector<int64_t>& dims,
                       const std::string& batch_name) {
  onnx::GraphProto* g = impl_->graph;
  for (int i = g->node_size() - 1; i >= 0; --i) {
    onnx::NodeProto* n = g->mutable_node(i);
    for (int o = 0; o < n->output_size(); ++o)
      if (n->output(o) == x) n->set_output(o, name);
  }
  AddOutput(name, dims, batch_name);
}

std::string OnnxGraph::Initializer(const std::string& name, const torch::Tensor& t) {
  torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
  onnx::TensorProto* p = impl_->graph->add_initializer();
  p->set_name(name);
  p->set_data_type(onnx::TensorProto::FLOAT);
  for (int64_t d : c.sizes()) p->add_dims(d);
  p->set_raw_data(std::string(reinterpret_cast<const char*>(c.data_ptr<float>()), c.numel() * sizeof(float)));
  return name;
}

std::string OnnxGraph::Scalar(const std::string& name, float v) { return Initializer(name, torch::full({1}, v)); }

std::string OnnxGraph::Int64Initializer(const std::string& name, const std::vector<int64_t>& v) {
  onnx::TensorProto* p = impl_->graph->add_initializer();
  p->set_name(name);
  p->set_data_type(onnx::TensorProto::INT64);
  p->add_dims(static_cast<int64_t>(v.size()));
  for (int64_t x : v) p->add_int64_data(x);
  return name;
}

std::string OnnxGraph::Fresh(const std::string& base) { return base + "_" + std::to_string(counter_++); }

onnx::NodeProto* OnnxGraph::Node(const std::string& op, const std::vector<std::string>& in, const std::string& out,
                                 const std::string& name) {
  onnx::NodeProto* n = impl_->graph->add_node();
  n->set_op_type(op);
  n->set_name(name);
  for (const auto& i : in) n->add_input(i);
  n->add_output(out);
  return n;
}

void OnnxGraph::Ints(onnx::NodeProto* n, const std::string& name, const std::vector<int64_t>& v) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INTS);
  for (int64_t x : v) a->add_ints(x);
}

void OnnxGraph::Int(onnx::NodeProto* n, const std::string& name, int64_t v) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INT);
  a->set_i(v);
}

void OnnxGraph::Float(onnx::NodeProto* n, const std::string& name, float v) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::FLOAT);
  a->set_f(v);
}

void OnnxGraph::Str(onnx::NodeProto* n, const std::string& name, const std::string& v) {
  onnx::AttributeProto* a = n->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::STRING);
  a->set_s(v);
}

std::string OnnxGraph::Conv(const std::string& x, const torch::Tensor& w, const torch::Tensor& b,
                            const std::string& prefix, const OnnxConvSpec& s, const std::string& node_name,
                            const std::string& out) {
  const std::string wn = Initializer(prefix + ".w", w);
  std::vector<std::string> in = {x, wn};
  if (b.defined()) in.push_back(Initializer(prefix + ".b", b));
  const std::string o = out.empty() ? Fresh(prefix) : out;
  onnx::NodeProto* n = Node("Conv", in, o, node_name.empty() ? o : node_name);
  Ints(n, "kernel_shape", {w.size(2), w.size(3)});
  if (s.write_default_attrs || s.stride != 1) Ints(n, "strides", {s.stride, s.stride});
  if (s.write_default_attrs || s.pad != 0) Ints(n, "pads", {s.pad, s.pad, s.pad, s.pad});
  if (s.write_default_attrs || s.dilation != 1) Ints(n, "dilations", {s.dilation, s.dilation});
  if (s.write_default_attrs || s.group != 1) Int(n, "group", s.group);
  return o;
}

std::string OnnxGraph::Gemm(const std::string& x, const torch::Tensor& w, const torch::Tensor& b,
                            const std::string& prefix) {
  const std::string wn = Initializer(prefix + ".w", w), bn = Initializer(prefix + ".b", b);
  const std::string o = Fresh(prefix);
  onnx::NodeProto* n = Node("Gemm", {x, wn, bn}, o, o);
  Float(n, "alpha", 1.0f);
  Float(n, "beta", 1.0f);
  Int(n, "transB", 1);
  return o;
}

std::string OnnxGraph::Relu(const std::string& x, const std::string& node_name, const std::string& out) {
  const std::string o = out.empty() ? Fresh("relu") : out;
  Node("Relu", {x}, o, node_name.empty() ? o : node_name);
  return o;
}

std::string OnnxGraph::Sigmoid(const std::string& x) {
  const std::string o = Fresh("sigmoid");
  Node("Sigmoid", {x}, o, o);
  return o;
}

std::string OnnxGraph::Add(const std::string& a, const std::string& b) {
  const std::string o = Fresh("add");
  Node("Add", {a, b}, o, o);
  return o;
}

std::string OnnxGraph::Sub(const std::string& a, const std::string& b) {
  const std::string o = Fresh("sub");
  Node("Sub", {a, b}, o, o);
  return o;
}

std::string OnnxGraph::Mul(const std::string& a, const std::string& b) {
  const std::string o = Fresh("mul");
  Node("Mul", {a, b}, o, o);
  return o;
}

std::string OnnxGraph::Concat(const std::vector<std::string>& xs, int64_t axis) {
  const std::string o = Fresh("concat");
  Int(Node("Concat", xs, o, o), "axis", axis);
  return o;
}

namespace {
std::string ResizeScalesName(int64_t factor) {
  return factor == 2 ? "resize_scales" : "resize_scales_x" + std::to_string(factor);
}
}  // namespace

void OnnxGraph::DeclareResize(int64_t factor) {
  if (!HasInitializer("resize_roi")) Initializer("resize_roi", torch::zeros({0}));
  const std::string scales = ResizeScalesName(factor);
  const float f = static_cast<float>(factor);
  if (!HasInitializer(scales)) Initializer(scales, torch::tensor({1.0f, 1.0f, f, f}));
}

std::string OnnxGraph::ResizeNearest(const std::string& x, int64_t factor) {
  DeclareResize(factor);
  const std::string o = Fresh("up" + std::to_string(factor));
  onnx::NodeProto* n = Node("Resize", {x, "resize_roi", ResizeScalesName(factor)}, o, o);
  Str(n, "mode", "nearest");
  Str(n, "coordinate_transformation_mode", "asymmetric");
  Str(n, "nearest_mode", "floor");
  return o;
}

std::string OnnxGraph::ResizeBilinear(const std::string& x, int64_t factor) {
  DeclareResize(factor);
  const std::string o = Fresh("bilinear" + std::to_string(factor));
  onnx::NodeProto* n = Node("Resize", {x, "resize_roi", ResizeScalesName(factor)}, o, o);
  Str(n, "mode", "linear");
  Str(n, "coordinate_transformation_mode", "half_pixel");
  return o;
}

bool OnnxGraph::HasInitializer(const std::string& name) const {
  for (const auto& t : impl_->graph->initializer())
    if (t.name() == name) return true;
  return false;
}

std::string OnnxGraph::GlobalAveragePool(const std::string& x) {
  const std::string o = Fresh("gap");
  Node("GlobalAveragePool", {x}, o, o);
  return o;
}

std::string OnnxGraph::Flatten(const std::string& x, int64_t axis) {
  const std::string o = Fresh("flatten");
  Int(Node("Flatten", {x}, o, o), "axis", axis);
  return o;
}

std::string OnnxGraph::Reshape(const std::string& x, const std::vector<int64_t>& shape) {
  const std::string o = Fresh("reshape");
  const std::string s = Int64Initializer(o + ".shape", shape);
  Node("Reshape", {x, s}, o, o);
  return o;
}

StatusOr<std::string> OnnxGraph::Serialize() {
  try {
    onnx::checker::check_model(impl_->model);
  } catch (...) {
    return StatusFromTorchException(StatusCode::kInternal).WithContext("ONNX export: the checker rejects the graph");
  }
  std::string bytes;
  if (!impl_->model.SerializeToString(&bytes)) return InternalError("ONNX export: cannot serialise the model");
  return bytes;
}

}  // namespace gpos::nn
