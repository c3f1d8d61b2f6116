// gpos/workflow/duty_cycle.h: the power-saving duty cycle (ARCHITECTURE.md: "with no technician
// in view the pipeline runs at a low duty cycle and wakes to full rate when one appears").
//
// Two states:
//   idle   (the start state): the detector runs on one frame in idle_period_frames (default 6:
//          5 Hz at 30 FPS): on the very first frame, then idle_period_frames frames after the
//          previous run (so after the active state, idle_period_frames after the last active run);
//   active: the detector runs on every frame. Entered at once when a detector run reports a
//          technician hand (the very next ShouldRun is true); left, back to idle, on the first
//          frame more than wake_hold_s (default 2 s) after a technician hand was last reported.
// Time is injected (monotonic seconds, the frame's capture time); nothing here reads a clock. A
// time that goes backwards is accepted: the hold is measured from the latest report, so the cycle
// stays active longer (the safe direction: more detection, not less).
//
// Inputs:  ShouldRun(t_s) once per frame; Report(t_s, technician_seen) after each detector run.
// Outputs: whether to run the detector on this frame; counters; the state's name.
// Failure modes: invalid options are a Status from Create (DutyCycleOptions::Validate).
//
//   GPOS_ASSIGN_OR_RETURN(DutyCycle duty, DutyCycle::Create(DutyCycleOptions{}));
//   for (const Frame& f : frames) {
//     const double t = f.timestamp.seconds();
//     if (!duty.ShouldRun(t)) continue;            // skip detection on this frame
//     auto dets = detector.Process(f);
//     duty.Report(t, AnyTechnicianHand(dets));
//   }
//   log("duty state={} saved={:.0f}%", duty.state_name(), 100 * duty.fraction_saved());
#pragma once

#include <cstdint>
#include <optional>

#include "gpos/core/status.h"

namespace gpos::workflow {

struct DutyCycleOptions {
  double wake_hold_s = 2.0;    // stay active this long after the last technician hand, s
  int idle_period_frames = 6;  // idle: run the detector on 1 frame in this many (1 = always)
  Status Validate() const;     // wake_hold_s finite and >= 0; idle_period_frames >= 1
};

class DutyCycle {
 public:
  enum class State { kIdle, kActive };

  static StatusOr<DutyCycle> Create(const DutyCycleOptions& options);

  // Call once per frame: true when the detector should run on this frame.
  bool ShouldRun(double t_s);
  // Call after a detector run: technician_seen = a technician (non-patient) hand was detected.
  void Report(double t_s, bool technician_seen);

  State state() const { return state_; }
  const char* state_name() const { return state_ == State::kIdle ? "idle" : "active"; }
  int64_t frames_seen() const { return frames_seen_; }
  int64_t detector_runs() const { return detector_runs_; }
  // 1 - detector_runs / frames_seen (0 before the first frame).
  double fraction_saved() const;
  const DutyCycleOptions& options() const { return options_; }

 private:
  explicit DutyCycle(const DutyCycleOptions& options) : options_(options) {}
  DutyCycleOptions options_;
  State state_ = State::kIdle;
  std::optional<double> last_technician_s_;
  std::optional<int64_t> last_run_frame_;  // frames_seen_ index of the last detector run
  int64_t frames_seen_ = 0;
  int64_t detector_runs_ = 0;
};

}  // namespace gpos::workflow
