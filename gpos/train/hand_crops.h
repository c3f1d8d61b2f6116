// gpos/train/hand_crops.h: hand samples of any dataset turned into aligned crops at a network's
// input size, with every target the landmark, pose and gesture trainers need.
//
// Sources (LoadHandSamples spec):
//   DIR                               a twin hands set (gpos simulate dataset --task hands): the
//                                     crops are already aligned by the true angle; resized to S
//   hanco:ROOT                        HanCo (data/hanco.h), all sequences and cameras: aligned here
//                                     from the 224 x 224 image by the keypoint angle and box
//   hagrid:ANNOTATIONS_DIR@IMAGES_DIR HaGRID (data/hagrid.h): gesture crops from the boxes, aligned
//                                     by the landmark angle when there are landmarks, else upright
// A sample that is not a crop yet is warped with AlignedCropAffine (core/frame.h), the runtime's
// alignment, at crop scale 1.4.
//
// Targets, all in the crop ("aligned") frame:
//   keypoints   crop px (origin at the top-left pixel corner), weights 0 where unlabelled
//   rel_mm      root-relative 3D keypoints in millimetres, rotated about the optical axis by the
//               crop's in-plane rotation (x right and y down IN THE CROP, z along the camera's
//               optical axis): what an upright crop shows, independent of the hand's image angle.
//               AlignedToCamera() undoes it given the crop affine.
//   cam_t       auxiliary camera translation target: (u_wrist / S - 0.5, v_wrist / S - 0.5,
//               log(z_wrist_mm / (f * s))) with s the crop's scale (crop px per frame px) and f the
//               focal length (px): the wrist's place in the crop and its depth per crop-focal px.
//   ok          1 OK sign, 0 another gesture, -1 unknown;  hagrid_class 0..17 or -1.
//
//   GPOS_ASSIGN_OR_RETURN(auto samples, LoadHandSamples("data/hands_train"));
//   GPOS_ASSIGN_OR_RETURN(auto items, PrepareHandItems(samples, 96, 2, "training set"));
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/hand.h"
#include "gpos/core/status.h"
#include "gpos/data/samples.h"
#include "gpos/stages/hands/hand_models.h"
#include "gpos/train/hand_augment.h"

namespace gpos::train {

inline constexpr double kHandCropScale = hands::kCropScale;  // crop side / max(box w, h), as the runtime

struct HandTrainItem {
  std::string id;                 // the sample's id
  cv::Mat image;                  // S x S CV_8UC3 BGR
  cv::Mat mask;                   // S x S CV_8UC1, 255 = this hand; empty when the dataset has none
  HandKeypoints2d keypoints{};    // crop px
  data::KeypointWeights weight{};
  Box2d box;                      // hand box in crop px
  Box2d frame_box;                // hand box in the source frame px (PCK's normaliser)
  cv::Matx23d frame_to_crop = cv::Matx23d::eye();  // source frame px -> crop px
  std::optional<HandKeypoints3d> rel_mm;  // aligned root-relative mm (see above)
  std::optional<Vec3d> cam_t;
  int ok = -1;
  int hagrid_class = -1;
  std::string gesture;
};

// The aligned frame of the 3D targets is the runtime's (stages/hands/hand_models.h).
using hands::AlignedToCamera;
using hands::CameraToAligned;
using hands::CropRotation;

// Crop px -> source-frame px through the inverse of frame_to_crop.
Vec2d CropToFrame(const cv::Matx23d& frame_to_crop, const Vec2d& p_crop);

StatusOr<std::vector<data::HandSample>> LoadHandSamples(const std::string& spec);

// One sample -> one crop of side `size` px. Errors name the sample and its image.
StatusOr<HandTrainItem> PrepareHandItem(const data::HandSample& sample, int size);

// Every sample, on `threads` threads, with a progress bar named `what` (quiet: none).
StatusOr<std::vector<HandTrainItem>> PrepareHandItems(const std::vector<data::HandSample>& samples, int size,
                                                      int threads, const std::string& what, bool quiet = false);

// After a further affine B (crop px -> new crop px, e.g. an augmentation): keypoints, box and
// frame_to_crop follow it, rel_mm and cam_t are rotated / moved with it. Image and mask are not
// touched (the augmentation warps them).
void ApplyCropAffine(const cv::Matx23d& B, HandTrainItem& item);

// An augmented copy of an item (AugmentHandCrop): image, mask, keypoints and 3D targets move
// together; the source is left as it is.
StatusOr<HandTrainItem> AugmentHandItem(const HandTrainItem& src, const HandAugmentOptions& aug, std::mt19937_64& rng);

}  // namespace gpos::train
