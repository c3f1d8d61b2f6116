// gpos/stages/hands/hand_models.h: runtime stages 3-5 for the hands the detector kept — align and
// crop, 2D landmark heatmaps, dual-modality 3D pose + gesture — on the exported ONNX models through
// OpenCV DNN (no LibTorch on the real-time path).
//
// Backends: "opencv" runs the ONNX files on OpenCV DNN (the real-time path, the default); "torch"
// runs the training checkpoints (.pt) on LibTorch (debugging, and the reference the ONNX path is
// checked against); "auto" picks by the landmark file's extension. Both give the same HandEstimate.
//
// Models (gpos export of the trained checkpoints, docs/hands.md):
//   landmarks.onnx  "crop" N x 3 x S x S (BGR 0..255)            -> "heatmaps" N x 21 x S/2 x S/2
//   pose.onnx       "crop" + "heatmaps"                           -> "pose_mm" N x 21 x 3,
//                   "ok_logit" N x 1, "hagrid_logits" N x 18, "cam_t" N x 3
// Both are read with ReadOnnxModelFile (stages/common/onnx_model.h): names, shapes, gpos meta and
// (when given) the sha256 the model card records are checked before anything runs; the two models
// must agree on S.
//
// Per hand the stage gives the 2D keypoints in crop and frame px (the codec's DARK decoding, mapped
// back through the alignment), the 3D root-relative keypoints in the aligned crop frame and rotated
// back into the camera frame (mm), the OK probability, the 18 HaGRID class probabilities and the
// ring centre (core/hand.h RingCentre of the frame keypoints). All hands of a frame go through
// each network in one batch.
//
//   GPOS_ASSIGN_OR_RETURN(auto m, HandModels::Create({"models/landmarks.onnx", "models/pose.onnx"}));
//   std::vector<HandCropInput> in = {CropHand(frame.color, det.box, det.angle_deg, m->input_size())};
//   GPOS_ASSIGN_OR_RETURN(std::vector<HandEstimate> est, m->Run(in));
#pragma once

#include <array>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gpos/core/hand.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::hands {

inline constexpr double kCropScale = 1.4;  // crop side / max(box w, h), as the twin's hand crops
inline constexpr int kNumHagridClasses = 18;

struct HandModelsOptions {
  std::string landmarks_path;             // landmarks.onnx
  std::string pose_path;                  // pose.onnx
  std::string landmarks_sha256, pose_sha256;  // "" = do not check
  int threads = 1;                        // backend threads; 0 = leave as is
  std::string backend = "auto";           // auto (by extension: .onnx -> opencv, else torch) | opencv | torch
  Status Validate() const;
};

// One aligned crop and its frame -> crop affine.
struct HandCropInput {
  cv::Mat crop;                 // S x S CV_8UC3 BGR
  cv::Matx23d frame_to_crop;    // frame px -> crop px (top-left-corner convention)
};

// The crop the models expect: AlignedCropAffine(box, angle_deg, S, kCropScale) warped with
// WarpAffineCorner (core/frame.h), border black as in training.
HandCropInput CropHand(const cv::Mat& bgr, const Box2d& box, double angle_deg, int size);

// The crop's in-plane rotation: the 2x2 part of frame_to_crop with its scale divided out. The 3D
// pose is predicted in the aligned frame (x, y rotated by it; docs/hands.md); these map a
// camera-frame vector into it and back.
Eigen::Matrix2d CropRotation(const cv::Matx23d& frame_to_crop);
Vec3d CameraToAligned(const cv::Matx23d& frame_to_crop, const Vec3d& v);
Vec3d AlignedToCamera(const cv::Matx23d& frame_to_crop, const Vec3d& v);

struct HandEstimate {
  HandKeypoints2d keypoints_crop_px{};
  HandKeypoints2d keypoints_frame_px{};
  std::array<float, kNumHandKeypoints> confidence{};  // heatmap peaks
  HandKeypoints3d pose_aligned_mm{};  // root-relative, x right / y down in the crop, z forward
  HandKeypoints3d pose_camera_mm{};   // the same rotated back into the camera frame
  double ok_prob = 0;                 // sigmoid of the OK logit
  std::array<double, kNumHagridClasses> hagrid_prob{};  // softmax
  int hagrid_class = -1;              // argmax
  Vec3d cam_t = Vec3d::Zero();        // raw camera-translation output (train/hand_crops.h)
  Vec2d ring_centre_frame_px = Vec2d::Zero();
};

// Wall time of the two networks in the last Run (pre- and post-processing included), ms.
struct HandModelsTimings {
  double landmarks_ms = 0;
  double pose_ms = 0;
};

class HandModels {
 public:
  static StatusOr<std::unique_ptr<HandModels>> Create(const HandModelsOptions& options);
  ~HandModels();
  int input_size() const;
  const Json& landmarks_meta() const;
  const Json& pose_meta() const;
  const std::string& landmarks_sha256() const;
  const std::string& pose_sha256() const;
  const std::string& backend() const;  // "opencv" | "torch"
  // Every crop must be S x S CV_8UC3; an empty list gives an empty result.
  StatusOr<std::vector<HandEstimate>> Run(const std::vector<HandCropInput>& hands,
                                          HandModelsTimings* timings = nullptr);
  // The landmark network alone (keypoints_crop_px / frame_px / confidence / ring centre filled).
  StatusOr<std::vector<HandEstimate>> RunLandmarks(const std::vector<HandCropInput>& hands);

 private:
  HandModels();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gpos::hands
