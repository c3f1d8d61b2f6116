// gpos/nn/checkpoint.cc: checkpoint files (see the header).
#include "gpos/nn/checkpoint.h"

#include <filesystem>

#include "gpos/core/checksum.h"
#include "gpos/nn/detector_net.h"  // StatusFromTorchException

namespace gpos::nn {

Status SaveModuleCheckpoint(const std::string& path, torch::nn::Module& net, Json meta, const std::string& format,
                            int version, torch::optim::Optimizer* optimizer, const std::string& what) {
  const std::string tmp = path + ".partial";
  try {
    meta["format"] = format;
    meta["version"] = version;
    torch::serialize::OutputArchive ar;
    torch::serialize::OutputArchive model_ar;
    net.save(model_ar);
    ar.write("model", model_ar);
    if (optimizer) {
      torch::serialize::OutputArchive opt_ar;
      optimizer->save(opt_ar);
      ar.write("optimizer", opt_ar);
    }
    ar.write("meta", c10::IValue(meta.dump()));
    ar.save_to(tmp);
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    return StatusFromTorchException().WithContext("saving " + what + " " + path);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return InternalError(what + " " + path + ": cannot rename from " + tmp + ": " + ec.message());
  return OkStatus();
}

Status BuildNet(const std::function<void()>& build, const std::string& what, const std::string& path) {
  try {
    build();
  } catch (...) {
    return StatusFromTorchException(StatusCode::kInvalidArgument).WithContext(what + " " + path);
  }
  return OkStatus();
}

StatusOr<CheckpointMeta> ReadCheckpointMeta(const std::string& path, const std::string& format, int version,
                                            const std::string& what, const std::string& expected_sha256) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return NotFoundError(what + " " + path + ": no such file");
  CheckpointMeta out;
  GPOS_ASSIGN_OR_RETURN(out.sha256, Sha256File(path));
  if (!expected_sha256.empty() && out.sha256 != expected_sha256)
    return DataLossError(what + " " + path + ": sha256 " + out.sha256 + ", expected " + expected_sha256);
  try {
    torch::serialize::InputArchive ar;
    ar.load_from(path);
    c10::IValue meta_v;
    if (!ar.try_read("meta", meta_v) || !meta_v.isString())
      return InvalidArgumentError(what + " " + path + ": no meta string (not a gpos checkpoint)");
    out.meta = Json::parse(meta_v.toStringRef(), nullptr, false);
  } catch (...) {
    return StatusFromTorchException(StatusCode::kInvalidArgument)
        .WithContext(what + " " + path + ": not a readable checkpoint");
  }
  if (out.meta.is_discarded() || !out.meta.is_object())
    return InvalidArgumentError(what + " " + path + ": meta is not a JSON object");
  if (format.empty()) return out;
  const std::string got = out.meta.value("format", std::string("<missing>"));
  if (got != format)
    return InvalidArgumentError(what + " " + path + ": meta.format must be " + format + ", got " + got);
  const int got_version = out.meta.value("version", -1);
  if (got_version != version)
    return InvalidArgumentError(what + " " + path + ": meta.version must be " + std::to_string(version) + ", got " +
                                std::to_string(got_version));
  return out;
}

Status LoadModuleWeights(const std::string& path, torch::nn::Module& net, torch::optim::Optimizer* optimizer,
                         const std::string& what) {
  try {
    torch::serialize::InputArchive ar;
    ar.load_from(path);
    torch::serialize::InputArchive model_ar;
    if (!ar.try_read("model", model_ar)) return InvalidArgumentError(what + " " + path + ": no model weights");
    net.load(model_ar);
    if (optimizer) {
      torch::serialize::InputArchive opt_ar;
      if (!ar.try_read("optimizer", opt_ar))
        return InvalidArgumentError(what + " " + path + ": no optimizer state (a shipped model cannot be resumed)");
      optimizer->load(opt_ar);
    }
  } catch (...) {
    return StatusFromTorchException(StatusCode::kInvalidArgument)
        .WithContext(what + " " + path + ": weights do not fit the network");
  }
  return OkStatus();
}

}  // namespace gpos::nn
