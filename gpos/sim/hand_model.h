// gpos/sim/hand_model.h: the digital twin's articulated hand (geometry only).
//
// A HandShape (one person's proportions) and a HandPose (joint angles) give, by forward
// kinematics, the 21 keypoints of gpos/core/hand.h and an SdfBlob (smooth union of capsules and
// ellipsoids, scene.h) for the renderer: a palm that the fingers blend into, tapering phalanges,
// the thenar bulge, the wrist, and a forearm that ends in a sleeve. Units: metres and radians.
//
// HAND LOCAL FRAME ("hand frame"), right-handed:
//   origin at the wrist joint centre (keypoint 0);
//   +y from the wrist toward the middle-finger MCP (keypoint 9 is exactly on +y);
//   +z out of the palm (the palm normal; flexed fingers curl toward +z);
//   +x = y × z. A RIGHT hand has its thumb on +x, a LEFT hand is the exact mirror (x -> -x), so
//   its thumb is on -x. (Right hand held up, palm toward you: the thumb is on your right, +x.)
// ARM FRAME: world_from_wrist, also at the wrist joint centre; the forearm runs along its -y.
//   The hand frame is world_from_wrist * HandPose::wrist, so a non-identity HandPose::wrist
//   (inverted gestures, palm roll, wrist flexion) turns the hand relative to the forearm while the
//   forearm stays along the arm frame's -y.
// KEYPOINTS: MCP/PIP/DIP/IP/CMC are joint centres (inside the finger); TIPs are the fingertip ends
//   on the surface (the distal capsule's cap ends exactly at the tip keypoint).
//
//   Rng rng(7);
//   HandShape shape = HandShape::Random(rng);
//   HandPose pose = MakeGesturePose(Gesture::kOk, shape, rng);
//   HandBuild hand = BuildHand(shape, pose, world_from_wrist, materials, /*instance=*/5);
//   scene.blobs.push_back(hand.blob);
//   Vec3d ring = RingCentre(hand.keypoints_world);   // gpos/core/hand.h
#pragma once

#include <Eigen/Geometry>
#include <array>

#include "gpos/core/hand.h"
#include "gpos/sim/gesture.h"
#include "gpos/sim/rng.h"
#include "gpos/sim/scene.h"

namespace gpos::sim {

// Finger order used by the per-finger arrays: 0 thumb, 1 index, 2 middle, 3 ring, 4 little.
inline constexpr int kNumFingers = 5;

struct HandShape {
  double length_m = 0.185;  // wrist joint centre to middle fingertip, straight hand (0.165-0.205)
  double palm_width_m = 0.085;      // across the index..little MCP knuckles (0.075-0.095)
  double finger_radius_m = 0.0085;  // middle finger proximal phalanx radius (0.0075-0.010)
  std::array<double, kNumFingers> finger_scale = {1, 1, 1, 1, 1};  // length jitter, thumb..little
  bool left = false;  // mirror of the right hand in the hand frame (x -> -x)

  // Anthropometric draw: length ~ N(0.185, 0.011) clipped, width and radius correlated with it,
  // finger_scale ~ N(1, 0.025) clipped to [0.94, 1.06], left with probability 0.5.
  static HandShape Random(Rng& rng);
};

// Finger joint angles, radians. Flexion > 0 curls toward the palm (+z); abduction > 0 spreads the
// finger away from the middle finger (for the middle finger itself: toward the thumb).
struct FingerPose {
  double mcp_flex_rad = 0;
  double mcp_abd_rad = 0;
  double pip_flex_rad = 0;
  double dip_flex_rad = 0;
};

// Thumb joint angles, radians, relative to a neutral thumb lying ~38° radial of the index and
// ~20° in front of the palm plane.
struct ThumbPose {
  double cmc_flex_rad = 0;  // about the palm normal; > 0 swings the thumb toward the fingers
  double cmc_abd_rad = 0;   // palmar abduction; > 0 lifts the thumb in front of the palm (+z)
  // Axial rotation of the metacarpal; > 0 turns the pulp toward the fingers (opposition).
  double cmc_rot_rad = 0;
  double mcp_flex_rad = 0;  // > 0 bends toward the thumb pulp
  double ip_flex_rad = 0;
};

struct JointRange {
  double min_rad = 0;
  double max_rad = 0;
};

// Joint limits enforced by HandPose::Clamp().
struct HandJointLimits {
  JointRange mcp_flex, mcp_abd, pip_flex, dip_flex;  // fingers
  JointRange thumb_cmc_flex, thumb_cmc_abd, thumb_cmc_rot, thumb_mcp_flex, thumb_ip_flex;
};
// MCP flex -20..90°, abduction ±20°, PIP 0..110°, DIP 0..80°; thumb CMC flex -25..55°,
// CMC abduction -10..75°, CMC rotation -20..65°, MCP -10..65°, IP -15..85°.
const HandJointLimits& HandLimits();

// Angles flattened for blending, IK and labels: thumb (cmc_flex, cmc_abd, cmc_rot, mcp, ip), then
// index, middle, ring, little as (mcp_flex, mcp_abd, pip, dip).
inline constexpr int kNumHandPoseAngles = 21;
using HandPoseAngles = std::array<double, kNumHandPoseAngles>;

struct HandPose {
  ThumbPose thumb;
  std::array<FingerPose, 4> fingers;  // index, middle, ring, little
  // Rotation of the hand frame relative to the arm frame (world_from_hand = world_from_wrist *
  // wrist). Not limited by Clamp(): inverted gestures use a strong wrist flexion, "dislike" and
  // "mute" a forearm roll. Identity = the hand continues the forearm, palm normal = arm +z.
  Eigen::Quaterniond wrist = Eigen::Quaterniond::Identity();

  // Clips every joint angle to HandLimits() and normalises `wrist`.
  void Clamp();
  // True when every angle is inside HandLimits() (with tolerance).
  bool WithinLimits(double tol_rad = 1e-9) const;
  HandPoseAngles Angles() const;
  void SetAngles(const HandPoseAngles& angles);
};

// The canonical pose of a gesture with per-hand random variation (a few degrees per joint, times
// `jitter`; jitter = 0 gives the canonical pose of the draw's ring size / finger extension).
// The thumb of the ring gestures and of the gestures with the thumb pressed on curled fingers
// (fist, one, mute, peace, rock, three2, two_up, four) is placed by a small IK on the thumb (and,
// for the rings, the index) joints, inside HandLimits(). Guarantees, with HandBuild::tip_gap_m the
// surface gap between the thumb and index distal capsules:
//   kOk, kPinchCurled: -0.0015 <= tip_gap_m <= 0: the pads touch, pressed by 0.5 mm (0.48-0.52 mm
//     over 1000 draws); the tip KEYPOINTS are then within 9 mm of each other (< the sum of the two
//     tip radii + 3 mm); the index curl (ring size) and the other fingers' extension vary;
//   kAlmostOk: 0.008 <= tip_gap_m <= 0.025 (an open ring, drawn uniformly in 8.5-24.5 mm).
HandPose MakeGesturePose(Gesture g, const HandShape& shape, Rng& rng, double jitter = 1.0);

// In-between pose: angles linearly interpolated, wrist slerped. t = 0 gives a, t = 1 gives b.
HandPose BlendPoses(const HandPose& a, const HandPose& b, double t);

// Material indices (into Scene::materials) for a hand and its forearm.
struct HandMaterials {
  int skin_or_glove = 0;  // hand and wrist (a glove ends at the wrist)
  int forearm_skin = 0;   // bare forearm
  int sleeve = -1;        // sleeve material; -1: no sleeve (bare forearm to the elbow)
  // Distance from the wrist along the forearm where the sleeve begins (0.02-0.25).
  double sleeve_start_m = 0.12;
  double forearm_length_m = 0.26;  // wrist to elbow; <= 0: no forearm (hand + wrist only)
};

struct HandBuild {
  HandKeypoints3d keypoints_world;  // 21 keypoints, gpos/core/hand.h order, world metres
  // Finger radius at each keypoint (wrist: a fifth of the palm width), metres.
  std::array<double, kNumHandKeypoints> keypoint_radius_m{};
  SdfBlob blob;            // hand parts first, then wrist/forearm/sleeve parts
  int num_hand_parts = 0;  // blob.parts[0, num_hand_parts) are the hand proper (palm + fingers)
  Vec3d palm_normal_world = Vec3d::UnitZ();  // unit, out of the palm
  double tip_gap_m = 0;  // thumb-tip to index-tip surface gap (distal capsules); <= 0 touching
  Vec3d ring_normal_world = Vec3d::UnitX();  // thumb-index loop normal (RingNormalLocal), unit
  Isometry3d world_from_wrist = Isometry3d::Identity();  // the arm frame passed in
  Isometry3d world_from_hand = Isometry3d::Identity();   // world_from_wrist * pose.wrist
};

// Forward kinematics + blob. The forearm runs from the wrist along the arm frame's -y for
// materials.forearm_length_m; the blob gets `instance` and materials.skin_or_glove.
HandBuild BuildHand(const HandShape& shape, const HandPose& pose,
                    const Isometry3d& world_from_wrist, const HandMaterials& materials,
                    int instance);
// The same, with the forearm running from the wrist to `elbow_world` (its length replaces
// materials.forearm_length_m): bodies use it so the forearm meets their upper arm.
HandBuild BuildHandOnArm(const HandShape& shape, const HandPose& pose,
                         const Isometry3d& world_from_wrist, const Vec3d& elbow_world,
                         const HandMaterials& materials, int instance);

// Keypoints in the HAND frame (after mirroring for left hands, before any world transform).
HandKeypoints3d HandKeypointsLocal(const HandShape& shape, const HandPose& pose);
// Thumb/index distal surface gap of a pose (what BuildHand reports as tip_gap_m), metres.
double TipGap(const HandShape& shape, const HandPose& pose);
// Unit normal, in the HAND frame, of the best-fit plane through the ring loop keypoints
// (RingLoopKeypoints()), pointing to the thumb side. A camera looking along this normal sees
// through the "O" of an OK; one looking across it sees the ring edge-on.
Vec3d RingNormalLocal(const HandShape& shape, const HandPose& pose);

// A hand orientation (world_from_hand rotation, for WristPoseForRingAt) whose ring normal points
// along `toward_viewer_world` (e.g. from the ring up to a ceiling camera: the "O" is seen through)
// with the fingers (+y) as close as possible to `fingers_hint_world`. Tilt the result about the
// fingers for foreshortened views; pass a direction across the normal to see the ring edge-on.
Eigen::Quaterniond HandOrientationShowingRing(const HandShape& shape, const HandPose& pose,
                                              const Vec3d& toward_viewer_world,
                                              const Vec3d& fingers_hint_world);

// The world_from_wrist (arm frame, as BuildHand takes it) that puts RingCentre(keypoints) exactly
// at ring_centre_world with the HAND frame oriented as hand_orientation_world (world_from_hand
// rotation; pose.wrist is accounted for).
Isometry3d WristPoseForRingAt(const HandShape& shape, const HandPose& pose,
                              const Vec3d& ring_centre_world,
                              const Eigen::Quaterniond& hand_orientation_world);

// Signed distance of one part (capsule exact; ellipsoid: the usual first-order bound, exact on the
// surface), and of the blob's smooth union (quadratic smooth-min: min(a,b) - h²k/4 with
// h = max(k - |a-b|, 0)/k, k = blob.smooth_m, folded over parts in order). Metres, < 0 inside.
double BlobPartDistance(const BlobPart& part, const Vec3d& p);
double BlobDistance(const SdfBlob& blob, const Vec3d& p);

// Closest distance between segments [a0,a1] and [b0,b1].
double SegmentDistance(const Vec3d& a0, const Vec3d& a1, const Vec3d& b0, const Vec3d& b1);

}  // namespace gpos::sim
