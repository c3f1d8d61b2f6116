// gpos/data/hanco.h: HanCo (multi-view extension of FreiHAND) -> HandSamples with 3D keypoints.
//
// Layout (DATASETS.md §2.1; sid = "%04d" sequence, cid = camera 0..7, fid = "%08d" frame):
//   xyz/{sid}/{fid}.json              21 x [x, y, z], WORLD frame, metres (one file per time step)
//   calib/{sid}/{fid}.json            {"K": [8 x 3x3], "M": [8 x 4x4 world -> camera]}
//   {rgb_variant}/{sid}/cam{cid}/{fid}.jpg   224 x 224 images (rgb, rgb_merged, rgb_homo, ...)
//   mask_hand/{sid}/cam{cid}/{fid}.jpg       hand mask (optional)
//   meta.json                         per sequence, per frame: is_train, subject_id, ... (optional)
//
// One HandSample per (sequence, frame, camera), in that order:
//   keypoints_cam_m = R * X_world + t with R = M[:3,:3], t = M[:3,3] (metres, OpenCV camera frame);
//   keypoints_px    = (K * (X_cam / X_cam.z))[0:2]  (§2.4: pinhole, no distortion, no half-pixel shift;
//                     the full K is used, skew included);
//   keypoint_weight = 1, or 0 for a point with X_cam.z <= 0 (cannot be projected; its px is (0, 0));
//   box             = tight box of the projected keypoints with weight > 0 (HanCo ships no boxes);
//   camera          = fx K00, fy K11, cx K02, cy K12, 224 x 224 (PinholeCamera has no skew term);
//   angle_deg       = wrist -> middle MCP of the projection; side = "right" (all HanCo hands are
//                     right-hand MANO fits); gesture "" and is_ok nullopt (no gesture labels).
// Frames are those with an xyz file. The augmented rgb_* folders exist only for green-screen
// (meta.json is_train) frames; other frames fall back to rgb/ as the official toolbox does.
//
// Errors name the file: missing folders / files (kNotFound), not JSON, wrong array shapes
// ("<root>/xyz/0001/00000007.json: \"xyz\" has 20 rows, expected 21x3"), a camera index beyond the
// calib lists, meta.json without the frame.
//
//   HancoOptions o;
//   o.root = "/data/HanCo";
//   o.sequences = {1, 2};
//   o.cameras = {0, 3};
//   GPOS_ASSIGN_OR_RETURN(std::vector<HandSample> hands, LoadHanco(o));
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "gpos/core/status.h"
#include "gpos/data/samples.h"

namespace gpos::data {

inline constexpr int kHancoCameras = 8;
inline constexpr int kHancoImageSizePx = 224;

struct HancoOptions {
  std::string root;                // the HanCo folder
  std::vector<int> sequences;      // sequence ids; empty = every 4-digit folder under xyz/
  std::vector<int> cameras = {0, 1, 2, 3, 4, 5, 6, 7};
  // Image folder: "rgb" (original), "rgb_merged", "rgb_homo", "rgb_color_auto", "rgb_color_sample".
  std::string rgb_variant = "rgb";
  // With an augmented rgb_variant: frames that are not green-screen (meta.json is_train false)
  // use rgb/ instead. Needs meta.json. When false, every frame uses rgb_variant.
  bool non_train_frames_use_rgb = true;
  // Set mask_path (mask_hand/...) when the mask_hand folder exists.
  bool with_masks = true;
  Status Validate() const;
};

// The files of one time step.
struct HancoFrame {
  int sequence = 0, frame = 0;
  HandKeypoints3d xyz_world_m{};
  std::vector<Eigen::Matrix3d> K;  // per camera, px
  std::vector<Eigen::Matrix4d> M;  // per camera, world -> camera (metres)
};

// The §2.4 projection of world points into one camera.
struct HancoView {
  HandKeypoints3d keypoints_cam_m{};
  HandKeypoints2d keypoints_px{};
  std::array<bool, kNumHandKeypoints> in_front{};  // X_cam.z > 0
};
HancoView ProjectHanco(const HandKeypoints3d& xyz_world_m, const Eigen::Matrix3d& K, const Eigen::Matrix4d& M);

// "<root>/<folder>/<sid>/cam<cid>/<fid>.jpg"; cid < 0 leaves out the camera folder and uses ".json".
std::string HancoPath(const std::string& root, const std::string& folder, int sequence, int camera, int frame);

StatusOr<HancoFrame> ReadHancoFrame(const std::string& root, int sequence, int frame);
// Frame ids with an xyz file, ascending.
StatusOr<std::vector<int>> ListHancoFrames(const std::string& root, int sequence);
// Sequence ids under xyz/, ascending.
StatusOr<std::vector<int>> ListHancoSequences(const std::string& root);

StatusOr<std::vector<HandSample>> LoadHanco(const HancoOptions& options);

}  // namespace gpos::data
