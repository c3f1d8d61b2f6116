// gpos/workflow/duty_cycle.cc: idle / active detector scheduling on injected time.
#include "gpos/workflow/duty_cycle.h"

#include <cmath>
#include <sstream>

namespace gpos::workflow {

Status DutyCycleOptions::Validate() const {
  std::ostringstream os;
  if (!(wake_hold_s >= 0 && std::isfinite(wake_hold_s)))
    os << "wake_hold_s must be finite and >= 0, got " << wake_hold_s;
  else if (idle_period_frames < 1)
    os << "idle_period_frames must be >= 1, got " << idle_period_frames;
  else
    return OkStatus();
  return InvalidArgumentError("DutyCycleOptions: " + os.str());
}

StatusOr<DutyCycle> DutyCycle::Create(const DutyCycleOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  return DutyCycle(options);
}

bool DutyCycle::ShouldRun(double t_s) {
  const int64_t frame = frames_seen_++;
  if (state_ == State::kActive &&
      !(last_technician_s_ && t_s - *last_technician_s_ <= options_.wake_hold_s))
    state_ = State::kIdle;
  bool run = true;
  if (state_ == State::kIdle && last_run_frame_)
    run = frame - *last_run_frame_ >= options_.idle_period_frames;
  if (run) {
    ++detector_runs_;
    last_run_frame_ = frame;
  }
  return run;
}

void DutyCycle::Report(double t_s, bool technician_seen) {
  if (!technician_seen) return;
  if (!last_technician_s_ || t_s > *last_technician_s_) last_technician_s_ = t_s;
  state_ = State::kActive;
}

double DutyCycle::fraction_saved() const {
  if (frames_seen_ == 0) return 0.0;
  return 1.0 - static_cast<double>(detector_runs_) / static_cast<double>(frames_seen_);
}

}  // namespace gpos::workflow
