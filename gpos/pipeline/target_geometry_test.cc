// Pixel + depth -> scanner mm -> pixel round trips (distortion zero and non-zero), a constructed
// point, the flagged plane fallback against hand-computed cases (straight down, tilted, parallel,
// behind), Locate's choice of source, and calibration validation.
#include "gpos/pipeline/target_geometry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>

#include "gpos/testing/status_matchers.h"

namespace gpos::pipeline {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr double kRoundTripTolPx = 0.01;
constexpr double kPointTolMm = 0.01;

PinholeCamera Camera(bool distorted) {
  PinholeCamera c;
  c.width_px = 640;
  c.height_px = 480;
  c.fx = 585.0;
  c.fy = 583.0;
  c.cx = 322.3;
  c.cy = 238.7;
  if (distorted) c.distortion = Distortion{-0.12, 0.05, 0.0012, -0.0008, -0.01};
  return c;
}

// Camera axes in the scanner frame for a camera looking straight down: camera x = scanner x,
// camera y (image down) = scanner +z (into the bore), camera z (forward) = scanner -y (down).
Eigen::Matrix3d LookingDown() {
  Eigen::Matrix3d R;
  R.col(0) = Vec3d(1, 0, 0);
  R.col(1) = Vec3d(0, 0, 1);
  R.col(2) = Vec3d(0, -1, 0);
  return R;
}

// Down-looking camera 1.5 m above the isocentre, tilted 12 deg about scanner x and 5 about y.
Isometry3d TiltedCamera() {
  const Eigen::Matrix3d R = (Eigen::AngleAxisd(12.0 * M_PI / 180, Vec3d::UnitX()) *
                             Eigen::AngleAxisd(5.0 * M_PI / 180, Vec3d::UnitY()))
                                .toRotationMatrix() *
                            LookingDown();
  return MakeIsometry(R, Vec3d(0.04, 1.5, -0.7));
}

TEST(TargetGeometryTest, PixelDepthScannerPixelRoundTrip) {
  for (bool distorted : {false, true}) {
    SCOPED_TRACE(distorted ? "distorted" : "no distortion");
    GPOS_ASSERT_OK_AND_ASSIGN(TargetGeometry geo,
                              TargetGeometry::Create(Camera(distorted), TiltedCamera()));
    double worst_px = 0;
    int n = 0;
    for (double v = 0.5; v < 480; v += 29.5) {
      for (double u = 0.5; u < 640; u += 31.25) {
        for (double depth_mm : {600.0, 1234.5, 2500.0}) {
          const Vec2d px(u, v);
          std::optional<Vec3d> p = geo.PixelDepthToScanner_mm(px, depth_mm);
          ASSERT_TRUE(p.has_value()) << px.transpose();
          // Its camera z is the depth.
          const Vec3d p_cam = geo.T_scanner_from_camera().inverse() * (*p / 1000.0);
          EXPECT_NEAR(p_cam.z() * 1000.0, depth_mm, 1e-6);
          std::optional<Vec2d> back = geo.ScannerToPixel(*p);
          ASSERT_TRUE(back.has_value());
          worst_px = std::max(worst_px, (*back - px).norm());
          ++n;
        }
      }
    }
    EXPECT_EQ(n, 17 * 21 * 3);
    EXPECT_LT(worst_px, kRoundTripTolPx);
  }
}

TEST(TargetGeometryTest, ConstructedPointComesBack) {
  for (bool distorted : {false, true}) {
    const PinholeCamera cam = Camera(distorted);
    const Isometry3d T = TiltedCamera();
    const Vec3d target_mm(35.0, -120.0, -410.0);  // on the coil, 410 mm before the isocentre
    std::optional<Vec2d> px = ScannerToPixel(cam, T, target_mm);
    ASSERT_TRUE(px.has_value());
    ASSERT_TRUE(cam.Contains(*px));
    const double z_mm = (T.inverse() * (target_mm / 1000.0)).z() * 1000.0;
    std::optional<Vec3d> p = PixelDepthToScanner_mm(cam, T, *px, z_mm);
    ASSERT_TRUE(p.has_value());
    EXPECT_LT((*p - target_mm).norm(), kPointTolMm) << p->transpose();
  }
}

TEST(TargetGeometryTest, InvalidInputsGiveNullopt) {
  const PinholeCamera cam = Camera(true);
  const Isometry3d T = TiltedCamera();
  for (double bad : {0.0, -5.0, double(NAN), double(INFINITY)})
    EXPECT_FALSE(PixelDepthToScanner_mm(cam, T, Vec2d(100, 100), bad).has_value()) << bad;
  EXPECT_FALSE(PixelDepthToScanner_mm(cam, T, Vec2d(NAN, 100), 1000).has_value());
  // A point above the camera (behind it) has no pixel.
  EXPECT_FALSE(ScannerToPixel(cam, T, Vec3d(0, 2500, -700)).has_value());
  EXPECT_FALSE(ScannerToPixel(cam, T, Vec3d(NAN, 0, 0)).has_value());
}

TEST(TargetGeometryTest, StrongDistortionNeverReturnsAnUnconvergedPoint) {
  PinholeCamera cam = Camera(false);
  cam.distortion = Distortion{-0.6, 0.4, 0.0, 0.0, 0.0};
  const Isometry3d T = TiltedCamera();
  int refused = 0;
  for (double v = -200; v < 700; v += 25) {
    for (double u = -300; u < 950; u += 25) {
      std::optional<Vec3d> p = PixelDepthToScanner_mm(cam, T, Vec2d(u, v), 1500);
      if (!p) {
        ++refused;
        continue;
      }
      std::optional<Vec2d> back = ScannerToPixel(cam, T, *p);
      ASSERT_TRUE(back.has_value());
      EXPECT_LE((*back - Vec2d(u, v)).norm(), kMaxUndistortResidualPx);
    }
  }
  EXPECT_GT(refused, 0);  // far outside the image the iteration fails and is caught
  // Inside the image it converges.
  EXPECT_TRUE(PixelDepthToScanner_mm(cam, T, Vec2d(320, 240), 1500).has_value());
}

TEST(TargetGeometryTest, PlaneFallbackStraightDown) {
  const PinholeCamera cam = Camera(false);
  const Isometry3d T = MakeIsometry(LookingDown(), Vec3d(0.0, 1.5, 0.0));  // 1.5 m above
  const double plane_y_mm = -100.0;  // the coil surface, 100 mm below the isocentre
  std::optional<Vec3d> centre = RayPlaneFallback_mm(cam, T, Vec2d(cam.cx, cam.cy), plane_y_mm);
  ASSERT_TRUE(centre.has_value());
  EXPECT_LT((*centre - Vec3d(0, -100, 0)).norm(), 1e-9);
  // x_n = 0.2, y_n = -0.1 at camera z = 1.6 m: scanner x = 320 mm, z = -160 mm.
  const Vec2d px(cam.cx + 0.2 * cam.fx, cam.cy - 0.1 * cam.fy);
  std::optional<Vec3d> p = RayPlaneFallback_mm(cam, T, px, plane_y_mm);
  ASSERT_TRUE(p.has_value());
  EXPECT_LT((*p - Vec3d(320, -100, -160)).norm(), 1e-6) << p->transpose();
  // The plane above the camera is behind it.
  EXPECT_FALSE(RayPlaneFallback_mm(cam, T, px, 2000.0).has_value());
}

TEST(TargetGeometryTest, PlaneFallbackTiltedAgreesWithDepth) {
  for (bool distorted : {false, true}) {
    const PinholeCamera cam = Camera(distorted);
    const Isometry3d T = TiltedCamera();
    for (const Vec2d& px : {Vec2d(100.5, 80.25), Vec2d(320, 240), Vec2d(600, 450)}) {
      std::optional<Vec3d> p = RayPlaneFallback_mm(cam, T, px, -150.0);
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(p->y(), -150.0, 1e-9);
      std::optional<Vec2d> back = ScannerToPixel(cam, T, *p);
      ASSERT_TRUE(back.has_value());
      EXPECT_LT((*back - px).norm(), kRoundTripTolPx);
      const double z_mm = (T.inverse() * (*p / 1000.0)).z() * 1000.0;
      EXPECT_LT((*PixelDepthToScanner_mm(cam, T, px, z_mm) - *p).norm(), kPointTolMm);
    }
  }
}

TEST(TargetGeometryTest, PlaneFallbackParallelAndBehind) {
  const PinholeCamera cam = Camera(false);
  // Looking horizontally along -z: camera y = scanner -y, camera z = scanner -z.
  Eigen::Matrix3d R;
  R.col(0) = Vec3d(1, 0, 0);
  R.col(1) = Vec3d(0, -1, 0);
  R.col(2) = Vec3d(0, 0, -1);
  const Isometry3d T = MakeIsometry(R, Vec3d(0, 0.5, 2.0));
  const double plane_y_mm = -100.0;
  EXPECT_FALSE(
      RayPlaneFallback_mm(cam, T, Vec2d(100, cam.cy), plane_y_mm).has_value());  // parallel
  EXPECT_FALSE(
      RayPlaneFallback_mm(cam, T, Vec2d(100, 50), plane_y_mm).has_value());  // rises: behind
  // A pixel below the horizon: y_n = 0.25 -> the ray drops 0.25 m per metre; 0.6 m to drop.
  std::optional<Vec3d> p =
      RayPlaneFallback_mm(cam, T, Vec2d(cam.cx, cam.cy + 0.25 * cam.fy), plane_y_mm);
  ASSERT_TRUE(p.has_value());
  EXPECT_LT((*p - Vec3d(0, -100, 2000 - 2400)).norm(), 1e-6) << p->transpose();
}

TEST(TargetGeometryTest, LocateFlagsTheFallback) {
  GPOS_ASSERT_OK_AND_ASSIGN(TargetGeometry geo,
                            TargetGeometry::Create(Camera(true), TiltedCamera()));
  const Vec2d px(300, 200);
  DepthReading good;
  good.valid = true;
  good.depth_mm = 1480.0;
  std::optional<TargetPoint> t = geo.Locate(px, good, -150.0);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->source, TargetSource::kDepth);
  EXPECT_TRUE(t->motion_eligible());
  EXPECT_LT((t->p_scanner_mm - *geo.PixelDepthToScanner_mm(px, 1480.0)).norm(), 1e-9);
  EXPECT_DOUBLE_EQ(t->camera_z_mm, 1480.0);

  DepthReading bad;
  bad.reason = "spread 24.1 mm > 12 mm";
  t = geo.Locate(px, bad, -150.0);
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->source, TargetSource::kPlaneFallback);
  EXPECT_STREQ(TargetSourceName(t->source), "plane_fallback");
  EXPECT_FALSE(t->motion_eligible());
  EXPECT_EQ(t->note, "depth: spread 24.1 mm > 12 mm");
  EXPECT_NEAR(t->p_scanner_mm.y(), -150.0, 1e-9);
  EXPECT_LT((t->p_scanner_mm - *geo.PixelDepthToScanner_mm(px, t->camera_z_mm)).norm(),
            kPointTolMm);

  EXPECT_FALSE(geo.Locate(px, bad, std::nullopt).has_value());
}

TEST(TargetGeometryTest, CalibrationIsValidated) {
  GPOS_EXPECT_OK(ValidateCalibration(Camera(true), TiltedCamera()));
  Isometry3d scaled = TiltedCamera();
  scaled.linear() *= 1.01;
  EXPECT_THAT(TargetGeometry::Create(Camera(false), scaled).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr("T_scanner_from_camera"), HasSubstr("orthonormal"))));
  Isometry3d mirrored = TiltedCamera();
  mirrored.linear().col(0) *= -1.0;
  EXPECT_THAT(ValidateCalibration(Camera(false), mirrored),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("determinant")));
  Isometry3d nan_t = TiltedCamera();
  nan_t.translation().x() = NAN;
  EXPECT_THAT(ValidateCalibration(Camera(false), nan_t),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("non-finite")));
  PinholeCamera no_focal = Camera(false);
  no_focal.fx = 0;
  EXPECT_THAT(
      ValidateCalibration(no_focal, TiltedCamera()),
      StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("camera"), HasSubstr("focal"))));
}

}  // namespace
}  // namespace gpos::pipeline
