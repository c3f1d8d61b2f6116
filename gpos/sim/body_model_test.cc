// gpos/sim/body_model_test.cc: patient and technician bodies, arm IK and the hands on the arms.
#include "gpos/sim/body_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "gpos/core/hand.h"

namespace gpos::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

BodyMaterials Mats() {
  BodyMaterials m;
  m.skin = 1;
  m.top = 2;
  m.bottom = 3;
  m.hair = 4;
  m.shoes = 5;
  m.hand = {6, 1};
  m.sleeve = 7;
  m.sleeve_start_m = 0.12;
  return m;
}

std::array<HandPose, 2> Poses(const BodyShape& s, Rng& rng, Gesture right = Gesture::kRelaxed) {
  return {MakeGesturePose(Gesture::kRelaxed, s.hand, rng), MakeGesturePose(right, s.hand, rng)};
}

// Patient on a table whose top is at y = 0.9, head toward +z.
Isometry3d TablePelvis() {
  Isometry3d p = Isometry3d::Identity();
  p.translation() = Vec3d(0.02, 0.9, -0.3);
  return p;
}

// A hand orientation for an OK over a coil: fingers along `fwd` (horizontal), palm to the ceiling.
Eigen::Quaterniond PalmUpForward(const Vec3d& fwd = Vec3d::UnitZ()) {
  Eigen::Matrix3d r;
  r.col(1) = fwd;
  r.col(2) = Vec3d::UnitY();
  r.col(0) = r.col(1).cross(r.col(2));
  return Eigen::Quaterniond(r);
}

void ExpectHandOnArm(const BodyBuild& b, int side) {
  ASSERT_TRUE(b.hands[side].has_value());
  const HandBuild& h = *b.hands[side];
  EXPECT_NEAR((h.keypoints_world[kWrist] - b.joints.wrist[side]).norm(), 0, 1e-9);
  // The forearm part of the blob ends at the elbow.
  EXPECT_NEAR((h.blob.parts.back().b - b.joints.elbow[side]).norm(), 0, 1e-9);
}

TEST(BodyShapeTest, RandomWithinRanges) {
  Rng rng(1);
  for (int i = 0; i < 300; ++i) {
    const BodyShape s = BodyShape::Random(rng);
    EXPECT_GE(s.height_m, 1.5);
    EXPECT_LE(s.height_m, 1.95);
    EXPECT_GE(s.girth, 0.8);
    EXPECT_LE(s.girth, 1.3);
    EXPECT_GT(s.shoulder_width_m, 0.30);
    EXPECT_LT(s.shoulder_width_m, 0.50);
    EXPECT_GE(s.hand.length_m, 0.165);
    EXPECT_LE(s.hand.length_m, 0.205);
  }
}

TEST(ArmIkTest, SolveElbowKeepsSegmentLengths) {
  Rng rng(2);
  for (int i = 0; i < 100; ++i) {
    const Vec3d s(rng.Uniform(-1, 1), rng.Uniform(0, 2), rng.Uniform(-1, 1));
    const double u = rng.Uniform(0.25, 0.35), f = rng.Uniform(0.22, 0.3);
    const Vec3d dir = Vec3d(rng.Normal(), rng.Normal(), rng.Normal()).normalized();
    const Vec3d w = s + dir * rng.Uniform(std::abs(u - f) + 0.01, u + f - 0.01);
    const Vec3d hint(0, -1, 0);
    const Vec3d e = SolveElbow(s, w, u, f, hint);
    EXPECT_NEAR((e - s).norm(), u, 1e-9);
    EXPECT_NEAR((w - e).norm(), f, 1e-9);
    // Bent toward the hint side of the shoulder-wrist line.
    const Vec3d axis = (w - s).normalized();
    const Vec3d h = hint - hint.dot(axis) * axis;
    if (h.norm() > 0.1) {
      EXPECT_GE((e - s).dot(h), -1e-9);
    }
  }
}

TEST(PatientTest, SidesHandsRestOnTheTableBesideTheHips) {
  for (int seed = 0; seed < 20; ++seed) {
    Rng rng(10 + seed);
    const BodyShape shape = BodyShape::Random(rng);
    Scene scene;
    const BodyBuild b = BuildPatient(scene, shape, TablePelvis(), PatientArms::kSides,
                                     Poses(shape, rng), Mats(), 3, {4, 5}, rng);
    for (int side = 0; side < 2; ++side) {
      ExpectHandOnArm(b, side);
      const HandBuild& h = *b.hands[side];
      double lowest = 1e9;
      for (int i = 0; i < kNumHandKeypoints; ++i) {
        const Vec3d q = TablePelvis().inverse() * h.keypoints_world[i];
        lowest = std::min(lowest, q.y() - h.keypoint_radius_m[i]);
        EXPECT_LT(q.y(), 0.15) << "seed " << seed;          // near the table top
        EXPECT_LT(std::abs(q.z()), 0.35 * shape.height_m);  // beside the hips, not the head
      }
      EXPECT_GE(lowest, -1e-6);  // does not sink into the table
      EXPECT_LT(lowest, 0.03);   // but rests on it
      // Patient's left (hands[0]) is on -x of the pelvis frame.
      const Vec3d w = TablePelvis().inverse() * h.keypoints_world[kWrist];
      EXPECT_LT(side == 0 ? w.x() : -w.x(), -0.12);
    }
  }
}

TEST(PatientTest, EveryArmModeBuilds) {
  const PatientArms modes[] = {PatientArms::kSides, PatientArms::kChest, PatientArms::kRaised,
                               PatientArms::kGesturing};
  for (PatientArms mode : modes) {
    for (int seed = 0; seed < 10; ++seed) {
      Rng rng(100 + seed);
      const BodyShape shape = BodyShape::Random(rng);
      Scene scene;
      scene.primitives.resize(2);  // the room's, left alone
      const BodyBuild b = BuildPatient(scene, shape, TablePelvis(), mode,
                                       Poses(shape, rng, Gesture::kOk), Mats(), 3, {4, 5}, rng);
      EXPECT_GT(scene.primitives.size(), 15u);
      for (size_t i = 2; i < scene.primitives.size(); ++i) {
        EXPECT_EQ(scene.primitives[i].instance, 3);
      }
      ASSERT_EQ(scene.blobs.size(), 2u);
      EXPECT_EQ(scene.blobs[0].instance, 4);
      EXPECT_EQ(scene.blobs[1].instance, 5);
      EXPECT_EQ(scene.blobs[0].material, 6);  // the left glove
      EXPECT_EQ(b.instances_used, (std::vector<int>{3, 4, 5}));
      const Isometry3d inv = TablePelvis().inverse();
      for (int side = 0; side < 2; ++side) {
        ExpectHandOnArm(b, side);
        EXPECT_NEAR((b.joints.elbow[side] - b.joints.shoulder[side]).norm(), b.upper_arm_m, 1e-9);
        for (const Vec3d& p : b.hands[side]->keypoints_world) {
          EXPECT_TRUE(p.allFinite());
          EXPECT_GT((inv * p).y(), -0.005);  // never under the table top
        }
        const Vec3d w = inv * b.joints.wrist[side];
        EXPECT_NEAR((b.joints.wrist[side] - b.joints.elbow[side]).norm(), b.forearm_m, 1e-6);
        if (mode == PatientArms::kRaised) {
          EXPECT_GT(w.z(), (inv * b.joints.shoulder[side]).z());
        }
        if (mode == PatientArms::kChest) {
          EXPECT_LT(std::abs(w.x()), 0.2);
        }
        if (mode == PatientArms::kGesturing) {
          EXPECT_GT(w.y(), 0.15);  // forearm up
          EXPECT_GT(b.hands[side]->palm_normal_world.dot(Vec3d::UnitY()),
                    0.5);  // palm to the ceiling
        }
      }
      // The outline covers the hands and the head.
      Vec3d lo = b.outline_world[0], hi = lo;
      for (const Vec3d& p : b.outline_world) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
      for (int side = 0; side < 2; ++side) {
        for (const Vec3d& p : b.hands[side]->keypoints_world) {
          EXPECT_TRUE((p.array() >= lo.array()).all() && (p.array() <= hi.array()).all());
        }
      }
      EXPECT_GE(hi.z(), b.joints.head_top.z() - 1e-9);
      EXPECT_GT(hi.z() - lo.z(), 0.8 * shape.height_m);
    }
  }
}

TEST(PatientTest, GesturingOkRingAboveTheChestAndOverrides) {
  Rng rng(7);
  const BodyShape shape = BodyShape::Random(rng);
  Scene scene;
  PatientOptions opt;
  opt.arm = {std::nullopt, PatientArms::kGesturing};
  const auto poses = Poses(shape, rng, Gesture::kOk);
  const BodyBuild b = BuildPatient(scene, shape, TablePelvis(), PatientArms::kSides, poses, Mats(),
                                   3, {4, 5}, rng, opt);
  const Vec3d ring = TablePelvis().inverse() * RingCentre(b.hands[1]->keypoints_world);
  EXPECT_GT(ring.y(), 0.2);
  EXPECT_LT((TablePelvis().inverse() * b.joints.wrist[0]).y(), 0.1);  // the left stays at the side
  // An explicit wrist: a ring centre placed exactly, reached by the arm.
  HandShape right = shape.hand;
  right.left = false;
  const Vec3d target = TablePelvis() * Vec3d(0.15, 0.35, 0.25 * shape.height_m);
  PatientOptions exact;
  exact.wrist_world[1] = WristPoseForRingAt(right, poses[1], target, PalmUpForward());
  Scene s2;
  const BodyBuild e = BuildPatient(s2, shape, TablePelvis(), PatientArms::kSides, poses, Mats(), 3,
                                   {4, 5}, rng, exact);
  EXPECT_TRUE(e.reached[1]);
  EXPECT_LT((RingCentre(e.hands[1]->keypoints_world) - target).norm(), 1e-9);
  ExpectHandOnArm(e, 1);
  EXPECT_NEAR((e.joints.wrist[1] - e.joints.elbow[1]).norm(), e.forearm_m, 1e-9);
}

TEST(PatientTest, NegativeHandInstanceLeavesTheHandOut) {
  Rng rng(8);
  const BodyShape shape = BodyShape::Random(rng);
  Scene scene;
  const BodyBuild b = BuildPatient(scene, shape, TablePelvis(), PatientArms::kSides,
                                   Poses(shape, rng), Mats(), 3, {-1, 5}, rng);
  EXPECT_FALSE(b.hands[0].has_value());
  EXPECT_TRUE(b.hands[1].has_value());
  EXPECT_EQ(scene.blobs.size(), 1u);
  EXPECT_EQ(b.instances_used, (std::vector<int>{3, 5}));
}

TEST(TechnicianTest, ReachesAReachableTargetExactly) {
  for (int seed = 0; seed < 30; ++seed) {
    Rng rng(200 + seed);
    const BodyShape shape = BodyShape::Random(rng);
    const double yaw = rng.Uniform(-M_PI, M_PI);
    const Vec3d feet(rng.Uniform(-1, 1), 0.0, rng.Uniform(-1, 1));
    const Vec3d fwd(std::sin(yaw), 0, std::cos(yaw));
    // In front of the chest at a comfortable distance.
    const Vec3d target_ring = feet + fwd * 0.35 + Vec3d(0, 0.62 * shape.height_m, 0);
    const auto poses = Poses(shape, rng, Gesture::kOk);
    HandShape right = shape.hand;
    right.left = false;
    const Isometry3d target = WristPoseForRingAt(right, poses[1], target_ring, PalmUpForward(fwd));
    Scene scene;
    const BodyBuild b = BuildTechnician(scene, shape, feet, yaw, {std::nullopt, target}, poses,
                                        Mats(), 10, {11, 12}, rng);
    EXPECT_TRUE(b.reached[1]) << "seed " << seed;
    EXPECT_TRUE(b.reached[0]);
    EXPECT_NEAR(b.lean_rad, 0, 1e-12);
    EXPECT_LT((RingCentre(b.hands[1]->keypoints_world) - target_ring).norm(), 1e-9);
    EXPECT_NEAR((b.joints.elbow[1] - b.joints.shoulder[1]).norm(), b.upper_arm_m, 1e-9);
    EXPECT_NEAR((b.joints.wrist[1] - b.joints.elbow[1]).norm(), b.forearm_m, 1e-9);
    ExpectHandOnArm(b, 0);
    ExpectHandOnArm(b, 1);
    // Elbow below the shoulder; the relaxed left hand hangs by the hip.
    EXPECT_LT(b.joints.elbow[1].y(), b.joints.shoulder[1].y());
    EXPECT_LT(b.joints.wrist[0].y(), 0.6 * shape.height_m);
    EXPECT_GT(b.joints.wrist[0].y(), 0.35 * shape.height_m);
    // Feet on the floor, head at the body height.
    EXPECT_NEAR(b.joints.head_top.y(), shape.height_m, 0.03);
  }
}

TEST(TechnicianTest, LeansTowardAFartherTarget) {
  Rng rng(300);
  BodyShape shape = BodyShape::Random(rng);
  const auto poses = Poses(shape, rng, Gesture::kOk);
  const double reach = 0.332 * shape.height_m;
  // Straight ahead at waist height, farther than the arm alone reaches.
  Isometry3d target = Isometry3d::Identity();
  target.linear() = PalmUpForward().toRotationMatrix();
  target.translation() = Vec3d(-0.15, 0.55 * shape.height_m, reach + 0.05);
  Scene scene;
  const BodyBuild b = BuildTechnician(scene, shape, Vec3d::Zero(), 0.0, {std::nullopt, target},
                                      poses, Mats(), 10, {11, 12}, rng);
  EXPECT_TRUE(b.reached[1]);
  EXPECT_GT(b.lean_rad, 5 * kDeg);
  EXPECT_LE(b.lean_rad, 35 * kDeg + 1e-9);
  EXPECT_NEAR((b.hands[1]->keypoints_world[kWrist] - target.translation()).norm(), 0, 1e-9);
  EXPECT_GT(b.joints.head_top.z(), 0.1);  // the upper body bends forward
}

TEST(TechnicianTest, ReportsAnUnreachableTarget) {
  Rng rng(400);
  const BodyShape shape = BodyShape::Random(rng);
  const auto poses = Poses(shape, rng, Gesture::kOk);
  Isometry3d target = Isometry3d::Identity();
  target.translation() = Vec3d(0.3, 1.0, 2.0);
  Scene scene;
  const BodyBuild b = BuildTechnician(scene, shape, Vec3d::Zero(), 0.0, {target, std::nullopt},
                                      poses, Mats(), 10, {11, 12}, rng);
  EXPECT_FALSE(b.reached[0]);
  EXPECT_TRUE(b.reached[1]);
  EXPECT_NEAR(b.lean_rad, 35 * kDeg, 1e-9);
  // Stretched toward the target: wrist at full reach on the shoulder-target line.
  const Vec3d s = b.joints.shoulder[0], w = b.joints.wrist[0];
  EXPECT_NEAR((w - s).norm(), b.upper_arm_m + b.forearm_m, 1e-6);
  EXPECT_GT((w - s).normalized().dot((target.translation() - s).normalized()), 1 - 1e-9);
  ExpectHandOnArm(b, 0);
  // The hand keeps the target's orientation.
  EXPECT_LT(Eigen::Quaterniond(b.hands[0]->world_from_wrist.linear())
                .angularDistance(Eigen::Quaterniond(target.linear())),
            1e-9);
}

TEST(TechnicianTest, DeterministicAndFacesYaw) {
  auto build = [](double yaw) {
    Rng rng(500);
    const BodyShape shape = BodyShape::Random(rng);
    const auto poses = Poses(shape, rng);
    Scene scene;
    BodyBuild b = BuildTechnician(scene, shape, Vec3d(1, 0, 2), yaw, {std::nullopt, std::nullopt},
                                  poses, Mats(), 10, {11, 12}, rng);
    return std::make_pair(b, scene);
  };
  const auto [a, sa] = build(0.7);
  const auto [b, sb] = build(0.7);
  ASSERT_EQ(sa.primitives.size(), sb.primitives.size());
  for (size_t i = 0; i < sa.primitives.size(); ++i) {
    EXPECT_EQ(sa.primitives[i].a, sb.primitives[i].a);
    EXPECT_EQ(sa.primitives[i].pose.matrix(), sb.primitives[i].pose.matrix());
  }
  for (int i = 0; i < kNumHandKeypoints; ++i) {
    EXPECT_EQ(a.hands[1]->keypoints_world[i], b.hands[1]->keypoints_world[i]);
  }
  // Facing (sin yaw, 0, cos yaw): the left shoulder is on up × facing.
  const Vec3d fwd(std::sin(0.7), 0, std::cos(0.7));
  const Vec3d left = Vec3d::UnitY().cross(fwd);
  EXPECT_GT((a.joints.shoulder[0] - a.joints.shoulder[1]).dot(left), 0.2);
  // The toes point forward.
  EXPECT_GT((a.joints.toe[0] - a.joints.ankle[0]).dot(fwd), 0.05);
}

}  // namespace
}  // namespace gpos::sim
