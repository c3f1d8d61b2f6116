// gpos/sim/twin.cc: rendering a sampled scene into an RGB-D frame with exact ground truth.
#include "gpos/sim/twin.h"

#include <memory>
#include <algorithm>
#include <cmath>

#include "gpos/sim/render.h"
#include "gpos/sim/room_build.h"

namespace gpos::sim {
namespace {

// Auto-exposure as a real camera does it: centre-weighted metering (the middle half of the
// frame, where the table is), exposure up to its limit (the frame time), then analog gain up to
// its limit; past both the picture stays dark. Targets a mean linear level of 0.18. With the
// twin's lights a normal room needs about 0.6 of the exposure limit, a dim one 2-3x the limit
// (gain, noise) and a dark one 10-30x (dark and noisy even at full gain).
void AutoExpose(const cv::Mat& radiance, ColorSensorOptions& o) {
  cv::Rect centre(radiance.cols / 4, radiance.rows / 4, radiance.cols / 2, radiance.rows / 2);
  cv::Scalar mean = cv::mean(radiance(centre));
  double level = (mean[0] * 0.114 + mean[1] * 0.587 + mean[2] * 0.299);
  constexpr double kTarget = 0.18, kMaxExposure = 0.9, kMaxGain = 4.0;
  double needed = kTarget / std::max(level, 1e-6);
  o.exposure = std::min(needed, kMaxExposure);
  o.gain = std::clamp(needed / o.exposure, 1.0, kMaxGain);
}

bool IsRingGesture(Gesture g) {
  return g == Gesture::kOk || g == Gesture::kAlmostOk || g == Gesture::kPinchCurled;
}

Json Vec2Json(const Vec2d& v) { return Json{v.x(), v.y()}; }
Json Vec3Json(const Vec3d& v) { return Json{v.x(), v.y(), v.z()}; }
template <typename T>
Json OptJson(const std::optional<T>& v) {
  if (!v) return nullptr;
  if constexpr (std::is_same_v<T, Vec2d>) return Vec2Json(*v);
  else return Vec3Json(*v);
}

}  // namespace

Json CameraJson(const SceneSpec& spec) {
  return Json{{"camera", CameraToJson(spec.room.camera)},
              {"T_scanner_camera", TransformToJsonMm(spec.room.T_scanner_from_camera)},
              {"camera_height_m", spec.room.camera_height_m},
              {"depth_unit", "mm"}};
}

Json FrameTruth::ToJson() const {
  Json j;
  j["id"] = id;
  j["t_us"] = timestamp.us;
  j["table"] = {{"position_mm", table.position_mm}, {"height_mm", table.height_mm}};
  j["bed_box"] = BoxToJson(bed_box);
  j["okay"] = okay;
  j["center_px"] = OptJson(center_px);
  j["center_scanner_mm"] = OptJson(center_scanner_mm);
  j["surface_scanner_mm"] = OptJson(surface_scanner_mm);
  j["lighting"] = lighting;
  j["gloves"] = gloves;
  j["coil"] = coil;
  j["camera_height_m"] = camera_height_m;
  Json bs = Json::array();
  for (const BodyTruth& b : bodies)
    bs.push_back({{"instance", b.instance}, {"role", RoleName(b.role)}, {"box", BoxToJson(b.box)},
                  {"rule_patient", b.rule_patient}, {"bed_overlap", b.bed_overlap}});
  j["bodies"] = bs;
  Json hs = Json::array();
  for (const HandTruth& h : hands) {
    Json kp = Json::array(), k3 = Json::array();
    for (int i = 0; i < kNumHandKeypoints; ++i) {
      kp.push_back({h.keypoints_px[i].x(), h.keypoints_px[i].y(),
                    h.keypoint_visible[i] ? 2 : (h.keypoint_in_image[i] ? 1 : 0)});
      k3.push_back(Vec3Json(h.keypoints_cam_m[i]));
    }
    hs.push_back({{"instance", h.instance},
                  {"body", h.body},
                  {"role", RoleName(h.role)},
                  {"side", h.side == 0 ? "left" : "right"},
                  {"gesture", GestureName(h.gesture)},
                  {"is_ok", h.is_ok},
                  {"box", BoxToJson(h.box)},
                  {"angle_deg", h.angle_deg},
                  {"assoc_px", Vec2Json(h.assoc_px)},
                  {"visible_fraction", h.visible_fraction},
                  {"mask_pixels", h.mask_pixels},
                  {"hand_size_px", h.hand_size_px},
                  {"keypoints_px", kp},
                  {"keypoints_cam_m", k3},
                  {"tip_gap_mm", h.tip_gap_mm},
                  {"ring_center_px", OptJson(h.ring_center_px)},
                  {"ring_center_scanner_mm", OptJson(h.ring_center_scanner_mm)},
                  {"ring_surface_scanner_mm", OptJson(h.ring_surface_scanner_mm)}});
  }
  j["hands"] = hs;
  return j;
}

SimFrame RenderSimFrame(const SceneSpec& spec, FrameId id, Timestamp t, Rng& sensor_rng, int threads) {
  BuiltScene built = BuildScene(spec);
  const RoomSpec& room = spec.room;
  const PinholeCamera& cam = room.camera;
  const Isometry3d& T_world_cam = room.T_scanner_from_camera;
  const Isometry3d T_cam_world = T_world_cam.inverse();

  RenderOptions ro;
  ro.camera = cam;
  ro.world_from_camera = T_world_cam;
  ro.shadows = true;
  ro.threads = threads;
  // Scenarios and benchmark sets keep one camera for every frame: undistort its rays once per
  // thread (bit-identical to computing them, render.h).
  thread_local std::shared_ptr<const CameraRays> rays;
  if (!rays || !rays->Matches(cam)) rays = std::make_shared<const CameraRays>(cam);
  ro.rays = rays;
  RenderResult rr = Render(built.scene, ro);

  ColorSensorOptions co = room.color_sensor;
  AutoExpose(rr.radiance, co);
  SimFrame out;
  out.frame.id = id;
  out.frame.timestamp = t;
  out.frame.table = room.table;
  out.frame.color = SimulateColorSensor(rr.radiance, co, sensor_rng);
  out.frame.depth = SimulateDepthSensor(rr, room.depth_sensor, sensor_rng);
  out.instance = rr.instance;
  out.depth_true_m = rr.depth_m;

  FrameTruth& tr = out.truth;
  tr.id = id;
  tr.timestamp = t;
  tr.table = room.table;
  tr.lighting = LightingName(room.lighting);
  tr.gloves = GloveName(room.glove);
  tr.coil = CoilName(room.coil);
  tr.camera_height_m = room.camera_height_m;

  // Bed box: the projected table top.
  {
    std::vector<Vec2d> pts;
    const Vec3d& a = built.layout.table_min;
    const Vec3d& b = built.layout.table_max;
    for (int i = 0; i < 8; ++i) {
      Vec3d c((i & 1) ? b.x() : a.x(), (i & 2) ? b.y() : a.y(), (i & 4) ? b.z() : a.z());
      if (auto px = cam.Project(T_cam_world * c)) pts.push_back(*px);
    }
    tr.bed_box = BoundingBox(pts).ClippedTo(cam.width_px, cam.height_px);
  }

  // A joint is visible when no surface lies more than (its finger radius + 8 mm) in front of the
  // joint centre along the pixel's ray: the finger's own surface is allowed, anything else
  // (another finger, the forearm, another hand, a body) occludes it.
  auto visible_at = [&](const Vec2d& px, const Vec3d& p_cam, double radius_m) {
    int x = static_cast<int>(std::lround(px.x())), y = static_cast<int>(std::lround(px.y()));
    if (x < 0 || y < 0 || x >= cam.width_px || y >= cam.height_px) return false;
    float d = rr.depth_m.at<float>(y, x);
    return d <= 0.0f || d >= p_cam.z() - radius_m - 0.008;
  };

  for (const BuiltPerson& bp : built.people) {
    const int body_index = static_cast<int>(tr.bodies.size());
    BodyTruth body;
    body.instance = BodyInstance(bp.person);
    body.role = bp.role;
    std::vector<Vec2d> outline;
    for (const Vec3d& p : bp.build.outline_world)
      if (auto px = cam.Project(T_cam_world * p)) outline.push_back(*px);
    Box2d body_box = BoundingBox(outline);
    std::vector<HandTruth> hands;
    for (int side = 0; side < 2; ++side) {
      const auto& hb = bp.build.hands[side];
      if (!hb) continue;
      HandTruth h;
      h.instance = HandInstance(bp.person, side);
      h.body = body_index;
      h.role = bp.role;
      h.side = side;
      h.gesture = bp.gestures[side];
      h.is_ok = h.gesture == Gesture::kOk;
      h.tip_gap_mm = hb->tip_gap_m * 1000.0;
      std::vector<Vec2d> extent;
      int n_visible = 0;
      bool all_projected = true;
      for (int k = 0; k < kNumHandKeypoints; ++k) {
        Vec3d pc = T_cam_world * hb->keypoints_world[k];
        h.keypoints_cam_m[k] = pc;
        auto px = cam.Project(pc);
        if (!px) {
          all_projected = false;
          continue;
        }
        h.keypoints_px[k] = *px;
        h.keypoint_in_image[k] = cam.Contains(*px);
        h.keypoint_visible[k] = h.keypoint_in_image[k] && visible_at(*px, pc, hb->keypoint_radius_m[k]);
        n_visible += h.keypoint_visible[k];
        // Finger surface margin around each joint (about one finger radius).
        double r_px = cam.fx * 0.009 / pc.z();
        extent.push_back(*px - Vec2d(r_px, r_px));
        extent.push_back(*px + Vec2d(r_px, r_px));
      }
      if (!all_projected) continue;
      h.visible_fraction = n_visible / static_cast<double>(kNumHandKeypoints);
      h.box = BoundingBox(extent).ClippedTo(cam.width_px, cam.height_px);
      if (h.box.area() < 4.0 || n_visible == 0) continue;  // out of view or fully hidden
      for (int y = static_cast<int>(h.box.y0); y < static_cast<int>(std::ceil(h.box.y1)); ++y)
        for (int x = static_cast<int>(h.box.x0); x < static_cast<int>(std::ceil(h.box.x1)); ++x)
          if (x >= 0 && y >= 0 && x < cam.width_px && y < cam.height_px &&
              rr.instance.at<uint16_t>(y, x) == h.instance)
            ++h.mask_pixels;
      h.hand_size_px = std::max(h.box.width(), h.box.height());
      h.angle_deg = HandAngleDeg(h.keypoints_px[kWrist], h.keypoints_px[kMiddleMcp]);
      if (IsRingGesture(h.gesture)) {
        Vec3d ring_world = RingCentre(hb->keypoints_world);
        if (auto px = cam.Project(T_cam_world * ring_world)) {
          h.ring_center_px = *px;
          h.ring_center_scanner_mm = MetresToMm(ring_world);
          Vec3d origin = T_world_cam.translation();
          Vec3d dir = (ring_world - origin).normalized();
          if (auto hit = CastRay(built.scene, origin, dir, h.instance))
            h.ring_surface_scanner_mm = MetresToMm(hit->point);
        }
      }
      body_box = body_box.United(h.box);
      hands.push_back(h);
    }
    body.box = body_box.ClippedTo(cam.width_px, cam.height_px);
    if (body.box.area() < 16.0) continue;  // body entirely out of view: its hands go too
    body.bed_overlap = BedOverlapFraction(body.box, tr.bed_box);
    body.rule_patient = IsPatientBody(body.box, tr.bed_box);
    tr.bodies.push_back(body);
    for (HandTruth& h : hands) {
      h.assoc_px = AssociationVector(h.box, body.box);
      tr.hands.push_back(h);
    }
  }

  // Image-level label: a technician hand shows OK, mostly visible and with its ring in view.
  for (const HandTruth& h : tr.hands) {
    if (h.role == Role::kTechnician && h.is_ok && h.visible_fraction >= 0.5 && h.ring_center_px &&
        cam.Contains(*h.ring_center_px)) {
      tr.okay = true;
      tr.center_px = h.ring_center_px;
      tr.center_scanner_mm = h.ring_center_scanner_mm;
      tr.surface_scanner_mm = h.ring_surface_scanner_mm;
      break;
    }
  }
  return out;
}

}  // namespace gpos::sim
