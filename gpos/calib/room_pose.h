// gpos/calib/room_pose.h: has the camera moved since it was calibrated? The camera's pose against
// the static room, from depth alone (SAFETY 9: a calibration is only "accepted" while it still
// describes the camera; docs/calibration.md "Camera moved").
//
// Why: a camera knocked by a few millimetres, or turned by a twentieth of a degree, still gives
// sharp, healthy frames, and every target it yields is off by the same displacement at the table
// (0.05 deg at 2.5 m: 2.2 mm). `gpos calibrate --check` catches it with the board on the table;
// this catches it on every frame of a run, without a board, in any light (depth only).
//
// The reference is the calibration's DepthReference (depth_reference.h): the room cells that
// stayed put across the calibration views, their depth in mm. Each static cell whose four
// neighbours are static and on the same plane (the second difference of the inverse depth within
// 1 % along both image axes) gives a point P (the cell centre back-projected at the reference depth, camera frame, mm) and a surface
// normal n (from the neighbours). A frame gives, at the same pixel, the point C it sees now. If
// the camera moved by M (camera_now <- camera_ref), A = M^-1 carries C onto P's surface:
//   minimise sum_i w_i (n_i . (A C_i - P_i))^2   (point to plane, Gauss-Newton on the 6 DoF of A)
// with cells farther than outlier_mm from their plane dropped (people, carts, the table: whatever
// is not the room; coarse_outlier_mm in the first steps) and Huber weights at huber_mm. When fewer
// than min_inlier_fraction of the visible cells remain, the room does not match: "camera position
// lost", a fault (a knock too large to follow, or a changed room). Small motions only (the same pixel is the same
// surface): a few cm and a degree or two, far beyond the 2 mm that matter.
// The figure that matters is the displacement at the TABLE: max over the caller's check points p
// (camera frame, m; e.g. the table top at the isocentre) of |A p - p|, i.e. how far a target
// measured with the stale calibration lands from the truth. ok when it is <= max_displacement_mm.
// Observability: the smallest eigenvalue of the normal matrix (scaled per DoF) must exceed
// min_information, else "unverified" (a room of one plane does not fix the pose).
//
// A depth scale error also moves points along their rays, and a small one looks like a camera
// moving along its axis: both move every target, and this estimate reports either as a
// displacement at the table. (Correcting the frame by the depth-scale check's mode first would
// absorb part of a real motion along the axis: a 3 mm shift read as 1.8 mm on the twin.)
//
// Inputs: CV_16UC1 depth in mm of the reference's size; the camera (intrinsics, of that size).
// Outputs: values, never exceptions; a bad image gives valid = false with a reason.
//
//   CameraMotionEstimate e = EstimateCameraMotion(frame.depth, *cal.depth_reference, cal.camera, table_pts);
//   if (!e.ok) Refuse(e.reason);    // "camera moved since calibration: 3.1 mm at the table (...)"
#pragma once

#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "gpos/calib/check_hysteresis.h"
#include "gpos/calib/depth_reference.h"
#include "gpos/core/geometry.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::calib {

struct CameraMotionOptions {
  double min_valid_fraction = 0.5;   // a cell's depth in the frame needs this share of valid pixels
  int min_cells = 300;               // planar room cells with a depth now (before outliers)
  double outlier_mm = 10.0;          // |distance to the plane| beyond this: not the room now
  double coarse_outlier_mm = 60.0;   // ... in the first coarse_iterations steps (large knocks converge)
  int coarse_iterations = 5;
  double huber_mm = 2.0;             // Huber weights beyond this
  int iterations = 30;               // Gauss-Newton steps at most (it stops when a step is < 0.1 um)
  // Fewer inliers than this share of the visible planar cells: the room does not match (a fault).
  double min_inlier_fraction = 0.5;
  // The smallest eigenvalue of J^T J / n with J's rotation columns in mm per radian scaled by
  // 1/1000 (metres), translation columns per mm: below it the room does not fix the pose.
  double min_information = 1e-3;
  double max_displacement_mm = 2.0;  // at the check points (the same 2 mm as calibrate --check)
  // The monitor: one estimate every estimate_every frames, on the per-cell median of the last
  // window_frames frames (the camera is still; noise and passers-by average out).
  int window_frames = 30;
  int estimate_every = 15;
  int fault_estimates = 2;           // bad estimates in a row that make the monitor unhealthy
  int verify_estimates = 1;          // good ones in a row that make it healthy (start-up included)
  Status Validate() const;
};

struct CameraMotionEstimate {
  bool valid = false;          // enough cells, converged, observable
  bool ok = false;             // valid and displacement_mm <= max_displacement_mm
  Isometry3d motion = Isometry3d::Identity();  // camera_now <- camera_ref, metres
  double displacement_mm = 0;  // max over the check points of |motion^-1 p - p|
  double translation_mm = 0;   // |translation of motion|
  double rotation_deg = 0;     // angle of motion's rotation
  int n_cells = 0;             // planar room cells with a depth in the frame
  int n_inliers = 0;           // within outlier_mm of their plane at the end
  double rms_mm = 0;           // point-to-plane RMS of the inliers
  bool mismatch = false;       // the room is in view but most of it is off its planes (a fault)
  std::string reason;          // "" when ok
  Json ToJson() const;
};

// The planar room cells of a reference, once: cell, its point and normal (camera frame, mm), and the
// ray to scale by a depth.
struct RoomPlanes {
  std::vector<int> cx, cy;
  std::vector<Vec3d> ray, p, n;
};
RoomPlanes BuildRoomPlanes(const DepthReference& ref, const PinholeCamera& camera);
// The depth of every planar cell in a frame (0: not enough valid pixels).
void SampleRoomPlanes(const cv::Mat& depth_mm, const DepthReference& ref, const RoomPlanes& planes,
                      double min_valid_fraction, std::vector<uint16_t>* out);
// The point-to-plane solve on cell depths (one per plane, 0 = none).
CameraMotionEstimate SolveCameraMotion(const RoomPlanes& planes, const std::vector<uint16_t>& now_mm,
                                       const std::vector<Vec3d>& check_points_camera_m,
                                       const CameraMotionOptions& o = {});

// The motion of the camera since `ref` was recorded, from one depth frame. Never throws.
CameraMotionEstimate EstimateCameraMotion(const cv::Mat& depth_mm, const DepthReference& ref,
                                          const PinholeCamera& camera,
                                          const std::vector<Vec3d>& check_points_camera_m,
                                          const CameraMotionOptions& o = {});

struct CameraMotionVerdict {
  bool healthy = false;
  std::string reason;  // "" when healthy
  CameraMotionEstimate estimate;
};

// Per frame: the planar cells' depths go into a window of window_frames frames; every
// estimate_every frames the solve runs on their per-cell medians (a cell needs half the window
// valid). Hysteresis over the estimates: unhealthy until the window is full and verify_estimates
// good estimates in a row ("camera position not yet verified (12 of 30 frames)"), unhealthy after
// fault_estimates bad ones in a row (the reason: the bad estimate's), healthy again after
// verify_estimates good ones. Once verified, an estimate that is not valid for want of room in
// view (the table moved in front of it, people; the pose not fixed) leaves the verdict as it was
// (counted in unverified()): only a valid estimate over the limit is a fault. A frame of the wrong
// size or type is a bad estimate.
class CameraMotionMonitor {
 public:
  static StatusOr<CameraMotionMonitor> Create(DepthReference ref, PinholeCamera camera,
                                              std::vector<Vec3d> check_points_camera_m,
                                              const CameraMotionOptions& o = {});
  CameraMotionVerdict OnFrame(const cv::Mat& depth_mm);
  const CameraMotionVerdict& last() const { return last_; }
  int estimates() const { return estimates_; }
  int unverified() const { return unverified_; }

 private:
  CameraMotionMonitor(DepthReference ref, PinholeCamera camera, std::vector<Vec3d> pts, const CameraMotionOptions& o)
      : ref_(std::move(ref)),
        camera_(std::move(camera)),
        pts_(std::move(pts)),
        o_(o),
        check_(o.verify_estimates, o.fault_estimates) {}
  DepthReference ref_;
  PinholeCamera camera_;
  std::vector<Vec3d> pts_;
  CameraMotionOptions o_;
  RoomPlanes planes_;
  std::vector<std::vector<uint16_t>> window_;
  size_t next_slot_ = 0;
  int frames_since_estimate_ = 0, estimates_ = 0, unverified_ = 0;
  CheckHysteresis check_;
  CameraMotionVerdict last_;
};

}  // namespace gpos::calib
