// gpos/sim/body_model.h: patient and technician bodies for the digital twin (geometry only).
//
// Bodies are seen by a ceiling camera 2-3 m above the floor. They are built from scene primitives
// (ellipsoids and capsules: head with a hair cap, neck, chest, abdomen, pelvis, upper arms, legs,
// feet) appended to the Scene with the body's instance id. Forearms and hands are the hand model's
// SdfBlobs (hand_model.h), one per hand with its own instance id, also appended to the Scene, so
// a forearm's pixels belong to its hand's instance (use the keypoints for hand boxes).
// Units: metres, radians. World = scanner frame (scene.h): y up.
//
// Anthropometry (fractions of body height H, Drillis & Contini 1966): shoulder height 0.818 H,
// hip joint 0.53 H, knee 0.285 H, ankle 0.039 H, upper arm 0.186 H, forearm 0.146 H,
// hand 0.108 H, thigh 0.245 H, shank 0.246 H, foot 0.152 H, biacromial width ~0.23 H, head 0.13 H.
//
// PATIENT frame (world_from_pelvis): origin at the pelvis centre ON the table-top surface, +y up
//   (out of the table), +z toward the head (the bore, by default), +x = y × z, which is the
//   supine patient's RIGHT side; the patient's left side is -x.
// TECHNICIAN frame: origin between the feet on the floor, +y up, facing (sin yaw, 0, cos yaw);
//   the person's left is +y × facing.
// Hands are indexed [0] = left, [1] = right everywhere.
//
//   BodyShape shape = BodyShape::Random(rng);
//   BodyBuild tech = BuildTechnician(scene, shape, feet, yaw, {std::nullopt, wrist_target},
//                                    {relaxed, ok}, materials, /*body_instance=*/10, {11, 12},
//                                    rng);
//   if (!tech.reached[1]) { ... the OK ring is not where it was asked for ... }
#pragma once

#include <array>
#include <optional>
#include <vector>

#include "gpos/sim/hand_model.h"
#include "gpos/sim/rng.h"
#include "gpos/sim/scene.h"

namespace gpos::sim {

struct BodyShape {
  double height_m = 1.75;          // standing height (1.5-1.95)
  double shoulder_width_m = 0.40;  // biacromial breadth
  double girth = 1.0;              // multiplier on every body radius (0.8-1.3)
  HandShape hand;                  // both hands (left/right set per side by the builders)

  // Height ~ N(1.72, 0.09) clipped to 1.5-1.95, shoulders ~0.23 H (x girth^0.3), girth
  // ~ N(1.0, 0.1) clipped to 0.8-1.3, a hand ~0.108 H long.
  static BodyShape Random(Rng& rng);
};

struct BodyMaterials {
  int skin = 0;
  int top = 0;     // scrubs top / gown: torso and shoulders
  int bottom = 0;  // trousers: pelvis and legs (a patient's sheet is the room's job)
  int hair = -1;   // hair cap over the back/top of the head; -1: bald / none
  int shoes = 0;
  std::array<int, 2> hand = {0, 0};  // skin or a glove, per hand ([0] left, [1] right)
  int sleeve = -1;                   // forearm sleeve material; -1: the top's material
  double sleeve_start_m = 0.30;  // from the wrist along the arm; >= forearm length: short sleeves
                                 // that end on the upper arm that much further up
};

enum class PatientArms {
  kSides,      // along the body, hands on the table beside the hips
  kChest,      // elbows on the table, hands resting on the chest/abdomen
  kRaised,     // above the head, hands on the table beside the head
  kGesturing,  // elbow on the table beside the torso, forearm up, palm toward the ceiling
};

// Per-hand refinements of BuildPatient.
struct PatientOptions {
  // Per-arm placement overriding the `arms` argument (e.g. {nullopt, kGesturing}: the right hand
  // gestures, the left follows `arms`).
  std::array<std::optional<PatientArms>, 2> arm = {};
  // Explicit world_from_wrist (arm frame as BuildHand takes it) per hand, reached by arm IK from
  // the shoulder; BodyBuild::reached says whether it was reachable.
  std::array<std::optional<Isometry3d>, 2> wrist_world = {};
};

// Named joints of a built body, world metres.
struct BodyJoints {
  Vec3d head_top = Vec3d::Zero(), head = Vec3d::Zero(), neck = Vec3d::Zero(), chest = Vec3d::Zero(),
        pelvis = Vec3d::Zero();
  std::array<Vec3d, 2> shoulder{}, elbow{}, wrist{}, hip{}, knee{}, ankle{}, toe{};
};

struct BodyBuild {
  // Surface sample points of every body primitive and hand part (extremes along 26 directions):
  // their projection's bounding box is the body box, hands and forearms included.
  std::vector<Vec3d> outline_world;
  std::array<std::optional<HandBuild>, 2> hands;  // [0] left, [1] right; nullopt: not built
  std::vector<int> instances_used;                // body first, then the hands built
  std::array<bool, 2> reached = {true, true};     // each wrist target met exactly
  double lean_rad = 0;                            // technician: torso lean toward the targets
  BodyJoints joints;
  double upper_arm_m = 0, forearm_m = 0;  // arm segment lengths used by the IK
};

// A supine patient on the table. hand_instances[i] < 0 leaves that hand and forearm out. The Rng
// varies arm spread, which hands show the palm or the back to the camera, leg spread, head turn.
BodyBuild BuildPatient(Scene& scene, const BodyShape& shape, const Isometry3d& world_from_pelvis,
                       PatientArms arms, const std::array<HandPose, 2>& hand_poses,
                       const BodyMaterials& materials, int body_instance,
                       std::array<int, 2> hand_instances, Rng& rng,
                       const PatientOptions& options = {});

// A standing technician. A hand with a wrist target (world_from_wrist, the arm frame as BuildHand
// takes it: the hand is built exactly there) is reached by two-bone arm IK, elbow outward/down, the
// torso leaning toward the target (up to 35°) when needed; an unreachable target leaves the arm
// stretched toward it, the hand at the nearest reachable point with the target's orientation, and
// reached[i] = false. nullopt: the arm hangs relaxed at the side.
BodyBuild BuildTechnician(Scene& scene, const BodyShape& shape, const Vec3d& feet_world,
                          double yaw_rad,
                          const std::array<std::optional<Isometry3d>, 2>& wrist_targets_world,
                          const std::array<HandPose, 2>& hand_poses, const BodyMaterials& materials,
                          int body_instance, std::array<int, 2> hand_instances, Rng& rng);

// Two-bone IK: the elbow for a shoulder, a wrist and segment lengths, bent toward `elbow_hint`
// (a direction; only its part perpendicular to shoulder->wrist matters). The wrist must be within
// reach (|wrist - shoulder| in [|upper - fore|, upper + fore]); it is clamped into that range.
Vec3d SolveElbow(const Vec3d& shoulder, const Vec3d& wrist, double upper_m, double fore_m,
                 const Vec3d& elbow_hint);

}  // namespace gpos::sim
