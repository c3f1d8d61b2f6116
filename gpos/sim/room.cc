// gpos/sim/room.cc: sampling a scan room (SampleScene), its layout, and building its geometry.
//
// Everything random comes from the Rng passed in, so a seed fixes the whole scene. The sampler
// varies what TWIN-NOTES.md lists as the levers: hand and body shapes, skin tones and gloves,
// gestures and hard negatives, lights (count, power, colour temperature), camera height, tilt
// and field of view, coil type, clutter, sensor settings.
#include <algorithm>
#include <cmath>

#include "gpos/sim/room_build.h"
#include "gpos/sim/twin.h"

namespace gpos::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;

Vec3f Srgb(double r, double g, double b) {
  auto lin = [](double c) { return static_cast<float>(std::pow(std::clamp(c, 0.0, 1.0), 2.2)); };
  return Vec3f(lin(r), lin(g), lin(b));
}

Vec3f Jitter(Rng& rng, const Vec3f& c, double amount) {
  Vec3f o;
  for (int i = 0; i < 3; ++i)
    o[i] = static_cast<float>(std::clamp(c[i] * (1.0 + rng.Normal(0, amount)), 0.0, 1.0));
  return o;
}

// Approximate blackbody colour (linear RGB, max channel 1) for 1500–10000 K.
Vec3f ColourTemperature(double kelvin) {
  double t = kelvin / 100.0;
  double r, g, b;
  if (t <= 66) {
    r = 255;
    g = 99.4708025861 * std::log(t) - 161.1195681661;
    b = t <= 19 ? 0 : 138.5177312231 * std::log(t - 10) - 305.0447927307;
  } else {
    r = 329.698727446 * std::pow(t - 60, -0.1332047592);
    g = 288.1221695283 * std::pow(t - 60, -0.0755148492);
    b = 255;
  }
  Vec3f c = Srgb(std::clamp(r, 0.0, 255.0) / 255, std::clamp(g, 0.0, 255.0) / 255,
                 std::clamp(b, 0.0, 255.0) / 255);
  return c / c.maxCoeff();
}

Vec3f SkinTone(Rng& rng) {
  // From very light to very dark (Fitzpatrick I-VI), sRGB anchors interpolated.
  static const Vec3f kAnchors[] = {Srgb(0.96, 0.80, 0.69), Srgb(0.90, 0.72, 0.58), Srgb(0.78, 0.58, 0.43),
                                   Srgb(0.62, 0.43, 0.30), Srgb(0.45, 0.30, 0.20), Srgb(0.28, 0.18, 0.12)};
  double u = rng.Uniform(0, 5);
  int i = std::min(4, static_cast<int>(u));
  float f = static_cast<float>(u - i);
  return Jitter(rng, kAnchors[i] * (1 - f) + kAnchors[i + 1] * f, 0.04);
}

Vec3f ScrubsColour(Rng& rng) {
  static const Vec3f kScrubs[] = {Srgb(0.20, 0.35, 0.55), Srgb(0.15, 0.45, 0.45), Srgb(0.35, 0.55, 0.65),
                                  Srgb(0.12, 0.15, 0.30), Srgb(0.45, 0.60, 0.45), Srgb(0.55, 0.35, 0.50),
                                  Srgb(0.85, 0.85, 0.85), Srgb(0.25, 0.25, 0.27)};
  return Jitter(rng, kScrubs[rng.UniformInt(0, 7)], 0.08);
}

Vec3f GownColour(Rng& rng) {
  static const Vec3f kGowns[] = {Srgb(0.70, 0.80, 0.88), Srgb(0.85, 0.85, 0.80), Srgb(0.55, 0.65, 0.75),
                                 Srgb(0.80, 0.75, 0.65), Srgb(0.35, 0.40, 0.50)};
  return Jitter(rng, kGowns[rng.UniformInt(0, 4)], 0.08);
}

Glove ParseGloveOrRandom(const std::string& s, Rng& rng) {
  if (s == "none") return Glove::kNone;
  if (s == "white") return Glove::kWhite;
  if (s == "blue") return Glove::kBlue;
  if (s == "purple") return Glove::kPurple;
  if (s == "black") return Glove::kBlack;
  if (s == "green") return Glove::kGreen;
  // random: about half the technicians wear gloves in the paper's setting.
  return static_cast<Glove>(rng.Choice({0.45, 0.15, 0.15, 0.1, 0.1, 0.05}));
}

Lighting ParseLightingOrRandom(const std::string& s, Rng& rng) {
  if (s == "normal") return Lighting::kNormal;
  if (s == "dim") return Lighting::kDim;
  if (s == "dark") return Lighting::kDark;
  return static_cast<Lighting>(rng.Choice({0.5, 0.3, 0.2}));
}

Gesture RandomNonOkGesture(Rng& rng) {
  // HaGRID classes (other than ok), relaxed/holding, and the hard negatives close to OK.
  double u = rng.Uniform();
  if (u < 0.25) return rng.Bernoulli(0.5) ? Gesture::kAlmostOk : Gesture::kPinchCurled;
  if (u < 0.50) return rng.Bernoulli(0.5) ? Gesture::kRelaxed : Gesture::kHolding;
  for (;;) {
    Gesture g = static_cast<Gesture>(rng.UniformInt(0, 17));
    if (g != Gesture::kOk) return g;
  }
}

HandSpec SampleHand(Rng& rng, const HandShape& shape, Gesture g) {
  HandSpec h;
  h.shape = shape;
  h.gesture = g;
  h.pose = MakeGesturePose(g, shape, rng, 1.0);
  return h;
}

Appearance SampleLook(Rng& rng, bool technician, Glove glove) {
  Appearance a;
  a.skin = SkinTone(rng);
  a.top = technician ? ScrubsColour(rng) : GownColour(rng);
  a.bottom = technician ? (rng.Bernoulli(0.7) ? a.top : ScrubsColour(rng)) : GownColour(rng);
  static const Vec3f kHair[] = {Srgb(0.08, 0.06, 0.05), Srgb(0.30, 0.20, 0.12), Srgb(0.65, 0.50, 0.30),
                                Srgb(0.55, 0.55, 0.55), Srgb(0.15, 0.15, 0.15)};
  a.hair = kHair[rng.UniformInt(0, 4)];
  if (technician && rng.Bernoulli(0.4)) a.hair = Jitter(rng, Srgb(0.3, 0.45, 0.6), 0.1);  // cap
  a.shoes = rng.Bernoulli(0.5) ? Srgb(0.9, 0.9, 0.9) : Srgb(0.15, 0.15, 0.2);
  a.glove = technician ? glove : Glove::kNone;
  a.sleeve_start_m = technician ? rng.Uniform(0.03, 0.26) : rng.Uniform(0.15, 0.35);
  return a;
}

}  // namespace

const char* LightingName(Lighting l) {
  switch (l) {
    case Lighting::kNormal: return "normal";
    case Lighting::kDim: return "dim";
    case Lighting::kDark: return "dark";
  }
  return "normal";
}

const char* GloveName(Glove g) {
  switch (g) {
    case Glove::kNone: return "none";
    case Glove::kWhite: return "white";
    case Glove::kBlue: return "blue";
    case Glove::kPurple: return "purple";
    case Glove::kBlack: return "black";
    case Glove::kGreen: return "green";
  }
  return "none";
}

const char* CoilName(CoilType c) {
  switch (c) {
    case CoilType::kHead: return "head";
    case CoilType::kKnee: return "knee";
    case CoilType::kTorso: return "torso";
    case CoilType::kSpine: return "spine";
  }
  return "torso";
}

const char* RoleName(Role r) { return r == Role::kPatient ? "patient" : "technician"; }

Status DomainOptions::Validate() const {
  static const char* kLight[] = {"normal", "dim", "dark", "random"};
  static const char* kGlove[] = {"none", "white", "blue", "purple", "black", "green", "random"};
  if (std::find(std::begin(kLight), std::end(kLight), lighting) == std::end(kLight))
    return InvalidArgumentError("--lighting must be normal|dim|dark|random, got \"" + lighting + "\"");
  if (std::find(std::begin(kGlove), std::end(kGlove), gloves) == std::end(kGlove))
    return InvalidArgumentError("--gloves must be none|white|blue|purple|black|green|random, got \"" +
                                gloves + "\"");
  if (camera_height_m != 0.0 && (camera_height_m < 1.8 || camera_height_m > 3.5))
    return InvalidArgumentError("--camera-height must be within [1.8, 3.5] m (or 0 for random), got " +
                                std::to_string(camera_height_m));
  if (width_px < 64 || height_px < 48 || width_px > 4096 || height_px > 4096)
    return InvalidArgumentError("--resolution must be between 64x48 and 4096x4096, got " +
                                std::to_string(width_px) + "x" + std::to_string(height_px));
  return OkStatus();
}

StatusOr<std::pair<int, int>> ParseResolution(const std::string& s) {
  int w = 0, h = 0;
  char x = 0, extra = 0;
  if (std::sscanf(s.c_str(), "%d%c%d%c", &w, &x, &h, &extra) != 3 || (x != 'x' && x != 'X'))
    return InvalidArgumentError("resolution must look like 640x480, got \"" + s + "\"");
  return std::make_pair(w, h);
}

RoomLayout ComputeLayout(const SceneSpec& spec) {
  const RoomSpec& r = spec.room;
  RoomLayout L;
  double top = r.table.height_mm * 1e-3;
  double head_end = r.table.position_mm * 1e-3;
  L.table_min = Vec3d(-r.table_width_m / 2, top - 0.10, head_end - r.table_length_m);
  L.table_max = Vec3d(r.table_width_m / 2, top, head_end);
  double pelvis_z = head_end - spec.patient.pelvis_offset_m;
  L.world_from_pelvis = Isometry3d::Identity();
  L.world_from_pelvis.translation() = Vec3d(0, top, pelvis_z);
  double s = spec.patient.shape.height_m / 1.75;
  double g = spec.patient.shape.girth;
  switch (r.coil) {
    case CoilType::kHead:
      L.coil_centre_world = Vec3d(0, top + 0.27, pelvis_z + 0.74 * s);
      break;
    case CoilType::kKnee:
      L.coil_centre_world = Vec3d(0.1, top + 0.19, pelvis_z - 0.45 * s);
      break;
    case CoilType::kTorso:
      L.coil_centre_world = Vec3d(0, top + 0.22 * g + 0.04, pelvis_z + 0.27 * s);
      break;
    case CoilType::kSpine:
      L.coil_centre_world = Vec3d(0, top + 0.20 * g, pelvis_z + 0.33 * s);
      break;
  }
  L.coil_top_y_m = L.coil_centre_world.y();
  return L;
}

Isometry3d OkWristPose(const HandShape& shape, const HandPose& pose, const Vec3d& ring_world,
                       const Vec3d& viewer_world, double yaw_rad, double tilt_rad) {
  // The ring normal points at the viewer (the "O" is seen through), the fingers as close as
  // possible to the horizontal direction `yaw_rad` (0 = +z), then tilted about the fingers.
  Vec3d fingers_hint(std::sin(yaw_rad), 0, std::cos(yaw_rad));
  Eigen::Quaterniond q = HandOrientationShowingRing(shape, pose, viewer_world - ring_world, fingers_hint);
  Vec3d fingers = q * Vec3d::UnitY();
  q = Eigen::Quaterniond(Eigen::AngleAxisd(tilt_rad, fingers)) * q;
  return WristPoseForRingAt(shape, pose, ring_world, q);
}

SceneSpec SampleScene(const DomainOptions& dom, const SceneIntent& intent, Rng& rng) {
  SceneSpec s;
  RoomSpec& r = s.room;

  // --- light ---
  r.lighting = ParseLightingOrRandom(dom.lighting, rng);
  switch (r.lighting) {
    case Lighting::kNormal: r.light_level = rng.Uniform(0.7, 1.4); break;
    case Lighting::kDim: r.light_level = rng.Uniform(0.15, 0.35); break;
    case Lighting::kDark: r.light_level = rng.Uniform(0.01, 0.04); break;
  }
  r.glove = ParseGloveOrRandom(dom.gloves, rng);

  // --- room and table ---
  r.floor_y_m = -rng.Uniform(1.0, 1.15);
  r.bore_radius_m = rng.Uniform(0.30, 0.36);
  r.gantry_face_z_m = -rng.Uniform(0.75, 0.95);
  r.table.height_mm = std::round(rng.Uniform(-0.21, -0.15) * 1000.0);
  r.table.position_mm = std::round((r.gantry_face_z_m - rng.Uniform(0.02, 0.35)) * 1000.0);
  r.table_width_m = rng.Uniform(0.46, 0.56);
  r.floor_color = Jitter(rng, Srgb(0.55, 0.55, 0.52), 0.15);
  r.wall_color = Jitter(rng, Srgb(0.78, 0.78, 0.74), 0.08);
  r.gantry_color = Jitter(rng, Srgb(0.88, 0.89, 0.91), 0.04);
  r.table_color = Jitter(rng, Srgb(0.25, 0.27, 0.30), 0.2);
  r.sheet_color = Jitter(rng, Srgb(0.86, 0.88, 0.92), 0.06);
  r.coil = static_cast<CoilType>(rng.Choice({0.25, 0.2, 0.35, 0.2}));
  static const Vec3f kCoil[] = {Srgb(0.85, 0.85, 0.87), Srgb(0.55, 0.57, 0.60), Srgb(0.30, 0.32, 0.36),
                                Srgb(0.55, 0.65, 0.80), Srgb(0.92, 0.92, 0.90)};
  r.coil_color = kCoil[rng.UniformInt(0, 4)];
  r.bore_light = static_cast<float>(rng.Uniform(0.2, 1.0) * (r.lighting == Lighting::kDark ? 0.3 : 1.0));

  // --- camera: over the table, looking down, table along the image x axis, bore on the right ---
  r.camera_height_m = dom.camera_height_m > 0 ? dom.camera_height_m : rng.Uniform(2.0, 3.0);
  double hfov = rng.Uniform(72.0, 90.0);
  r.camera = PinholeCamera::FromFov(dom.width_px, dom.height_px, hfov);
  r.camera.cx += rng.Normal(0, 0.01 * dom.width_px);
  r.camera.cy += rng.Normal(0, 0.01 * dom.height_px);
  r.camera.distortion.k1 = rng.Uniform(-0.08, 0.0);
  r.camera.distortion.k2 = rng.Uniform(0.0, 0.02);
  {
    // Base orientation: camera x = world +z, camera z = world -y, camera y = world -x.
    Eigen::Matrix3d R;
    R.col(0) = Vec3d(0, 0, 1);
    R.col(1) = Vec3d(-1, 0, 0);
    R.col(2) = Vec3d(0, -1, 0);
    double yaw = rng.Normal(0, 6.0) * kDeg;         // about world y
    double pitch = rng.Uniform(-5.0, 18.0) * kDeg;  // tilt toward the bore (about world x)
    double roll = rng.Normal(0, 4.0) * kDeg;        // tilt across the table (about world z)
    Eigen::Matrix3d tilt = (Eigen::AngleAxisd(yaw, Vec3d::UnitY()) *
                            Eigen::AngleAxisd(-pitch, Vec3d::UnitX()) *
                            Eigen::AngleAxisd(roll, Vec3d::UnitZ())).toRotationMatrix();
    double head_end = r.table.position_mm * 1e-3;
    Vec3d pos(rng.Normal(0, 0.12), r.floor_y_m + r.camera_height_m,
              head_end - rng.Uniform(0.55, 1.0));
    r.T_scanner_from_camera = MakeIsometry(tilt * R, pos);
  }

  // --- sensor settings (exposure and gain are set per frame by auto-exposure) ---
  r.color_sensor.gamma = rng.Uniform(2.0, 2.4);
  r.color_sensor.white_balance = Eigen::Vector3d(rng.Uniform(0.9, 1.1), 1.0, rng.Uniform(0.9, 1.1));
  r.color_sensor.vignetting = rng.Uniform(0.05, 0.3);
  r.color_sensor.blur_sigma_px = rng.Bernoulli(0.3) ? rng.Uniform(0.3, 1.0) : 0.0;
  r.color_sensor.jpeg_quality = rng.Bernoulli(0.5) ? rng.UniformInt(60, 95) : 0;
  r.color_sensor.shot_noise = rng.Uniform(0.005, 0.02);
  r.color_sensor.read_noise = rng.Uniform(0.001, 0.004);
  r.depth_sensor.noise_sigma_at_1m_mm = rng.Uniform(1.0, 2.5);

  // --- lights: ceiling panels over the table area, random count, power and colour temperature ---
  int n_lights = rng.UniformInt(2, 4);
  double kelvin = rng.Uniform(2800, 6500);
  double ceiling = r.floor_y_m + std::max(r.camera_height_m + 0.1, rng.Uniform(2.8, 3.3));
  for (int i = 0; i < n_lights; ++i) {
    Light l;
    double head_end = r.table.position_mm * 1e-3;
    l.position = Vec3d(rng.Uniform(-1.5, 1.5), ceiling - 0.05, head_end - rng.Uniform(-0.3, 2.6));
    l.color = ColourTemperature(kelvin + rng.Normal(0, 300));
    l.intensity = static_cast<float>(rng.Uniform(1.5, 3.5) * r.light_level);
    l.casts_shadow = true;
    r.lights.push_back(l);
  }
  if (r.lighting == Lighting::kDark && rng.Bernoulli(0.5)) {
    // A dark room often keeps one warm, weak lamp or a monitor glow near a wall.
    Light l;
    l.position = Vec3d(rng.Uniform(-2.0, 2.0), r.floor_y_m + 1.6, rng.Uniform(-3.5, -1.0));
    l.color = ColourTemperature(2700);
    l.intensity = static_cast<float>(rng.Uniform(0.05, 0.2));
    r.lights.push_back(l);
  }

  // --- clutter ---
  if (rng.Bernoulli(0.7)) {
    ClutterItem it;
    it.kind = ClutterItem::kBlanket;
    it.color = Jitter(rng, rng.Bernoulli(0.5) ? r.sheet_color : GownColour(rng), 0.05);
    r.clutter.push_back(it);
  }
  if (rng.Bernoulli(0.6)) {
    ClutterItem it;
    it.kind = ClutterItem::kStrap;
    it.color = Jitter(rng, Srgb(0.2, 0.25, 0.35), 0.3);
    r.clutter.push_back(it);
  }
  if (rng.Bernoulli(0.7)) {
    ClutterItem it;
    it.kind = ClutterItem::kCable;
    it.color = Jitter(rng, Srgb(0.15, 0.15, 0.17), 0.3);
    r.clutter.push_back(it);
  }
  if (rng.Bernoulli(0.4)) {
    ClutterItem it;
    it.kind = ClutterItem::kIvStand;
    it.pose.translation() = Vec3d((rng.Bernoulli(0.5) ? 1 : -1) * rng.Uniform(0.8, 1.5), r.floor_y_m,
                                  r.table.position_mm * 1e-3 - rng.Uniform(0.2, 2.0));
    it.color = Srgb(0.75, 0.75, 0.78);
    r.clutter.push_back(it);
  }
  if (rng.Bernoulli(0.4)) {
    ClutterItem it;
    it.kind = ClutterItem::kCart;
    it.pose.translation() = Vec3d((rng.Bernoulli(0.5) ? 1 : -1) * rng.Uniform(1.3, 2.0), r.floor_y_m,
                                  r.table.position_mm * 1e-3 - rng.Uniform(0.5, 2.5));
    it.size = Vec3d(rng.Uniform(0.2, 0.35), rng.Uniform(0.4, 0.5), rng.Uniform(0.25, 0.4));
    it.color = Jitter(rng, Srgb(0.7, 0.72, 0.75), 0.1);
    r.clutter.push_back(it);
  }

  // --- patient ---
  PersonSpec& p = s.patient;
  p.shape = BodyShape::Random(rng);
  p.look = SampleLook(rng, false, Glove::kNone);
  p.arms = static_cast<PatientArms>(rng.Choice({0.55, 0.3, 0.15}));
  p.pelvis_offset_m = rng.Uniform(0.85, 1.05) * p.shape.height_m / 1.75;
  {
    HandShape hs = HandShape::Random(rng);
    for (int side = 0; side < 2; ++side) {
      HandShape h = hs;
      h.left = side == 0;
      Gesture g = rng.Bernoulli(0.6) ? Gesture::kRelaxed : RandomNonOkGesture(rng);
      p.hands[side] = SampleHand(rng, h, g);
    }
    if (intent.patient_ok) {
      int side = rng.UniformInt(0, 1);
      p.hands[side] = SampleHand(rng, p.hands[side].shape, Gesture::kOk);
      p.arms = PatientArms::kChest;  // the hand is raised over the chest, ring toward the camera
    }
  }

  // --- technicians ---
  RoomLayout layout = ComputeLayout(s);
  int n_tech = intent.technicians >= 0 ? intent.technicians : rng.Choice({0.0, 0.55, 0.35, 0.10});
  if ((intent.technician_ok || intent.second_ok) && n_tech < 1) n_tech = 1;
  if (intent.second_ok && n_tech < 2) n_tech = 2;
  std::array<double, 2> side_used = {0, 0};
  double third_side = 1.0;
  for (int t = 0; t < n_tech; ++t) {
    PersonSpec tech;
    tech.shape = BodyShape::Random(rng);
    tech.look = SampleLook(rng, true, r.glove);
    bool ok_here = (intent.technician_ok && t == 0) || (intent.second_ok && t == 1);
    // Side of the table: alternate, the OK technician on a random side.
    double side = (t == 0) ? (rng.Bernoulli(0.5) ? 1.0 : -1.0) : -side_used[0];
    if (t == 2) side = rng.Bernoulli(0.5) ? 1.0 : -1.0;
    if (t == 3) side = -third_side;  // a fourth (asked for explicitly only) opposite the third
    if (t == 2) third_side = side;
    if (t < 2) side_used[t] = side;
    double along = ok_here ? layout.coil_centre_world.z() + rng.Uniform(-0.35, 0.25)
                           : layout.table_max.z() - rng.Uniform(0.2, 1.9);
    if (t >= 2) along = layout.table_max.z() - rng.Uniform(1.2, 2.2);
    double dist = r.table_width_m / 2 + rng.Uniform(0.22, 0.42);
    tech.feet = Vec3d(side * dist, r.floor_y_m, along);
    // Facing the table (toward -side along x), with some turn.
    tech.yaw_rad = std::atan2(-side, 0.0) + rng.Normal(0, 15.0) * kDeg;
    HandShape hs = HandShape::Random(rng);
    for (int hand = 0; hand < 2; ++hand) {
      HandShape h = hs;
      h.left = hand == 0;
      Gesture g = intent.technician_gesture ? *intent.technician_gesture : RandomNonOkGesture(rng);
      if (!intent.technician_gesture && rng.Bernoulli(0.35)) g = Gesture::kRelaxed;
      tech.hands[hand] = SampleHand(rng, h, g);
    }
    // Which hand reaches over the table.
    int reach = rng.Bernoulli(0.8) ? 1 : 0;
    if (ok_here) {
      HandSpec& hand = tech.hands[reach];
      const bool almost = intent.held_almost_ok && t == 0;
      hand = SampleHand(rng, hand.shape, almost ? Gesture::kAlmostOk : Gesture::kOk);
      Vec3d ring = layout.coil_centre_world +
                   Vec3d(rng.Normal(0, 0.008), rng.Uniform(0.06, 0.22), rng.Normal(0, 0.008));
      if (t == 1) ring.z() += rng.Bernoulli(0.5) ? 0.2 : -0.2;  // a second OK hand beside the first
      // Fingers point from the technician over the table, +- 40 deg.
      Vec3d to_table = Vec3d(-side, 0, 0);
      double yaw = std::atan2(to_table.x(), to_table.z()) + rng.Normal(0, 25.0) * kDeg;
      double tilt = rng.Normal(0, 15.0) * kDeg;
      hand.wrist_target = OkWristPose(hand.shape, hand.pose, ring, r.T_scanner_from_camera.translation(), yaw, tilt);
      if (!almost) s.ok_technician = (t == 0) ? 0 : s.ok_technician;
    } else if (tech.hands[reach].gesture != Gesture::kRelaxed || rng.Bernoulli(0.5)) {
      // A non-OK hand over the patient (adjusting the coil, pointing, gesturing).
      HandSpec& hand = tech.hands[reach];
      Vec3d over(rng.Uniform(-0.15, 0.15), layout.coil_top_y_m + rng.Uniform(0.0, 0.3),
                 std::clamp(tech.feet.z() + rng.Uniform(-0.3, 0.3), layout.table_min.z() + 0.2,
                            layout.table_max.z() - 0.05));
      double yaw = std::atan2(-side, 0.0) + rng.Normal(0, 40.0) * kDeg;
      double tilt = rng.Uniform(-M_PI, M_PI);
      hand.wrist_target = OkWristPose(hand.shape, hand.pose, over, r.T_scanner_from_camera.translation(), yaw, tilt);
    }
    if (intent.both_hands_over_table) {
      // The other hand over the table too (benchmarks that need many hands in view).
      HandSpec& hand = tech.hands[1 - reach];
      Vec3d over(rng.Uniform(-0.2, 0.2), layout.coil_top_y_m + rng.Uniform(0.1, 0.35),
                 std::clamp(tech.feet.z() + rng.Uniform(-0.45, 0.45), layout.table_min.z() + 0.2,
                            layout.table_max.z() - 0.05));
      double yaw = std::atan2(-side, 0.0) + rng.Normal(0, 40.0) * kDeg;
      double tilt = rng.Uniform(-M_PI, M_PI);
      hand.wrist_target = OkWristPose(hand.shape, hand.pose, over, r.T_scanner_from_camera.translation(), yaw, tilt);
    }
    s.technicians.push_back(tech);
  }
  if (intent.technician_ok && !intent.held_almost_ok) s.ok_technician = 0;
  return s;
}

}  // namespace gpos::sim
