// gpos/sim/hand_model_test.cc: hand kinematics, gesture poses, the ring IK and the hand blob.
#include "gpos/sim/hand_model.h"

#include <gtest/gtest.h>

#include <cmath>

#include "gpos/core/geometry.h"
#include "gpos/core/hand.h"

namespace gpos::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr double kOkGapMin = -0.0015, kOkGapMax = 0.0;  // the documented OK guarantee
constexpr double kTipSurfaceTolM = 0.002;
constexpr double kRingCentreToTipMaxM = 0.035;

Isometry3d Pose(const Eigen::Quaterniond& q, const Vec3d& t) {
  Isometry3d p = Isometry3d::Identity();
  p.linear() = q.toRotationMatrix();
  p.translation() = t;
  return p;
}

Eigen::Quaterniond RandomRotation(Rng& rng) {
  Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  return q.normalized();
}

HandMaterials Mats() {
  HandMaterials m;
  m.skin_or_glove = 1;
  m.forearm_skin = 2;
  m.sleeve = 3;
  m.sleeve_start_m = 0.1;
  m.forearm_length_m = 0.25;
  return m;
}

bool AllFinite(const HandKeypoints3d& kp) {
  for (const Vec3d& p : kp) {
    if (!p.allFinite()) return false;
  }
  return true;
}

TEST(HandShapeTest, RandomWithinAnthropometricRanges) {
  Rng rng(1);
  int left = 0;
  for (int i = 0; i < 500; ++i) {
    const HandShape s = HandShape::Random(rng);
    EXPECT_GE(s.length_m, 0.165);
    EXPECT_LE(s.length_m, 0.205);
    EXPECT_GE(s.palm_width_m, 0.075);
    EXPECT_LE(s.palm_width_m, 0.095);
    EXPECT_GE(s.finger_radius_m, 0.0075);
    EXPECT_LE(s.finger_radius_m, 0.010);
    for (double f : s.finger_scale) {
      EXPECT_GE(f, 0.94);
      EXPECT_LE(f, 1.06);
    }
    left += s.left;
  }
  EXPECT_GT(left, 150);
  EXPECT_LT(left, 350);
}

TEST(HandKinematicsTest, KeypointOrderAndProportions) {
  HandShape s;          // defaults, right hand
  const HandPose flat;  // all joints 0: fingers straight
  const HandKeypoints3d kp = HandKeypointsLocal(s, flat);
  EXPECT_EQ(kp[kWrist], Vec3d::Zero());
  // Frame: the middle MCP is on +y; the right thumb is on +x; index..little go +x -> -x.
  EXPECT_NEAR(kp[kMiddleMcp].x(), 0, 1e-12);
  EXPECT_NEAR(kp[kMiddleMcp].z(), 0, 1e-12);
  EXPECT_GT(kp[kMiddleMcp].y(), 0);
  EXPECT_GT(kp[kThumbTip].x(), kp[kIndexMcp].x());
  EXPECT_GT(kp[kIndexMcp].x(), kp[kMiddleMcp].x());
  EXPECT_GT(kp[kMiddleMcp].x(), kp[kRingMcp].x());
  EXPECT_GT(kp[kRingMcp].x(), kp[kLittleMcp].x());
  // Wrist -> middle tip is the hand length for a straight hand.
  EXPECT_NEAR((kp[kMiddleTip] - kp[kWrist]).norm(), s.length_m, 0.1 * s.length_m);
  EXPECT_NEAR(kp[kMiddleTip].y(), s.length_m, 1e-9);
  // Each chain moves away from the wrist, and the parents of gpos/core/hand.h are bones.
  const auto& parents = HandKeypointParents();
  for (int i = 1; i < kNumHandKeypoints; ++i) {
    const double bone = (kp[i] - kp[parents[i]]).norm();
    EXPECT_GT(bone, 0.01) << HandKeypointNames()[i];
    EXPECT_LT(bone, 0.1) << HandKeypointNames()[i];
  }
  // Index phalanges proximal : middle : distal ~ 1 : 0.63 : 0.45.
  const double p = (kp[kIndexPip] - kp[kIndexMcp]).norm();
  EXPECT_NEAR((kp[kIndexDip] - kp[kIndexPip]).norm() / p, 0.63, 0.03);
  EXPECT_NEAR((kp[kIndexTip] - kp[kIndexDip]).norm() / p, 0.45, 0.03);
  // Finger lengths: middle > index ~ ring > little; the thumb CMC sits near the wrist.
  auto finger_len = [&](int mcp) { return (kp[mcp + 3] - kp[mcp]).norm(); };
  EXPECT_GT(finger_len(kMiddleMcp), finger_len(kIndexMcp));
  EXPECT_GT(finger_len(kMiddleMcp), finger_len(kRingMcp));
  EXPECT_GT(finger_len(kRingMcp), finger_len(kLittleMcp));
  EXPECT_LT(kp[kThumbCmc].norm(), 0.2 * s.length_m);
  // Knuckle span ~ palm width minus a finger.
  const double span = kp[kIndexMcp].x() - kp[kLittleMcp].x();
  EXPECT_GT(span, 0.6 * s.palm_width_m);
  EXPECT_LT(span, 0.8 * s.palm_width_m);
}

TEST(HandKinematicsTest, FingerScaleLengthensFinger) {
  HandShape s;
  HandShape longer = s;
  longer.finger_scale[1] = 1.05;
  const HandKeypoints3d a = HandKeypointsLocal(s, HandPose()),
                        b = HandKeypointsLocal(longer, HandPose());
  const double la = (a[kIndexTip] - a[kIndexMcp]).norm(), lb = (b[kIndexTip] - b[kIndexMcp]).norm();
  EXPECT_NEAR(lb / la, 1.05, 1e-9);
}

TEST(HandKinematicsTest, FlexionCurlsTowardThePalm) {
  HandShape s;
  HandPose p;
  p.fingers[1].mcp_flex_rad = 60 * kDeg;
  const HandKeypoints3d kp = HandKeypointsLocal(s, p);
  EXPECT_GT(kp[kMiddleTip].z(), 0.04);  // +z is out of the palm
  s.left = true;
  const HandKeypoints3d kl = HandKeypointsLocal(s, p);
  EXPECT_GT(kl[kMiddleTip].z(), 0.04);
  EXPECT_LT(kl[kThumbTip].x(), 0);  // a left thumb is on -x
}

TEST(HandPoseTest, ClampEnforcesLimits) {
  Rng rng(3);
  for (int i = 0; i < 300; ++i) {
    HandPose p;
    HandPoseAngles a;
    for (double& v : a) v = rng.Uniform(-4, 4);
    p.SetAngles(a);
    p.wrist = Eigen::Quaterniond(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
    if (i % 3 == 0) {
      EXPECT_FALSE(p.WithinLimits());
    }
    p.Clamp();
    EXPECT_TRUE(p.WithinLimits());
    EXPECT_NEAR(p.wrist.norm(), 1.0, 1e-12);
    const HandPoseAngles c = p.Angles();
    p.Clamp();
    EXPECT_EQ(p.Angles(), c);  // idempotent
  }
  const HandJointLimits& l = HandLimits();
  EXPECT_DOUBLE_EQ(l.mcp_flex.min_rad, -20 * kDeg);
  EXPECT_DOUBLE_EQ(l.mcp_flex.max_rad, 90 * kDeg);
  EXPECT_DOUBLE_EQ(l.pip_flex.max_rad, 110 * kDeg);
  EXPECT_DOUBLE_EQ(l.dip_flex.max_rad, 80 * kDeg);
  EXPECT_DOUBLE_EQ(l.mcp_abd.max_rad, 20 * kDeg);
  HandPose nan;
  nan.fingers[0].pip_flex_rad = std::nan("");
  nan.Clamp();
  EXPECT_EQ(nan.fingers[0].pip_flex_rad, 0.0);
}

TEST(HandPoseTest, BlendPoses) {
  Rng rng(4);
  HandShape s = HandShape::Random(rng);
  const HandPose a = MakeGesturePose(Gesture::kPalm, s, rng);
  const HandPose b = MakeGesturePose(Gesture::kPeaceInverted, s, rng);
  EXPECT_EQ(BlendPoses(a, b, 0).Angles(), a.Angles());
  const HandPose e = BlendPoses(a, b, 1);
  for (int i = 0; i < kNumHandPoseAngles; ++i) EXPECT_NEAR(e.Angles()[i], b.Angles()[i], 1e-12);
  EXPECT_NEAR(e.wrist.angularDistance(b.wrist), 0, 1e-9);
  const HandPose m = BlendPoses(a, b, 0.5);
  EXPECT_TRUE(m.WithinLimits());
  EXPECT_NEAR(m.fingers[2].pip_flex_rad,
              0.5 * (a.fingers[2].pip_flex_rad + b.fingers[2].pip_flex_rad), 1e-12);
}

TEST(GesturePoseTest, EveryGestureBuildsFiniteWithinLimits) {
  for (int gi = 0; gi < kNumGestures; ++gi) {
    const Gesture g = static_cast<Gesture>(gi);
    for (int seed = 0; seed < 8; ++seed) {
      Rng rng(100 + seed * 31 + gi);
      const HandShape s = HandShape::Random(rng);
      const HandPose p = MakeGesturePose(g, s, rng);
      EXPECT_TRUE(p.WithinLimits()) << GestureName(g);
      const HandBuild b =
          BuildHand(s, p, Pose(RandomRotation(rng), Vec3d(0.1, 1.0, -0.3)), Mats(), 7);
      EXPECT_TRUE(AllFinite(b.keypoints_world)) << GestureName(g);
      EXPECT_NEAR(b.palm_normal_world.norm(), 1.0, 1e-9);
      EXPECT_EQ(b.blob.instance, 7);
      EXPECT_EQ(b.blob.material, 1);
      EXPECT_GT(b.num_hand_parts, 20);
      EXPECT_GT(static_cast<int>(b.blob.parts.size()), b.num_hand_parts);
      for (const BlobPart& part : b.blob.parts) {
        EXPECT_TRUE(part.a.allFinite() && part.b.allFinite());
        EXPECT_TRUE(part.ellipsoid ? part.radii.minCoeff() > 0 : part.radius > 0);
      }
      // Fingertips stay within a hand length of the wrist.
      for (int i = 0; i < kNumHandKeypoints; ++i) {
        EXPECT_LT((b.keypoints_world[i] - b.keypoints_world[kWrist]).norm(), 1.05 * s.length_m);
      }
    }
  }
}

TEST(GesturePoseTest, OkTipsTouchFor200Hands) {
  for (int seed = 0; seed < 200; ++seed) {
    Rng rng(1000 + seed);
    const HandShape s = HandShape::Random(rng);
    const HandPose p = MakeGesturePose(Gesture::kOk, s, rng);
    const HandBuild b = BuildHand(s, p, Isometry3d::Identity(), Mats(), 1);
    EXPECT_GE(b.tip_gap_m, kOkGapMin) << "seed " << seed;
    EXPECT_LE(b.tip_gap_m, kOkGapMax) << "seed " << seed;
    EXPECT_NEAR(b.tip_gap_m, TipGap(s, p), 1e-12);
    const double kp_dist = (b.keypoints_world[kThumbTip] - b.keypoints_world[kIndexTip]).norm();
    EXPECT_LE(kp_dist, b.keypoint_radius_m[kThumbTip] + b.keypoint_radius_m[kIndexTip] + 0.003)
        << "seed " << seed;
    EXPECT_TRUE(p.WithinLimits());
  }
}

TEST(GesturePoseTest, PinchCurledTipsTouch) {
  for (int seed = 0; seed < 100; ++seed) {
    Rng rng(2000 + seed);
    const HandShape s = HandShape::Random(rng);
    const HandPose p = MakeGesturePose(Gesture::kPinchCurled, s, rng);
    const double gap = TipGap(s, p);
    EXPECT_GE(gap, kOkGapMin) << "seed " << seed;
    EXPECT_LE(gap, kOkGapMax) << "seed " << seed;
    // The other three fingers are curled.
    for (int f = 1; f < 4; ++f) EXPECT_GT(p.fingers[f].mcp_flex_rad, 60 * kDeg);
  }
}

TEST(GesturePoseTest, AlmostOkRingIsOpen) {
  for (int seed = 0; seed < 200; ++seed) {
    Rng rng(3000 + seed);
    const HandShape s = HandShape::Random(rng);
    const HandPose p = MakeGesturePose(Gesture::kAlmostOk, s, rng);
    const double gap = TipGap(s, p);
    EXPECT_GE(gap, 0.008) << "seed " << seed;
    EXPECT_LE(gap, 0.025) << "seed " << seed;
  }
}

TEST(GesturePoseTest, RingCentreLiesBetweenThumbAndIndex) {
  for (int seed = 0; seed < 100; ++seed) {
    Rng rng(4000 + seed);
    const HandShape s = HandShape::Random(rng);
    const HandPose p = MakeGesturePose(Gesture::kOk, s, rng);
    const HandBuild b = BuildHand(s, p, Pose(RandomRotation(rng), Vec3d(0, 1, 0)), Mats(), 1);
    const HandKeypoints3d& kp = b.keypoints_world;
    const Vec3d c = RingCentre(kp);
    Vec3d lo = kp[RingLoopKeypoints()[0]], hi = lo;
    for (int i : RingLoopKeypoints()) {
      lo = lo.cwiseMin(kp[i]);
      hi = hi.cwiseMax(kp[i]);
    }
    EXPECT_TRUE((c.array() >= lo.array()).all() && (c.array() <= hi.array()).all());
    // The loop includes both MCPs, so its mean sits ~25 mm (at most ~34 mm) from the tips.
    EXPECT_LT((c - kp[kThumbTip]).norm(), kRingCentreToTipMaxM) << "seed " << seed;
    EXPECT_LT((c - kp[kIndexTip]).norm(), kRingCentreToTipMaxM) << "seed " << seed;
    // The centre of the "O" is outside the flesh (background shows through the ring).
    EXPECT_GT(BlobDistance(b.blob, c), 0.0) << "seed " << seed;
  }
}

// Background shows through the "O": the line through the ring centre along the ring normal
// misses the hand entirely.
TEST(GesturePoseTest, OkRingIsOpenAlongItsNormal) {
  for (int seed = 0; seed < 100; ++seed) {
    Rng rng(4500 + seed);
    const HandShape s = HandShape::Random(rng);
    const HandPose p = MakeGesturePose(Gesture::kOk, s, rng);
    const HandBuild b = BuildHand(s, p, Pose(RandomRotation(rng), Vec3d(0, 1, 0)), Mats(), 1);
    const Vec3d c = RingCentre(b.keypoints_world), n = b.ring_normal_world;
    EXPECT_NEAR(n.norm(), 1.0, 1e-9);
    EXPECT_NEAR((b.world_from_hand.linear() * RingNormalLocal(s, p) - n).norm(), 0, 1e-12);
    EXPECT_GT(BlobDistance(b.blob, c), 0.003) << "seed " << seed;
    for (double t = -0.15; t <= 0.15; t += 0.002) {
      ASSERT_GT(BlobDistance(b.blob, c + t * n), 0.0) << "seed " << seed << " t " << t;
    }
  }
}

// A hand turned to show its ring to a ceiling camera: seen through from above.
TEST(GesturePoseTest, HandOrientationShowingRingFacesTheViewer) {
  for (int seed = 0; seed < 30; ++seed) {
    Rng rng(4700 + seed);
    const HandShape s = HandShape::Random(rng);
    const HandPose p = MakeGesturePose(Gesture::kOk, s, rng);
    const Vec3d ring(rng.Uniform(-0.3, 0.3), 1.1, rng.Uniform(-0.5, 0.5));
    const Vec3d camera(0.0, 2.8, 0.0);
    const Vec3d hint(std::sin(seed), 0, std::cos(seed));
    const Eigen::Quaterniond q = HandOrientationShowingRing(s, p, camera - ring, hint);
    const HandBuild b = BuildHand(s, p, WristPoseForRingAt(s, p, ring, q), Mats(), 1);
    EXPECT_GT(b.ring_normal_world.dot((camera - ring).normalized()), 1 - 1e-9);
    const Vec3d fingers = b.keypoints_world[kMiddleMcp] - b.keypoints_world[kWrist];
    EXPECT_GT(fingers.normalized().dot(hint), 0.3);
    // The camera ray through the ring centre reaches it without touching the hand.
    const Vec3d c = RingCentre(b.keypoints_world);
    for (double t = 0; t <= 1.0; t += 0.002) {
      ASSERT_GT(BlobDistance(b.blob, c + t * (camera - c)), 0.0) << "seed " << seed;
    }
  }
}

TEST(GesturePoseTest, JitterZeroIsCanonicalAndJitterVaries) {
  HandShape s;
  Rng r1(5), r2(5), r3(6);
  const HandPose a = MakeGesturePose(Gesture::kPeace, s, r1, 0.0);
  const HandPose b = MakeGesturePose(Gesture::kPeace, s, r2, 0.0);
  EXPECT_EQ(a.Angles(), b.Angles());
  const HandPose c = MakeGesturePose(Gesture::kPeace, s, r3, 1.0);
  EXPECT_NE(a.Angles(), c.Angles());
  // Peace: index and middle extended, ring and little curled.
  EXPECT_LT(a.fingers[0].pip_flex_rad, 20 * kDeg);
  EXPECT_LT(a.fingers[1].pip_flex_rad, 20 * kDeg);
  EXPECT_GT(a.fingers[2].pip_flex_rad, 80 * kDeg);
  EXPECT_GT(a.fingers[3].pip_flex_rad, 80 * kDeg);
}

TEST(GesturePoseTest, InvertedGesturesPointAwayFromTheForearm) {
  Rng rng(8);
  HandShape s = HandShape::Random(rng);
  const HandPose p = MakeGesturePose(Gesture::kStopInverted, s, rng);
  const HandBuild b = BuildHand(s, p, Isometry3d::Identity(), Mats(), 1);
  // Arm frame = world here: the forearm is along -y, the fingers no longer continue it.
  const Vec3d hand_dir = (b.keypoints_world[kMiddleMcp] - b.keypoints_world[kWrist]).normalized();
  EXPECT_LT(hand_dir.y(), 0.5);
  // The forearm does not follow the wrist rotation.
  const HandPose upright = MakeGesturePose(Gesture::kStop, s, rng);
  const HandBuild u = BuildHand(s, upright, Isometry3d::Identity(), Mats(), 1);
  ASSERT_EQ(u.blob.parts.size() - u.num_hand_parts, b.blob.parts.size() - b.num_hand_parts);
  for (size_t i = 0; i + b.num_hand_parts < b.blob.parts.size(); ++i) {
    EXPECT_NEAR(
        (u.blob.parts[u.num_hand_parts + i].a - b.blob.parts[b.num_hand_parts + i].a).norm(), 0,
        1e-12);
  }
}

// Every tip keypoint is on the surface (within 2 mm) where the fingertip is free, and never
// outside the flesh where it presses on the palm (fist).
TEST(HandBlobTest, SurfaceEndsAtTheFingertips) {
  const Gesture gestures[] = {Gesture::kPalm,     Gesture::kOk,   Gesture::kFist, Gesture::kRelaxed,
                              Gesture::kAlmostOk, Gesture::kCall, Gesture::kStop};
  const int tips[] = {kThumbTip, kIndexTip, kMiddleTip, kRingTip, kLittleTip};
  for (Gesture g : gestures) {
    for (int seed = 0; seed < 10; ++seed) {
      Rng rng(5000 + seed);
      HandShape s = HandShape::Random(rng);
      const HandPose p = MakeGesturePose(g, s, rng);
      const HandBuild b =
          BuildHand(s, p, Pose(RandomRotation(rng), Vec3d(0.2, 0.9, 0.4)), Mats(), 1);
      for (int t : tips) {
        const double d = BlobDistance(b.blob, b.keypoints_world[t]);
        const bool pressed = g == Gesture::kFist && t != kThumbTip;
        EXPECT_LE(pressed ? d : std::abs(d), kTipSurfaceTolM)
            << GestureName(g) << " tip " << HandKeypointNames()[t];
      }
      // Joint centres are inside the flesh.
      for (int j : {kIndexPip, kMiddleMcp, kLittleDip, kThumbIp}) {
        EXPECT_LT(BlobDistance(b.blob, b.keypoints_world[j]), -0.004) << GestureName(g);
      }
    }
  }
}

TEST(HandBlobTest, ForearmAndSleeve) {
  HandShape s;
  HandMaterials m = Mats();
  const HandBuild b = BuildHand(s, HandPose(), Isometry3d::Identity(), m, 1);
  bool has_sleeve = false, has_skin = false;
  for (size_t i = b.num_hand_parts; i < b.blob.parts.size(); ++i) {
    const BlobPart& part = b.blob.parts[i];
    EXPECT_LE(part.a.y(), 1e-12);  // along -y of the arm frame
    EXPECT_GE(std::min(part.a.y(), part.b.y()), -m.forearm_length_m - 1e-9);
    if (part.material == m.sleeve) {
      has_sleeve = true;
      EXPECT_LE(part.b.y(), -m.sleeve_start_m + 1e-9);
      EXPECT_GE(part.radius, 0.030);
      EXPECT_LE(part.radius, 0.047);
    }
    has_skin |= part.material == m.forearm_skin;
  }
  EXPECT_TRUE(has_sleeve);
  EXPECT_TRUE(has_skin);
  // The surface at the far end of the forearm is the sleeve's.
  EXPECT_LT(BlobDistance(b.blob, Vec3d(0, -0.2, 0)), -0.02);
  // No sleeve material -> bare forearm; no forearm -> just the wrist.
  m.sleeve = -1;
  for (const BlobPart& part : BuildHand(s, HandPose(), Isometry3d::Identity(), m, 1).blob.parts) {
    EXPECT_NE(part.material, 3);
  }
  m.forearm_length_m = 0;
  const HandBuild w = BuildHand(s, HandPose(), Isometry3d::Identity(), m, 1);
  EXPECT_EQ(static_cast<int>(w.blob.parts.size()), w.num_hand_parts + 1);
  // On an arm: the forearm ends at the elbow.
  const Vec3d elbow(0.05, -0.24, 0.03);
  const HandBuild a = BuildHandOnArm(s, HandPose(), Isometry3d::Identity(), elbow, Mats(), 1);
  EXPECT_NEAR((a.blob.parts.back().b - elbow).norm(), 0, 1e-9);
}

TEST(HandBuildTest, DeterministicForASeed) {
  for (int gi = 0; gi < kNumGestures; ++gi) {
    Rng a(77), b(77);
    const HandShape sa = HandShape::Random(a), sb = HandShape::Random(b);
    const HandPose pa = MakeGesturePose(static_cast<Gesture>(gi), sa, a);
    const HandPose pb = MakeGesturePose(static_cast<Gesture>(gi), sb, b);
    const HandBuild ba = BuildHand(sa, pa, Isometry3d::Identity(), Mats(), 1);
    const HandBuild bb = BuildHand(sb, pb, Isometry3d::Identity(), Mats(), 1);
    for (int i = 0; i < kNumHandKeypoints; ++i)
      EXPECT_EQ(ba.keypoints_world[i], bb.keypoints_world[i]);
    ASSERT_EQ(ba.blob.parts.size(), bb.blob.parts.size());
    for (size_t i = 0; i < ba.blob.parts.size(); ++i) {
      EXPECT_EQ(ba.blob.parts[i].a, bb.blob.parts[i].a);
      EXPECT_EQ(ba.blob.parts[i].radius, bb.blob.parts[i].radius);
    }
  }
}

TEST(HandBuildTest, LeftIsMirrorOfRight) {
  Rng rng(9);
  HandShape right = HandShape::Random(rng);
  right.left = false;
  HandShape left = right;
  left.left = true;
  const HandPose p = MakeGesturePose(Gesture::kOk, right, rng);
  // Same pose, both sides: the ring IK result depends only on the right-hand geometry.
  Rng ra(11), rb(11);
  const HandPose pl = MakeGesturePose(Gesture::kOk, left, ra);
  const HandPose pr = MakeGesturePose(Gesture::kOk, right, rb);
  EXPECT_EQ(pl.Angles(), pr.Angles());
  HandPose flat = p;
  flat.wrist = Eigen::Quaterniond::Identity();
  const HandBuild r = BuildHand(right, flat, Isometry3d::Identity(), Mats(), 1);
  const HandBuild l = BuildHand(left, flat, Isometry3d::Identity(), Mats(), 1);
  const Eigen::Vector3d m(-1, 1, 1);
  for (int i = 0; i < kNumHandKeypoints; ++i) {
    EXPECT_NEAR((l.keypoints_world[i] - r.keypoints_world[i].cwiseProduct(m)).norm(), 0, 1e-12);
  }
  EXPECT_DOUBLE_EQ(l.tip_gap_m, r.tip_gap_m);
  Rng probe(10);
  for (int i = 0; i < 200; ++i) {
    const Vec3d q(probe.Uniform(-0.1, 0.1), probe.Uniform(-0.1, 0.2), probe.Uniform(-0.05, 0.08));
    EXPECT_NEAR(BlobDistance(l.blob, q.cwiseProduct(m)), BlobDistance(r.blob, q), 1e-9);
  }
}

TEST(HandBuildTest, WristPoseForRingAtPlacesTheRing) {
  Rng rng(12);
  for (int i = 0; i < 50; ++i) {
    HandShape s = HandShape::Random(rng);
    const Gesture g = i % 3 == 0 ? Gesture::kPeaceInverted : Gesture::kOk;
    const HandPose p = MakeGesturePose(g, s, rng);
    const Vec3d target(rng.Uniform(-0.3, 0.3), rng.Uniform(0.8, 1.2), rng.Uniform(-0.5, 0.5));
    const Eigen::Quaterniond q = RandomRotation(rng);
    const Isometry3d w = WristPoseForRingAt(s, p, target, q);
    const HandBuild b = BuildHand(s, p, w, Mats(), 1);
    EXPECT_LT((RingCentre(b.keypoints_world) - target).norm(), 1e-9);
    EXPECT_LT(Eigen::Quaterniond(b.world_from_hand.linear()).angularDistance(q), 1e-9);
  }
}

// The hand angle of gpos/core/hand.h, from a top-down camera, follows a rotation of the hand about
// the camera axis.
TEST(HandBuildTest, HandAngleFollowsInPlaneRotation) {
  PinholeCamera cam = PinholeCamera::FromFov(640, 480, 70);
  // Camera 2.6 m above the floor looking straight down: camera x = world x, camera y (image down)
  // = world +z, camera z = world -y.
  Eigen::Matrix3d r_cam_world;
  r_cam_world << 1, 0, 0, 0, 0, 1, 0, -1, 0;
  const Vec3d cam_pos(0.05, 2.6, 0.1);
  auto project = [&](const HandKeypoints3d& kp) {
    HandKeypoints2d out;
    for (int i = 0; i < kNumHandKeypoints; ++i)
      out[i] = *cam.Project(r_cam_world * (kp[i] - cam_pos));
    return out;
  };
  Rng rng(13);
  for (Gesture g : {Gesture::kOk, Gesture::kPalm, Gesture::kStopInverted, Gesture::kFist}) {
    HandShape s = HandShape::Random(rng);
    const HandPose p = MakeGesturePose(g, s, rng);
    const double roll = rng.Uniform(-1.0, 1.0);  // palm tilt about the hand's own axis
    for (int deg = -180; deg <= 180; deg += 15) {
      // Hand frame at angle 0: +y (toward the middle MCP) along world -z = up the image, palm
      // normal toward the camera (+y world), then rolled about its own axis and rotated about
      // the camera axis (world -y; clockwise on screen is positive).
      Eigen::Matrix3d hand0;
      hand0.col(1) = -Vec3d::UnitZ();
      hand0.col(2) = Vec3d::UnitY();
      hand0.col(0) = hand0.col(1).cross(hand0.col(2));
      const Eigen::Quaterniond q(Eigen::AngleAxisd(deg * kDeg, -Vec3d::UnitY()) * hand0 *
                                 Eigen::AngleAxisd(roll, Vec3d::UnitY()));
      const Isometry3d w = WristPoseForRingAt(s, p, Vec3d(0.1, 0.9, 0.2), q);
      const HandBuild b = BuildHand(s, p, w, Mats(), 1);
      const HandKeypoints2d kp = project(b.keypoints_world);
      EXPECT_LT(AngleDiffDeg(HandAngleDeg(kp), deg), 1.0) << GestureName(g) << " " << deg;
    }
  }
}

TEST(BlobDistanceTest, PartsAndSmoothUnion) {
  BlobPart cap;
  cap.a = Vec3d(0, 0, 0);
  cap.b = Vec3d(0, 0.1, 0);
  cap.radius = 0.01;
  EXPECT_NEAR(BlobPartDistance(cap, Vec3d(0.03, 0.05, 0)), 0.02, 1e-12);
  EXPECT_NEAR(BlobPartDistance(cap, Vec3d(0, 0.13, 0)), 0.02, 1e-12);
  BlobPart ell;
  ell.ellipsoid = true;
  ell.pose.translation() = Vec3d(1, 0, 0);
  ell.radii = Vec3d(0.05, 0.02, 0.03);
  EXPECT_NEAR(BlobPartDistance(ell, Vec3d(1.05, 0, 0)), 0, 1e-12);
  EXPECT_NEAR(BlobPartDistance(ell, Vec3d(1, 0.04, 0)), 0.02, 1e-12);
  EXPECT_LT(BlobPartDistance(ell, Vec3d(1, 0, 0)), 0);
  SdfBlob blob;
  blob.parts = {cap, ell};
  blob.smooth_m = 0.006;
  const Vec3d q(0.5, 0, 0);
  EXPECT_LE(BlobDistance(blob, q), std::min(BlobPartDistance(cap, q), BlobPartDistance(ell, q)));
  // Far apart parts: the union is the plain minimum.
  EXPECT_NEAR(BlobDistance(blob, Vec3d(0.02, 0.05, 0)), 0.01, 1e-12);
  EXPECT_NEAR(SegmentDistance(Vec3d(0, 0, 0), Vec3d(1, 0, 0), Vec3d(0.5, 1, -1), Vec3d(0.5, 1, 1)),
              1.0, 1e-12);
}

}  // namespace
}  // namespace gpos::sim
