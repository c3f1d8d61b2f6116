// gpos/nn/detector_export_test.cc: the detector's ONNX export is reproducible byte for byte:
// re-exporting the shipped models/detector.pt gives exactly the shipped models/detector.onnx
// (when the .onnx names that .pt as its source), so refactoring the graph writer cannot change it.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "gpos/core/checksum.h"
#include "gpos/nn/detector_net.h"
#include "gpos/nn/onnx_export.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::nn {
namespace {

std::string SourceDir() {
  const char* s = std::getenv("GPOS_SOURCE_DIR");
  return s ? s : ".";
}

TEST(DetectorExport, ReproducesShippedOnnxByteForByte) {
  const std::string pt = SourceDir() + "/models/detector.pt", onnx = SourceDir() + "/models/detector.onnx";
  if (!std::filesystem::exists(pt) || !std::filesystem::exists(onnx)) GTEST_SKIP() << "no shipped detector";
  GPOS_ASSERT_OK_AND_ASSIGN(LoadedDetector m, LoadDetectorCheckpoint(pt));
  GPOS_ASSERT_OK_AND_ASSIGN(std::string bytes, ExportDetectorOnnx(m));
  std::ifstream f(onnx, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string shipped = ss.str();
  if (shipped.find(m.sha256) == std::string::npos)
    GTEST_SKIP() << "models/detector.onnx was not exported from this models/detector.pt";
  if (const char* dump = std::getenv("GPOS_DUMP_DETECTOR_ONNX")) {
    std::ofstream(dump, std::ios::binary) << bytes;
  }
  EXPECT_EQ(Sha256Hex(bytes), Sha256Hex(shipped));
  EXPECT_TRUE(bytes == shipped);
}

}  // namespace
}  // namespace gpos::nn
