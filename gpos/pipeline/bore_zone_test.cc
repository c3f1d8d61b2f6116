// Technician hands in the bore-entry zone: a hand's point comes from its box and the nearest part of
// its depth; inside the cylinder in front of the gantry face is an intrusion, beside it, farther
// out or the patient's hand is not; a box without depth is unlocated, never "outside"; no
// calibration or depth means not checked; the zone's own limits are exact.
#include "gpos/pipeline/bore_zone.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "gpos/pipeline/target_geometry.h"

namespace gpos::pipeline {
namespace {

using ::testing::HasSubstr;

PinholeCamera Camera() {
  PinholeCamera c;
  c.width_px = 640;
  c.height_px = 480;
  c.fx = c.fy = 500.0;
  c.cx = 320.0;
  c.cy = 240.0;
  return c;
}

// Looking straight down from 1.5 m above the isocentre's height, over z = -1100 mm: camera x =
// scanner x, image down = scanner +z (towards the bore), forward = scanner -y.
Isometry3d Pose() {
  Eigen::Matrix3d R;
  R.col(0) = Vec3d(1, 0, 0);
  R.col(1) = Vec3d(0, 0, 1);
  R.col(2) = Vec3d(0, -1, 0);
  return MakeIsometry(R, Vec3d(0, 1.5, -1.1));
}

struct Scene {
  cv::Mat depth;
  FrameResult r;
};

// A floor 2500 mm below the camera and one hand of 40x40 px whose centre is the scanner point p
// (its depth: the camera height above p), `hand_fraction` of its box covered by the hand.
Scene HandAt(const Vec3d& p_mm, bool technician = true, double hand_fraction = 1.0) {
  Scene s;
  s.depth = cv::Mat(480, 640, CV_16UC1, cv::Scalar(2500));
  const std::optional<Vec2d> px = ScannerToPixel(Camera(), Pose(), p_mm);
  EXPECT_TRUE(px.has_value());
  const Box2d box{px->x() - 20, px->y() - 20, px->x() + 20, px->y() + 20};
  const int rows = static_cast<int>(40 * hand_fraction);
  const uint16_t hand_z = static_cast<uint16_t>(std::lround(1500.0 - p_mm.y()));
  for (int y = static_cast<int>(box.y0); y < static_cast<int>(box.y0) + rows; ++y)
    for (int x = static_cast<int>(box.x0); x < static_cast<int>(box.x1); ++x)
      if (x >= 0 && y >= 0 && x < 640 && y < 480) s.depth.at<uint16_t>(y, x) = hand_z;
  HandResult h;
  h.det.category = 1;
  h.det.box = box;
  h.technician = technician;
  h.det.is_patient = !technician;
  h.track_id = 7;
  s.r.hands.push_back(h);
  return s;
}

BoreZone Zone() {
  BoreZone z;
  z.face_z_mm = -850;
  return z;
}

TEST(BoreZone, ContainsIsTheCylinderInFrontOfTheFace) {
  const BoreZone z = Zone();  // radius 350 + 150, from 250 mm in front to 150 mm inside
  EXPECT_TRUE(z.Contains({0, 0, -850}));
  EXPECT_TRUE(z.Contains({0, 0, -1100}));
  EXPECT_FALSE(z.Contains({0, 0, -1100.5}));
  EXPECT_TRUE(z.Contains({0, 0, -700}));
  EXPECT_FALSE(z.Contains({0, 0, -699.5}));
  EXPECT_TRUE(z.Contains({300, 400, -900}));   // radius exactly 500
  EXPECT_FALSE(z.Contains({300, 401, -900}));
  EXPECT_FALSE(z.Contains({std::nan(""), 0, -900}));
  BoreZone bad = z;
  bad.front_mm = -1;
  EXPECT_FALSE(bad.Validate().ok());
  EXPECT_TRUE(z.Validate().ok());
}

TEST(BoreZone, TechnicianHandAtTheBoreIsAnIntrusion) {
  const Scene s = HandAt({100, 200, -900});
  const BoreZoneCheck c = CheckBoreZone(s.r, s.depth, Camera(), Pose(), Zone(), std::nullopt);
  ASSERT_TRUE(c.checked) << c.reason;
  EXPECT_EQ(c.hands_checked, 1);
  ASSERT_EQ(c.intrusions.size(), 1u);
  EXPECT_EQ(c.intrusions[0].track_id, 7);
  EXPECT_NEAR(c.intrusions[0].point_scanner_mm.x(), 100, 2);
  EXPECT_NEAR(c.intrusions[0].point_scanner_mm.y(), 200, 2);
  EXPECT_NEAR(c.intrusions[0].point_scanner_mm.z(), -900, 2);
  EXPECT_NEAR(c.intrusions[0].front_mm, 50, 2);
  EXPECT_THAT(c.Describe(), HasSubstr("technician hand (track 7) in the bore-entry zone at (100, 200, -900) mm, 50 mm in front of"));
}

TEST(BoreZone, TheHandsDepthIsItsNearestPartNotTheFloorBehindIt) {
  // Only 40 % of the box is hand; the floor behind it (2500 mm) would put the point 1.2 m lower,
  // far outside the zone's radius.
  const Scene s = HandAt({100, 200, -900}, true, 0.4);
  const BoreZoneCheck c = CheckBoreZone(s.r, s.depth, Camera(), Pose(), Zone(), std::nullopt);
  ASSERT_EQ(c.intrusions.size(), 1u);
  EXPECT_NEAR(c.intrusions[0].point_scanner_mm.y(), 200, 2);
}

TEST(BoreZone, HandsAwayFromTheBoreOrThePatientsAreNot) {
  for (const Vec3d& p : {Vec3d(0, 200, -1300), Vec3d(600, 0, -900), Vec3d(0, 600, -900)}) {
    const Scene s = HandAt(p);
    const BoreZoneCheck c = CheckBoreZone(s.r, s.depth, Camera(), Pose(), Zone(), std::nullopt);
    EXPECT_TRUE(c.checked);
    EXPECT_EQ(c.hands_checked, 1);
    EXPECT_TRUE(c.intrusions.empty()) << p.transpose();
    EXPECT_EQ(c.Describe(), "");
  }
  const Scene patient = HandAt({100, 200, -900}, /*technician=*/false);
  const BoreZoneCheck c = CheckBoreZone(patient.r, patient.depth, Camera(), Pose(), Zone(), std::nullopt);
  EXPECT_EQ(c.hands_checked, 0);
  EXPECT_TRUE(c.intrusions.empty());
}

TEST(BoreZone, HandsRidingOnTheTableAreLeftToThePatientRule) {
  // The table top at y = -190 mm: a hand 150 mm above it and 200 mm off the axis rides into the
  // bore with the load; beside the table (x = 350) or above the load (y = 300: 490 mm up) it is checked.
  const Scene on = HandAt({-200, -40, -900});
  BoreZoneCheck c = CheckBoreZone(on.r, on.depth, Camera(), Pose(), Zone(), -190.0);
  EXPECT_EQ(c.hands_on_table, 1);
  EXPECT_TRUE(c.intrusions.empty());
  // Without the table's height nothing is left out.
  EXPECT_EQ(CheckBoreZone(on.r, on.depth, Camera(), Pose(), Zone(), std::nullopt).intrusions.size(), 1u);
  for (const Vec3d& p : {Vec3d(350, -40, -900), Vec3d(-200, 300, -900)}) {
    const Scene s = HandAt(p);
    c = CheckBoreZone(s.r, s.depth, Camera(), Pose(), Zone(), -190.0);
    EXPECT_EQ(c.hands_on_table, 0) << p.transpose();
    EXPECT_EQ(c.intrusions.size(), 1u) << p.transpose();
  }
}

TEST(BoreZone, NoDepthInTheBoxIsUnlocatedAndNoCalibrationIsUnchecked) {
  Scene s = HandAt({100, 200, -900});
  s.depth.setTo(0);
  BoreZoneCheck c = CheckBoreZone(s.r, s.depth, Camera(), Pose(), Zone(), std::nullopt);
  EXPECT_TRUE(c.checked);
  EXPECT_EQ(c.hands_unlocated, 1);
  EXPECT_EQ(c.hands_checked, 0);
  c = CheckBoreZone(s.r, s.depth, Camera(), std::nullopt, Zone(), std::nullopt);
  EXPECT_FALSE(c.checked);
  EXPECT_EQ(c.reason, "no calibration");
  c = CheckBoreZone(s.r, cv::Mat(), Camera(), Pose(), Zone(), std::nullopt);
  EXPECT_FALSE(c.checked);
  EXPECT_EQ(c.reason, "no depth");
}

}  // namespace
}  // namespace gpos::pipeline
