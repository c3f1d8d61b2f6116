// The camera's pose against the room (room_pose.h) on an exact synthetic room: a floor and three
// walls seen by a pinhole camera. A known camera motion is recovered to a tenth of a millimetre;
// a room of one plane does not fix the pose ("unverified", never "ok"); people in front of the room
// are left out; bad input is named; the monitor's start-up, fault and hold.
#include "gpos/calib/room_pose.h"

#include <cmath>

#include "gpos/testing/status_matchers.h"

namespace gpos::calib {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr int kW = 320, kH = 240;

PinholeCamera Camera() { return PinholeCamera::FromFov(kW, kH, 80.0); }

// The reference camera looks down at 40 deg, as a ceiling camera does.
Isometry3d Base() {
  Isometry3d b = Isometry3d::Identity();
  b.linear() = Eigen::AngleAxisd(-0.7, Vec3d::UnitX()).toRotationMatrix();
  return b;
}

// Depth (mm) seen by a camera at Base() * camera_motion in a room (world: y down, the camera at the
// origin): floor y = 1.6 m, back wall z = 4.5 m, side walls x = -2.2 and x = 2.6 m; `floor_only`
// leaves the walls out (a plane only). A box ("a person") at `person_x` m covers part of the view.
cv::Mat RoomDepth(const Isometry3d& ref_from_camera, bool floor_only = false, double person_x = 99) {
  const PinholeCamera cam = Camera();
  const Isometry3d world_from_camera = Base() * ref_from_camera;
  cv::Mat d(kH, kW, CV_16UC1, cv::Scalar(0));
  const Vec3d c = world_from_camera.translation();
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const Vec3d dir = world_from_camera.linear() * cam.Ray(Vec2d(u, v));
      double best = 1e9;
      auto plane = [&](int axis, double at) {
        if (std::fabs(dir[axis]) < 1e-9) return;
        const double s = (at - c[axis]) / dir[axis];
        if (s > 0 && s < best) best = s;
      };
      plane(1, 1.6);
      if (!floor_only) {
        plane(2, 4.5);
        plane(0, -2.2);
        plane(0, 2.6);
      }
      // The person: a vertical board at z = 1.2 m, x in [person_x, person_x + 0.5], from the floor up.
      const double s0 = (1.2 - c.z()) / dir.z();
      const Vec3d hit = c + s0 * dir;
      if (s0 > 0 && s0 < best && hit.x() >= person_x && hit.x() <= person_x + 0.5 && hit.y() < 1.6) best = s0;
      if (best < 1e8) {
        const Vec3d p_cam = world_from_camera.inverse() * (c + best * dir);  // camera frame
        d.at<uint16_t>(v, u) = static_cast<uint16_t>(std::lround(p_cam.z() * 1000.0));
      }
    }
  return d;
}

DepthReference Reference(bool floor_only = false) {
  auto r = BuildDepthReference({RoomDepth(Isometry3d::Identity(), floor_only), RoomDepth(Isometry3d::Identity(), floor_only)});
  EXPECT_TRUE(r.ok()) << r.status().message();
  return *r;
}

// Points near the floor in front of the camera (camera frame, m): where the table would be.
std::vector<Vec3d> TablePoints() { return {Vec3d(-0.3, 0.2, 2.0), Vec3d(0.3, 0.2, 2.0), Vec3d(0.0, 0.0, 2.5)}; }

Isometry3d Moved(const Vec3d& t_mm, double deg_about_y = 0) {
  Isometry3d m = Isometry3d::Identity();
  m.linear() = Eigen::AngleAxisd(deg_about_y * M_PI / 180.0, Vec3d::UnitY()).toRotationMatrix();
  m.translation() = t_mm * 1e-3;
  return m;
}

TEST(RoomPose, UnmovedCameraReadsZero) {
  const CameraMotionEstimate e = EstimateCameraMotion(RoomDepth(Isometry3d::Identity()), Reference(), Camera(), TablePoints());
  ASSERT_TRUE(e.ok) << e.reason;
  EXPECT_LT(e.displacement_mm, 0.2);
  EXPECT_GT(e.n_inliers, 500);
}

TEST(RoomPose, RecoversAKnownMotion) {
  for (const Isometry3d& ref_from_now : {Moved(Vec3d(3, 0, 0)), Moved(Vec3d(0, -3, 0)), Moved(Vec3d(0, 0, 3)),
                                           Moved(Vec3d(0, 0, 0), 0.1), Moved(Vec3d(2, 1, -2), 0.05)}) {
    const CameraMotionEstimate e = EstimateCameraMotion(RoomDepth(ref_from_now), Reference(), Camera(), TablePoints());
    ASSERT_TRUE(e.valid) << e.reason;
    // The truth: motion = camera_now <- camera_ref = ref_from_now^-1; a point p measured now lands
    // at motion^-1 p = ref_from_now p in the reference frame.
    const Isometry3d truth = ref_from_now.inverse();
    EXPECT_NEAR(e.translation_mm, truth.translation().norm() * 1e3, 0.25);  // 1 mm depth steps, 8 px cells
    double want = 0;
    for (const Vec3d& p : TablePoints()) want = std::max(want, (ref_from_now * p - p).norm() * 1e3);
    EXPECT_NEAR(e.displacement_mm, want, 0.3);
    EXPECT_EQ(e.ok, want <= 2.0) << e.reason;
    if (!e.ok) { EXPECT_THAT(e.reason, HasSubstr("camera moved since calibration")); }
  }
}

// A knock of centimetres is never "ok": the coarse steps follow it, or the room no longer matches.
TEST(RoomPose, ALargeKnockIsNeverOk) {
  for (const Vec3d& t : {Vec3d(40, 0, 0), Vec3d(0, 0, -45), Vec3d(0, 150, 0)}) {
    const CameraMotionEstimate e = EstimateCameraMotion(RoomDepth(Moved(t)), Reference(), Camera(), TablePoints());
    EXPECT_FALSE(e.ok) << t.transpose() << ": " << e.reason;
    EXPECT_TRUE((e.valid && e.displacement_mm > 30) || e.mismatch) << t.transpose() << ": " << e.reason;
  }
}

TEST(RoomPose, PeopleInFrontOfTheRoomAreLeftOut) {
  const CameraMotionEstimate e =
      EstimateCameraMotion(RoomDepth(Moved(Vec3d(3, 0, 0)), false, -0.4), Reference(), Camera(), TablePoints());
  ASSERT_TRUE(e.valid) << e.reason;
  EXPECT_LT(e.n_inliers, e.n_cells);
  EXPECT_NEAR(e.translation_mm, 3.0, 1.0);  // the board's foot stands within the outlier margin of the floor
}

TEST(RoomPose, OnePlaneDoesNotFixThePose) {
  const CameraMotionEstimate e =
      EstimateCameraMotion(RoomDepth(Moved(Vec3d(3, 0, 0)), true), Reference(true), Camera(), TablePoints());
  EXPECT_FALSE(e.valid);
  EXPECT_FALSE(e.ok);
  EXPECT_THAT(e.reason, HasSubstr("does not fix the camera's pose"));
}

TEST(RoomPose, BadInputIsNamed) {
  const DepthReference ref = Reference();
  EXPECT_THAT(EstimateCameraMotion(cv::Mat(), ref, Camera(), TablePoints()).reason, HasSubstr("CV_16UC1"));
  EXPECT_THAT(EstimateCameraMotion(cv::Mat(10, 10, CV_16UC1, cv::Scalar(2000)), ref, Camera(), TablePoints()).reason,
              HasSubstr("differ in size"));
  EXPECT_THAT(EstimateCameraMotion(RoomDepth(Isometry3d::Identity()), ref, Camera(), {}).reason, HasSubstr("no check points"));
  EXPECT_THAT(EstimateCameraMotion(cv::Mat(kH, kW, CV_16UC1, cv::Scalar(0)), ref, Camera(), TablePoints()).reason,
              HasSubstr("planar room cells visible"));
  CameraMotionOptions o;
  o.window_frames = 0;
  EXPECT_THAT(CameraMotionMonitor::Create(ref, Camera(), TablePoints(), o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("window_frames")));
  EXPECT_THAT(CameraMotionMonitor::Create(ref, Camera(), {}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("no check points")));
}

TEST(RoomPose, MonitorStartsUnverifiedFaultsOnAMoveAndHoldsWhenTheRoomIsHidden) {
  CameraMotionOptions o;
  o.window_frames = 4;
  o.estimate_every = 2;
  GPOS_ASSERT_OK_AND_ASSIGN(CameraMotionMonitor m, CameraMotionMonitor::Create(Reference(), Camera(), TablePoints(), o));
  const cv::Mat still = RoomDepth(Isometry3d::Identity()), knocked = RoomDepth(Moved(Vec3d(0, 0, 8)));
  const cv::Mat hidden(kH, kW, CV_16UC1, cv::Scalar(0));
  for (int i = 0; i < 3; ++i) {
    const CameraMotionVerdict v = m.OnFrame(still);
    EXPECT_FALSE(v.healthy);
    EXPECT_THAT(v.reason, HasSubstr("camera position not yet verified"));
  }
  EXPECT_TRUE(m.OnFrame(still).healthy);  // the window is full: the first estimate, good
  EXPECT_EQ(m.estimates(), 1);
  // Hidden room: not valid, the verdict holds.
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(m.OnFrame(hidden).healthy);
  EXPECT_GT(m.unverified(), 0);
  // Knocked by 8 mm: once the window's medians show it, two bad estimates in a row.
  bool faulted = false;
  for (int i = 0; i < 8 && !faulted; ++i) faulted = !m.OnFrame(knocked).healthy;
  ASSERT_TRUE(faulted);
  EXPECT_THAT(m.last().reason, HasSubstr("camera moved since calibration"));
}

}  // namespace
}  // namespace gpos::calib
