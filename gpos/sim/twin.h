// gpos/sim/twin.h: the scan-room digital twin — sampling a room, building it, rendering a frame
// with exact ground truth.
//
// Frames: the world is the scanner frame (metres; origin at the isocentre, z along the bore axis
// into the bore, y up). The ceiling camera looks down on the patient table; by default the table's
// long axis runs along the image's x axis with the bore on the right.
//
// Room layout (defaults; every value is varied by SampleRoom):
//   floor           y = -1.05 m (the isocentre 1.05 m above the floor)
//   gantry          front face at z = -0.85 m, bore radius 0.35 m
//   table top       y = table.height_mm / 1000 (default -0.17 m), 0.50 m wide, 2.0 m long;
//                   table.position_mm = z of the head end (the end nearest the bore)
//   camera          2.0–3.0 m above the floor, over the table, wide field of view
//
//   DomainOptions dom;  dom.lighting = "dark";
//   Rng rng(7);
//   SceneSpec spec = SampleScene(dom, SceneIntent::OkFrame(), rng);
//   SimFrame f = RenderSimFrame(spec, /*id=*/0, Timestamp{}, rng, /*threads=*/1);
//   // f.frame.color / f.frame.depth, f.truth.hands[0].keypoints_px, f.truth.center_px ...
#pragma once

#include <array>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/frame.h"
#include "gpos/core/geometry.h"
#include "gpos/core/hand.h"
#include "gpos/core/json.h"
#include "gpos/sim/body_model.h"
#include "gpos/sim/gesture.h"
#include "gpos/sim/hand_model.h"
#include "gpos/sim/rng.h"
#include "gpos/sim/scene.h"
#include "gpos/sim/sensor.h"

namespace gpos::sim {

enum class Lighting { kNormal = 0, kDim, kDark };
enum class Glove { kNone = 0, kWhite, kBlue, kPurple, kBlack, kGreen };
enum class CoilType { kHead = 0, kKnee, kTorso, kSpine };
const char* LightingName(Lighting l);
const char* GloveName(Glove g);
const char* CoilName(CoilType c);

// The domain: what `gpos simulate dataset` lets a user pin down. Strings so that the CLI and the
// dataset metadata speak the same words.
struct DomainOptions {
  std::string lighting = "random";  // normal | dim | dark | random
  std::string gloves = "random";    // none | white | blue | purple | black | green | random
  double camera_height_m = 0.0;     // camera above the floor; 0 = random in [2.0, 3.0]
  int width_px = 640;
  int height_px = 480;
  Status Validate() const;
};

// Parses "640x480".
StatusOr<std::pair<int, int>> ParseResolution(const std::string& s);

// What a sampled scene must contain (the sampler fills in everything else at random).
struct SceneIntent {
  int technicians = -1;          // 0..4; -1 = random (0..3); 4 only when asked (benchmarks)
  bool technician_ok = false;    // one technician holds OK with the ring over the coil centre
  bool second_ok = false;        // a second technician also holds OK (the "two OK hands" case)
  bool patient_ok = false;       // the patient makes an OK sign
  // Gesture of the technicians' other hands/gestures when not OK; nullopt = random mix
  // (HaGRID classes, relaxed, holding, and the almost-OK hard negatives).
  std::optional<Gesture> technician_gesture;
  // Both hands of every technician over the table (benchmarks that need many hands in view).
  bool both_hands_over_table = false;
  // With technician_ok: technician 0's held hand shows an almost-OK (the ring open 8.5-24.5 mm)
  // placed exactly as the OK would be, ring toward the camera over the coil: the unfinished OK, the
  // hardest negative. The frame is then not okay.
  bool held_almost_ok = false;
  static SceneIntent OkFrame() { SceneIntent i; i.technician_ok = true; return i; }
};

// A person's look, as colours (materials are made when the scene is built).
struct Appearance {
  Vec3f skin{0.6f, 0.45f, 0.35f};
  Vec3f top{0.2f, 0.4f, 0.5f};
  Vec3f bottom{0.2f, 0.4f, 0.5f};
  Vec3f hair{0.1f, 0.07f, 0.05f};
  Vec3f shoes{0.9f, 0.9f, 0.9f};
  Glove glove = Glove::kNone;
  double sleeve_start_m = 0.1;   // distance from the wrist where the sleeve begins
};

// One hand of a person: its shape, the gesture, the pose, and (for a reaching technician hand)
// where the wrist must be.
struct HandSpec {
  HandShape shape;
  Gesture gesture = Gesture::kRelaxed;
  HandPose pose;
  std::optional<Isometry3d> wrist_target;  // world_from_wrist; nullopt = resting
};

struct PersonSpec {
  BodyShape shape;
  Appearance look;
  std::array<HandSpec, 2> hands;  // [0] left, [1] right
  // Technician: feet on the floor and facing direction; patient: unused.
  Vec3d feet = Vec3d::Zero();
  double yaw_rad = 0.0;
  // Patient only.
  PatientArms arms = PatientArms::kSides;
  double pelvis_offset_m = 0.9;   // pelvis centre, metres from the table's head end
};

struct ClutterItem {
  enum Kind { kPillow, kStrap, kCable, kIvStand, kCart, kBlanket } kind = kPillow;
  Isometry3d pose = Isometry3d::Identity();
  Vec3d size = Vec3d::Zero();
  Vec3f color{0.8f, 0.8f, 0.8f};
};

// A flat printed panel lying on the table top and moving with it: the calibration board
// (docs/calibration.md). Panel frame: origin at the image's top-left corner, x along the image
// columns, y along its rows, z = x × y into the panel; the printed face is z = 0 and faces -z.
// Table frame: origin on the table top's centre line at its head end, world (0, table.height_mm,
// table.position_mm) / 1000, axes parallel to the world's. The image (its extent is the panel's
// size) is rendered on the printed face; the panel is thickness_m thick, behind the face.
struct TablePanel {
  std::shared_ptr<const ImageTexture> image;
  Isometry3d table_from_panel = Isometry3d::Identity();
  double thickness_m = 0.003;
};

// The table frame above in the world (metres) for a table state: a translation only.
inline Isometry3d WorldFromTable(const TableState& t) {
  Isometry3d T = Isometry3d::Identity();
  T.translation() = Vec3d(0, t.height_mm * 1e-3, t.position_mm * 1e-3);
  return T;
}

struct RoomSpec {
  // Camera and sensor.
  PinholeCamera camera;
  Isometry3d T_scanner_from_camera = Isometry3d::Identity();
  double camera_height_m = 2.6;   // above the floor
  ColorSensorOptions color_sensor;
  DepthSensorOptions depth_sensor;
  // Light.
  Lighting lighting = Lighting::kNormal;
  double light_level = 1.0;       // scales every light (normal 1, dim ~0.25, dark ~0.05)
  std::vector<Light> lights;
  float bore_light = 0.6f;
  // Room and table.
  double floor_y_m = -1.05;
  double bore_radius_m = 0.35;
  double gantry_face_z_m = -0.85;
  TableState table{-900.0, -170.0};
  double table_width_m = 0.50;
  double table_length_m = 2.00;
  Vec3f floor_color{0.55f, 0.55f, 0.52f}, wall_color{0.75f, 0.75f, 0.72f};
  Vec3f gantry_color{0.85f, 0.86f, 0.88f}, table_color{0.25f, 0.27f, 0.30f};
  Vec3f sheet_color{0.85f, 0.87f, 0.9f};
  // Coil (the body part to scan).
  CoilType coil = CoilType::kTorso;
  Vec3f coil_color{0.8f, 0.8f, 0.82f};
  std::vector<ClutterItem> clutter;
  Glove glove = Glove::kNone;     // the technicians' gloves in this scene
  // Calibration views (sim/calibration_views.h); both off in every ordinary scene, which then
  // renders exactly as before.
  std::optional<TablePanel> panel;  // a printed panel on the table top (instance kInstancePanel)
  bool empty_table = false;         // no patient, coil, pillow or clutter on the table
};

struct SceneSpec {
  RoomSpec room;
  PersonSpec patient;
  std::vector<PersonSpec> technicians;
  int ok_technician = -1;   // index of the technician whose right hand holds OK over the coil
};

// Samples a complete scene at random within the domain and the intent.
SceneSpec SampleScene(const DomainOptions& domain, const SceneIntent& intent, Rng& rng);

// Where a scene's parts are, for placing hands and for the ground truth.
struct RoomLayout {
  Vec3d coil_centre_world = Vec3d::Zero();   // top-surface centre of the coil (the body part)
  double coil_top_y_m = 0;
  Vec3d table_min = Vec3d::Zero(), table_max = Vec3d::Zero();  // table-top box, world
  Isometry3d world_from_pelvis = Isometry3d::Identity();
};
RoomLayout ComputeLayout(const SceneSpec& spec);

// Wrist pose that puts the ring centre (core/hand.h RingCentre) of a hand at `ring_world`, with
// the ring's normal pointing at `viewer_world` (the ceiling camera sees through the "O"), the
// fingers as near as possible to the horizontal direction `yaw_rad` (0 = +z, pi/2 = +x), and the
// hand tilted by `tilt_rad` about its fingers (foreshortening).
Isometry3d OkWristPose(const HandShape& shape, const HandPose& pose, const Vec3d& ring_world,
                       const Vec3d& viewer_world, double yaw_rad, double tilt_rad);

// ---- ground truth ----------------------------------------------------------------------------

enum class Role { kPatient = 0, kTechnician };
const char* RoleName(Role r);

struct HandTruth {
  int instance = 0;
  int body = -1;                  // index into FrameTruth::bodies
  Role role = Role::kTechnician;
  int side = 1;                   // 0 left, 1 right
  Gesture gesture = Gesture::kRelaxed;
  bool is_ok = false;
  Box2d box;                      // pixels, amodal box of the hand (keypoints + finger radius)
  double angle_deg = 0;           // core/hand.h convention
  Vec2d assoc_px = Vec2d::Zero(); // body-box centre - hand-box centre
  double visible_fraction = 0;    // visible keypoints / 21
  int mask_pixels = 0;            // pixels of this hand's instance inside the box
  HandKeypoints2d keypoints_px{};
  std::array<bool, kNumHandKeypoints> keypoint_visible{};
  std::array<bool, kNumHandKeypoints> keypoint_in_image{};
  HandKeypoints3d keypoints_cam_m{};     // camera frame, metres
  double tip_gap_mm = 0;                 // thumb-index tip surface gap
  std::optional<Vec2d> ring_center_px;   // OK-like hands (ok, almost_ok, pinch)
  std::optional<Vec3d> ring_center_scanner_mm;
  std::optional<Vec3d> ring_surface_scanner_mm;  // surface seen through the ring (hand excluded)
  double hand_size_px = 0;               // max(box w, h)
};

struct BodyTruth {
  int instance = 0;
  Role role = Role::kTechnician;
  Box2d box;
  bool rule_patient = false;      // the body∩bed/body > 0.65 rule applied to the true boxes
  double bed_overlap = 0;
};

struct FrameTruth {
  FrameId id = 0;
  Timestamp timestamp;
  TableState table;
  Box2d bed_box;
  std::vector<BodyTruth> bodies;
  std::vector<HandTruth> hands;
  // Image-level label: a technician hand holds OK (at least one eligible OK hand).
  bool okay = false;
  std::optional<Vec2d> center_px;              // ring centre of the (first) technician OK hand
  std::optional<Vec3d> center_scanner_mm;
  std::optional<Vec3d> surface_scanner_mm;
  std::string lighting, gloves, coil;
  double camera_height_m = 0;
  Json ToJson() const;
};

struct SimFrame {
  Frame frame;                    // colour (CV_8UC3), depth (CV_16UC1 mm), id, timestamp, table
  cv::Mat instance;               // CV_16UC1 instance ids (0 background); a hand's id covers its forearm
  cv::Mat depth_true_m;           // CV_32FC1 exact depth (z, metres) before the sensor model, 0 = none
  FrameTruth truth;
};

// Builds the scene geometry of `spec` (room, table, coil, patient, technicians) and renders it,
// then applies the colour and depth sensor models with `sensor_rng`.
SimFrame RenderSimFrame(const SceneSpec& spec, FrameId id, Timestamp t, Rng& sensor_rng, int threads = 1);

// The camera description written with every recording and dataset.
Json CameraJson(const SceneSpec& spec);

}  // namespace gpos::sim
