#include "gpos/core/geometry.h"

#include <random>

#include "gpos/testing/status_matchers.h"

namespace gpos {
namespace {
using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

TEST(CameraTest, ProjectBackProjectRoundTripWithDistortion) {
  PinholeCamera cam = PinholeCamera::FromFov(640, 480, 90.0);
  cam.distortion = {-0.12, 0.03, 0.001, -0.0005, 0.0};
  std::mt19937 rng(7767517);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 500; ++i) {
    Vec2d px(u(rng) * 639, u(rng) * 479);
    double z = 0.5 + 3.0 * u(rng);
    Vec3d p = cam.BackProject(px, z);
    EXPECT_NEAR(p.z(), z, 1e-12);
    auto back = cam.Project(p);
    ASSERT_TRUE(back.has_value());
    EXPECT_NEAR((*back - px).norm(), 0.0, 1e-6) << "pixel " << px.transpose();
  }
}

TEST(CameraTest, ProjectRejectsPointsBehind) {
  PinholeCamera cam = PinholeCamera::FromFov(640, 480, 60.0);
  EXPECT_FALSE(cam.Project(Vec3d(0, 0, -1)).has_value());
  EXPECT_FALSE(cam.Project(Vec3d(0, 0, 0)).has_value());
  auto c = cam.Project(Vec3d(0, 0, 2));
  ASSERT_TRUE(c.has_value());
  EXPECT_NEAR(c->x(), 320, 1e-9);
  EXPECT_NEAR(c->y(), 240, 1e-9);
}

TEST(CameraTest, FovGivesFocalLength) {
  PinholeCamera cam = PinholeCamera::FromFov(640, 480, 90.0);
  EXPECT_NEAR(cam.fx, 320.0, 1e-9);
  // A point at 45 deg lands on the right edge.
  EXPECT_NEAR(cam.Project(Vec3d(1, 0, 1))->x(), 640.0, 1e-9);
}

TEST(CameraTest, ValidateNamesProblem) {
  PinholeCamera cam;
  EXPECT_THAT(cam.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("focal")));
  cam = PinholeCamera::FromFov(640, 480, 60);
  GPOS_EXPECT_OK(cam.Validate());
  cam.width_px = 0;
  EXPECT_THAT(cam.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("0x480")));
}

TEST(TransformTest, CompositionIsLeftToRight) {
  Isometry3d T_scanner_from_camera =
      MakeIsometry(Eigen::AngleAxisd(M_PI / 2, Vec3d::UnitX()).toRotationMatrix(), Vec3d(0, 2, -1));
  Isometry3d T_camera_from_hand = MakeIsometry(Eigen::Matrix3d::Identity(), Vec3d(0.1, 0.2, 1.5));
  Isometry3d T_scanner_from_hand = T_scanner_from_camera * T_camera_from_hand;
  Vec3d p_hand(0.01, -0.02, 0.03);
  Vec3d via = T_scanner_from_camera * (T_camera_from_hand * p_hand);
  EXPECT_NEAR((T_scanner_from_hand * p_hand - via).norm(), 0, 1e-12);
  // Inverse undoes.
  EXPECT_NEAR((T_scanner_from_hand.inverse() * (T_scanner_from_hand * p_hand) - p_hand).norm(), 0, 1e-12);
  EXPECT_NEAR(RotationDistanceDeg(T_scanner_from_camera, T_scanner_from_hand), 0.0, 1e-9);
  EXPECT_NEAR(TranslationDistance(T_scanner_from_camera, T_scanner_from_hand),
              (T_scanner_from_camera.linear() * Vec3d(0.1, 0.2, 1.5)).norm(), 1e-12);
}

TEST(TransformTest, ValidateRigidRejectsReflectionAndScale) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  GPOS_EXPECT_OK(ValidateRigid(m));
  m(0, 0) = -1;
  EXPECT_THAT(ValidateRigid(m), StatusIs(StatusCode::kInvalidArgument, HasSubstr("reflection")));
  m(0, 0) = 1.1;
  EXPECT_THAT(ValidateRigid(m), StatusIs(StatusCode::kInvalidArgument, HasSubstr("orthonormal")));
}

TEST(BoxTest, IouAndIntersection) {
  Box2d a = Box2d::FromXywh(0, 0, 10, 10);
  Box2d b = Box2d::FromXywh(21, 21, 10, 10);
  Box2d c = Box2d::FromXywh(20, 20, 10, 10);
  EXPECT_DOUBLE_EQ(IoU(a, b), 0.0);
  EXPECT_NEAR(IoU(b, c), 81.0 / 119.0, 1e-12);  // DATASETS.md 5.1
  EXPECT_DOUBLE_EQ(IntersectionArea(b, c), 81.0);
  EXPECT_DOUBLE_EQ(a.United(c).area(), 900.0);
}

}  // namespace
}  // namespace gpos
