// gpos/data/samples.h: the common sample structs every dataset reader produces.
//
// Two shapes, one per kind of training data:
//   DetectionSample  a full image with hand / body / bed boxes (the detector's targets: per hand
//                    the angle, the association vector to its owner body, patient flag, keypoints).
//   HandSample       one hand: image + box + 21 keypoints (+ 3D in the camera frame, camera,
//                    gesture, OK flag) for the crop/landmark/gesture stages.
// Readers: coco_wholebody.h, hanco.h, hagrid.h (public datasets), twin.h (our digital twin).
//
// Conventions (gpos/core/hand.h, docs/coordinate-frames.md):
//   pixels of the image at image_path, origin at the top-left pixel corner, x right, y down;
//   boxes are Box2d (x0, y0) top-left, (x1, y1) bottom-right, x1 = x + w (no -1);
//   camera frame is OpenCV (x right, y down, z forward), metres;
//   keypoint order is core/hand.h (wrist 0, thumb 1-4, index 5-8, middle 9-12, ring 13-16,
//   little 17-20), which is also the order of COCO-WholeBody, FreiHAND/HanCo and MediaPipe/HaGRID;
//   hand angle: wrist (0) -> middle MCP (9), 0 deg = up the image, clockwise positive (HandAngleDeg);
//   association vector: owner-body box centre minus hand box centre, pixels (AssociationVector).
//   keypoint_weight: 0 = not labelled (ignore the point); otherwise in (0, 1], the dataset's
//   visibility / confidence, min(1, v) (COCO-WholeBody keeps fractional v; see WeightFromVisibility).
//
//   GPOS_ASSIGN_OR_RETURN(auto samples, LoadCocoWholeBodyDetection(json_path, options));
//   for (const DetectionSample& s : samples)
//     for (const DetObject& o : s.objects)
//       if (o.category == kHand && o.angle_deg) Train(o.box, *o.angle_deg, o.assoc_px);
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/hand.h"

namespace gpos::data {

// Detection categories (the same ids as the twin's annotations.json categories).
enum DetCategory : int { kHand = 1, kBody = 2, kBed = 3 };
const char* DetCategoryName(int category);  // "hand", "body", "bed", "unknown"

using KeypointWeights = std::array<double, kNumHandKeypoints>;

// min(1, v) for v > 0, else 0: the visibility flag / confidence of a dataset as a training weight.
double WeightFromVisibility(double v);

struct DetObject {
  int category = kHand;  // DetCategory
  Box2d box;             // image px
  int64_t annotation_id = -1;  // the id in the source file, -1 when the format has none

  // Hands only (bodies and beds leave these at their defaults).
  // Hand angle in degrees (core/hand.h), nullopt when unknown (e.g. wrist or middle MCP unlabelled).
  std::optional<double> angle_deg;
  // Owner body centre minus hand centre, image px; (0, 0) when body_index is -1.
  Vec2d assoc_px = Vec2d::Zero();
  // Index of the owner body in DetectionSample::objects, -1 when the hand has no labelled owner.
  int body_index = -1;
  // Hands and bodies: the object is (belongs to) the patient. Public datasets: false.
  bool is_patient = false;
  // 21 keypoints in image px, when the dataset has them; weights 0 where unlabelled.
  std::optional<HandKeypoints2d> keypoints;
  KeypointWeights keypoint_weight{};  // all 0 when keypoints is nullopt
  std::string gesture;                // dataset label, "" when unknown (COCO-WholeBody)
  std::optional<bool> is_ok;          // the OK sign; nullopt when the dataset does not say
  std::string side;                   // "left" | "right" (the person's own side), "" unknown
  // Share of the hand's area that is visible (not occluded), in [0, 1]; 1 when the dataset does
  // not say. Hands below kMinVisibleFraction are ignore regions for training and evaluation.
  double visible_fraction = 1.0;
};

// A hand seen less than this is not a detection target (COCO-style ignore region): nothing can
// find a hand hidden under a blanket or behind a body, and no gesture can be read from it.
inline constexpr double kMinVisibleFraction = 0.25;

struct DetectionSample {
  std::string image_path;  // as given: image root / file name
  int width = 0, height = 0;  // image size, px
  int64_t image_id = -1;      // the id in the source file, -1 when none
  std::vector<DetObject> objects;
  // Twin only: aligned depth (16-bit, mm) and instance mask images; "" when absent.
  std::string depth_path, mask_path;
};

struct HandSample {
  std::string sample_id;   // readable origin, e.g. "ann 70 left", "0001/cam1/00000003", "<key>#1"
  std::string image_path;  // the image the box and keypoints refer to (a full frame or a crop)
  int image_width_px = 0, image_height_px = 0;  // 0 when the reader does not know it
  Box2d box;               // hand box in that image, px
  HandKeypoints2d keypoints_px{};  // in that image, px
  KeypointWeights keypoint_weight{};  // 0 = unlabelled
  // 21 keypoints in the camera frame, metres (HanCo, twin); nullopt for 2D-only datasets.
  std::optional<HandKeypoints3d> keypoints_cam_m;
  // The camera the 3D points are in. For a crop (crop_affine set) it is the camera of the source
  // frame: keypoints_px = crop_affine * camera.Project(keypoints_cam_m).
  std::optional<PinholeCamera> camera;
  std::string gesture;     // dataset label ("ok", "no_gesture", "relaxed"...), "" unknown
  int gesture_class = -1;  // HaGRID index 0..17 (HagridClassNames()), -1 otherwise
  std::optional<bool> is_ok;  // nullopt when the dataset has no gesture labels
  // Set when image_path is already an aligned crop: the 2x3 affine from source-frame px to crop px.
  std::optional<cv::Matx23d> crop_affine;
  // When the image is a crop: the hand box in the source frame, px.
  std::optional<Box2d> source_box;
  // Hand angle (core/hand.h) in the source frame, degrees; nullopt when unknown.
  std::optional<double> angle_deg;
  std::string side;        // "left" | "right", "" unknown
  std::string mask_path;   // hand mask image in the same pixel grid, "" when none
};

// Helpers shared by the readers.
// The image of a box under a 2x3 affine: the axis-aligned hull of its four mapped corners.
Box2d TransformBox(const cv::Matx23d& A, const Box2d& box);
Vec2d TransformPoint(const cv::Matx23d& A, const Vec2d& p);
// Hand angle from keypoints when wrist and middle MCP both have weight > 0, else nullopt.
std::optional<double> AngleFromKeypoints(const HandKeypoints2d& kp, const KeypointWeights& w);

}  // namespace gpos::data
