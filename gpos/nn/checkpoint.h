// gpos/nn/checkpoint.h: the checkpoint file shared by the landmark and pose networks (the
// detector's own functions in detector_net.h write the same layout):
//   torch::serialize archive with "model" (parameters and buffers), optionally "optimizer", and
//   "meta", a JSON string {"format": "<format>", "version": N, "net": {...options...}, ...}.
// Writes are atomic (path.partial, then rename). Every error names the file.
//
// Includes <torch/torch.h>: include only from training / export code.
#pragma once

#include <torch/torch.h>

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

}  // namespace gpos::nn
