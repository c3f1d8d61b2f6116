// gpos/data/twin.h: readers for the digital twin's own datasets (`gpos simulate dataset`).
//
// The writer is gpos/sim/dataset.h; the formats below are the contract (docs/datasets-public.md
// lists which keys are required). Paths in the files are relative to DIR; the readers return
// absolute paths. Units: pixels; camera frame metres (keypoints_cam_m); files carry scanner
// positions and transform translations in millimetres, returned in metres (house rule: metres in
// memory, millimetres in files).
//
// detect     DIR/annotations.json, COCO style:
//              images [{id, file_name, width, height, depth_file, mask_file, lighting, gloves, coil,
//                       camera_height_m, table {position_mm, height_mm}, camera}]
//              categories [{1, hand}, {2, body}, {3, bed}]   (mapped by name)
//              annotations [{id, image_id, category_id, bbox [x, y, w, h], iscrowd, ...;
//                hands: angle_deg, assoc_px [dx, dy], body_id (owner body's annotation id), is_patient,
//                       side, gesture, is_ok, keypoints 21 x [x, y, v] (v 0 outside the image,
//                       1 in the image but occluded, 2 visible), role, visible_fraction;
//                bodies: is_patient, role, rule_patient}]
//            -> TwinDetectImage (a DetectionSample + scene metadata); body_index resolved from body_id.
// hands      DIR/labels.jsonl, one crop per line: {crop, mask, frame, gesture, hagrid_class, is_ok, role,
//              side, angle_deg, box [x0, y0, x1, y1] (source frame), affine [[a,b,c],[d,e,f]] (source px ->
//              crop px), keypoints_crop_px 21 x [x, y, v], keypoints_cam_m 21 x [x, y, z],
//              root_relative_mm 21 x 3, cam_translation_m, camera {width, height, fx, fy, cx, cy,
//              distortion}, tip_gap_mm, visible_fraction, hand_size_px, lighting, gloves}
//            -> TwinHandCrop: a HandSample whose image is the crop (keypoints_px = keypoints_crop_px,
//              box = the source box mapped into the crop, source_box = the stored box, crop_affine set).
// benchmark  DIR/camera.json {camera, T_scanner_camera (4x4 mm, or a note when per frame), depth_unit}
//            + DIR/labels.jsonl {image, depth, mask, label "okay" | "non-okay", center_px [x, y] | null,
//              center_scanner_mm [x, y, z] | null, surface_scanner_mm, T_scanner_camera 4x4 mm,
//              lighting, gloves, coil, camera_height_m, table, n_hands, truth}
//            -> BenchmarkSet of BenchmarkFrame.
// Keypoint weights: min(1, v), so occluded-but-in-image points (v = 1) weigh 1 and points outside the
// image (v = 0) weigh 0 (their coordinates are still the true projection).
//
// Errors: every line-level message reads "DIR/labels.jsonl line 12: <problem with the key>", and
// annotations.json ones "DIR/annotations.json: annotation 7: ..."; missing files are kNotFound,
// everything else kInvalidArgument.
//
//   GPOS_ASSIGN_OR_RETURN(std::vector<DetectionSample> det, LoadTwinDetect("runs/sim/detect"));
//   GPOS_ASSIGN_OR_RETURN(std::vector<HandSample> crops, LoadTwinHands("runs/sim/hands"));
//   GPOS_ASSIGN_OR_RETURN(BenchmarkSet bench, ReadTwinBenchmark("runs/sim/bench"));
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/hand.h"
#include "gpos/core/status.h"
#include "gpos/data/samples.h"

namespace gpos::data {

// ---- detect ----
struct TwinDetectImage {
  DetectionSample sample;          // image_path, depth_path, mask_path absolute
  std::string lighting, gloves, coil;  // "" when absent
  double camera_height_m = 0;          // 0 when absent
  std::optional<TableState> table;
  std::optional<PinholeCamera> camera;
  std::optional<Isometry3d> T_scanner_from_camera;  // metres
};
StatusOr<std::vector<TwinDetectImage>> ReadTwinDetect(const std::string& dir);
StatusOr<std::vector<DetectionSample>> LoadTwinDetect(const std::string& dir);

// ---- hands ----
struct TwinHandCrop {
  HandSample sample;       // image = the crop; camera = the source frame's camera
  int line = 0;            // 1-based line in labels.jsonl
  int frame = -1;          // source frame index, -1 when absent
  std::string role;        // "patient" | "technician" | ""
  std::optional<HandKeypoints3d> root_relative_mm;  // keypoints_cam_m - wrist, millimetres
  double tip_gap_mm = 0;   // thumb-index tip gap
  double visible_fraction = 0;
  double hand_size_px = 0;
  std::string lighting, gloves;
};
StatusOr<std::vector<TwinHandCrop>> ReadTwinHands(const std::string& dir);
StatusOr<std::vector<HandSample>> LoadTwinHands(const std::string& dir);

// ---- benchmark ----
struct BenchmarkFrame {
  int line = 0;  // 1-based line in labels.jsonl
  std::string color_path, depth_path, mask_path;  // absolute; mask "" when absent
  bool okay = false;                              // label "okay" (vs "non-okay")
  std::optional<Vec2d> center_px;                 // ring centre in the colour image
  std::optional<Vec3d> center_scanner_m;          // ring centre, scanner frame, metres
  std::optional<Vec3d> surface_scanner_m;         // body surface under the ring, metres
  Isometry3d T_scanner_from_camera = Isometry3d::Identity();  // metres
  std::string lighting, gloves, coil;
  double camera_height_m = 0;
  std::optional<TableState> table;
  int n_hands = -1;  // -1 when absent
};
struct BenchmarkSet {
  PinholeCamera camera;        // camera.json
  std::string depth_unit = "mm";
  std::vector<BenchmarkFrame> frames;
};
StatusOr<BenchmarkSet> ReadTwinBenchmark(const std::string& dir);

}  // namespace gpos::data
