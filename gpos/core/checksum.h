// gpos/core/checksum.h: sha256 of files and byte strings (model and calibration checksums).
//
//   GPOS_ASSIGN_OR_RETURN(std::string hex, Sha256File("models/detector.onnx"));
#pragma once

#include <string>

#include "gpos/core/status.h"

namespace gpos {

// Lower-case hex sha256 of the bytes.
std::string Sha256Hex(const std::string& bytes);
// Lower-case hex sha256 of a file's bytes; kNotFound naming the file when it cannot be read.
StatusOr<std::string> Sha256File(const std::string& path);

}  // namespace gpos
