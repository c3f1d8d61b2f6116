// gpos/stages/detector/onnx_model.h: reading and checking an ONNX model file before the runtime
// uses it — the file exists, is a parseable ONNX ModelProto, has the named input and output with
// the expected ranks and channel counts, carries its gpos meta, and has the sha256 its model card
// records. Every failure names the file and the problem; nothing runs on a doubtful model.
//
//   OnnxExpectation e{"images", 4, 3, "raw", 4, 19};
//   GPOS_ASSIGN_OR_RETURN(OnnxModelFile f, ReadOnnxModelFile(path, e, expected_sha256));
//   cv::dnn::Net net = cv::dnn::readNetFromONNX(f.bytes.data(), f.bytes.size());
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::detector {

struct OnnxExpectation {
  std::string input_name;
  int input_rank = 4;
  int64_t input_channels = 3;   // dim 1 of the input
  std::string output_name;
  int output_rank = 4;
  int64_t output_channels = 0;  // dim 1 of the output
};

struct OnnxModelFile {
  std::string path;
  std::string bytes;
  std::string sha256;
  Json meta;                          // metadata_props["gpos_meta"]
  std::vector<int64_t> input_dims;    // -1 for a symbolic dimension (batch)
  std::vector<int64_t> output_dims;
};

StatusOr<OnnxModelFile> ReadOnnxModelFile(const std::string& path, const OnnxExpectation& expect,
                                          const std::string& expected_sha256 = "");

}  // namespace gpos::detector
