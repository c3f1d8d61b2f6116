// gpos/nn/checkpoint.h: the checkpoint file shared by the landmark and pose networks (the
// detector's own functions in detector_net.h write the same layout):
//   torch::serialize archive with "model" (parameters and buffers), optionally "optimizer", and
//   "meta", a JSON string {"format": "<format>", "version": N, "net": {...options...}, ...}.
// Writes are atomic (path.partial, then rename). Every error names the file.
//
// Includes <torch/torch.h>: include only from training / export code.
#pragma once

#include <torch/torch.h>

#include <functional>
#include <string>

#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::nn {

// Writes meta (with "format" and "version" set) and net's weights (and optimizer's state when not
// null) to path atomically. what: "landmark model" etc., for messages.
Status SaveModuleCheckpoint(const std::string& path, torch::nn::Module& net, Json meta, const std::string& format,
                            int version, torch::optim::Optimizer* optimizer, const std::string& what);

struct CheckpointMeta {
  Json meta;           // the whole meta JSON object
  std::string sha256;  // of the file
};

// Reads and checks a checkpoint's meta: kNotFound when the file is missing, kDataLoss when its
// sha256 differs from a non-empty expected_sha256, kInvalidArgument when it is not a checkpoint,
// or (with a non-empty format) its meta.format / meta.version differ.
StatusOr<CheckpointMeta> ReadCheckpointMeta(const std::string& path, const std::string& format, int version,
                                            const std::string& what, const std::string& expected_sha256 = "");

// Loads the "model" weights into net (built with the checkpoint's options) and, when optimizer is
// not null, the "optimizer" state (which the file must have).
Status LoadModuleWeights(const std::string& path, torch::nn::Module& net, torch::optim::Optimizer* optimizer,
                         const std::string& what);

// Builds a network with `build` (which may throw on bad options), as a Status naming the file.
Status BuildNet(const std::function<void()>& build, const std::string& what, const std::string& path);

// A whole typed checkpoint: Loaded has members net (a TORCH_MODULE holder), net_options (with
// static FromJson, read from meta.net), meta and sha256. Checks format, version and sha256 as
// ReadCheckpointMeta, builds the net from its options, loads the weights, leaves it in eval mode.
template <typename Loaded>
StatusOr<Loaded> LoadTypedCheckpoint(const std::string& path, const std::string& format, int version,
                                     const std::string& what, const std::string& expected_sha256) {
  using Net = decltype(Loaded::net);
  using Options = decltype(Loaded::net_options);
  GPOS_ASSIGN_OR_RETURN(CheckpointMeta cm, ReadCheckpointMeta(path, format, version, what, expected_sha256));
  Loaded out;
  out.meta = std::move(cm.meta);
  out.sha256 = std::move(cm.sha256);
  auto opts = Options::FromJson(out.meta.value("net", Json()));
  if (!opts.ok()) return opts.status().WithContext(what + " " + path + ": meta.net");
  out.net_options = *opts;
  GPOS_RETURN_IF_ERROR(BuildNet([&] { out.net = Net(out.net_options); }, what, path));
  GPOS_RETURN_IF_ERROR(LoadModuleWeights(path, *out.net, nullptr, what));
  out.net->eval();
  return out;
}

// Resuming: the checkpoint's net options must equal net's; loads weights and optimizer state and
// returns the meta.
template <typename Options, typename Net>
StatusOr<Json> LoadTypedTrainingState(const std::string& path, Net& net, torch::optim::Optimizer& optimizer,
                                      const std::string& format, int version, const std::string& what) {
  GPOS_ASSIGN_OR_RETURN(CheckpointMeta cm, ReadCheckpointMeta(path, format, version, what));
  GPOS_ASSIGN_OR_RETURN(Options opts, Options::FromJson(cm.meta.value("net", Json())));
  if (opts.ToJson() != net->options().ToJson())
    return InvalidArgumentError("checkpoint " + path + ": net " + opts.ToJson().dump() + ", training uses " +
                                net->options().ToJson().dump());
  GPOS_RETURN_IF_ERROR(LoadModuleWeights(path, *net, &optimizer, what));
  return cm.meta;
}

}  // namespace gpos::nn
