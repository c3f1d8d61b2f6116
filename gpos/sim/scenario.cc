// gpos/sim/scenario.cc: the scenario catalogue and the hand-timeline player.
#include "gpos/sim/scenario.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "gpos/sim/calibration_views.h"
#include "gpos/sim/room_build.h"

namespace gpos::sim {
namespace {

constexpr double kRest = 1.0, kApproach = 0.8, kWithdraw = 0.8;

double Smooth(double u) {
  u = std::clamp(u, 0.0, 1.0);
  return u * u * (3 - 2 * u);
}

Isometry3d Lerp(const Isometry3d& a, const Isometry3d& b, double u) {
  Eigen::Quaterniond qa(a.linear()), qb(b.linear());
  Isometry3d o = Isometry3d::Identity();
  o.linear() = qa.slerp(u, qb).toRotationMatrix();
  o.translation() = (1 - u) * a.translation() + u * b.translation();
  return o;
}

// The index (person, side) of the OK hand of technician `t`, or side -1.
int OkSide(const SceneSpec& s, int t) {
  if (t < 0 || t >= static_cast<int>(s.technicians.size())) return -1;
  for (int side = 0; side < 2; ++side)
    if (s.technicians[t].hands[side].gesture == Gesture::kOk) return side;
  return -1;
}

// 6 -> "6", 5.25 -> "5.25" (for messages).
std::string FormatSeconds(double s) {
  std::ostringstream o;
  o << s;
  return o.str();
}

// rest -> approach -> hold `hold_s` -> withdraw -> rest, starting at `start_s`.
std::vector<HandKey> ReachAndHold(double start_s, double hold_s, Gesture g, const Isometry3d& wrist) {
  return {{0.0, Gesture::kRelaxed, std::nullopt},
          {start_s, Gesture::kRelaxed, std::nullopt},
          {start_s + kApproach, g, wrist},
          {start_s + kApproach + hold_s, g, wrist},
          {start_s + kApproach + hold_s + kWithdraw, Gesture::kRelaxed, std::nullopt}};
}

// photo_ok: renders the scene with the technician's OK hand held over the coil, crops the hand
// from that frame (the photo, as this camera shot it), lays it flat on the coil under the ring,
// life size and aligned with the image axes (so that the camera sees much what it saw), and sends
// the technician's hand back to rest. The photo's depth is the coil's: a flat hand.
Status PlacePhotoOfOk(SceneSpec& s, Rng& rng) {
  const int side = OkSide(s, 0);
  if (side < 0) return InternalError("scenario photo_ok: no OK hand was sampled");
  Rng shot_rng = rng.Fork(0x9070);
  const SimFrame shot = RenderSimFrame(s, 0, Timestamp{}, shot_rng, 1);
  const HandTruth* ok = nullptr;
  for (const HandTruth& h : shot.truth.hands)
    if (h.is_ok && h.role == Role::kTechnician && h.ring_center_px && h.ring_surface_scanner_mm) {
      ok = &h;
      break;
    }
  if (!ok) return FailedPreconditionError("scenario photo_ok: the OK hand is not in view (try another seed)");
  const cv::Mat& img = shot.frame.color;
  const int side_px = std::clamp(static_cast<int>(std::lround(1.6 * ok->hand_size_px)), 48, std::min(img.cols, img.rows));
  const int x0 = std::clamp(static_cast<int>(std::lround(ok->ring_center_px->x())) - side_px / 2, 0, img.cols - side_px);
  const int y0 = std::clamp(static_cast<int>(std::lround(ok->ring_center_px->y())) - side_px / 2, 0, img.rows - side_px);
  const cv::Mat photo = img(cv::Rect(x0, y0, side_px, side_px)).clone();
  const Isometry3d T_cam_world = s.room.T_scanner_from_camera.inverse();
  const Vec3d ring_cam = T_cam_world * MmToMetres(*ok->ring_center_scanner_mm);
  const double m_per_px = ring_cam.z() / s.room.camera.fx;
  GPOS_ASSIGN_OR_RETURN(std::shared_ptr<const ImageTexture> tex,
                        MakePanelTexture(photo, side_px * m_per_px, side_px * m_per_px, 0.0, 0.02f, 0.85f));
  // Axes: the image's x and y laid on the horizontal plane; z = x × y points down (the printed
  // face, -z, looks up at the camera).
  const Vec3d up(0, 1, 0);
  const Eigen::Matrix3d R_wc = s.room.T_scanner_from_camera.linear();
  Vec3d ax = R_wc.col(0) - R_wc.col(0).dot(up) * up;
  ax.normalize();
  Vec3d ay = R_wc.col(1) - R_wc.col(1).dot(up) * up;
  ay = (ay - ay.dot(ax) * ax).normalized();
  Eigen::Matrix3d R;
  R.col(0) = ax;
  R.col(1) = ay;
  R.col(2) = ax.cross(ay);
  // The ring's pixel in the photo lies on the coil surface under the ring, 1 cm above it.
  const Vec3d on_coil = MmToMetres(*ok->ring_surface_scanner_mm) + 0.01 * up;
  const double ur = (ok->ring_center_px->x() - x0) * m_per_px, vr = (ok->ring_center_px->y() - y0) * m_per_px;
  const Isometry3d world_from_panel = MakeIsometry(R, on_coil - ur * ax - vr * ay);
  TablePanel panel;
  panel.image = tex;
  panel.table_from_panel = WorldFromTable(s.room.table).inverse() * world_from_panel;
  panel.thickness_m = 0.002;
  s.room.panel = panel;
  HandSpec& h = s.technicians[0].hands[side];
  h.gesture = Gesture::kRelaxed;
  h.wrist_target.reset();
  h.pose = MakeGesturePose(Gesture::kRelaxed, h.shape, rng, 0.5);
  return OkStatus();
}

}  // namespace

const std::vector<ScenarioInfo>& ScenarioCatalog() {
  static const std::vector<ScenarioInfo> kCatalog = {
      {"ok_hold", "a technician holds OK over the coil centre for 4.0 s, then withdraws", 1, "move", false},
      {"ok_short", "a technician holds OK for 2.0 s and withdraws before the 3 s confirmation", 0, "cancel",
       false},
      {"patient_ok", "the patient raises an OK sign over the chest for 4 s; a technician stands by", 0, "none",
       true},
      {"coil_adjust",
       "a technician adjusts the coil and shows other signs (holding, peace, like, almost-OK, pinch, three)", 0,
       "none", false},
      {"two_technicians", "two technicians; one holds OK over the coil for 4.0 s, the other works", 1, "move",
       false},
      {"two_ok", "two technicians hold OK at the same time for 4 s (one operator only)", 0, "refuse", false},
      {"almost_ok", "a technician holds an almost-OK (ring open by 8-25 mm) over the coil for 4 s", 0, "none",
       false},
      {"partial_occlusion",
       "a technician holds OK for 5.5 s; the other technician's hand passes over it for 0.6 s after 1.2 s "
       "(confirmation restarts, then completes)",
       1, "move", false},
      {"dark_room", "ok_hold in a dark room (sensor gain, noise)", 1, "move", false},
      {"bore_reach",
       "a technician holds OK over the coil for 9 s (hold-to-run); 1.3 s into the table motion the other "
       "technician reaches into the bore entry beside the table for 1.5 s (the table must stop: SAFETY 15)",
       1, "stop", false},
      {"photo_ok",
       "a printed photo of a technician's OK hand (shot by this camera) lies on the coil; the technician stands "
       "by (a flat hand: SAFETY 8)",
       0, "refuse", false},
      {"idle", "no technician in view for 10 s; the patient lies still (duty-cycle reference)", 0, "none", false},
  };
  return kCatalog;
}

StatusOr<ScenarioInfo> FindScenario(const std::string& name) {
  std::string names;
  for (const ScenarioInfo& s : ScenarioCatalog()) {
    if (s.name == name) return s;
    names += (names.empty() ? "" : ", ") + s.name;
  }
  return NotFoundError("unknown scenario \"" + name + "\" (known: " + names + "; see 'gpos simulate scenario --list')");
}

StatusOr<ScenarioPlayer> ScenarioPlayer::Create(const std::string& name, uint64_t seed, const DomainOptions& domain_in,
                                               const ScenarioOptions& options) {
  GPOS_ASSIGN_OR_RETURN(ScenarioInfo info, FindScenario(name));
  DomainOptions domain = domain_in;
  if (name == "dark_room") domain.lighting = "dark";
  GPOS_RETURN_IF_ERROR(domain.Validate());
  ScenarioPlayer p;
  p.info_ = info;
  p.options_ = options;
  p.seed_ = seed;
  Rng rng(seed ^ 0x5CE7A410ULL);

  SceneIntent intent;
  intent.technicians = 1;
  if (name == "ok_hold" || name == "ok_short" || name == "dark_room" || name == "almost_ok" || name == "photo_ok") {
    intent.technician_ok = true;
  } else if (name == "patient_ok") {
    intent.patient_ok = true;
    intent.technician_gesture = Gesture::kRelaxed;
  } else if (name == "coil_adjust") {
    intent.technician_gesture = Gesture::kHolding;
  } else if (name == "two_technicians" || name == "partial_occlusion" || name == "bore_reach") {
    intent.technicians = 2;
    intent.technician_ok = true;
  } else if (name == "two_ok") {
    intent.technicians = 2;
    intent.technician_ok = true;
    intent.second_ok = true;
  } else if (name == "idle") {
    intent.technicians = 0;
  }
  p.base_ = SampleScene(domain, intent, rng);
  SceneSpec& s = p.base_;
  // Animated hands start at rest: find their resting wrist poses.
  auto add_track = [&](int person, int side, std::vector<HandKey> keys) {
    HandTrack tr;
    tr.person = person;
    tr.side = side;
    tr.keys = std::move(keys);
    tr.tremor_mm = rng.Uniform(0.8, 2.0);
    p.tracks_.push_back(tr);
  };
  double hold_start = kRest + kApproach;
  if (name == "photo_ok") {
    if (options.hold_s > 0)
      return InvalidArgumentError("scenario photo_ok: the photo lies on the coil for the whole run; it has no "
                                  "hold to lengthen (hold=" + FormatSeconds(options.hold_s) + ")");
    GPOS_RETURN_IF_ERROR(PlacePhotoOfOk(s, rng));
    p.duration_s_ = 8.0;
  } else if (intent.technician_ok) {
    int side = OkSide(s, 0);
    GPOS_RET_CHECK(side >= 0) << "scenario " << name << ": no OK hand was sampled";
    Isometry3d wrist = *s.technicians[0].hands[side].wrist_target;
    double hold = 4.0;
    if (name == "ok_short") hold = 2.0;
    if (name == "partial_occlusion") hold = 5.5;
    if (name == "bore_reach") hold = 9.0;
    if (options.hold_s > 0) hold = options.hold_s;
    Gesture g = Gesture::kOk;
    if (name == "almost_ok") {
      g = Gesture::kAlmostOk;
      // The scene sampled an OK hand here: draw the almost-OK pose too (relabelling alone left a
      // closed ring on screen). Its own stream, so the rest of the scenario is unchanged.
      HandSpec& h = s.technicians[0].hands[side];
      h.gesture = g;
      Rng pose_rng = Rng(seed).Fork(0xA1);
      h.pose = MakeGesturePose(g, h.shape, pose_rng, 1.0);
    }
    add_track(0, side, ReachAndHold(kRest, hold, g, wrist));
    p.duration_s_ = kRest + kApproach + hold + kWithdraw + kRest;
    if (g == Gesture::kOk) {
      p.ok_hold_ = std::make_pair(hold_start, hold_start + hold);
      HandPose pose = s.technicians[0].hands[side].pose;
      HandBuild hb = BuildHand(s.technicians[0].hands[side].shape, pose, wrist, HandMaterials{}, 0);
      p.target_mm_ = MetresToMm(RingCentre(hb.keypoints_world));
    }
    if (intent.second_ok) {
      int side1 = OkSide(s, 1);
      GPOS_RET_CHECK(side1 >= 0) << "scenario two_ok: no second OK hand was sampled";
      add_track(1, side1, ReachAndHold(kRest + 0.2, hold, Gesture::kOk, *s.technicians[1].hands[side1].wrist_target));
    }
    if (name == "partial_occlusion" && s.technicians.size() >= 2) {
      // The other technician's hand passes 12 cm above the OK ring, palm down, flat.
      int occ_side = 1;
      HandSpec& h = s.technicians[1].hands[occ_side];
      h.gesture = Gesture::kStop;
      h.pose = MakeGesturePose(Gesture::kStop, h.shape, rng, 0.5);
      Vec3d ring = MmToMetres(*p.target_mm_);
      Vec3d over = ring + Vec3d(0, 0.12, 0);
      Vec3d fingers = Vec3d(-(s.technicians[1].feet.x() > 0 ? 1.0 : -1.0), 0, 0);
      Eigen::Matrix3d R;
      R.col(1) = fingers;
      R.col(2) = Vec3d(0, -1, 0);
      R.col(0) = R.col(1).cross(R.col(2));
      // Wrist 8 cm back from the palm centre so the palm covers the ring.
      Isometry3d W = MakeIsometry(R, over - fingers * 0.08);
      double t0 = hold_start + 1.2;
      add_track(1, occ_side,
                {{0.0, Gesture::kRelaxed, std::nullopt},
                 {t0 - 0.5, Gesture::kRelaxed, std::nullopt},
                 {t0, Gesture::kStop, W},
                 {t0 + 0.6, Gesture::kStop, W},
                 {t0 + 1.1, Gesture::kRelaxed, std::nullopt}});
    }
    if (name == "bore_reach" && s.technicians.size() >= 2) {
      // The other technician steps to the gantry and reaches, palm open, into the space in front of
      // the bore face beside the table, 1.3 s after the motion starts (the motion starts ~1.0 s
      // after the 3 s confirmation; SAFETY 15's bore-entry zone).
      PersonSpec& t1 = s.technicians[1];
      const double side = t1.feet.x() >= 0 ? 1.0 : -1.0;
      const RoomLayout L = ComputeLayout(s);
      const double face = s.room.gantry_face_z_m;
      // Beside the table top, at the gantry's rim: where a hand is caught between the table and the
      // gantry.
      const Vec3d reach(side * (0.5 * s.room.table_width_m + rng.Uniform(0.08, 0.15)),
                        L.table_max.y() + rng.Uniform(0.05, 0.20), face - rng.Uniform(0.06, 0.14));
      t1.feet = Vec3d(side * rng.Uniform(0.70, 0.80), t1.feet.y(), face - rng.Uniform(0.30, 0.40));
      const Vec3d dir = reach - t1.feet;
      t1.yaw_rad = std::atan2(dir.x(), dir.z());
      const int reach_side = 1;
      HandSpec& h = t1.hands[reach_side];
      h.gesture = Gesture::kRelaxed;
      const HandPose palm = MakeGesturePose(Gesture::kPalm, h.shape, rng, 0.5);
      const Isometry3d W = OkWristPose(h.shape, palm, reach, s.room.T_scanner_from_camera.translation(),
                                       std::atan2(-side, 0.3), rng.Normal(0, 0.2));
      const double t0 = hold_start + 3.0 + 1.0 + 1.3;  // confirmation, warning, 1.3 s of motion
      add_track(1, reach_side,
                {{0.0, Gesture::kRelaxed, std::nullopt},
                 {t0 - 0.8, Gesture::kRelaxed, std::nullopt},
                 {t0, Gesture::kPalm, W},
                 {t0 + 1.5, Gesture::kPalm, W},
                 {t0 + 2.3, Gesture::kRelaxed, std::nullopt}});
    }
  } else if (options.hold_s > 0) {
    return InvalidArgumentError("scenario " + name + ": has no technician OK hold to lengthen (hold=" +
                                FormatSeconds(options.hold_s) + ")");
  }
  if (name == "patient_ok") {
    int side = s.patient.hands[0].gesture == Gesture::kOk ? 0 : 1;
    Isometry3d wrist = PatientOkWrist(s, side);
    add_track(-1, side, ReachAndHold(kRest, 4.0, Gesture::kOk, wrist));
    p.duration_s_ = kRest + kApproach + 4.0 + kWithdraw + kRest;
  } else if (name == "coil_adjust") {
    int side = 1;
    HandSpec& h = s.technicians[0].hands[side];
    RoomLayout L = ComputeLayout(s);
    double yaw = std::atan2(-(s.technicians[0].feet.x() > 0 ? 1.0 : -1.0), 0.0);
    std::vector<HandKey> keys = {{0.0, Gesture::kRelaxed, std::nullopt}, {kRest, Gesture::kRelaxed, std::nullopt}};
    const Gesture seq[] = {Gesture::kHolding, Gesture::kPeace, Gesture::kLike, Gesture::kAlmostOk,
                           Gesture::kPinchCurled, Gesture::kThree, Gesture::kPalm};
    double t = kRest + kApproach;
    for (Gesture g : seq) {
      Vec3d at = L.coil_centre_world + Vec3d(rng.Normal(0, 0.03), rng.Uniform(0.04, 0.2), rng.Normal(0, 0.05));
      HandPose pose = MakeGesturePose(g, h.shape, rng, 1.0);
      Isometry3d W = OkWristPose(h.shape, pose, at, s.room.T_scanner_from_camera.translation(),
                                 yaw + rng.Normal(0, 0.3), rng.Normal(0, 0.3));
      keys.push_back({t, g, W});
      keys.push_back({t + 1.2, g, W});
      t += 1.6;
    }
    keys.push_back({t + kWithdraw, Gesture::kRelaxed, std::nullopt});
    add_track(0, side, keys);
    p.duration_s_ = t + kWithdraw + kRest;
  } else if (name == "idle") {
    p.duration_s_ = 10.0;
  }
  // Resting wrist poses for the animated hands (nullopt keys interpolate from/to these).
  {
    SceneSpec rest = s;
    for (const HandTrack& tr : p.tracks_) {
      PersonSpec& person = tr.person < 0 ? rest.patient : rest.technicians[tr.person];
      person.hands[tr.side].wrist_target.reset();
      person.hands[tr.side].gesture = Gesture::kRelaxed;
    }
    BuiltScene built = BuildScene(rest);
    for (const HandTrack& tr : p.tracks_) {
      const BuiltPerson& bp = built.people[tr.person < 0 ? 0 : tr.person + 1];
      const auto& hb = bp.build.hands[tr.side];
      p.rest_.push_back(hb ? hb->world_from_wrist : Isometry3d::Identity());
    }
  }
  return p;
}

SceneSpec ScenarioPlayer::SpecAt(double t_s, const TableState& table) const {
  SceneSpec s = base_;
  s.room.table = table;
  for (size_t i = 0; i < tracks_.size(); ++i) {
    const HandTrack& tr = tracks_[i];
    PersonSpec& person = tr.person < 0 ? s.patient : s.technicians[tr.person];
    HandSpec& hand = person.hands[tr.side];
    // Find the segment.
    const auto& k = tr.keys;
    size_t j = 0;
    while (j + 1 < k.size() && k[j + 1].t_s <= t_s) ++j;
    const HandKey& a = k[j];
    const HandKey& b = (j + 1 < k.size()) ? k[j + 1] : k[j];
    double u = (b.t_s > a.t_s) ? Smooth((t_s - a.t_s) / (b.t_s - a.t_s)) : 1.0;
    if (j + 1 >= k.size()) u = 1.0;
    // Pose: blend the two gestures' poses (each drawn once per track with a fixed stream).
    auto pose_of = [&](Gesture g) {
      Rng r = Rng(seed_).Fork(1000 * (i + 1) + static_cast<int>(g));
      return g == hand.gesture ? hand.pose : MakeGesturePose(g, hand.shape, r, 1.0);
    };
    HandPose pa = pose_of(a.gesture), pb = pose_of(b.gesture);
    hand.pose = (a.gesture == b.gesture) ? pa : BlendPoses(pa, pb, u);
    if (a.gesture == b.gesture || u >= 1.0) {
      hand.gesture = (u >= 1.0) ? b.gesture : a.gesture;
    } else {
      // In-between poses are never labelled OK.
      Gesture other = a.gesture == Gesture::kOk ? b.gesture : (b.gesture == Gesture::kOk ? a.gesture : (u < 0.5 ? a.gesture : b.gesture));
      hand.gesture = other;
    }
    // Wrist: interpolate between key wrists (rest where a key has none).
    if (!a.wrist && !b.wrist) {
      hand.wrist_target.reset();
    } else {
      Isometry3d wa = a.wrist ? *a.wrist : rest_[i];
      Isometry3d wb = b.wrist ? *b.wrist : rest_[i];
      Isometry3d w = Lerp(wa, wb, u);
      // Tremor: 4-9 Hz physiological tremor plus a slow sway, amplitude tremor_mm.
      Rng r = Rng(seed_).Fork(77 + i);
      Vec3d d = Vec3d::Zero();
      for (int c = 0; c < 3; ++c) {
        double f1 = r.Uniform(4.0, 9.0), f2 = r.Uniform(0.3, 0.8), ph1 = r.Uniform(0, 6.3), ph2 = r.Uniform(0, 6.3);
        d[c] = 0.6 * std::sin(2 * M_PI * f1 * t_s + ph1) + 0.8 * std::sin(2 * M_PI * f2 * t_s + ph2);
      }
      w.translation() += d * tr.tremor_mm * 1e-3;
      hand.wrist_target = w;
    }
  }
  return s;
}

SimFrame ScenarioPlayer::Render(int frame, const TableState& table, int threads) const {
  double t = frame / fps_;
  SceneSpec s = SpecAt(t, table);
  if (t >= options_.camera_motion_at_s && !options_.camera_motion.matrix().isIdentity())
    s.room.T_scanner_from_camera = options_.camera_motion * s.room.T_scanner_from_camera;
  Rng sensor = Rng(seed_).Fork(0xF00D0000ULL + static_cast<uint64_t>(frame));
  return RenderSimFrame(s, frame, TimeOf(frame), sensor, threads);
}

Json ScenarioPlayer::Describe() const {
  Json j;
  j["scenario"] = info_.name;
  j["description"] = info_.description;
  j["seed"] = seed_;
  j["fps"] = fps_;
  j["duration_s"] = duration_s_;
  j["frame_count"] = frame_count();
  j["expected_motions"] = info_.expected_motions;
  j["expected_outcome"] = info_.expected_outcome;
  j["patient_originated"] = info_.patient_originated;
  j["lighting"] = LightingName(base_.room.lighting);
  j["gloves"] = GloveName(base_.room.glove);
  j["coil"] = CoilName(base_.room.coil);
  j["technicians"] = base_.technicians.size();
  j["initial_table"] = {{"position_mm", base_.room.table.position_mm}, {"height_mm", base_.room.table.height_mm}};
  if (ok_hold_) j["ok_hold_s"] = {ok_hold_->first, ok_hold_->second};
  else j["ok_hold_s"] = nullptr;
  if (target_mm_) j["target_scanner_mm"] = {target_mm_->x(), target_mm_->y(), target_mm_->z()};
  else j["target_scanner_mm"] = nullptr;
  return j;
}

StatusOr<ScenarioPlayer> CreateFirstPlayable(const std::string& name, uint64_t seed, const DomainOptions& domain,
                                             const ScenarioOptions& options, int max_tries, uint64_t seed_stride,
                                             std::vector<SkippedSeed>* skipped) {
  if (max_tries < 1) return InvalidArgumentError("scenario " + name + ": max_tries must be >= 1");
  if (seed_stride == 0 && max_tries > 1) return InvalidArgumentError("scenario " + name + ": seed_stride must be > 0");
  Status last;
  for (int k = 0; k < max_tries; ++k) {
    const uint64_t s = seed + static_cast<uint64_t>(k) * seed_stride;
    StatusOr<ScenarioPlayer> p = ScenarioPlayer::Create(name, s, domain, options);
    if (p.ok() || p.status().code() != StatusCode::kFailedPrecondition) return p;
    last = p.status();
    if (skipped) skipped->push_back({s, last.message()});
  }
  return FailedPreconditionError("scenario " + name + ": no playable scene in " + std::to_string(max_tries) +
                                 " seeds from " + std::to_string(seed) + " (last: " + last.message() + ")");
}

}  // namespace gpos::sim
