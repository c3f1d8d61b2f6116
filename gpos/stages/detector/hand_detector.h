// gpos/stages/detector/hand_detector.h: stage 1 of the pipeline — hands, bodies and the bed in one
// colour frame, every hand with its angle, association vector, body and patient flag.
//
// Inputs:
//   image  cv::Mat CV_8UC3, BGR, any size (resized to the model's input size, e.g. 320x240;
//          aspect ratios other than the model's are stretched). Required, non-empty.
// Outputs:
//   std::vector<Detection> (postprocess.h), best first, after per-class NMS, association and the
//   patient rule. All coordinates are in pixels of the input image (x right, y down). An empty
//   vector means nothing was found — a value, not an error.
// Backends: a model path ending in .onnx runs on OpenCV DNN (the real-time path, PERF-NOTES.md);
// a .pt checkpoint runs on LibTorch (debugging, and the reference the ONNX path is tested
// against). Both give the same detections (hand_detector_test.cc).
// Failure modes:
//   Create: missing model file (kNotFound), sha256 mismatch (kDataLoss), not a gpos detector
//   checkpoint or ONNX model, wrong inputs/outputs, or bad options (kInvalidArgument). Process: empty image or a type other than
//   CV_8UC3 (kInvalidArgument, naming the type); a LibTorch error (kInternal).
//
//   HandDetectorOptions o;
//   o.model_path = "models/detector-1a2b3c4d_20261213.pt";
//   GPOS_ASSIGN_OR_RETURN(std::unique_ptr<HandDetector> det, HandDetector::Create(o));
//   GPOS_ASSIGN_OR_RETURN(std::vector<Detection> d, det->Process(bgr));
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/stages/detector/detector_codec.h"
#include "gpos/stages/detector/postprocess.h"

namespace gpos::detector {

struct HandDetectorOptions {
  std::string model_path;
  std::string expected_sha256;  // "" = do not check
  float score_threshold = 0.3f;  // peak score to report a detection, [0, 1]
  double nms_iou = 0.5;          // per-class NMS IoU threshold
  // Weak hands: hand peaks scoring in [weak_hand_threshold, score_threshold) are reported too,
  // flagged Detection::weak, for the pipeline's track continuation (pipeline.h); bodies and the bed
  // still need score_threshold. The other detections are the same as without them (NMS keeps the
  // best box first; a weak box only ever suppresses weaker ones). 0 = off.
  float weak_hand_threshold = 0;
  int max_detections = 100;
  std::string backend = "auto";  // auto (by extension: .onnx -> opencv, else torch) | opencv | torch
  int threads = 1;               // intra-op threads of the backend; 0 = leave as is
  bool channels_last = true;     // torch backend: faster for plain convs on this CPU (PERF-NOTES.md)
  Status Validate() const;
};

class HandDetector {
 public:
  static StatusOr<std::unique_ptr<HandDetector>> Create(const HandDetectorOptions& options);
  ~HandDetector();
  StatusOr<std::vector<Detection>> Process(const cv::Mat& bgr);
  // Several images in one forward pass (evaluation); same results as Process on each.
  StatusOr<std::vector<std::vector<Detection>>> ProcessBatch(const std::vector<cv::Mat>& bgr);
  // The raw network output for one image (kNumDetectorChannels x H/4 x W/4, heat as logits).
  StatusOr<std::vector<float>> RawOutput(const cv::Mat& bgr);
  // Decodes a raw output of an image of the given size (the same post-processing as Process).
  std::vector<Detection> DecodeRaw(const float* raw, int image_width, int image_height) const;
  const DetectorCodecOptions& codec() const;
  const Json& meta() const;
  const std::string& sha256() const;
  // "opencv" or "torch".
  const std::string& backend() const;

 private:
  struct Impl;
  explicit HandDetector(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

Json CodecOptionsToJson(const DetectorCodecOptions& c);
StatusOr<DetectorCodecOptions> CodecOptionsFromJson(const Json& j);

// Post-processing of decoded peaks (input px) into image detections: scale to the image, NMS per
// class, association and patient rule.
std::vector<Detection> FinishDetections(const std::vector<RawDetection>& raw, double scale_x,
                                        double scale_y, double nms_iou, int max_detections);

}  // namespace gpos::detector
