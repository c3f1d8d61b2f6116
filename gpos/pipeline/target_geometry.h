// gpos/pipeline/target_geometry.h: the ring centre pixel + its depth -> the target point in the
// scanner frame (ARCHITECTURE.md step 7), its inverse (scanner -> pixel, for overlays and
// round-trip tests), and a FLAGGED fallback for when the depth is invalid: the pixel's ray cut with
// a horizontal plane of known height (the coil / table surface from calibration).
//
// Frames and units (docs/coordinate-frames.md):
//   px: image pixels, origin at the top-left pixel corner, x right, y down (PinholeCamera's).
//   depth_mm: along the optical axis (camera z, not the ray length), millimetres.
//   camera frame: OpenCV, metres in memory; T_scanner_from_camera maps camera -> scanner, metres.
//   scanner frame: origin at the isocentre, y up, z into the bore; the API speaks millimetres.
// The mapping: p_camera = BackProject(px, depth_mm / 1000)   (undistorts, fixed-point iteration)
//              p_scanner_mm = 1000 * T_scanner_from_camera * p_camera
// and back:    px = Project(T_scanner_from_camera^-1 * p_scanner_mm / 1000)   (distorts, exact)
// Undistortion is iterative and may fail to converge far outside the image under strong
// distortion; every back-projection is therefore re-projected and refused (nullopt) when it misses
// the pixel by more than kMaxUndistortResidualPx.
//
// Failure modes (values, never exceptions): nullopt for a non-finite pixel, a depth that is not
// finite and > 0, a point behind the camera, a ray parallel to (or pointing away from) the
// fallback plane, or an undistortion that did not converge. A bad calibration (camera invalid or
// T not a proper rigid transform) is a Status from ValidateCalibration / TargetGeometry::Create;
// the free functions assume a validated calibration.
//
// The plane fallback is NOT a measurement: SAFETY.md rule 8 requires a valid depth reading for
// motion, so TargetPoint marks it (source kPlaneFallback, motion_eligible() false) for display and
// diagnostics only; the motion gate must refuse it.
//
//   GPOS_ASSIGN_OR_RETURN(TargetGeometry geo, TargetGeometry::Create(camera,
//   T_scanner_from_camera)); DepthReading d = ReadDepthAt(frame.depth, ring_px, depth_options);
//   std::optional<TargetPoint> t = geo.Locate(ring_px, d, /*fallback_plane_y_mm=*/table_y_mm);
//   if (t && t->motion_eligible()) Propose(t->p_scanner_mm);
//   std::optional<Vec2d> px = geo.ScannerToPixel(t->p_scanner_mm);   // == ring_px (< 0.01 px)
#pragma once

#include <optional>
#include <string>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"
#include "gpos/pipeline/depth_reading.h"

namespace gpos::pipeline {

// A back-projection whose re-projection misses the pixel by more than this is refused.
inline constexpr double kMaxUndistortResidualPx = 0.05;

// Camera valid (PinholeCamera::Validate) and T_scanner_from_camera a proper rigid transform
// (ValidateRigid: orthonormal, det +1, finite); kInvalidArgument naming the part that is wrong.
Status ValidateCalibration(const PinholeCamera& camera, const Isometry3d& T_scanner_from_camera);

// Pixel + depth along the optical axis (mm) -> scanner point (mm). nullopt: see above.
std::optional<Vec3d> PixelDepthToScanner_mm(const PinholeCamera& camera,
                                            const Isometry3d& T_scanner_from_camera,
                                            const Vec2d& px, double depth_mm);

// Scanner point (mm) -> pixel (distortion applied). nullopt when the point is not in front of the
// camera or not finite. The pixel may lie outside the image (check camera.Contains).
std::optional<Vec2d> ScannerToPixel(const PinholeCamera& camera,
                                    const Isometry3d& T_scanner_from_camera,
                                    const Vec3d& p_scanner_mm);

// FALLBACK: the pixel's ray cut with the horizontal plane y = plane_y_mm of the scanner frame
// (y up). nullopt when the ray is parallel to the plane or the plane lies behind the camera.
std::optional<Vec3d> RayPlaneFallback_mm(const PinholeCamera& camera,
                                         const Isometry3d& T_scanner_from_camera, const Vec2d& px,
                                         double plane_y_mm);

enum class TargetSource {
  kDepth,          // from a valid depth reading
  kPlaneFallback,  // depth invalid: ray cut with the calibrated surface plane (flagged)
};
const char* TargetSourceName(TargetSource s);  // "depth", "plane_fallback"

struct TargetPoint {
  Vec3d p_scanner_mm = Vec3d::Zero();  // scanner frame, mm
  double camera_z_mm = 0;              // the point's depth along the optical axis, mm
  TargetSource source = TargetSource::kDepth;
  std::string
      note;  // for kPlaneFallback: why the depth was not used ("depth: spread 24 mm > 12 mm")
  // Only a depth-based target may lead to motion (SAFETY.md rule 8).
  bool motion_eligible() const { return source == TargetSource::kDepth; }
};

// A validated calibration with the functions above as methods.
class TargetGeometry {
 public:
  static StatusOr<TargetGeometry> Create(const PinholeCamera& camera,
                                         const Isometry3d& T_scanner_from_camera);
  const PinholeCamera& camera() const { return camera_; }
  const Isometry3d& T_scanner_from_camera() const { return T_scanner_from_camera_; }

  std::optional<Vec3d> PixelDepthToScanner_mm(const Vec2d& px, double depth_mm) const;
  std::optional<Vec2d> ScannerToPixel(const Vec3d& p_scanner_mm) const;
  std::optional<Vec3d> RayPlaneFallback_mm(const Vec2d& px, double plane_y_mm) const;
  // The target at px: from the depth reading when it is valid; otherwise, when a fallback plane is
  // given, the flagged plane intersection with the reading's reason in `note`; else nullopt.
  std::optional<TargetPoint> Locate(const Vec2d& px, const DepthReading& depth,
                                    std::optional<double> fallback_plane_y_mm) const;

 private:
  TargetGeometry(const PinholeCamera& camera, const Isometry3d& T);
  PinholeCamera camera_;
  Isometry3d T_scanner_from_camera_;
};

}  // namespace gpos::pipeline
