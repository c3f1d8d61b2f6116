// gpos/workflow/confirmation.h: the confirmation state machine (ARCHITECTURE.md step 6; SAFETY.md
// rules 5-8, 13, 14, 15, 17, 18). It turns per-frame hand observations into one motion request
// per deliberate, steady, 3-second OK sign from one technician, and into stop requests. It is
// deterministic on injected time: no clock, no thread, no I/O (events go to sinks the caller
// registers). It never talks to the table: a motion gate (built separately) acts on the Decision
// every call returns, and checks its own rules (9-12, 16) before moving.
//
// States (start-up is idle, armed, nothing pending: rule 18):
//   idle       waiting for an OK sign. Armed unless the last motion's hand (any technician OK) has
//              not yet been absent for rearm_clear_s.
//   pending    the dwell (prompt on): the OK from one track is being held.
//   confirmed  the dwell completed (passed through within the same call, then warning).
//   warning    the pre-motion warning (sound + light); after warning_s (>= 1 s, rule 13) the
//              machine emits start_motion once and waits for MotionStarted.
//   moving     the caller reported that the table moves.
//   done       the motion ended; back to idle (armed) once the hand has left.
//   cancelled  LATCHED: a request stopped or cancelled after confirmation (operator stop, enable
//              lost, camera unhealthy or stale, Cancel). Only Reset leaves it.
//   fault      LATCHED: MotionFault, or the caller broke the protocol (MotionStarted without a
//              start_motion, MotionDone without a motion). Only Reset leaves it.
//
// Eligibility of a hand (rules 7, 8): a hand "shows OK" when ok && ok_score >= ok_threshold; only
// technician hands count (a patient's OK never pends; alone it gives refused "patient hand"). A
// technician OK hand is eligible when its target is present, finite and from depth (a
// plane-fallback target never confirms: "plane fallback target"), depth_valid_fraction >=
// min_depth_valid_fraction ("depth invalid"), and hand_height_mm is known ("hand height unknown")
// and >= min_hand_height_mm ("flat hand": a photo or a screen). Two or more technician OK hands in
// one frame, eligible or not, refuse with "one operator only" (a photo next to a real hand must
// not leave the real hand free to confirm); so does a technician OK hand beside a raised OK hand
// marked the patient's (raised_patient_ok_is_operator); so does a technician OK hand beside a
// second hand (a technician's, or a raised patient-marked one) whose OK score stays at or above
// weak_second_ok_threshold in most recent frames (below); and no dwell starts until such a frame
// is operator_clear_s old. No dwell starts, either, in a frame without the patient's body in view
// ("patient not seen", require_patient_seen: the association cannot tell whose hands are whose). Refusals are rate-limited: a refused event is emitted
// when the reason changes, not on every frame.
//
// The dwell (rules 5, 6): pending starts on the first frame with exactly one eligible OK hand
// (armed). Each later frame:
//   - camera_healthy false, a frame id that does not increase or a timestamp that goes back:
//     cancelled ("camera unhealthy" / "frame id not increasing" / "timestamp not increasing").
//   - the same track present but its score under threshold (or not ok): a frame without the OK,
//     like a missed one (score_dips_are_gaps, the default): tolerated while the frames without the
//     OK in a row are at most max_gap_frames, not sampled; one more and cancelled "withdrawn"
//     (evidence cause "score"). With score_dips_are_gaps false, or a score that is not finite, the
//     first such frame cancels. No longer a technician: cancelled "withdrawn" at once.
//     A single hand's OK score varies from frame to frame with the sensor noise (0.2-0.9 on the
//     shipped models for a hand held still), so one low frame is no evidence of a withdrawn hand;
//     three in a row (100 ms at 30 FPS) are.
//   - the same track OK but no longer eligible: cancelled with the refusal reason; except, with
//     depth_dropouts_are_gaps (the default), a frame that only lacks its depth reading ("no
//     target", "depth invalid", "hand height unknown": the sensor's holes along the fingers come
//     and go) is a frame without a sample, tolerated for max_depth_gap_frames (6) in a row, of
//     which the OK itself may be missing for max_gap_frames (a depth hole is not a withdrawn
//     hand: the OK is still seen). So, with flat_frames_are_gaps (the default), is a "flat hand" frame of a dwell that
//     started on a raised hand: the depth through the ring of a hand held still reads the thumb
//     or a finger now and then (the twin's ok_hold 9: 13-19 mm "above the surface" in 1 frame of
//     8, between readings of 90-150 mm), while a photo or a screen on the coil reads flat in every
//     frame and so never starts a dwell. "plane fallback target" and a target that is not finite
//     cancel at once.
//   - the track absent: tolerated for max_gap_frames frames by frame id (frames the camera dropped
//     count); one more and cancelled "withdrawn" (cause "gap"). A different single technician OK
//     hand instead: cancelled "interrupted" (change of track).
//   - the OK from the track after a gap > max_gap_frames: cancelled "withdrawn", then a new dwell.
//   - spread > max_spread_mm or drift > max_drift_mm: cancelled "hold still", and a new dwell
//     starts on this frame (MeasureDwell, below, on the samples so far: target_scanner_mm of each
//     OK frame). spread = the spread_quantile (0.8) of the samples' distances from their median;
//     drift = the farthest of the medians of the dwell's first, middle and last thirds and of its
//     latest drift_recent_samples (5) from that median. A hand that moves moves the recent median
//     at once (a 10 mm step in 3 frames of 5), a slow drift moves the thirds' and the recent
//     medians apart, and a single depth reading through a finger or the coil's edge (13-111 mm
//     off at the 95th percentile in 12 of 23 of the twin's positive runs) moves neither.
//   - t - (first frame's t) >= hold_s, on a frame with the OK: confirmed, if at least
//     min_ok_fraction of the dwell's frames (by frame id, first to this one: dropped frames count
//     as without the OK) showed the OK and at least min_sample_fraction gave a sample; else
//     cancelled "withdrawn" (cause "ok fraction") and a new
//     dwell starts on this frame. The request carries the median target (MeasureDwell's centre),
//     the track, dwell_s, spread_mm, drift_mm, the OK frames and confirmed_at = that frame's t.
// A cancelled dwell goes back to idle (nothing was requested; any new dwell is a complete new
// confirmation) and, in the same call, a new dwell starts if the frame allows one.
//
// After confirmation (rules 13, 14, 15): warning starts at confirmed_at; start_motion is emitted
// on the first frame whose capture time is >= warning_s later (frame times only, so the warning's
// length is not shortened by the camera's latency); in hold mode (default)
// the confirming track must keep showing OK (no depth or eligibility needed: the table moves under
// the hand) and more than max_gap_frames frames without it stop ("enable lost"); trigger mode does
// not look at the hands (hysteresis and gap: enable_ok_threshold, enable_max_gap_s). In both modes an unhealthy frame stops ("camera unhealthy") and so does a
// Tick more than max_frame_age_s after the last healthy frame ("camera stale"): call Tick at the
// heartbeat rate (>= 20 Hz) so a camera that goes silent stops the table. Every stop goes to
// cancelled, latched.
//
// Operator stop (rule 15: wins over everything) and Cancel: from ANY state a stop decision and,
// except in fault (which stays fault, the stronger latch), cancelled, latched, even from idle: a
// stop pressed means nothing starts until a deliberate Reset (rule 17, ARCHITECTURE.md "any manual
// table input or stop cancels our request, latched"). The gate reports its own refusals (rules
// 9-12) and manual table input with Cancel(t, reason).
// Reset(t, reason) (rule 17): from any state to idle, never to moving; a stop decision when it
// interrupts warning or moving; unarmed until no technician OK has been seen for rearm_clear_s
// (then "rearmed"). done goes to idle the same way. Re-arming waits for ANY technician OK to go,
// not only the confirming track's: a tracker that loses and re-finds the same raised hand gives it
// a new id. Frames with an unhealthy camera restart the re-arm wait (the hand may be there unseen).
//
// Inputs: WorkflowObservation per camera frame (monotonic capture t in microseconds, frame ids
// increasing; both are checked against the previous frame only); Tick(t) between frames, t = now
// on the same monotonic clock (a Tick older than the previous Tick is ignored); the caller's
// motion reports; Reset. Targets in the scanner frame, millimetres; heights in millimetres; times
// in seconds (options) or Timestamp (us).
// Outputs: a Decision per call: kind none / start_motion (with the MotionRequest) / stop (with the
// reason), and the events emitted, which also go to every registered sink in order.
// From the pipeline (the caller converts; the workflow never links it): per HandResult h,
// {h.track_id, h.technician, h.est.ok_prob, h.ok, h.target_scanner_mm (or _smoothed),
// h.target_source == "depth", h.depth.valid_fraction, h.hand_height_mm}.
// Timing: confirmation comes on the first OK frame >= hold_s after the first, so at most one
// frame period late (33 ms at 30 FPS; rule 5 allows 0.1 s). Not thread-safe: call from one thread.
// Failure modes: invalid options are a Status from Create. Bad inputs (NaN, missing depth, time
// going back, caller protocol errors) are never errors: they refuse, cancel, stop or fault.
//
//   GPOS_ASSIGN_OR_RETURN(ConfirmationMachine fsm, ConfirmationMachine::Create({}));
//   fsm.AddSink(&audit_log);
//   for (each processed frame) {
//     Decision d = fsm.Observe(ToObservation(frame_result, camera_ok));
//     if (d.kind == Decision::Kind::kStop) gate.Stop(d.reason);
//     if (d.kind == Decision::Kind::kStartMotion && gate.Start(*d.request).ok())
//       fsm.MotionStarted(now);                   // else fsm.Cancel(now, "gate refused: ...")
//   }
//   on heartbeat: Act(fsm.Tick(now));  on table done: fsm.MotionDone(now);
//   on table fault: fsm.MotionFault(now, why);  on the console's stop: fsm.OperatorStop(now);
#pragma once

#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"
#include "gpos/workflow/events.h"

namespace gpos::workflow {

// One hand as the perception reports it for one frame (pipeline HandResult, reduced).
struct HandCandidate {
  int64_t track_id = 0;                    // stable across frames for the same hand
  bool technician = false;                 // not the patient's hand (association + bed rule)
  double ok_score = 0;                     // OK probability, 0..1
  bool ok = false;                         // the perception's own OK flag
  // The OK score this hand is counted with as a second hand beside an operator's OK (rule 7: a
  // second OK hand, weak or not); NaN: ok_score. The perception's dual-crop scoring
  // (PipelineOptions::dual_crops) gives the higher of its two crops' scores here and the lower as
  // ok_score: to start or keep a dwell both crops must show the OK, to stop one either may.
  double second_ok_score = std::numeric_limits<double>::quiet_NaN();
  std::optional<Vec3d> target_scanner_mm;  // surface point through the ring, scanner frame, mm
  bool target_from_depth = false;          // false: a plane-fallback (or no) target
  double depth_valid_fraction = 0;         // valid depth pixels around the ring, 0..1
  std::optional<double> hand_height_mm;    // hand above the surface below it, mm (photo ~0)
};

struct WorkflowObservation {
  Timestamp t;                       // capture time, monotonic us
  FrameId frame = 0;                 // increasing; skipped ids are dropped frames
  bool camera_healthy = false;       // the caller's rule-11 verdict (age, rate, freeze, sync)
  std::vector<HandCandidate> hands;  // every hand in view, any order
  // The perception saw the patient's body in this frame (the association's anchor). Without it,
  // whose hands are whose is unknown (ConfirmationOptions::require_patient_seen). Callers without
  // a body detector leave it true.
  bool patient_seen = true;
};

enum class EnableMode { kHold, kTrigger };
const char* EnableModeName(EnableMode m);  // "hold" | "trigger"
StatusOr<EnableMode> ParseEnableMode(const std::string& s);

struct ConfirmationOptions {
  double hold_s = 3.0;                    // dwell, s (rule 5: 3.0 s); in (0, 60]
  int max_gap_frames = 2;                 // frames without the OK tolerated in a dwell; [0, 30]
  bool score_dips_are_gaps = true;        // a frame under ok_threshold is a frame without the OK (above)
  bool depth_dropouts_are_gaps = true;    // a frame without a depth reading is a frame without a sample
  bool flat_frames_are_gaps = true;       // so is a "flat hand" frame inside a dwell (above)
  double min_ok_fraction = 0.8;           // of the dwell's frames showing the OK, to confirm; [0, 1]
  // Of the dwell's frames with a sample (the OK and a depth target), to confirm; [0, 1].
  double min_sample_fraction = 0.6;
  // Frames in a row without a sample while the track still shows the OK (depth dropouts, flat
  // readings: above), before the dwell ends; [max_gap_frames, 30]. The OK itself may still be
  // missing for no more than max_gap_frames of them.
  int max_depth_gap_frames = 6;
  double max_spread_mm = 10.0;            // target spread during the dwell (rule 6); > 0
  // Rule 6's spread: this quantile of the samples' distances from their median; (0, 1]. 1: the
  // largest (one outlier counts in full; until session 16 it was measured from the mean).
  double spread_quantile = 0.8;
  double max_drift_mm = 10.0;             // thirds' and latest samples' medians from the median; > 0
  int drift_recent_samples = 5;           // the latest samples whose median is checked; [1, 30]
  double ok_threshold = 0.5;              // ok_score needed for "OK"; (0, 1]
  double min_hand_height_mm = 30.0;       // above the surface (rules 7, 8); >= 0
  double min_depth_valid_fraction = 0.3;  // around the ring (rule 8); [0, 1]
  double warning_s = 1.0;                 // pre-motion warning (rule 13); >= 1.0
  double rearm_clear_s = 1.0;             // no technician OK this long re-arms; >= 0
  double max_frame_age_s = 0.1;           // Tick: older last healthy frame stops (rule 11); > 0
  EnableMode enable = EnableMode::kHold;  // rule 14
  // Hold mode, after confirmation: the confirming track keeps the enable while its ok_score is at
  // least enable_ok_threshold (hysteresis: lower than ok_threshold, since the scene under the hand
  // moves with the table; a withdrawn or relaxed hand scores near 0); in (0, ok_threshold].
  double enable_ok_threshold = 0.25;
  // Hold mode: the enable is lost on the first frame more than this after the last enable frame
  // (by capture time, so dropped frames count); (0, 0.2]. With a 30 FPS camera the stop decision
  // comes <= 0.12 s + one frame after the last valid frame, inside rule 14's 250 ms with the
  // processing and the link.
  double enable_max_gap_s = 0.12;
  // Rule 7 against a wrong patient rule: a hand marked the patient's (technician false) that shows
  // the OK with its hand_height_mm >= min_hand_height_mm (raised off the body, as an operator's
  // hand is; a patient's hand lying on the body or the coil is not) counts as a second OK hand
  // beside a technician's: "one operator only", before and during the dwell. It is never eligible
  // itself: alone it still gives "patient hand". The association marks a second technician's hand
  // held over the patient as the patient's (the twin's two_ok), and that hand must not leave the
  // first one free to confirm. Needs the perception to score patient-marked hands
  // (PipelineOptions::max_patient_hands). Up to raised_patient_max_height_mm: a patient's hand
  // lying at the patient's side, over the table's edge, reads the floor through its ring, 850-950
  // mm below (the twin's ok_hold 200004: a relaxed patient hand scored OK in 9 of 129 frames, 8
  // of them so); a hand held over the patient is 50-300 mm above the body (two_ok 100137: 48-84).
  bool raised_patient_ok_is_operator = true;
  double raised_patient_max_height_mm = 400.0;  // > min_hand_height_mm
  // After a frame with a second OK hand (two technician OK hands, or one and a raised
  // patient-marked one), a dwell starts only once no such frame has come for operator_clear_s
  // ("one operator only" until then). A second hand whose OK flickers (scored OK in 3 frames of 4)
  // otherwise lets a new dwell start in every gap, prompting and cancelling several times a
  // second; and a dwell must not grow in the gaps of a second operator. [0, 10].
  double operator_clear_s = 0.5;
  // A second operator whose OK the gesture model scores low: in a frame with exactly one technician
  // OK hand, another hand (a technician's, or a patient-marked one raised as above, with
  // raised_patient_ok_is_operator) with ok_score >= weak_second_ok_threshold is a weak second OK;
  // when at least weak_second_ok_fraction of the last weak_second_ok_frames good frames had one,
  // that frame counts as one with a second OK hand ("one operator only", evidence "weak_second").
  // A sustained score, not a single frame: a hand at rest or at work scores 0.00-0.05, and its
  // isolated frames up to 0.6 (the twin's positives); a second technician's OK held over the
  // patient, marked the patient's, scored 0.15-0.50 in 75 % of 135 frames (two_ok 100277, which
  // moved without this). 0 turns it off; threshold in [0, ok_threshold), frames [1, 300],
  // fraction (0, 1].
  double weak_second_ok_threshold = 0.15;
  int weak_second_ok_frames = 15;
  double weak_second_ok_fraction = 0.6;
  // Rule 7's patient rule needs the patient: in a frame without a detected patient body no dwell
  // starts ("patient not seen") and a dwell counts it as a frame without the OK (max_gap_frames in
  // a row; one more cancels "patient not seen"). Not checked after confirmation (the table takes
  // the patient into the bore). The twin's patient_ok 103001: the patient's raised arm hid the
  // patient's body from the detector in every frame of the OK, the OK hand was associated with the
  // technician's body, and it moved; in 30 other runs the patient's body was seen in every frame.
  bool require_patient_seen = true;
  Status Validate() const;                // the message names the field and its value
  Json ToJson() const;                    // for the audit header
};

// Rule 6 on a dwell's targets, in order (ConfirmationOptions' spread_quantile, recent samples).
// centre: the component-wise median (the request's target). spread: the quantile of the distances
// from the centre, element floor(quantile * (n - 1)) of them sorted. drift: the largest distance
// from the centre of the medians of the first, middle and last thirds (from n >= 3 * recent on;
// sizes n / 3, the rest in the middle) and of the last `recent` samples (all of them when
// fewer). Empty: zeros.
struct DwellSpread {
  Vec3d centre = Vec3d::Zero();
  double spread_mm = 0;
  double drift_mm = 0;
};
DwellSpread MeasureDwell(const std::vector<Vec3d>& targets, double quantile, int recent);

enum class State { kIdle, kPending, kConfirmed, kWarning, kMoving, kDone, kCancelled, kFault };
const char* StateName(State s);  // "idle", "pending", ...

struct MotionRequest {
  Vec3d target_scanner_mm = Vec3d::Zero();  // median of the dwell samples, scanner frame, mm
  int64_t track_id = 0;                     // the confirming hand
  double dwell_s = 0;                       // confirmed_at - first dwell frame, s
  double spread_mm = 0;                     // MeasureDwell's spread of the samples, mm
  double drift_mm = 0;                      // MeasureDwell's drift of the samples, mm
  Timestamp confirmed_at;                   // the confirming frame's t
  FrameId frame = 0;                        // the confirming frame
  int samples = 0;                          // OK frames in the dwell
  int dwell_frames = 0;                     // frames of the dwell by frame id (first to confirming)
  Json ToJson() const;
};

struct Decision {
  enum class Kind { kNone, kStartMotion, kStop };
  Kind kind = Kind::kNone;
  std::optional<MotionRequest> request;  // with kStartMotion
  std::string reason;                    // with kStop
  std::vector<WorkflowEvent> events;     // emitted by this call, in order
  bool has_event(const std::string& kind) const;
};
const char* DecisionKindName(Decision::Kind k);  // "none" | "start_motion" | "stop"

class ConfirmationMachine {
 public:
  static StatusOr<ConfirmationMachine> Create(const ConfirmationOptions& options);

  // Not owned; must outlive the machine. Every event goes to every sink, in registration order.
  void AddSink(EventSink* sink);

  Decision Observe(const WorkflowObservation& obs);  // once per processed camera frame
  Decision Tick(Timestamp t);                        // between frames: staleness, warning time
  Decision MotionStarted(Timestamp t);               // the gate started the requested motion
  Decision MotionDone(Timestamp t);                  // the table reached the target and stopped
  Decision MotionFault(Timestamp t, const std::string& reason);  // -> fault (latched) + stop
  Decision Cancel(Timestamp t, const std::string& reason);       // -> cancelled (latched) + stop
  Decision OperatorStop(Timestamp t);  // Cancel(t, "operator stop"); wins always
  Decision Reset(Timestamp t, const std::string& reason);  // -> idle (unarmed), never moving

  State state() const { return state_; }
  const char* state_name() const { return StateName(state_); }
  bool armed() const { return armed_; }
  // The dwell's track while pending, else the last request's track, else nullopt.
  std::optional<int64_t> track() const;
  // The current (or last) request: set at confirmation, cleared by Reset.
  const std::optional<MotionRequest>& request() const { return request_; }
  // Hold mode, after confirmation: the capture time of the last frame that kept the enable (the
  // confirming track at >= enable_ok_threshold), from which rule 14's 250 ms are counted.
  Timestamp last_enable_time() const { return last_enable_t_; }
  const ConfirmationOptions& options() const { return options_; }

 private:
  struct Sample {
    Timestamp t;
    FrameId frame;
    Vec3d target_mm;
    double ok_score;
  };
  explicit ConfirmationMachine(const ConfirmationOptions& options);

  bool IsOk(const HandCandidate& h) const;
  // The score h is counted with as a second hand: the higher of ok_score and second_ok_score.
  static double SecondScore(const HandCandidate& h);
  // Frames of the dwell by frame id, its first sample to obs (dropped frames included).
  int64_t DwellFrames(const WorkflowObservation& obs) const { return obs.frame - samples_.front().frame + 1; }
  // "" when eligible; *depth_dropout (if given) says whether the reason is only a missing depth
  // reading (no target, depth invalid, hand height unknown: depth_dropouts_are_gaps).
  std::string Ineligibility(const HandCandidate& h, bool* depth_dropout = nullptr) const;
  void Emit(Decision& d, Timestamp t, const std::string& kind, const std::string& reason,
            Json evidence = Json::object());
  Decision Finish(Decision d);
  void Refuse(Decision& d, Timestamp t, const std::string& reason, Json evidence);
  void TryStart(Decision& d, const WorkflowObservation& obs,
                const std::vector<const HandCandidate*>& ok_hands, bool patient_ok);
  void StartDwell(Decision& d, const WorkflowObservation& obs, const HandCandidate& h);
  void ContinueDwell(Decision& d, const WorkflowObservation& obs,
                     const std::vector<const HandCandidate*>& ok_hands, bool patient_ok);
  void CancelDwell(Decision& d, Timestamp t, const std::string& reason, const Json& evidence);
  void Confirm(Decision& d, const WorkflowObservation& obs, const DwellSpread& m);  // m: Measure() now
  void StopRequest(Decision& d, Timestamp t, State to, const std::string& reason,
                   const Json& evidence = Json::object());
  void MaybeStartMotion(Decision& d, Timestamp t);
  DwellSpread Measure() const;  // MeasureDwell on samples_
  Json DwellEvidence(Timestamp t) const;
  // Marked the patient's and raised off the body (raised_patient_ok_is_operator's heights).
  bool RaisedPatientHand(const HandCandidate& h) const;
  // A frame without the track's OK (or without a sample) keeps the dwell: the OK missing for at
  // most max_gap_frames, a sample for at most max_depth_gap_frames, this frame included.
  bool GapTolerated(FrameId frame) const;
  // A technician OK hand and another OK hand (technician, or raised and marked the patient's).
  bool SecondOperator(const std::vector<const HandCandidate*>& ok_hands) const;
  Json OperatorsEvidence(FrameId frame, const std::vector<const HandCandidate*>& ok_hands) const;

  ConfirmationOptions options_;
  int64_t hold_us_, warning_us_, rearm_us_, max_frame_age_us_, operator_clear_us_;
  std::vector<EventSink*> sinks_;

  State state_ = State::kIdle;
  bool armed_ = true;
  std::optional<FrameId> last_frame_;           // latest frame id seen
  std::optional<Timestamp> last_frame_t_;       // latest frame capture time seen
  std::optional<Timestamp> last_good_frame_t_;  // latest healthy, monotonic frame
  std::optional<Timestamp> last_tick_t_;        // latest Tick time
  std::string last_refusal_;                    // rate limit for refused events
  std::vector<int64_t> raised_patient_ok_;      // this frame's (raised_patient_ok_is_operator)
  std::vector<int64_t> second_crop_ok_;         // technician hands OK by second_ok_score only
  std::optional<Timestamp> last_second_ok_;     // the last good frame with a second OK hand
  std::vector<int64_t> weak_second_tracks_;     // this frame's weak second OK hands
  std::vector<bool> weak_second_history_;       // the last weak_second_ok_frames good frames, oldest first
  bool weak_second_ = false;                    // this frame: the weak second OK is sustained

  // The dwell (pending).
  int64_t dwell_track_ = 0;
  Timestamp dwell_since_;
  FrameId last_ok_frame_ = 0;    // the dwell's last frame with a sample
  FrameId last_seen_frame_ = 0;  // the dwell's last frame with the track's OK (a sample or not)
  int64_t seen_frames_ = 0;      // the dwell's frames with the track's OK
  std::vector<Sample> samples_;

  // After confirmation.
  std::optional<MotionRequest> request_;
  Timestamp warning_since_;
  bool start_sent_ = false;
  FrameId last_enable_frame_ = 0;
  Timestamp last_enable_t_;

  // Re-arm: the later of the last motion end / reset and the last technician OK (or blind frame).
  Timestamp clear_since_;
};

}  // namespace gpos::workflow
