// gpos/stages/common/onnx_model.h: reading and checking an ONNX model file before a runtime stage
// uses it — the file exists, is a parseable ONNX ModelProto, has exactly the named inputs and the
// named outputs with the expected ranks and channel counts, carries its gpos meta, and has the
// sha256 its model card records. Every failure names the file and the problem; nothing runs on a
// doubtful model. Shared by the detector and the hand (landmark, pose) stages.
//
//   OnnxExpectation e{{{"images", 4, 3}}, {{"raw", 4, 19}}};
//   GPOS_ASSIGN_OR_RETURN(OnnxModelFile f, ReadOnnxModelFile(path, e, expected_sha256));
//   cv::dnn::Net net = cv::dnn::readNetFromONNX(f.bytes.data(), f.bytes.size());
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::stages {

struct OnnxTensorSpec {
  std::string name;
  int rank = 4;
  int64_t channels = 0;  // dim 1; 0 = any
};

struct OnnxExpectation {
  std::vector<OnnxTensorSpec> inputs;   // exactly these graph inputs (initialisers aside), any order
  std::vector<OnnxTensorSpec> outputs;  // at least these graph outputs
};

struct OnnxModelFile {
  std::string path;
  std::string bytes;
  std::string sha256;
  Json meta;  // metadata_props["gpos_meta"]
  // Shapes of the expected inputs and outputs by name; -1 for a symbolic dimension (batch).
  std::map<std::string, std::vector<int64_t>> dims;
};

StatusOr<OnnxModelFile> ReadOnnxModelFile(const std::string& path, const OnnxExpectation& expect,
                                          const std::string& expected_sha256 = "");

}  // namespace gpos::stages
