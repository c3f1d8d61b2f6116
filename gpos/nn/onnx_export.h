// gpos/nn/onnx_export.h: writes the project's LibTorch networks as ONNX models for the real-time
// path (OpenCV DNN, or any ONNX runtime an integrator deploys with). The graphs are written with
// gpos/nn/onnx_graph.h; the landmark and pose nets' exporters sit beside those nets.
//
// What the exported graph holds (docs/onnx.md):
//   - batch-norm folded into the preceding convolution (inference statistics), ReLU kept
//   - the network's own input normalisation ((x - 110) / 64) as Sub and Mul nodes, so the model
//     takes the same input as the checkpoint: N x 3 x H x W float, BGR, 0..255
//   - nearest 2x upsampling as a Resize node (opset 11, asymmetric / floor)
//   - a dynamic batch dimension ("batch"); H and W fixed to the codec's input size
//   - the checkpoint's meta JSON under metadata_props "gpos_meta", and its sha256 under
//     "gpos_source_sha256", so a runtime can decode the output without the .pt
// Decoding (peaks, NMS, association, patient rule) stays outside the graph: it is the same C++
// code for both backends (gpos/stages/detector).
//
// Every model is checked with onnx::checker::check_model before it is returned.
//
//   GPOS_ASSIGN_OR_RETURN(nn::LoadedDetector m, nn::LoadDetectorCheckpoint("models/detector.pt"));
//   GPOS_ASSIGN_OR_RETURN(std::string bytes, nn::ExportDetectorOnnx(m));
//   GPOS_RETURN_IF_ERROR(WriteTextFileAtomic("models/detector.onnx", bytes));
#pragma once

#include <string>

#include "gpos/core/status.h"
#include "gpos/nn/detector_net.h"

namespace gpos::nn {

inline constexpr const char* kOnnxInputName = "images";
inline constexpr const char* kOnnxOutputName = "raw";
inline constexpr int kOnnxOpset = 11;

// The serialised ModelProto of a loaded detector (its meta["codec"] gives H and W).
StatusOr<std::string> ExportDetectorOnnx(const LoadedDetector& model);

// Loads `pt` and writes its ONNX model to `onnx_path` atomically. Dispatches on the checkpoint's
// meta "format": gpos-detector (ExportDetectorOnnx), gpos-landmarks (ExportLandmarkOnnx,
// gpos/nn/landmark_net.h), gpos-pose (ExportPoseOnnx, gpos/nn/pose_net.h).
Status ExportModelFile(const std::string& pt, const std::string& onnx_path);

}  // namespace gpos::nn
