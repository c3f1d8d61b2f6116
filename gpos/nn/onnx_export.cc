// gpos/nn/onnx_export.cc: ONNX graphs written node by node from LibTorch weights (see the header).
#include "gpos/nn/onnx_export.h"

#include <onnx/checker.h>
#include <onnx/onnx_pb.h>

#include <cmath>
#include <map>

#include "gpos/core/json.h"

namespace gpos::nn {

namespace {

// A tiny graph writer: initialisers from tensors, nodes with attributes, unique value names.
class GraphWriter {
 public:
  explicit GraphWriter(onnx::GraphProto* g) : g_(g) {}

  std::string Initializer(const std::string& name, const torch::Tensor& t) {
    torch::Tensor c = t.detach().to(torch::kFloat).contiguous();
    onnx::TensorProto* p = g_->add_initializer();
    p->set_name(name);
    p->set_data_type(onnx::TensorProto::FLOAT);
    for (int64_t d : c.sizes()) p->add_dims(d);
    p->set_raw_data(std::string(reinterpret_cast<const char*>(c.data_ptr<float>()), c.numel() * sizeof(float)));
    return name;
  }
  std::string Scalar(const std::string& name, float v) {
    return Initializer(name, torch::full({1}, v));
  }
  std::string Fresh(const std::string& base) { return base + "_" + std::to_string(counter_++); }

  onnx::NodeProto* Node(const std::string& op, const std::vector<std::string>& in, const std::string& out,
                        const std::string& name) {
    onnx::NodeProto* n = g_->add_node();
    n->set_op_type(op);
    n->set_name(name);
    for (const auto& i : in) n->add_input(i);
    n->add_output(out);
    return n;
  }
  static void Ints(onnx::NodeProto* n, const std::string& name, const std::vector<int64_t>& v) {
    onnx::AttributeProto* a = n->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::INTS);
    for (int64_t x : v) a->add_ints(x);
  }
  static void Int(onnx::NodeProto* n, const std::string& name, int64_t v) {
    onnx::AttributeProto* a = n->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::INT);
    a->set_i(v);
  }
  static void Str(onnx::NodeProto* n, const std::string& name, const std::string& v) {
    onnx::AttributeProto* a = n->add_attribute();
    a->set_name(name);
    a->set_type(onnx::AttributeProto::STRING);
    a->set_s(v);
  }

 private:
  onnx::GraphProto* g_;
  int counter_ = 0;
};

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

    onnx::ModelProto m;
    m.set_ir_version(7);
    m.set_producer_name("gpos");
    m.set_producer_version("1");
    m.set_doc_string("gpos hand/body/bed detector (docs/detector.md); input N x 3 x H x W float BGR 0..255; "
                     "output N x 19 x H/stride x W/stride, layout of gpos/stages/detector/detector_codec.h");
    m.add_opset_import()->set_version(kOnnxOpset);
    auto* meta = m.add_metadata_props();
    meta->set_key("gpos_meta");
    meta->set_value(model.meta.dump());
    auto* src = m.add_metadata_props();
    src->set_key("gpos_source_sha256");
    src->set_value(model.sha256);
    onnx::GraphProto* g = m.mutable_graph();
    g->set_name("gpos_detector");
    GraphWriter gw(g);
    SetTensorType(g->add_input(), kOnnxInputName, {1, 3, H, W}, "batch");

    // Folded conv: W' = W * gamma / sqrt(var + eps), b' = beta - mean * gamma / sqrt(var + eps).
    auto cbr = [&](const std::string& mod, const std::string& x, int stride, int dilation) -> StatusOr<std::string> {
      GPOS_ASSIGN_OR_RETURN(torch::Tensor cw, w.Get(mod + ".conv.weight"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor gamma, w.Get(mod + ".bn.weight"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor beta, w.Get(mod + ".bn.bias"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor mean, w.Get(mod + ".bn.running_mean"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor var, w.Get(mod + ".bn.running_var"));
      const double eps = 1e-5;  // torch::nn::BatchNorm2dOptions default, used by ConvBnRelu
      torch::Tensor scale = gamma.to(torch::kDouble) / torch::sqrt(var.to(torch::kDouble) + eps);
      torch::Tensor fw = (cw.to(torch::kDouble) * scale.view({-1, 1, 1, 1})).to(torch::kFloat);
      torch::Tensor fb = (beta.to(torch::kDouble) - mean.to(torch::kDouble) * scale).to(torch::kFloat);
      const std::string wn = gw.Initializer(mod + ".w", fw), bn = gw.Initializer(mod + ".b", fb);
      const std::string conv_out = gw.Fresh(mod + "_conv");
      onnx::NodeProto* n = gw.Node("Conv", {x, wn, bn}, conv_out, mod + "/conv");
      GraphWriter::Ints(n, "kernel_shape", {3, 3});
      GraphWriter::Ints(n, "strides", {stride, stride});
      GraphWriter::Ints(n, "pads", {dilation, dilation, dilation, dilation});
      GraphWriter::Ints(n, "dilations", {dilation, dilation});
      GraphWriter::Int(n, "group", 1);
      const std::string out = gw.Fresh(mod);
      gw.Node("Relu", {conv_out}, out, mod + "/relu");
      return out;
    };
    auto conv1 = [&](const std::string& mod, const std::string& x) -> StatusOr<std::string> {
      GPOS_ASSIGN_OR_RETURN(torch::Tensor cw, w.Get(mod + ".weight"));
      GPOS_ASSIGN_OR_RETURN(torch::Tensor cb, w.Get(mod + ".bias"));
      const std::string out = gw.Fresh(mod);
      onnx::NodeProto* n =
          gw.Node("Conv", {x, gw.Initializer(mod + ".w", cw), gw.Initializer(mod + ".b", cb)}, out, mod);
      GraphWriter::Ints(n, "kernel_shape", {1, 1});
      return out;
    };
    const std::string roi = gw.Initializer("resize_roi", torch::zeros({0}));
    const std::string scales = gw.Initializer("resize_scales", torch::tensor({1.0f, 1.0f, 2.0f, 2.0f}));
    auto up2 = [&](const std::string& x) {
      const std::string out = gw.Fresh("up2");
      onnx::NodeProto* n = gw.Node("Resize", {x, roi, scales}, out, out);
      GraphWriter::Str(n, "mode", "nearest");
      GraphWriter::Str(n, "coordinate_transformation_mode", "asymmetric");
      GraphWriter::Str(n, "nearest_mode", "floor");
      return out;
    };
    auto add = [&](const std::string& a, const std::string& b) {
      const std::string out = gw.Fresh("add");
      gw.Node("Add", {a, b}, out, out);
      return out;
    };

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
    GPOS_ASSIGN_OR_RETURN(std::string p4, conv1("lat4", f4));
    GPOS_ASSIGN_OR_RETURN(std::string l3, conv1("lat3", f3));
    const std::string p3 = add(l3, up2(p4));
    GPOS_ASSIGN_OR_RETURN(std::string l2, conv1("lat2", f2));
    GPOS_ASSIGN_OR_RETURN(std::string p2, cbr("p2", add(l2, up2(p3)), 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string hc, cbr("heat_conv", p2, 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string heat, conv1("heat_out", hc));
    GPOS_ASSIGN_OR_RETURN(std::string rc, cbr("reg_conv", p2, 1, 1));
    GPOS_ASSIGN_OR_RETURN(std::string reg, conv1("reg_out", rc));
    onnx::NodeProto* cat = gw.Node("Concat", {heat, reg}, kOnnxOutputName, "concat");
    GraphWriter::Int(cat, "axis", 1);
    const int64_t st = model.net_options.stride;
    SetTensorType(g->add_output(), kOnnxOutputName, {1, 19, H / st, W / st}, "batch");

    onnx::checker::check_model(m);
    std::string bytes;
    if (!m.SerializeToString(&bytes)) return InternalError("ONNX export: cannot serialise the model");
    return bytes;
  } catch (...) {
    return StatusFromTorchException().WithContext("ONNX export");
  }
}

Status ExportModelFile(const std::string& pt, const std::string& onnx_path) {
  GPOS_ASSIGN_OR_RETURN(LoadedDetector m, LoadDetectorCheckpoint(pt));
  GPOS_ASSIGN_OR_RETURN(std::string bytes, ExportDetectorOnnx(m));
  return WriteTextFileAtomic(onnx_path, bytes).WithContext("writing " + onnx_path);
}

}  // namespace gpos::nn
