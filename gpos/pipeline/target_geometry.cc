// gpos/pipeline/target_geometry.cc: pixel + depth <-> scanner mm, and the flagged plane fallback.
#include "gpos/pipeline/target_geometry.h"

#include <cmath>

namespace gpos::pipeline {
namespace {

constexpr double kMmPerM = 1000.0;

// The undistorted camera-frame point at z = z_m, or nullopt when undistortion did not converge.
std::optional<Vec3d> CheckedBackProject(const PinholeCamera& camera, const Vec2d& px, double z_m) {
  const Vec3d p = camera.BackProject(px, z_m);
  if (!p.allFinite()) return std::nullopt;
  const std::optional<Vec2d> back = camera.Project(p);
  if (!back || !back->allFinite() || (*back - px).norm() > kMaxUndistortResidualPx)
    return std::nullopt;
  return p;
}

}  // namespace

Status ValidateCalibration(const PinholeCamera& camera, const Isometry3d& T_scanner_from_camera) {
  if (Status s = camera.Validate(); !s.ok()) return s.WithContext("calibration: camera");
  if (Status s = ValidateRigid(T_scanner_from_camera.matrix()); !s.ok())
    return s.WithContext("calibration: T_scanner_from_camera");
  return OkStatus();
}

std::optional<Vec3d> PixelDepthToScanner_mm(const PinholeCamera& camera,
                                            const Isometry3d& T_scanner_from_camera,
                                            const Vec2d& px, double depth_mm) {
  if (!px.allFinite() || !std::isfinite(depth_mm) || !(depth_mm > 0)) return std::nullopt;
  const std::optional<Vec3d> p_camera = CheckedBackProject(camera, px, depth_mm / kMmPerM);
  if (!p_camera) return std::nullopt;
  return Vec3d(kMmPerM * (T_scanner_from_camera * *p_camera));
}

std::optional<Vec2d> ScannerToPixel(const PinholeCamera& camera,
                                    const Isometry3d& T_scanner_from_camera,
                                    const Vec3d& p_scanner_mm) {
  if (!p_scanner_mm.allFinite()) return std::nullopt;
  const Vec3d p_camera = T_scanner_from_camera.inverse(Eigen::Isometry) * (p_scanner_mm / kMmPerM);
  return camera.Project(p_camera);
}

std::optional<Vec3d> RayPlaneFallback_mm(const PinholeCamera& camera,
                                         const Isometry3d& T_scanner_from_camera, const Vec2d& px,
                                         double plane_y_mm) {
  if (!px.allFinite() || !std::isfinite(plane_y_mm)) return std::nullopt;
  // The ray through px at camera z = 1 m: p(s) = s * q, s = camera z in metres.
  const std::optional<Vec3d> q = CheckedBackProject(camera, px, 1.0);
  if (!q) return std::nullopt;
  const Vec3d origin = T_scanner_from_camera.translation();
  const Vec3d dir = T_scanner_from_camera.linear() * *q;  // scanner frame, per metre of camera z
  const double plane_y_m = plane_y_mm / kMmPerM;
  if (std::abs(dir.y()) < 1e-9) return std::nullopt;  // parallel to the plane
  const double s = (plane_y_m - origin.y()) / dir.y();
  if (!(s > 1e-6) || !std::isfinite(s)) return std::nullopt;  // behind the camera
  return Vec3d(kMmPerM * (origin + s * dir));
}

const char* TargetSourceName(TargetSource s) {
  switch (s) {
    case TargetSource::kDepth:
      return "depth";
    case TargetSource::kPlaneFallback:
      return "plane_fallback";
  }
  return "unknown";
}

StatusOr<TargetGeometry> TargetGeometry::Create(const PinholeCamera& camera,
                                                const Isometry3d& T_scanner_from_camera) {
  GPOS_RETURN_IF_ERROR(ValidateCalibration(camera, T_scanner_from_camera));
  return TargetGeometry(camera, T_scanner_from_camera);
}

TargetGeometry::TargetGeometry(const PinholeCamera& camera, const Isometry3d& T)
    : camera_(camera), T_scanner_from_camera_(T) {}

std::optional<Vec3d> TargetGeometry::PixelDepthToScanner_mm(const Vec2d& px,
                                                            double depth_mm) const {
  return pipeline::PixelDepthToScanner_mm(camera_, T_scanner_from_camera_, px, depth_mm);
}

std::optional<Vec2d> TargetGeometry::ScannerToPixel(const Vec3d& p_scanner_mm) const {
  return pipeline::ScannerToPixel(camera_, T_scanner_from_camera_, p_scanner_mm);
}

std::optional<Vec3d> TargetGeometry::RayPlaneFallback_mm(const Vec2d& px, double plane_y_mm) const {
  return pipeline::RayPlaneFallback_mm(camera_, T_scanner_from_camera_, px, plane_y_mm);
}

std::optional<TargetPoint> TargetGeometry::Locate(const Vec2d& px, const DepthReading& depth,
                                                  std::optional<double> fallback_plane_y_mm) const {
  TargetPoint t;
  if (depth.valid) {
    std::optional<Vec3d> p = PixelDepthToScanner_mm(px, depth.depth_mm);
    if (!p) return std::nullopt;
    t.p_scanner_mm = *p;
    t.camera_z_mm = depth.depth_mm;
    t.source = TargetSource::kDepth;
    return t;
  }
  if (!fallback_plane_y_mm) return std::nullopt;
  std::optional<Vec3d> p = RayPlaneFallback_mm(px, *fallback_plane_y_mm);
  if (!p) return std::nullopt;
  t.p_scanner_mm = *p;
  t.camera_z_mm = (T_scanner_from_camera_.inverse(Eigen::Isometry) * (*p / kMmPerM)).z() * kMmPerM;
  t.source = TargetSource::kPlaneFallback;
  t.note = "depth: " + (depth.reason.empty() ? std::string("invalid") : depth.reason);
  return t;
}

}  // namespace gpos::pipeline
