// gpos/core/geometry.h: rigid transforms, the pinhole camera with distortion, 2D boxes.
//
// Conventions (docs/coordinate-frames.md):
//   camera frame: OpenCV (x right, y down, z forward), metres.
//   scanner frame: origin at the isocentre, z along the bore axis (positive into the bore), y up,
//     x = y × z (right-handed). Metres in memory; millimetres in files and on the wire.
//   T_a_from_b maps points in frame b to frame a, and composes left to right:
//     T_scanner_from_table = T_scanner_from_camera * T_camera_from_table.
//
//   PinholeCamera cam = PinholeCamera::FromFov(640, 480, 90.0);
//   Eigen::Vector2d px = *cam.Project(Eigen::Vector3d(0.1, 0.0, 2.0));
//   Eigen::Vector3d p = cam.BackProject(px, 2.0);  // == (0.1, 0, 2)
#pragma once

#include <Eigen/Geometry>
#include <array>
#include <optional>

#include "gpos/core/status.h"

namespace gpos {

using Isometry3d = Eigen::Isometry3d;
using Vec2d = Eigen::Vector2d;
using Vec3d = Eigen::Vector3d;

// Builds an isometry from a rotation (any proper rotation matrix) and a translation.
Isometry3d MakeIsometry(const Eigen::Matrix3d& R, const Vec3d& t);
// Checks that the 4x4 matrix is a proper rigid transform (orthonormal, det +1, last row 0 0 0 1).
Status ValidateRigid(const Eigen::Matrix4d& m, double tol = 1e-6);
// Rotation angle between two isometries in degrees, and translation distance in metres.
double RotationDistanceDeg(const Isometry3d& a, const Isometry3d& b);
double TranslationDistance(const Isometry3d& a, const Isometry3d& b);

// OpenCV's 5-parameter radial-tangential model (k1, k2, p1, p2, k3).
struct Distortion {
  double k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0;
  bool IsZero() const { return k1 == 0 && k2 == 0 && p1 == 0 && p2 == 0 && k3 == 0; }
};

struct PinholeCamera {
  int width_px = 640;
  int height_px = 480;
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pixels
  Distortion distortion;

  // A camera with square pixels, principal point at the image centre and the given horizontal
  // field of view in degrees.
  static PinholeCamera FromFov(int width_px, int height_px, double hfov_deg);
  Status Validate() const;

  // Normalised image coordinates (x/z, y/z) -> distorted normalised coordinates.
  Vec2d Distort(const Vec2d& xn) const;
  // Inverse of Distort by fixed-point iteration (as cv::undistortPoints).
  Vec2d Undistort(const Vec2d& xd) const;
  // Camera-frame point -> pixel. nullopt when the point is not in front of the camera (z <= 0).
  std::optional<Vec2d> Project(const Vec3d& p_camera) const;
  // Pixel + depth along the optical axis (z, metres) -> camera-frame point.
  Vec3d BackProject(const Vec2d& px, double z_m) const;
  // Unit ray direction through a pixel, camera frame.
  Vec3d Ray(const Vec2d& px) const;
  bool Contains(const Vec2d& px) const {
    return px.x() >= 0 && px.y() >= 0 && px.x() < width_px && px.y() < height_px;
  }
};

// Axis-aligned box in pixels, corners (x0, y0) top-left and (x1, y1) bottom-right (x1 >= x0).
struct Box2d {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  static Box2d FromXywh(double x, double y, double w, double h) { return {x, y, x + w, y + h}; }
  double width() const { return x1 - x0; }
  double height() const { return y1 - y0; }
  double area() const { return (x1 > x0 && y1 > y0) ? (x1 - x0) * (y1 - y0) : 0.0; }
  Vec2d center() const { return {(x0 + x1) * 0.5, (y0 + y1) * 0.5}; }
  bool valid() const { return x1 >= x0 && y1 >= y0; }
  bool Contains(const Vec2d& p, double margin = 0) const {
    return p.x() >= x0 - margin && p.x() <= x1 + margin && p.y() >= y0 - margin && p.y() <= y1 + margin;
  }
  Box2d ClippedTo(int width, int height) const;
  // Smallest box containing both.
  Box2d United(const Box2d& o) const;
};

double IntersectionArea(const Box2d& a, const Box2d& b);
double IoU(const Box2d& a, const Box2d& b);

}  // namespace gpos
