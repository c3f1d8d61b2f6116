#include "gpos/core/hand.h"

#include "gpos/testing/status_matchers.h"

namespace gpos {
namespace {

TEST(HandTest, KeypointOrderMatchesContract) {
  const auto& names = HandKeypointNames();
  EXPECT_STREQ(names[0], "wrist");
  EXPECT_STREQ(names[4], "thumb_tip");
  EXPECT_STREQ(names[5], "index_mcp");
  EXPECT_STREQ(names[9], "middle_mcp");
  EXPECT_STREQ(names[12], "middle_tip");
  EXPECT_STREQ(names[17], "little_mcp");
  EXPECT_STREQ(names[20], "little_tip");
  const auto& parents = HandKeypointParents();
  for (int base : {1, 5, 9, 13, 17}) {
    EXPECT_EQ(parents[base], 0);
    for (int j = 1; j < 4; ++j) EXPECT_EQ(parents[base + j], base + j - 1);
  }
}

TEST(HandTest, AngleConvention) {
  Vec2d w(100, 100);
  EXPECT_NEAR(HandAngleDeg(w, Vec2d(100, 50)), 0.0, 1e-12);     // up the image
  EXPECT_NEAR(HandAngleDeg(w, Vec2d(150, 100)), 90.0, 1e-12);   // right: clockwise
  EXPECT_NEAR(HandAngleDeg(w, Vec2d(50, 100)), -90.0, 1e-12);   // left
  EXPECT_NEAR(HandAngleDeg(w, Vec2d(100, 150)), 180.0, 1e-12);  // down: +180, never -180
}

TEST(HandTest, HandRotatedByThetaReportsTheta) {
  HandKeypoints2d kp;
  // An upright hand: MCPs above the wrist.
  for (int i = 0; i < kNumHandKeypoints; ++i) kp[i] = Vec2d(200 + (i % 5) * 3.0, 300 - i * 4.0);
  kp[kWrist] = Vec2d(200, 300);
  kp[kMiddleMcp] = Vec2d(200, 260);
  ASSERT_NEAR(HandAngleDeg(kp), 0.0, 1e-12);
  for (double theta = -179.0; theta <= 180.0; theta += 7.0) {
    HandKeypoints2d r;
    for (int i = 0; i < kNumHandKeypoints; ++i) r[i] = RotateClockwiseDeg(kp[i], kp[kWrist], theta);
    EXPECT_NEAR(AngleDiffDeg(HandAngleDeg(r), theta), 0.0, 1e-9) << theta;
    // Rotating by -angle makes it upright again.
    HandKeypoints2d u;
    for (int i = 0; i < kNumHandKeypoints; ++i) u[i] = RotateClockwiseDeg(r[i], r[kWrist], -HandAngleDeg(r));
    EXPECT_NEAR(HandAngleDeg(u), 0.0, 1e-9);
  }
  EXPECT_NEAR((AngleToDirection(90) - Vec2d(1, 0)).norm(), 0, 1e-12);
}

TEST(HandTest, WrapAngle) {
  EXPECT_DOUBLE_EQ(WrapAngleDeg(180), 180);
  EXPECT_DOUBLE_EQ(WrapAngleDeg(-180), 180);
  EXPECT_DOUBLE_EQ(WrapAngleDeg(190), -170);
  EXPECT_DOUBLE_EQ(WrapAngleDeg(-540), 180);
  EXPECT_DOUBLE_EQ(AngleDiffDeg(170, -170), 20);
}

TEST(HandTest, AssociationPicksNearestBodyToHandPlusVector) {
  std::vector<Box2d> bodies = {Box2d::FromXywh(0, 0, 100, 200), Box2d::FromXywh(300, 0, 100, 200)};
  Box2d hand = Box2d::FromXywh(180, 100, 40, 40);  // centre (200, 120), between the two
  EXPECT_EQ(AssociateHand(hand, AssociationVector(hand, bodies[0]), bodies), 0);
  EXPECT_EQ(AssociateHand(hand, AssociationVector(hand, bodies[1]), bodies), 1);
  EXPECT_EQ(AssociateHand(hand, Vec2d(140, -20), bodies), 1);  // points roughly at body 1
  EXPECT_EQ(AssociateHand(hand, Vec2d(0, 0), {}), -1);
}

TEST(HandTest, PatientRuleThreshold) {
  Box2d bed = Box2d::FromXywh(0, 0, 100, 100);
  // Body of area 100 overlapping bed by exactly 65 -> not patient (strictly greater).
  Box2d body65 = Box2d::FromXywh(35, 0, 100, 1);
  EXPECT_NEAR(BedOverlapFraction(body65, bed), 0.65, 1e-12);
  EXPECT_FALSE(IsPatientBody(body65, bed));
  Box2d body66 = Box2d::FromXywh(34, 0, 100, 1);
  EXPECT_TRUE(IsPatientBody(body66, bed));
  EXPECT_FALSE(IsPatientBody(Box2d::FromXywh(200, 0, 10, 10), bed));
  EXPECT_FALSE(IsPatientBody(Box2d{}, bed));  // empty body box is never the patient
}

TEST(HandTest, RingCentreIsLoopMean) {
  HandKeypoints3d kp{};
  for (auto& p : kp) p = Vec3d(100, 100, 100);
  int k = 0;
  for (int i : RingLoopKeypoints()) kp[i] = Vec3d(std::cos(k * 2 * M_PI / 7), std::sin(k * 2 * M_PI / 7), 0), ++k;
  EXPECT_NEAR(RingCentre(kp).norm(), 0.0, 1e-12);
}

}  // namespace
}  // namespace gpos
