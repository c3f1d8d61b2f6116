// gpos/pipeline/pipeline.cc: see the header.
#include "gpos/pipeline/pipeline.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

#include "gpos/core/hand.h"
#include "gpos/pipeline/target_geometry.h"
#include "gpos/stages/detector/hand_detector.h"

namespace gpos::pipeline {

namespace {

using Clock = std::chrono::steady_clock;
double Ms(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

Json Vec(const Vec2d& v) { return Json{v.x(), v.y()}; }
Json Vec(const Vec3d& v) { return Json{v.x(), v.y(), v.z()}; }
Json OptVec(const std::optional<Vec3d>& v) { return v ? Vec(*v) : Json(nullptr); }

double RingRadiusPx(const HandKeypoints2d& kp, const Vec2d& centre) {
  double sum = 0;
  for (int k : RingLoopKeypoints()) sum += (kp[k] - centre).norm();
  return sum / static_cast<double>(RingLoopKeypoints().size());
}

// The training crops' box and angle (sim/twin.cc) from estimated keypoints: their bounding box
// padded by a finger's radius (9 mm at the hand's depth: the median depth reading at the keypoints,
// MedianDepthAt, else 6 % of the box's side), clipped to the image; the wrist -> middle-MCP angle.
struct RefinedCrop {
  Box2d box;
  double angle_deg = 0;
};
RefinedCrop RefinedCropFromKeypoints(const HandKeypoints2d& kp, const Frame& frame,
                                     const std::optional<PinholeCamera>& camera) {
  RefinedCrop rc;
  const std::vector<Vec2d> pts(kp.begin(), kp.end());
  const Box2d b = BoundingBox(pts);
  double pad = 0.06 * std::max(b.width(), b.height());
  if (camera) {
    if (const std::optional<double> z = MedianDepthAt(frame.depth, pts, 0, 5)) pad = camera->fx * 9.0 / *z;
  }
  rc.box = Box2d{b.x0 - pad, b.y0 - pad, b.x1 + pad, b.y1 + pad}.ClippedTo(frame.color.cols, frame.color.rows);
  rc.angle_deg = HandAngleDeg(kp[kWrist], kp[kMiddleMcp]);
  return rc;
}

}  // namespace

std::string DualKeypointsName(PipelineOptions::DualKeypoints k) {
  switch (k) {
    case PipelineOptions::DualKeypoints::kDetector: return "detector";
    case PipelineOptions::DualKeypoints::kMean: return "mean";
    case PipelineOptions::DualKeypoints::kRefined: break;
  }
  return "refined";
}

StatusOr<PipelineOptions::DualKeypoints> ParseDualKeypoints(const std::string& name) {
  for (auto k : {PipelineOptions::DualKeypoints::kRefined, PipelineOptions::DualKeypoints::kDetector,
                 PipelineOptions::DualKeypoints::kMean})
    if (DualKeypointsName(k) == name) return k;
  return InvalidArgumentError("dual_keypoints: \"" + name + "\" is not one of refined, detector, mean");
}

void KeepContinuingWeakHands(const std::vector<Track>& tracks, const PipelineOptions& o,
                             std::vector<detector::Detection>* dets) {
  std::vector<detector::Detection>& d = *dets;
  std::vector<bool> keep(d.size(), true);
  std::vector<int> weak;
  for (size_t i = 0; i < d.size(); ++i)
    if (d[i].weak) {
      keep[i] = false;
      if (d[i].category == 1 && !d[i].is_patient) weak.push_back(static_cast<int>(i));
    }
  for (const Track& t : tracks) {
    if (t.is_patient || t.hits < o.tracker.established_hits || t.consecutive_misses > o.continue_max_missed)
      continue;
    bool served = false;  // a hand above the threshold is there: the tracker gives it that one
    for (const detector::Detection& s : d)
      if (s.category == 1 && !s.weak && IoU(s.box, t.box) >= o.continue_min_iou) served = true;
    if (served) continue;
    int best = -1;  // detections are best first: the first that fits is the best
    for (int i : weak)
      if (!keep[i] && IoU(d[i].box, t.box) >= o.continue_min_iou) {
        best = i;
        break;
      }
    if (best >= 0) keep[best] = true;
  }
  // Erase the others; body_index (hand -> body) follows the bodies' new places.
  std::vector<int> new_index(d.size(), -1);
  std::vector<detector::Detection> out;
  for (size_t i = 0; i < d.size(); ++i)
    if (keep[i]) {
      new_index[i] = static_cast<int>(out.size());
      out.push_back(d[i]);
    }
  for (detector::Detection& x : out)
    if (x.body_index >= 0) x.body_index = new_index[x.body_index];
  d = std::move(out);
}

std::vector<bool> DuplicateHands(const std::vector<HandKeypoints2d>& best_first, double min_iou) {
  std::vector<bool> dup(best_first.size(), false);
  std::vector<Box2d> kept;
  for (size_t n = 0; n < best_first.size(); ++n) {
    const Box2d b = BoundingBox(std::vector<Vec2d>(best_first[n].begin(), best_first[n].end()));
    for (const Box2d& k : kept) dup[n] = dup[n] || IoU(b, k) >= min_iou;
    if (!dup[n]) kept.push_back(b);
  }
  return dup;
}

Status PipelineOptions::Validate() const {
  if (threads < 0)
    return InvalidArgumentError("pipeline: threads must be >= 0, got " + std::to_string(threads));
  if (!(detector_threshold > 0 && detector_threshold < 1))
    return InvalidArgumentError("pipeline: detector threshold must be in (0, 1), got " +
                                std::to_string(detector_threshold));
  if (!(hand_margin_mm >= 0 && hand_margin_mm < 200) || !(widen_fraction > 0 && widen_fraction <= 3))
    return InvalidArgumentError("pipeline: need 0 <= hand margin < 200 mm and 0 < widen fraction <= 3");
  if (!(ok_threshold == 0 || (ok_threshold > 0 && ok_threshold < 1)))
    return InvalidArgumentError("pipeline: OK threshold must be in (0, 1) (or 0: the models'), got " +
                                std::to_string(ok_threshold));
  if (max_hands < 1)
    return InvalidArgumentError("pipeline: max hands must be >= 1, got " +
                                std::to_string(max_hands));
  if (max_patient_hands < 0)
    return InvalidArgumentError("pipeline: max patient hands must be >= 0 (0: off), got " +
                                std::to_string(max_patient_hands));
  if (!(continue_threshold == 0 || (continue_threshold > 0 && continue_threshold < detector_threshold)))
    return InvalidArgumentError("pipeline: continue threshold must be 0 (off) or in (0, detector threshold = " +
                                std::to_string(detector_threshold) + "), got " +
                                std::to_string(continue_threshold));
  if (!(continue_min_iou > 0 && continue_min_iou < 1))
    return InvalidArgumentError("pipeline: continue min IoU must be in (0, 1), got " +
                                std::to_string(continue_min_iou));
  if (continue_max_missed < 0)
    return InvalidArgumentError("pipeline: continue max missed must be >= 0, got " +
                                std::to_string(continue_max_missed));
  if (!(dedup_min_iou >= 0 && dedup_min_iou < 1))
    return InvalidArgumentError("pipeline: dedup min IoU must be in [0, 1) (0: off), got " +
                                std::to_string(dedup_min_iou));
  if (!(held_min_ok > 0 && held_min_ok < 1))
    return InvalidArgumentError("pipeline: held min OK must be in (0, 1), got " + std::to_string(held_min_ok));
  if (held_max_low < 1)
    return InvalidArgumentError("pipeline: held max low must be >= 1, got " + std::to_string(held_max_low));
  if (!(held_max_drift > 0 && held_max_drift <= 2))
    return InvalidArgumentError("pipeline: held max drift must be in (0, 2] crop sides, got " +
                                std::to_string(held_max_drift));
  if (!(refine_min_iou >= 0 && refine_min_iou < 1))
    return InvalidArgumentError("pipeline: refine min IoU must be in [0, 1), got " + std::to_string(refine_min_iou));
  GPOS_RETURN_IF_ERROR(depth.Validate().WithContext("pipeline: depth reading"));
  GPOS_RETURN_IF_ERROR(tracker.Validate().WithContext("pipeline: tracker"));
  if (fallback_plane_y_mm && !std::isfinite(*fallback_plane_y_mm))
    return InvalidArgumentError("pipeline: fallback plane height must be finite");
  return OkStatus();
}

Json FrameResult::ToJson() const {
  Json hands_json = Json::array();
  for (const HandResult& h : hands) {
    Json j{{"track_id", h.track_id},
           {"body_index", h.det.body_index},  // "index" in bodies_and_bed
           {"score", h.det.score},
           {"box", BoxToJson(h.det.box)},
           {"angle_deg", h.det.angle_deg},
           {"assoc_px", Vec(h.det.assoc_px)},
           {"patient", h.det.is_patient},
           {"technician", h.technician},
           {"estimated", h.estimated}};
    if (h.det.weak) j["weak"] = true;  // under the detector threshold, continuing its track
    if (h.held_crop) j["held_crop"] = true;  // no detection: the held track's crop (held_crops)
    if (h.estimated) {
      j["crop_refined"] = h.crop_refined;
      j["crop_tracked"] = h.crop_tracked;
      j["keypoints_crop"] = h.keypoints_crop;
      if (h.crop_refined || h.crop_tracked) {
        j["crop_box"] = BoxToJson(h.crop_box);
        j["crop_angle_deg"] = h.crop_angle_deg;
      }
      j["ok_score"] = h.est.ok_prob;
      j["ok_score_either"] = h.ok_score_either();
      if (std::isfinite(h.ok_score_detector_crop)) j["ok_score_detector_crop"] = h.ok_score_detector_crop;
      if (std::isfinite(h.ok_score_refined_crop)) j["ok_score_refined_crop"] = h.ok_score_refined_crop;
      // Thumb tip to index tip in the 3D pose, mm (the ring's closure; diagnostics, no rule uses it).
      j["thumb_index_tip_mm"] = (h.est.pose_aligned_mm[kThumbTip] - h.est.pose_aligned_mm[kIndexTip]).norm();
      j["ok"] = h.ok;
      j["hagrid_class"] = h.est.hagrid_class;
      j["hagrid_ok_prob"] = h.est.hagrid_prob[6];  // HaGRID class 6 is "ok" (data/hagrid.h)
      j["ring_px"] = Vec(h.ring_px);
      j["ring_px_smoothed"] = Vec(h.ring_px_smoothed);
      Json kp = Json::array();
      for (const Vec2d& p : h.est.keypoints_frame_px)
        kp.push_back(Json{std::round(p.x() * 10) / 10, std::round(p.y() * 10) / 10});
      j["keypoints_px"] = kp;
      j["depth"] = Json{{"valid", h.depth.valid},
                        {"depth_mm", h.depth.depth_mm},
                        {"spread_mm", h.depth.spread_mm},
                        {"valid_fraction", h.depth.valid_fraction},
                        {"widened", h.depth_widened},
                        {"n_used", h.depth.n_used},
                        {"reason", h.depth.reason}};
      j["hand_height_mm"] = h.hand_height_mm ? Json(*h.hand_height_mm) : Json(nullptr);
      j["target_scanner_mm"] = OptVec(h.target_scanner_mm);
      j["target_scanner_mm_smoothed"] = OptVec(h.target_scanner_mm_smoothed);
      j["target_source"] = h.target_source;
      j["no_target_reason"] = h.no_target_reason;
    }
    hands_json.push_back(j);
  }
  Json others = Json::array();  // bodies and the bed
  for (size_t i = 0; i < detections.size(); ++i) {
    const detector::Detection& d = detections[i];
    if (d.category == 1) continue;
    others.push_back(Json{{"index", i},
                          {"category", d.category == 2 ? "body" : "bed"},
                          {"score", d.score},
                          {"box", BoxToJson(d.box)},
                          {"patient", d.is_patient}});
  }
  Json stages = Json::object();
  for (const auto& [k, v] : stage_ms) stages[k] = std::round(v * 1000) / 1000;
  return Json{{"frame", frame_id},
              {"t_s", timestamp.seconds()},
              {"detector_ran", detector_ran},
              {"n_detections", detections.size()},
              {"n_technician", n_technician},
              {"n_patient", n_patient},
              {"duplicate_hands", duplicate_hands},
              {"refined_pass_skipped", refined_pass_skipped},
              {"best_hand", best_hand},
              {"max_ok_score", max_ok_score},
              {"hands", hands_json},
              {"bodies_and_bed", others},
              {"stage_ms", stages}};
}

struct Pipeline::Impl {
  PipelineOptions o;
  ModelSet models;
  std::unique_ptr<detector::HandDetector> detector;
  std::unique_ptr<hands::HandModels> hand_models;
  std::optional<PinholeCamera> camera;
  std::optional<TargetGeometry> geometry;  // nullopt without T_scanner_camera
  std::optional<HandTracker> tracker;
  // track_crops: the hands estimated in the last processed frame (detector box, keypoint crop).
  struct PrevCrop {
    Box2d det_box;
    RefinedCrop crop;
  };
  std::vector<PrevCrop> prev_crops;
  // held_crops: the held track, its crop from the keypoints of the last frame it was estimated,
  // and that crop where the hold began (the first one).
  std::optional<int64_t> held_track;
  std::optional<RefinedCrop> held_crop;
  std::optional<Box2d> held_anchor;
  int held_low = 0;  // the held track's estimates in a row under held_min_ok

  void Localize(const Frame& frame, HandResult* h) const;
};

// Depth through the ring -> camera frame -> scanner frame, or the flagged fallback, or no target
// with its reason.
void Pipeline::Impl::Localize(const Frame& frame, HandResult* h) const {
  // The hand's own depth on its thumb / index ring keypoints: the fingers are left out of the
  // surface reading, and a real hand is above the surface seen through its ring, a photo or a hand
  // lying flat is not (SAFETY.md rules 7-8).
  if (frame.has_depth()) {
    std::vector<Vec2d> ring_pts;
    for (int k : RingLoopKeypoints()) ring_pts.push_back(h->est.keypoints_frame_px[k]);
    h->hand_depth_mm = MedianDepthAt(frame.depth, ring_pts, 1);
  }
  DepthReadingOptions dopt = o.depth;
  dopt.radius_px = RingDepthRadiusPx(h->ring_radius_px);
  if (h->hand_depth_mm) dopt.exclude_nearer_than_mm = *h->hand_depth_mm + o.hand_margin_mm;
  h->depth = ReadDepthAt(frame.depth, h->ring_px, dopt);
  if (!h->depth.valid && h->hand_depth_mm && frame.has_depth()) {
    DepthReadingOptions wide = dopt;
    wide.radius_px = std::clamp(o.widen_fraction * h->ring_radius_px, 4.0, 20.0);
    // Most of the wide disc is fingers and the holes along their edges: a few agreeing surface
    // readings (min_pixels, spread, MAD) are enough there.
    wide.min_valid_fraction = std::min(dopt.min_valid_fraction, 0.1);
    DepthReading w = ReadDepthAt(frame.depth, h->ring_px, wide);
    if (w.valid) {
      h->depth = w;
      h->depth_widened = true;
    }
  }
  if (h->depth.valid && h->hand_depth_mm) h->hand_height_mm = h->depth.depth_mm - *h->hand_depth_mm;
  if (!geometry) {
    h->no_target_reason = "no calibration (T_scanner_camera unknown)";
    return;
  }
  if (!camera->Contains(h->ring_px)) {
    h->no_target_reason = "ring centre outside the image";
    return;
  }
  const std::optional<TargetPoint> t =
      geometry->Locate(h->ring_px, h->depth, o.fallback_plane_y_mm);
  if (!h->depth.valid) h->no_target_reason = "depth through the ring: " + h->depth.reason;
  if (!t) {
    if (h->depth.valid)
      h->no_target_reason = "the ring's ray does not give a point in front of the camera";
    return;
  }
  h->target_scanner_mm = t->p_scanner_mm;
  h->target_camera_mm =
      MetresToMm(geometry->T_scanner_from_camera().inverse() * MmToMetres(t->p_scanner_mm));
  h->target_source = TargetSourceName(t->source);
  if (t->source != TargetSource::kDepth)
    h->no_target_reason += " (flagged fallback: " + t->note + ")";
}

Pipeline::Pipeline() : impl_(std::make_unique<Impl>()) {}
Pipeline::~Pipeline() = default;
const PipelineOptions& Pipeline::options() const { return impl_->o; }
const ModelSet& Pipeline::models() const { return impl_->models; }
double Pipeline::ok_threshold() const { return impl_->o.ok_threshold; }

StatusOr<std::unique_ptr<Pipeline>> Pipeline::Create(const PipelineOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  std::unique_ptr<Pipeline> p(new Pipeline());
  Impl& I = *p->impl_;
  I.o = o;
  GPOS_ASSIGN_OR_RETURN(I.models, FindModelSet(o.models_dir, o.backend, o.verify_checksums));
  if (I.o.ok_threshold == 0) I.o.ok_threshold = I.models.ok_threshold;
  detector::HandDetectorOptions d;
  d.model_path = I.models.detector.path;
  d.expected_sha256 = I.models.detector.sha256;
  d.score_threshold = o.detector_threshold;
  if (o.track) d.weak_hand_threshold = o.continue_threshold;  // weak hands only continue tracks
  d.backend = o.backend;
  d.threads = o.threads;
  GPOS_ASSIGN_OR_RETURN(I.detector, detector::HandDetector::Create(d));
  hands::HandModelsOptions h;
  h.landmarks_path = I.models.landmarks.path;
  h.pose_path = I.models.pose.path;
  h.landmarks_sha256 = I.models.landmarks.sha256;
  h.pose_sha256 = I.models.pose.sha256;
  h.threads = o.threads;
  h.backend = o.backend;
  GPOS_ASSIGN_OR_RETURN(I.hand_models, hands::HandModels::Create(h));
  GPOS_ASSIGN_OR_RETURN(HandTracker tracker, HandTracker::Create(o.tracker));
  I.tracker = std::move(tracker);
  return p;
}

Status Pipeline::SetCalibration(const PinholeCamera& camera, const std::optional<Isometry3d>& T) {
  GPOS_RETURN_IF_ERROR(camera.Validate().WithContext("pipeline: calibration"));
  std::optional<TargetGeometry> g;
  if (T) {
    GPOS_ASSIGN_OR_RETURN(TargetGeometry tg, TargetGeometry::Create(camera, *T));
    g = std::move(tg);
  }
  impl_->camera = camera;
  impl_->geometry = std::move(g);
  return OkStatus();
}

void Pipeline::Reset() {
  impl_->tracker->Reset();
  impl_->prev_crops.clear();
  impl_->held_track.reset();  // its track is gone
  impl_->held_crop.reset();
  impl_->held_anchor.reset();
  impl_->held_low = 0;
}

void Pipeline::SetHeldTrack(std::optional<int64_t> track_id) {
  Impl& I = *impl_;
  if (track_id == I.held_track) return;
  I.held_track = track_id;
  I.held_crop.reset();
  I.held_anchor.reset();
  I.held_low = 0;
}

std::optional<int64_t> Pipeline::held_track() const { return impl_->held_track; }

Json Pipeline::Describe() const {
  const Impl& I = *impl_;
  return Json{{"models", I.models.ToJson()},      {"backend", I.detector->backend()},
              {"threads", I.o.threads},           {"detector_threshold", I.o.detector_threshold},
              {"ok_threshold", I.o.ok_threshold}, {"tracking", I.o.track},
              {"continue_threshold", I.o.track ? I.o.continue_threshold : 0.f},
              {"dedup_min_iou", I.o.dedup_min_iou},  {"max_patient_hands", I.o.max_patient_hands},
              {"held_crops", I.o.track && I.o.held_crops},
              {"refine_crops", I.o.refine_crops},   {"dual_crops", I.o.dual_crops},
              {"dual_keypoints", DualKeypointsName(I.o.dual_keypoints)}};
}

FrameResult Pipeline::Skip(const Frame& frame) {
  FrameResult r;
  r.frame_id = frame.id;
  r.timestamp = frame.timestamp;
  r.detector_ran = false;
  impl_->prev_crops.clear();  // the hands may have moved: the next crops come from the detector
  if (impl_->o.track) impl_->tracker->Update(frame.timestamp.seconds(), {}).status().IgnoreError();
  return r;
}

StatusOr<FrameResult> Pipeline::Process(const Frame& frame) {
  Impl& I = *impl_;
  const auto t_start = Clock::now();
  const std::string what = "frame " + std::to_string(frame.id);
  if (frame.color.empty())
    return InvalidArgumentError("pipeline: " + what + " has no colour image");
  GPOS_RETURN_IF_ERROR(ValidateFrame(frame, "pipeline: " + what));
  if (I.camera &&
      (frame.color.cols != I.camera->width_px || frame.color.rows != I.camera->height_px))
    return InvalidArgumentError(
        "pipeline: " + what + " is " + std::to_string(frame.color.cols) + "x" +
        std::to_string(frame.color.rows) + " but the calibrated camera is " +
        std::to_string(I.camera->width_px) + "x" + std::to_string(I.camera->height_px));
  FrameResult r;
  r.frame_id = frame.id;
  r.timestamp = frame.timestamp;

  // 1-2. Detect; the patient rule marks the patient's hands.
  GPOS_ASSIGN_OR_RETURN(r.detections, I.detector->Process(frame.color));
  const auto t_det = Clock::now();
  r.stage_ms["detect"] = Ms(t_start, t_det);
  if (I.o.track && I.o.continue_threshold > 0)
    KeepContinuingWeakHands(I.tracker->tracks(), I.o, &r.detections);

  for (const detector::Detection& d : r.detections) {
    if (d.category != 1) continue;
    HandResult h;
    h.det = d;
    h.technician = !d.is_patient;
    r.n_technician += h.technician;
    r.n_patient += !h.technician;
    r.hands.push_back(h);
  }
  // Held crops: the held track's hand, when no technician hand is on its last box.
  if (I.o.track && I.o.held_crops && I.held_track && I.held_crop && I.held_anchor) {
    const Track* t = nullptr;
    for (const Track& k : I.tracker->tracks())
      if (k.id == *I.held_track) t = &k;
    bool served = false;
    if (t)
      for (const HandResult& h : r.hands)
        if (h.technician && IoU(h.det.box, t->box) >= I.o.continue_min_iou) served = true;
    const Box2d& a = *I.held_anchor;
    const double drift = (I.held_crop->box.center() - a.center()).norm();
    if (t && !served && !t->is_patient && t->consecutive_misses <= I.o.continue_max_missed &&
        I.held_low < I.o.held_max_low &&
        drift <= I.o.held_max_drift * std::max(a.width(), a.height())) {
      HandResult h;
      h.det.category = 1;
      h.det.box = I.held_crop->box;
      h.det.angle_deg = I.held_crop->angle_deg;
      h.det.score = 0;
      h.det.weak = true;
      h.det.is_patient = false;
      h.det.body_index = -1;
      h.technician = true;
      h.held_crop = true;
      h.keypoints_crop = "held";
      r.n_technician += 1;
      r.hands.push_back(h);
    }
  }

  // 3-5. Align and crop the hands, then landmarks, then pose + gesture, all hands in one batch each.
  // The technician hands first (best first, at most max_hands); then, in a frame where one of them
  // shows the OK (the only frames in which a second OK hand matters: SAFETY.md rule 7), the
  // patient-marked ones (best first, at most max_patient_hands), in a second batch.
  const int S = I.hand_models->input_size();
  std::vector<bool> prev_used(I.prev_crops.size(), false);
  hands::HandModelsTimings ht;
  double crop_ms = 0;
  const auto estimate = [&](const std::vector<int>& idx, bool force_refine) -> StatusOr<std::vector<hands::HandEstimate>> {
    const auto t0 = Clock::now();
    std::vector<hands::HandCropInput> crops;
    crops.reserve(idx.size());
    for (int i : idx) {
      HandResult& h = r.hands[i];
      h.crop_box = h.det.box;
      h.crop_angle_deg = h.det.angle_deg;
      if (I.o.track_crops && I.o.track && !h.held_crop) {
        int best = -1;
        double best_iou = I.o.refine_min_iou;
        for (size_t k = 0; k < I.prev_crops.size(); ++k) {
          if (prev_used[k]) continue;
          const double iou = IoU(I.prev_crops[k].det_box, h.det.box);
          // ... and the keypoint box must still cover this detection (a hand that moved far: no).
          if (iou >= best_iou && IoU(I.prev_crops[k].crop.box, h.det.box) >= I.o.refine_min_iou)
            best = static_cast<int>(k), best_iou = iou;
        }
        if (best >= 0) {
          prev_used[best] = true;
          h.crop_box = I.prev_crops[best].crop.box;
          h.crop_angle_deg = I.prev_crops[best].crop.angle_deg;
          h.crop_tracked = true;
          h.keypoints_crop = "tracked";
        }
      }
      crops.push_back(hands::CropHand(frame.color, h.crop_box, h.crop_angle_deg, S));
    }
    const auto t_crop = Clock::now();
    crop_ms += Ms(t0, t_crop);
    const bool dual = I.o.dual_crops;
    // dual_crops: (n, its estimate on the detector's crop) for each hand cropped again.
    std::vector<std::pair<size_t, hands::HandEstimate>> detector_crop_est;
    std::vector<std::optional<hands::HandEstimate>> known(idx.size());  // estimated already
    if (I.o.refine_crops || dual) {
      // Landmarks on the crops from the detector's box (not on the ones already cut from
      // keypoints), then those hands are cut again from their keypoints. dual_crops: the whole
      // hand models on those first crops, their OK scores kept.
      std::vector<size_t> untracked;
      std::vector<hands::HandCropInput> first_crops;
      for (size_t n = 0; n < idx.size(); ++n)
        if (!r.hands[idx[n]].crop_tracked && !r.hands[idx[n]].held_crop) {
          untracked.push_back(n);
          first_crops.push_back(crops[n]);
        }
      if (!first_crops.empty()) {
        std::vector<hands::HandEstimate> first;
        bool refine_now = true;
        if (dual) {
          hands::HandModelsTimings t1;
          GPOS_ASSIGN_OR_RETURN(first, I.hand_models->Run(first_crops, &t1));
          ht.landmarks_ms += t1.landmarks_ms;
          ht.pose_ms += t1.pose_ms;
          // The refined crops only where they can change a decision: a hand is the operator's
          // only when both crops show the OK, so in a frame where no hand shows it on the
          // detector's crop there is no operator, and a second hand's score changes nothing
          // (PipelineOptions::dual_crops). Always while a track is held (its enable reads the
          // lower score) and when a hand's crop came from elsewhere (its score is not known yet).
          refine_now = force_refine || untracked.size() < idx.size() || I.held_track.has_value() ||
                       std::any_of(first.begin(), first.end(),
                                   [&](const hands::HandEstimate& x) { return x.ok_prob >= I.o.ok_threshold; });
          for (size_t m = 0; m < untracked.size(); ++m) {
            r.hands[idx[untracked[m]]].ok_score_detector_crop = first[m].ok_prob;
            known[untracked[m]] = first[m];
          }
          if (!refine_now) r.refined_pass_skipped = true;
        } else {
          GPOS_ASSIGN_OR_RETURN(first, I.hand_models->RunLandmarks(first_crops));
          ht.landmarks_ms += Ms(t_crop, Clock::now());
        }
        for (size_t m = 0; m < untracked.size() && refine_now; ++m) {
          const size_t n = untracked[m];
          HandResult& h = r.hands[idx[n]];
          const RefinedCrop rc = RefinedCropFromKeypoints(first[m].keypoints_frame_px, frame, I.camera);
          if (rc.box.area() <= 0 || IoU(rc.box, h.det.box) < I.o.refine_min_iou) continue;
          if (dual) {
            detector_crop_est.emplace_back(n, first[m]);
            known[n].reset();
          }
          h.crop_box = rc.box;
          h.crop_angle_deg = rc.angle_deg;
          h.crop_refined = true;
          h.keypoints_crop = "refined";
          crops[n] = hands::CropHand(frame.color, h.crop_box, h.crop_angle_deg, S);
        }
      }
    }
    // The hand models on every crop not estimated already.
    std::vector<hands::HandCropInput> todo;
    std::vector<size_t> todo_n;
    for (size_t n = 0; n < idx.size(); ++n)
      if (!known[n]) {
        todo.push_back(crops[n]);
        todo_n.push_back(n);
      }
    std::vector<hands::HandEstimate> e(idx.size());
    if (!todo.empty()) {
      hands::HandModelsTimings t;
      GPOS_ASSIGN_OR_RETURN(std::vector<hands::HandEstimate> run, I.hand_models->Run(todo, &t));
      ht.landmarks_ms += t.landmarks_ms;
      ht.pose_ms += t.pose_ms;
      for (size_t k = 0; k < todo_n.size(); ++k) e[todo_n[k]] = std::move(run[k]);
    }
    for (size_t n = 0; n < idx.size(); ++n)
      if (known[n]) e[n] = std::move(*known[n]);
    // dual_crops: the hand shows the OK only when both crops say so; a second hand counts when
    // either does (PipelineOptions::dual_crops).
    // The keypoints from the crop dual_keypoints names.
    for (auto& [n, det] : detector_crop_est) {
      HandResult& h = r.hands[idx[n]];
      h.ok_score_refined_crop = e[n].ok_prob;
      const double lower = std::min(det.ok_prob, e[n].ok_prob);
      switch (I.o.dual_keypoints) {
        case PipelineOptions::DualKeypoints::kRefined:
          break;
        case PipelineOptions::DualKeypoints::kDetector:
          e[n] = std::move(det);
          h.keypoints_crop = "detector";
          break;
        case PipelineOptions::DualKeypoints::kMean:
          for (int k = 0; k < kNumHandKeypoints; ++k) {
            e[n].keypoints_frame_px[k] = 0.5 * (e[n].keypoints_frame_px[k] + det.keypoints_frame_px[k]);
            e[n].confidence[k] = 0.5f * (e[n].confidence[k] + det.confidence[k]);
          }
          e[n].ring_centre_frame_px = RingCentre(e[n].keypoints_frame_px);
          h.keypoints_crop = "mean";
          break;
      }
      e[n].ok_prob = lower;
    }
    return e;
  };
  std::vector<int> order;
  for (size_t i = 0; i < r.hands.size(); ++i)
    if (r.hands[i].technician) order.push_back(static_cast<int>(i));
  const auto by_score = [&](int a, int b) { return r.hands[a].det.score > r.hands[b].det.score; };
  std::stable_sort(order.begin(), order.end(), by_score);
  if (static_cast<int>(order.size()) > I.o.max_hands) order.resize(I.o.max_hands);
  GPOS_ASSIGN_OR_RETURN(std::vector<hands::HandEstimate> est, estimate(order, false));
  const bool technician_ok = std::any_of(est.begin(), est.end(), [&](const hands::HandEstimate& e) {
    return e.ok_prob >= I.o.ok_threshold;
  });
  if (I.o.max_patient_hands > 0 && technician_ok) {
    std::vector<int> patient;
    for (size_t i = 0; i < r.hands.size(); ++i)
      if (!r.hands[i].technician) patient.push_back(static_cast<int>(i));
    std::stable_sort(patient.begin(), patient.end(), by_score);
    if (static_cast<int>(patient.size()) > I.o.max_patient_hands) patient.resize(I.o.max_patient_hands);
    if (!patient.empty()) {
      GPOS_ASSIGN_OR_RETURN(std::vector<hands::HandEstimate> more, estimate(patient, true));
      order.insert(order.end(), patient.begin(), patient.end());
      est.insert(est.end(), more.begin(), more.end());
    }
  }
  r.stage_ms["crop"] = crop_ms;
  const auto t_models = Clock::now();
  // One hand, one result (dedup_min_iou): `order` is best first, so the better-scored one stays.
  std::vector<bool> duplicate(r.hands.size(), false);
  if (I.o.dedup_min_iou > 0) {
    std::vector<HandKeypoints2d> kps;
    for (const hands::HandEstimate& e : est) kps.push_back(e.keypoints_frame_px);
    const std::vector<bool> dup = DuplicateHands(kps, I.o.dedup_min_iou);
    for (size_t n = 0; n < order.size(); ++n) duplicate[order[n]] = dup[n];
  }
  if (I.o.track_crops && I.o.track) {  // frames that follow each other (not eval benchmark's)
    I.prev_crops.clear();
    for (size_t n = 0; n < order.size(); ++n) {
      if (duplicate[order[n]]) continue;
      const RefinedCrop rc = RefinedCropFromKeypoints(est[n].keypoints_frame_px, frame, I.camera);
      if (rc.box.area() > 0 && IoU(rc.box, r.hands[order[n]].det.box) >= I.o.refine_min_iou)
        I.prev_crops.push_back({r.hands[order[n]].det.box, rc});
    }
  }
  r.stage_ms["landmarks"] = ht.landmarks_ms;
  r.stage_ms["pose"] = ht.pose_ms;

  // The "O": ring centre, depth through the ring, camera and scanner frame.
  for (size_t n = 0; n < order.size(); ++n) {
    if (duplicate[order[n]]) continue;  // dropped below: no depth reading or geometry for it
    HandResult& h = r.hands[order[n]];
    h.estimated = true;
    h.est = est[n];
    h.ok = h.est.ok_prob >= I.o.ok_threshold;
    h.ring_px = h.est.ring_centre_frame_px;
    h.ring_px_smoothed = h.ring_px;
    h.ring_radius_px = RingRadiusPx(h.est.keypoints_frame_px, h.ring_px);
    I.Localize(frame, &h);
  }
  if (std::find(duplicate.begin(), duplicate.end(), true) != duplicate.end()) {
    std::vector<HandResult> kept;
    for (size_t i = 0; i < r.hands.size(); ++i)
      if (!duplicate[i]) kept.push_back(std::move(r.hands[i]));
      else (r.hands[i].technician ? r.n_technician : r.n_patient) -= 1, r.duplicate_hands += 1;
    r.hands = std::move(kept);
  }
  // best_hand: the technician hand with the highest OK score, OK or not (the image-level score).
  for (size_t i = 0; i < r.hands.size(); ++i)
    if (r.hands[i].estimated && r.hands[i].technician &&
        (r.best_hand < 0 || r.hands[i].est.ok_prob > r.max_ok_score)) {
      r.best_hand = static_cast<int>(i);
      r.max_ok_score = r.hands[i].est.ok_prob;
    }
  const auto t_loc = Clock::now();
  r.stage_ms["localize"] = Ms(t_models, t_loc);

  // Tracks and smoothing.
  if (I.o.track) {
    std::vector<HandObservation> obs;
    for (const HandResult& h : r.hands) {
      HandObservation ob;
      ob.box = h.det.box;
      ob.ring_px = h.estimated ? h.ring_px : h.det.box.center();
      ob.score = h.det.score;
      ob.is_patient = h.det.is_patient;
      ob.target_scanner_mm = h.target_scanner_mm;
      obs.push_back(ob);
    }
    GPOS_ASSIGN_OR_RETURN(TrackerUpdate up, I.tracker->Update(frame.timestamp.seconds(), obs));
    for (size_t i = 0; i < r.hands.size(); ++i) {
      HandResult& h = r.hands[i];
      h.track_id = up.ids[i];
      const Track* t = up.Find(h.track_id);
      if (!t) continue;
      if (h.estimated) h.ring_px_smoothed = t->ring_px_smoothed;
      if (h.target_scanner_mm) h.target_scanner_mm_smoothed = t->target_scanner_mm_smoothed;
    }
    // Held crops: the held track's next crop, from its keypoints here.
    if (I.o.held_crops && I.held_track)
      for (const HandResult& h : r.hands)
        if (h.estimated && h.technician && h.track_id == *I.held_track) {
          const RefinedCrop rc = RefinedCropFromKeypoints(h.est.keypoints_frame_px, frame, I.camera);
          if (rc.box.area() <= 0) continue;
          I.held_crop = rc;
          I.held_low = h.est.ok_prob >= I.o.held_min_ok ? 0 : I.held_low + 1;
          if (!I.held_anchor) I.held_anchor = rc.box;
        }
  } else {
    for (HandResult& h : r.hands) h.target_scanner_mm_smoothed = h.target_scanner_mm;
  }
  const auto t_end = Clock::now();
  r.stage_ms["track"] = Ms(t_loc, t_end);
  r.stage_ms["total"] = Ms(t_start, t_end);
  return r;
}

}  // namespace gpos::pipeline
