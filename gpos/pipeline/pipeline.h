// gpos/pipeline/pipeline.h: the runtime pipeline on whole RGB-D frames (ARCHITECTURE.md stages 1-5
// and the "O" localisation): detect -> drop the patient's hands -> align and crop each technician
// hand by its angle -> 2D landmarks -> 3D pose + gesture -> ring centre -> depth through the ring
// -> camera frame -> scanner frame, with hand tracks and smoothing across frames.
//
// Inputs: frames (core/frame.h: colour CV_8UC3 BGR of the calibrated camera's size, depth CV_16UC1
// mm registered to colour, or empty for RGB-only sources) in capture order; the calibration
// (intrinsics + T_scanner_from_camera) set once, or per frame for benchmark sets whose camera
// moves. Outputs: FrameResult per frame: every detection, every hand with its track id, and for
// each technician hand the landmarks, 3D pose, OK score, ring centre (px, raw and smoothed), the
// depth reading with its validity, the hand's height above the surface and the target in scanner mm
// (raw and smoothed), or the reason there is none. Timings per stage.
//
// No training code is linked; the models are loaded once in Create (models/manifest.json gives
// their files and sha256, checked on load: model_set.h), nothing is read or written in Process.
//
// Failure modes: Create: missing / corrupt models or manifest, checksum mismatch (the stages'
// errors, naming the file). SetCalibration: an invalid camera or a non-rigid transform
// (kInvalidArgument). Process: a frame whose colour is empty, not CV_8UC3, or not the calibrated
// size, or whose depth is not CV_16UC1 of the colour's size (kInvalidArgument naming the frame id
// and the problem). Missing or doubtful depth, a missing calibration or a ring outside the image
// are not errors: the hand gets no target and says why (HandResult::no_target_reason); nothing
// downstream may move on it.
//
//   GPOS_ASSIGN_OR_RETURN(auto p, Pipeline::Create(PipelineOptions{}));
//   GPOS_RETURN_IF_ERROR(p->SetCalibration(src->camera(), src->T_scanner_from_camera()));
//   GPOS_ASSIGN_OR_RETURN(FrameResult r, p->Process(frame));
//   if (r.best_hand >= 0 && r.hands[r.best_hand].target_scanner_mm) ...
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/frame.h"
#include "gpos/core/geometry.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/pipeline/depth_reading.h"
#include "gpos/pipeline/model_set.h"
#include "gpos/pipeline/target_geometry.h"
#include "gpos/pipeline/tracker.h"
#include "gpos/stages/detector/postprocess.h"
#include "gpos/stages/hands/hand_models.h"

namespace gpos::pipeline {

struct PipelineOptions {
  std::string models_dir = "models";  // manifest.json + detector / landmarks / pose
  std::string backend = "opencv";     // opencv (ONNX, real-time) | torch (checkpoints, debugging)
  bool verify_checksums = true;       // models must match manifest.json's sha256
  int threads = 2;                    // backend threads per network (2: both cores of the target; bench pipeline)
  float detector_threshold = 0.3f;    // detection score to keep a hand / body / bed
  // OK probability for "OK" (the paper's T); 0 = the models' operating point (ModelSet::ok_threshold,
  // from manifest.json). Pipeline::ok_threshold() gives the one in use.
  double ok_threshold = 0;
  int max_hands = 8;  // technician hands through the hand models per frame, best first
  // Patient-marked hands through the hand models too (SAFETY.md rule 7: one eligible OK hand in
  // view). The patient rule marks a hand the patient's from the detector's association and the
  // bed; when it is wrong about a second technician's hand (held over the patient, so associated
  // with the patient's body), that hand's OK would never be seen and a first technician's OK would
  // confirm beside it. Estimated, such a hand shows its OK, and the workflow counts a raised one
  // as a second operator (ConfirmationOptions::raised_patient_ok_is_operator). Only in frames in
  // which a technician hand shows the OK (ok_threshold): the only frames where a second OK hand
  // changes a decision, so a frame without one costs nothing more. Never eligible itself, never
  // the image-level best hand, never a held crop; at most max_patient_hands per frame (best
  // detector score first), after every technician hand, so that a duplicate of a technician hand
  // (dedup_min_iou) is dropped, not the technician's. 0 = off. 4: the patient's two hands and two
  // more (the twin's two_ok puts the second technician's hand third).
  int max_patient_hands = 4;
  // Landmark-refined crops: after the landmarks on the crop from the detector's box, each hand is
  // cropped again from its own keypoints, the way the training crops were made (the keypoints' box
  // padded by a finger's radius, the wrist -> middle-MCP angle; sim/twin.cc), and the hand models
  // run again on that crop. The detector's box is quantised by its stride (8 px at 640x480) and
  // jumps between frames; the gesture score follows it. Costs one more landmark pass per hand
  // (pose and gesture still run once). A refined crop whose box overlaps the detector's by less than refine_min_iou (the
  // landmarks went astray) is not used.
  bool refine_crops = false;
  double refine_min_iou = 0.3;
  // Dual-crop scoring (implies refine_crops): the hand models run in full on both crops, the
  // detector's and the landmark-refined one, and each hand keeps both OK scores. The hand's OK
  // score (HandEstimate::ok_prob, what ok_threshold, the image-level score and the operator's
  // dwell use) is the lower of the two: a hand shows the OK only when both crops say so. Its
  // HandResult::ok_score_either(), the higher of the two, is what a second hand is counted with
  // (SAFETY.md rule 7: a second operator is seen when either crop shows its OK). The refined crop
  // alone gains OK frames and loses non-OK ones (docs/pipeline.md "Crops from keypoints"); both
  // crops together lose neither way. A hand whose refined crop is not used (refine_min_iou) has one
  // score. In a frame where no technician hand shows the OK on its detector's crop, no hand can be
  // the operator's and a second hand changes nothing, so the refined crops are not cut (unless a
  // track is held, or a hand's crop came from track_crops or held_crops):
  // FrameResult::refined_pass_skipped, each hand's one score its OK score. Otherwise costs one
  // more landmark, pose and gesture pass per hand. On by default (session
  // 19, docs/pipeline.md "Dual-crop scoring"): on the twin's validation frames the same OK frames
  // as the detector's crop alone and 3.3 points more of the held almost-OKs rejected, and neither
  // scene that still moved with the detector's crop alone (two_ok 104004, almost_ok 100243, the
  // second by chance) moves.
  // Off (--no-dual-crops): the detector's crop only, or with refine_crops the refined one only.
  bool dual_crops = true;
  // dual_crops: which crop's landmarks a hand scored on both gives its keypoints, ring, 3D pose and
  // so its target. kRefined: the refined crop's (as refine_crops). kDetector: the detector crop's
  // (as without dual_crops; its pose and HaGRID class too). kMean: the mean of the two crops' frame
  // keypoints and confidences, the ring centre from that mean, the 3D pose and HaGRID class the
  // refined crop's (two views of one hand: their mean spreads less than either). crop_box is the
  // refined crop's in every case. Only the target and what reads the keypoints (the ring's depth,
  // dedup, track_crops, held_crops) change; every OK score is the same.
  enum class DualKeypoints { kRefined, kDetector, kMean };
  DualKeypoints dual_keypoints = DualKeypoints::kRefined;
  // Crops that follow the hand: a technician hand whose detector box overlaps (IoU >= refine_min_iou)
  // the box of a hand estimated in the previous processed frame, and that hand's keypoint box
  // (the same IoU), is cropped from that hand's keypoints (their box and angle, as refine_crops),
  // not from its own detector box: the crop
  // then stays put on a hand held still while the detector's box jumps between positions, at no
  // extra network cost (MediaPipe's hand tracking does the same). A frame the duty cycle skipped,
  // Reset or no overlap: the detector's box (and refine_crops, if on). Only with track on.
  bool track_crops = false;
  // The depth disc's radius is set per hand from its ring (RingDepthRadiusPx: inside the hole).
  // Readings nearer than the hand's own depth (on its ring keypoints) + hand_margin_mm are the
  // fingers and are left out. When the disc inside the hole has too few readings (structured-light
  // sensors leave holes along every finger edge), the surface is read again on a disc of the whole
  // ring's radius (x widen_fraction, 4-20 px), the hand still left out: the body surface varies by
  // millimetres over a ring's width. HandResult::depth_widened says which one was used.
  DepthReadingOptions depth;
  double hand_margin_mm = 12.0;
  double widen_fraction = 1.0;
  // Documented fallback when the depth through the ring is missing or doubtful: the ray through the
  // ring centre meets the horizontal plane y = fallback_plane_y_mm of the scanner frame (e.g. the
  // coil or table surface known from calibration). Off by default; a target from it is flagged
  // target_source = "plane_fallback" and is never a confirmed target (SAFETY.md rule 8).
  std::optional<double> fallback_plane_y_mm;
  bool track = true;  // hand tracks and smoothing across frames (off: each frame on its own)
  // Track continuation (ByteTrack's second association, Zhang et al., ECCV 2022): a technician
  // hand the detector scores in [continue_threshold, detector_threshold) is kept when it continues
  // an established technician track (tracker.established_hits matches, seen within the last
  // continue_max_missed frames) that no hand above detector_threshold overlaps: its box overlaps
  // that track's last box by IoU >= continue_min_iou; each track takes at most one (the best).
  // Every other weak hand is dropped, so a weak box never starts a track, never is a patient's
  // hand and never is seen without tracking. A hand held still over a scene that moves under it
  // (the table in a hold-to-run motion) keeps its track and its hold-to-run enable while the
  // detector's score sags under the threshold; the hand models still decide OK or not. 0 = off.
  float continue_threshold = 0.f;
  // One hand, one result: two technician hands whose landmarks' bounding boxes overlap by IoU >=
  // dedup_min_iou are one hand seen twice (the detector's boxes on a hand held still jump between
  // two positions overlapping by IoU 0.2-0.45, both above NMS's reach, while the landmarks of both
  // crops land on the same fingers: IoU 0.6-0.9 on the twin); the one the detector scores higher
  // is kept. Without it the second box starts a second track on the same hand, which can take the
  // hand's id (and with it the confirmation or the hold-to-run enable) or, showing the OK too, look
  // like a second operator. 0 = off. On by default (0.5, MediaPipe's value for the same rule):
  // on the held-out benchmarks it changed one frame of 500 (docs/pipeline.md).
  double dedup_min_iou = 0.5;
  double continue_min_iou = 0.3;
  int continue_max_missed = 2;
  // Held crops (hold-to-run, SAFETY.md rule 14): while the run loop holds a track (SetHeldTrack:
  // the confirming hand, in the warning and the motion of a hold-mode request), a frame in which no
  // technician hand overlaps that track's last box (IoU >= continue_min_iou) still estimates that
  // hand, from a crop cut from its keypoints in the last frame it was estimated (their box and
  // angle, as refine_crops: MediaPipe's region of interest from the previous landmarks), and the
  // hand models decide OK or not as on any crop. The hand is held still while the table moves under
  // it, and the scene under it is what the detector loses it in (its score falls under 0.05 as the
  // patient's hands slide under the held hand). Such a hand is flagged HandResult::held_crop; it
  // continues the held track only (never starts one, never confirms: the workflow holds a track
  // after confirmation only), and not once its crop has drifted from where the hold began by more
  // than held_max_drift x that crop's side (the hand has moved: no held crop, the enable goes with
  // the OK), nor once the held track's last held_max_low estimates in a row scored under
  // held_min_ok (the OK has gone: a withdrawn hand leaves crops of the scene, scored not OK, and
  // the track then ends as any track does; the workflow's enable is lost on those scores before,
  // after enable_max_gap_s; a single low frame of a held OK does not end it).
  bool held_crops = true;
  double held_max_drift = 0.5;
  double held_min_ok = 0.25;  // the run loop sets the workflow's enable_ok_threshold
  int held_max_low = 3;       // the run loop sets the workflow's max_gap_frames + 1
  TrackerOptions tracker;
  Status Validate() const;
};

struct HandResult {
  detector::Detection det;        // box, score, angle, association, patient flag
  int64_t track_id = 0;           // 0 when tracking is off
  bool technician = false;        // a hand that is not the patient's
  bool estimated = false;         // went through the hand models (within max_hands / max_patient_hands)
  hands::HandEstimate est;        // valid when estimated
  bool ok = false;                // estimated && est.ok_prob >= ok_threshold
  Vec2d ring_px = Vec2d::Zero();  // est.ring_centre_frame_px
  Vec2d ring_px_smoothed = Vec2d::Zero();  // track-smoothed (== ring_px without tracking)
  double ring_radius_px = 0;               // mean distance of the ring loop keypoints to the centre
  DepthReading depth;                      // through the ring
  bool depth_widened = false;              // read on the wider disc (see PipelineOptions)
  std::optional<double> hand_depth_mm;     // median depth on the ring keypoints (the fingers)
  std::optional<double> hand_height_mm;   // surface depth - depth on the thumb/index ring keypoints
  std::optional<Vec3d> target_camera_mm;  // surface point through the ring, camera frame
  std::optional<Vec3d> target_scanner_mm;  // the same in the scanner frame
  std::optional<Vec3d> target_scanner_mm_smoothed;
  std::string target_source = "none";  // "depth" | "plane_fallback" | "none"
  std::string no_target_reason;        // "" when target_source == "depth"
  bool crop_refined = false;           // the estimate is from the landmark-refined crop
  // The crop the keypoints are from: "detector", "refined", "tracked", "held" or, dual_crops with
  // DualKeypoints::kMean, "mean" (PipelineOptions::dual_keypoints).
  std::string keypoints_crop = "detector";
  // dual_crops: the OK score on the detector's crop and on the refined one (NaN: that crop was not
  // scored); est.ok_prob is the lower of the two, ok_score_either() the higher. With one crop
  // scored (no dual_crops, or the refined crop not cut) ok_score_either() == est.ok_prob.
  double ok_score_detector_crop = std::numeric_limits<double>::quiet_NaN();
  double ok_score_refined_crop = std::numeric_limits<double>::quiet_NaN();
  double ok_score_either() const {
    return std::isfinite(ok_score_refined_crop) ? std::max(ok_score_detector_crop, ok_score_refined_crop)
                                                : est.ok_prob;
  }
  bool crop_tracked = false;           // ... from the previous frame's keypoints (track_crops)
  bool held_crop = false;  // no detection: the held track's crop from its last keypoints (held_crops)
  Box2d crop_box;                      // the box and angle the estimate's crop was cut from
  double crop_angle_deg = 0;
};

struct FrameResult {
  FrameId frame_id = 0;
  Timestamp timestamp;
  bool detector_ran = true;  // false for frames the duty cycle skipped (no hands then)
  std::vector<detector::Detection> detections;  // everything the detector kept
  std::vector<HandResult> hands;                // one per hand detection, detector order
  int best_hand = -1;       // index in hands of the technician hand with the highest OK score
  double max_ok_score = 0;  // that score (the paper's image-level score); 0 without one
  int n_technician = 0, n_patient = 0;
  int duplicate_hands = 0;  // hands dropped as a second view of another (dedup_min_iou)
  // dual_crops: no technician hand showed the OK on its detector's crop (and no track was held),
  // so the refined crops were not cut: each hand's OK score is its detector crop's.
  bool refined_pass_skipped = false;
  // Milliseconds per stage: detect, crop, landmarks, pose, localize (depth + geometry), track; and
  // total (the whole Process call).
  std::map<std::string, double> stage_ms;
  Json ToJson() const;
};

// PipelineOptions::DualKeypoints as "refined" | "detector" | "mean" and back; an unknown name is
// InvalidArgument naming it.
std::string DualKeypointsName(PipelineOptions::DualKeypoints k);
StatusOr<PipelineOptions::DualKeypoints> ParseDualKeypoints(const std::string& name);

// Track continuation (PipelineOptions::continue_threshold): keeps, of the weak hands in `dets`
// (Detection::weak), those that continue one of `tracks` (the tracker's tracks before this frame)
// and erases the rest, every body_index mapped to its body's new place.
void KeepContinuingWeakHands(const std::vector<Track>& tracks, const PipelineOptions& options,
                             std::vector<detector::Detection>* dets);

// One hand, one result (PipelineOptions::dedup_min_iou): of hands given best first by their
// keypoints in frame px, true for each whose keypoints' bounding box overlaps that of a better
// hand kept before it by IoU >= min_iou.
std::vector<bool> DuplicateHands(const std::vector<HandKeypoints2d>& best_first, double min_iou);

class Pipeline {
 public:
  static StatusOr<std::unique_ptr<Pipeline>> Create(const PipelineOptions& options);
  ~Pipeline();
  // The camera the frames come from and its pose in the scanner frame (nullopt: no targets, each
  // hand says "no calibration").
  Status SetCalibration(const PinholeCamera& camera,
                        const std::optional<Isometry3d>& T_scanner_from_camera);
  StatusOr<FrameResult> Process(const Frame& frame);
  // A frame the duty cycle skipped: no detector, tracks age by one frame.
  FrameResult Skip(const Frame& frame);
  // Forgets every track (a new scene).
  void Reset();
  // Held crops (PipelineOptions::held_crops): the track whose hand is kept estimated when the
  // detector misses it, from the next Process on; nullopt ends it. Setting a different track (or
  // nullopt) forgets the crop and where the hold began.
  void SetHeldTrack(std::optional<int64_t> track_id);
  std::optional<int64_t> held_track() const;
  const PipelineOptions& options() const;
  const ModelSet& models() const;
  double ok_threshold() const;  // the OK threshold in use (the option's, or the models' when it is 0)
  // {"models": ..., "backend", "detector_sha256", ...} for logs and result files.
  Json Describe() const;

 private:
  Pipeline();
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gpos::pipeline
