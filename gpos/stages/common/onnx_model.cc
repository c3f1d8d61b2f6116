// gpos/stages/common/onnx_model.cc: see the header.
#include "gpos/stages/common/onnx_model.h"

#include <onnx/onnx_pb.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "gpos/core/checksum.h"

namespace gpos::stages {

namespace {

std::vector<int64_t> Dims(const onnx::ValueInfoProto& v) {
  std::vector<int64_t> d;
  for (const auto& dim : v.type().tensor_type().shape().dim())
    d.push_back(dim.has_dim_value() ? dim.dim_value() : -1);
  return d;
}

std::string DimsText(const std::vector<int64_t>& d) {
  std::ostringstream s;
  s << "[";
  for (size_t i = 0; i < d.size(); ++i) s << (i ? ", " : "") << (d[i] < 0 ? std::string("?") : std::to_string(d[i]));
  s << "]";
  return s.str();
}

}  // namespace

StatusOr<OnnxModelFile> ReadOnnxModelFile(const std::string& path, const OnnxExpectation& e,
                                          const std::string& expected_sha256) {
  const std::string what = "ONNX model " + path;
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return NotFoundError(what + ": no such file");
  OnnxModelFile f;
  f.path = path;
  {
    std::ifstream in(path, std::ios::binary);
    f.bytes.assign(std::istreambuf_iterator<char>(in), {});
    if (!in.good() && !in.eof()) return DataLossError(what + ": read error");
  }
  f.sha256 = Sha256Hex(f.bytes);
  if (!expected_sha256.empty() && f.sha256 != expected_sha256)
    return DataLossError(what + ": sha256 " + f.sha256 + " does not match the model card's " + expected_sha256);
  onnx::ModelProto m;
  if (f.bytes.empty() || !m.ParseFromString(f.bytes) || !m.has_graph() || m.graph().node_size() == 0)
    return InvalidArgumentError(what + ": not an ONNX model (cannot parse a ModelProto with a graph)");
  const onnx::GraphProto& g = m.graph();
  // Graph inputs may list initialisers too (older exporters); ours lists only the real input.
  std::vector<const onnx::ValueInfoProto*> inputs;
  for (const auto& in : g.input()) {
    bool is_init = false;
    for (const auto& init : g.initializer()) is_init |= init.name() == in.name();
    if (!is_init) inputs.push_back(&in);
  }
  auto check = [&](const onnx::ValueInfoProto& v, const OnnxTensorSpec& t, const char* kind) -> Status {
    const std::vector<int64_t> d = Dims(v);
    if (static_cast<int>(d.size()) != t.rank || (t.channels > 0 && d[1] != t.channels))
      return InvalidArgumentError(what + ": " + kind + " \"" + t.name + "\" has shape " + DimsText(d) +
                                  ", expected rank " + std::to_string(t.rank) +
                                  (t.channels > 0 ? " with " + std::to_string(t.channels) + " channels" : std::string()));
    f.dims[t.name] = d;
    return OkStatus();
  };
  std::string want, have;
  for (const auto& t : e.inputs) want += (want.empty() ? "\"" : ", \"") + t.name + "\"";
  for (const auto* in : inputs) have += (have.empty() ? "\"" : ", \"") + in->name() + "\"";
  if (inputs.size() != e.inputs.size())
    return InvalidArgumentError(what + ": expected the input(s) " + want + ", found " + std::to_string(inputs.size()) +
                                (have.empty() ? std::string() : " (" + have + ")"));
  for (const auto& t : e.inputs) {
    const onnx::ValueInfoProto* in = nullptr;
    for (const auto* v : inputs)
      if (v->name() == t.name) in = v;
    if (!in) return InvalidArgumentError(what + ": expected the input(s) " + want + ", found " + have);
    GPOS_RETURN_IF_ERROR(check(*in, t, "input"));
  }
  for (const auto& t : e.outputs) {
    const onnx::ValueInfoProto* out = nullptr;
    for (const auto& o : g.output())
      if (o.name() == t.name) out = &o;
    if (!out) return InvalidArgumentError(what + ": no output named \"" + t.name + "\"");
    GPOS_RETURN_IF_ERROR(check(*out, t, "output"));
  }
  for (const auto& p : m.metadata_props())
    if (p.key() == "gpos_meta") {
      f.meta = Json::parse(p.value(), nullptr, false);
      if (f.meta.is_discarded() || !f.meta.is_object())
        return InvalidArgumentError(what + ": metadata gpos_meta is not a JSON object");
    }
  if (f.meta.is_null()) return InvalidArgumentError(what + ": no gpos_meta metadata (export it with gpos export)");
  return f;
}

}  // namespace gpos::stages
