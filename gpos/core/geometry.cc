// gpos/core/geometry.cc: transform checks, camera projection with distortion, box arithmetic.
#include "gpos/core/geometry.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace gpos {

Isometry3d MakeIsometry(const Eigen::Matrix3d& R, const Vec3d& t) {
  Isometry3d T = Isometry3d::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

Status ValidateRigid(const Eigen::Matrix4d& m, double tol) {
  if (!m.allFinite()) return InvalidArgumentError("transform has non-finite entries");
  Eigen::Matrix3d R = m.block<3, 3>(0, 0);
  double orth = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (orth > tol) {
    std::ostringstream os;
    os << "rotation part is not orthonormal (max |R^T R - I| = " << orth << ", tolerance " << tol << ")";
    return InvalidArgumentError(os.str());
  }
  if (R.determinant() < 0) return InvalidArgumentError("rotation part has determinant -1 (a reflection)");
  if (std::abs(m(3, 0)) > tol || std::abs(m(3, 1)) > tol || std::abs(m(3, 2)) > tol ||
      std::abs(m(3, 3) - 1.0) > tol)
    return InvalidArgumentError("last row of the transform must be [0 0 0 1]");
  return OkStatus();
}

double RotationDistanceDeg(const Isometry3d& a, const Isometry3d& b) {
  Eigen::AngleAxisd aa(a.linear().transpose() * b.linear());
  return std::abs(aa.angle()) * 180.0 / M_PI;
}

double TranslationDistance(const Isometry3d& a, const Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

PinholeCamera PinholeCamera::FromFov(int width_px, int height_px, double hfov_deg) {
  PinholeCamera c;
  c.width_px = width_px;
  c.height_px = height_px;
  c.fx = c.fy = 0.5 * width_px / std::tan(0.5 * hfov_deg * M_PI / 180.0);
  c.cx = 0.5 * width_px;
  c.cy = 0.5 * height_px;
  return c;
}

Status PinholeCamera::Validate() const {
  std::ostringstream os;
  if (width_px <= 0 || height_px <= 0) {
    os << "camera size must be positive, got " << width_px << "x" << height_px;
    return InvalidArgumentError(os.str());
  }
  if (!(fx > 0) || !(fy > 0) || !std::isfinite(fx) || !std::isfinite(fy)) {
    os << "focal lengths must be positive and finite, got fx=" << fx << " fy=" << fy;
    return InvalidArgumentError(os.str());
  }
  if (!std::isfinite(cx) || !std::isfinite(cy)) return InvalidArgumentError("principal point is not finite");
  for (double k : {distortion.k1, distortion.k2, distortion.p1, distortion.p2, distortion.k3})
    if (!std::isfinite(k)) return InvalidArgumentError("distortion coefficient is not finite");
  return OkStatus();
}

Vec2d PinholeCamera::Distort(const Vec2d& xn) const {
  if (distortion.IsZero()) return xn;
  const Distortion& d = distortion;
  double x = xn.x(), y = xn.y();
  double r2 = x * x + y * y;
  double radial = 1 + d.k1 * r2 + d.k2 * r2 * r2 + d.k3 * r2 * r2 * r2;
  double xd = x * radial + 2 * d.p1 * x * y + d.p2 * (r2 + 2 * x * x);
  double yd = y * radial + d.p1 * (r2 + 2 * y * y) + 2 * d.p2 * x * y;
  return {xd, yd};
}

Vec2d PinholeCamera::Undistort(const Vec2d& xd) const {
  if (distortion.IsZero()) return xd;
  const Distortion& d = distortion;
  Vec2d x = xd;
  for (int i = 0; i < 20; ++i) {
    double r2 = x.squaredNorm();
    double radial = 1 + d.k1 * r2 + d.k2 * r2 * r2 + d.k3 * r2 * r2 * r2;
    double dx = 2 * d.p1 * x.x() * x.y() + d.p2 * (r2 + 2 * x.x() * x.x());
    double dy = d.p1 * (r2 + 2 * x.y() * x.y()) + 2 * d.p2 * x.x() * x.y();
    Vec2d next((xd.x() - dx) / radial, (xd.y() - dy) / radial);
    if ((next - x).squaredNorm() < 1e-24) {
      x = next;
      break;
    }
    x = next;
  }
  return x;
}

std::optional<Vec2d> PinholeCamera::Project(const Vec3d& p) const {
  if (!(p.z() > 1e-9)) return std::nullopt;
  Vec2d xd = Distort(Vec2d(p.x() / p.z(), p.y() / p.z()));
  return Vec2d(fx * xd.x() + cx, fy * xd.y() + cy);
}

Vec3d PinholeCamera::BackProject(const Vec2d& px, double z_m) const {
  Vec2d xn = Undistort(Vec2d((px.x() - cx) / fx, (px.y() - cy) / fy));
  return Vec3d(xn.x() * z_m, xn.y() * z_m, z_m);
}

Vec3d PinholeCamera::Ray(const Vec2d& px) const { return BackProject(px, 1.0).normalized(); }

Box2d Box2d::ClippedTo(int width, int height) const {
  Box2d b;
  b.x0 = std::clamp(x0, 0.0, static_cast<double>(width));
  b.x1 = std::clamp(x1, 0.0, static_cast<double>(width));
  b.y0 = std::clamp(y0, 0.0, static_cast<double>(height));
  b.y1 = std::clamp(y1, 0.0, static_cast<double>(height));
  return b;
}

Box2d Box2d::United(const Box2d& o) const {
  return {std::min(x0, o.x0), std::min(y0, o.y0), std::max(x1, o.x1), std::max(y1, o.y1)};
}

double IntersectionArea(const Box2d& a, const Box2d& b) {
  double w = std::min(a.x1, b.x1) - std::max(a.x0, b.x0);
  double h = std::min(a.y1, b.y1) - std::max(a.y0, b.y0);
  return (w > 0 && h > 0) ? w * h : 0.0;
}

double IoU(const Box2d& a, const Box2d& b) {
  double inter = IntersectionArea(a, b);
  double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

}  // namespace gpos
