// gpos/workflow/camera_health.h: the camera health monitor (SAFETY.md rule 11: frame age <= 100 ms,
// counter advancing, no freeze, rate >= 20 FPS, RGB and depth in sync, timestamps monotonic). It
// turns what the caller knows about each frame it receives (id, capture times, arrival time, a
// content fingerprint) into a healthy / unhealthy verdict with a reason, the `camera_healthy` of a
// WorkflowObservation. Like the rest of workflow it knows no images (the caller computes the
// fingerprint, e.g. io::FrameFingerprint) and reads no clock: every time is injected.
//
// Inputs: one FrameArrival per frame the caller receives, in arrival order: the frame id, its
// (colour) capture time, the depth image's own capture time when it has one, `now` = when the
// caller got the frame, on the SAME monotonic clock as the capture times (on virtual time: the
// source's delivery time, io::FaultyFrameSource::arrival()), and the fingerprint. Between frames,
// Check(now) at the heartbeat rate. Times are Timestamp (us); options in seconds / FPS. Feed the
// frames the perception actually sees: when a latest-frame queue drops frames, a pipeline slower
// than min_rate_fps reads as a low rate, on purpose (decisions on stale views are unsafe too);
// skipped ids are not a fault.
// Outputs: a CameraVerdict {healthy, reason}; reason is "" when healthy, else one or more of the
// reasons below joined with "; " in this (priority) order, the first being the most fundamental.
// Times in reasons are in ms (or s) with up to 3 decimals, trailing zeros dropped ("100.001 ms").
//
// Per-frame checks (OnFrame), each judged on this frame and the previous one only, with exact
// integer-microsecond boundaries (the limit itself is healthy):
//   "frame id not increasing"           id <= the previous frame's id
//   "timestamp went back 500 ms"        capture < the previous capture
//   "timestamp not increasing"          capture == the previous capture
//   "timestamp jumped 1.2 s"            the capture time advanced by more than max_jump_s MORE than
//                                       the arrival time did (dc - dnow > max_jump_s): a clock
//                                       jump. A real gap (a dropout: both advance) is no jump; it
//                                       shows as stale (Check) and then as a low rate.
//   "frame age 230 ms > 100 ms"         now - capture > max_frame_age_s (a delayed frame)
//   "capture time 2000 ms ahead of now" capture - now > max_frame_age_s: the camera clock runs
//                                       ahead of ours, so the age check cannot be trusted
//   "colour/depth skew 66 ms > 20 ms"   |capture - depth_capture| > max_sync_skew_s (when given)
//   "frozen: 3 identical frames"        freeze_frames fingerprints in a row are equal (2 of 3 is
//                                       healthy with the default 3)
//   "rate 5.0 FPS < 20 FPS"             fewer than N = ceil(min_rate_fps * rate_window_s) frames
//                                       arrived in (now - rate_window_s, now]; the rate shown is
//                                       count / rate_window_s. Exactly 20 FPS (a frame every 50 ms)
//                                       has 20 frames in every 1 s window: healthy.
//   "arrival time went back"            now < the previous frame's now (a caller bug); the rate
//                                       window restarts
// Start-up (unhealthy until shown healthy, as rule 18 starts idle): before any frame, "no frames
// yet". After the first frame and until the rate window has held N frames once, "starting: 12 of
// 20 frames in the 1 s rate window" (with the other reasons, if any), i.e. healthy from the N-th
// frame (0.63 s at 30 FPS, 0.95 s at exactly 20 FPS), because only then does the rate check mean
// something: N frames inside one window is a rate of at least min_rate_fps whatever came before.
// A camera slower than min_rate_fps stays unhealthy; once rate_window_s has passed since the first
// frame its reason is "rate ...". Start-up happens once per monitor (make a new one when the
// camera is reopened).
//
// Between frames (Check): "no frames yet" before the first frame; "stale: newest frame 230 ms old >
// 100 ms" when now - (the newest frame's capture time, or its arrival time if that is earlier)
// exceeds max_frame_age_s (a silent or dropped-out camera); otherwise the verdict of the last frame
// (freeze, rate, etc. persist between frames). The rate is judged at arrivals only (between
// frames a silent camera shows as stale first).
//
// Recovery (what clears each fault; nothing is latched here, the ConfirmationMachine latches the
// cancellation it causes): id, timestamp order, jump, age, ahead and skew clear on the next frame
// that passes that check against its predecessor (so a stepped clock costs one frame, a clock that
// stays offset keeps failing the age / ahead check); a freeze clears on the first frame with a
// different fingerprint; the rate clears once the window holds N frames again (after a 2 s
// dropout at 30 FPS: 20 frames, 0.63 s after the camera resumes); stale clears with the next frame
// (which then usually fails the rate until the window refills).
//
// Failure modes: invalid options are a Status from Create (the message names the field and value).
// Bad frames are never errors: they are unhealthy verdicts. Not thread-safe: one thread.
//
//   GPOS_ASSIGN_OR_RETURN(CameraHealthMonitor health, CameraHealthMonitor::Create({}));
//   per frame:   CameraVerdict v = health.OnFrame({frame.id, frame.timestamp, depth_t, now,
//                                                  io::FrameFingerprint(frame)});
//                obs.camera_healthy = v.healthy;   // v.reason into the log / audit
//   heartbeat:   if (!health.Check(now).healthy) ...  // and fsm.Tick(now)
#pragma once

#include <cstdint>
#include <deque>
#include <optional>
#include <string>

#include "gpos/core/status.h"
#include "gpos/core/time.h"

namespace gpos::workflow {

struct CameraHealthOptions {
  double max_frame_age_s = 0.100;  // now - capture time (rule 11); (0, 10]
  double min_rate_fps = 20.0;      // over the last rate_window_s (rule 11); (0, 1000]
  double rate_window_s = 1.0;      // (0, 60]; min_rate_fps * rate_window_s >= 1
  int freeze_frames = 3;           // this many identical fingerprints in a row = frozen; [2, 1000]
  double max_sync_skew_s = 0.020;  // |colour t - depth t|; [0, 10]
  double max_jump_s = 0.5;         // capture time advancing this much more than arrivals; (0, 3600]
  Status Validate() const;         // message names the field and value
};

struct FrameArrival {
  FrameId frame = 0;
  Timestamp capture;                       // the frame's (colour) capture time
  std::optional<Timestamp> depth_capture;  // when the depth has its own time
  Timestamp now;                           // when the caller got it (same monotonic clock)
  uint64_t fingerprint = 0;                // content hash from the caller (io::FrameFingerprint)
};

struct CameraVerdict {
  bool healthy = false;
  std::string reason;  // "" when healthy
};

class CameraHealthMonitor {
 public:
  static StatusOr<CameraHealthMonitor> Create(const CameraHealthOptions& o = {});

  CameraVerdict OnFrame(const FrameArrival& a);  // per frame the caller receives
  CameraVerdict Check(
      Timestamp now) const;  // between frames: stale when no frame for max_frame_age_s

  const CameraHealthOptions& options() const { return options_; }
  // Frames needed in the rate window: ceil(min_rate_fps * rate_window_s) (20 by default).
  int required_frames() const { return required_frames_; }
  // Frames that arrived in (last now - rate_window_s, last now].
  int frames_in_window() const { return static_cast<int>(arrivals_.size()); }
  int64_t frames_seen() const { return frames_seen_; }
  // The verdict of the last OnFrame ("no frames yet" before the first).
  const CameraVerdict& last_verdict() const { return last_verdict_; }

 private:
  explicit CameraHealthMonitor(const CameraHealthOptions& o);

  CameraHealthOptions options_;
  int64_t max_age_us_, window_us_, max_skew_us_, max_jump_us_;
  int required_frames_;

  int64_t frames_seen_ = 0;
  FrameId last_id_ = 0;
  Timestamp last_capture_, last_now_, first_now_;
  uint64_t last_fingerprint_ = 0;
  int identical_run_ = 0;
  bool window_filled_once_ = false;
  std::deque<int64_t> arrivals_;  // now.us of the frames in the rate window, ascending
  CameraVerdict last_verdict_{false, "no frames yet"};
};

}  // namespace gpos::workflow
