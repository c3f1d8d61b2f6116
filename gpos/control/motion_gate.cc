// gpos/control/motion_gate.cc: the motion gate (see motion_gate.h).
#include "gpos/control/motion_gate.h"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <utility>

namespace gpos::control {
namespace {

std::string Fmt(const char* fmt, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, fmt);
  std::vsnprintf(buf, sizeof(buf), fmt, ap);
  va_end(ap);
  return buf;
}

bool Finite(double v) { return std::isfinite(v); }

bool StatusFinite(const TableStatus& s) {
  return Finite(s.position_mm) && Finite(s.height_mm) && Finite(s.velocity_mm_s) &&
         Finite(s.height_velocity_mm_s) && Finite(s.limits.longitudinal_min_mm) &&
         Finite(s.limits.longitudinal_max_mm) && Finite(s.limits.height_min_mm) &&
         Finite(s.limits.height_max_mm) && Finite(s.limits.bore_face_mm) &&
         Finite(s.limits.slow_zone_mm) && Finite(s.limits.speed_limit_mm_s) &&
         Finite(s.limits.slow_zone_speed_mm_s) && Finite(s.limits.height_speed_limit_mm_s);
}

double Sign(double v) { return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0); }

// Length of [a, b] (either order) inside [lo, hi].
double Overlap(double a, double b, double lo, double hi) {
  const double x0 = std::max(std::min(a, b), lo);
  const double x1 = std::min(std::max(a, b), hi);
  return std::max(0.0, x1 - x0);
}

}  // namespace

Status MotionGateOptions::Validate() const {
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  if (!positive(max_lateral_mm)) return InvalidArgumentError("gate: max_lateral_mm must be > 0");
  if (!std::isfinite(travel_margin_mm) || travel_margin_mm < 0)
    return InvalidArgumentError("gate: travel_margin_mm must be >= 0");
  if (!positive(max_speed_mm_s)) return InvalidArgumentError("gate: max_speed_mm_s must be > 0");
  if (!positive(slow_zone_speed_mm_s) || slow_zone_speed_mm_s > max_speed_mm_s)
    return InvalidArgumentError("gate: slow_zone_speed_mm_s must be in (0, max_speed_mm_s]");
  if (!std::isfinite(slow_zone_mm) || slow_zone_mm < 0)
    return InvalidArgumentError("gate: slow_zone_mm must be >= 0");
  if (!std::isfinite(speed_tolerance_mm_s) || speed_tolerance_mm_s < 0)
    return InvalidArgumentError("gate: speed_tolerance_mm_s must be >= 0");
  if (!positive(wrong_direction_mm))
    return InvalidArgumentError("gate: wrong_direction_mm must be > 0");
  if (!positive(overshoot_mm)) return InvalidArgumentError("gate: overshoot_mm must be > 0");
  if (!positive(stall_s) || !positive(stall_progress_mm))
    return InvalidArgumentError("gate: stall_s and stall_progress_mm must be > 0");
  if (!positive(arrival_tolerance_mm))
    return InvalidArgumentError("gate: arrival_tolerance_mm must be > 0");
  if (!std::isfinite(duration_factor) || duration_factor < 1.0)
    return InvalidArgumentError("gate: duration_factor must be >= 1");
  if (!std::isfinite(duration_slack_s) || duration_slack_s < 0)
    return InvalidArgumentError("gate: duration_slack_s must be >= 0");
  if (command_lifetime_ms < 1 || command_lifetime_ms > 200)
    return InvalidArgumentError("gate: command_lifetime_ms must be in [1, 200] (SAFETY 1)");
  if (first_command_id == 0) return InvalidArgumentError("gate: first_command_id must be > 0");
  return OkStatus();
}

const char* GateStateName(GateState s) {
  switch (s) {
    case GateState::kIdle:
      return "idle";
    case GateState::kMoving:
      return "moving";
    case GateState::kLatched:
      return "latched";
  }
  return "unknown";
}

const char* GateStopCauseName(GateStopCause c) {
  switch (c) {
    case GateStopCause::kNone:
      return "none";
    case GateStopCause::kOperatorStop:
      return "operator_stop";
    case GateStopCause::kEnableLost:
      return "enable_lost";
    case GateStopCause::kHandInBoreZone:
      return "hand_in_bore_zone";
    case GateStopCause::kCameraUnhealthy:
      return "camera_unhealthy";
    case GateStopCause::kLinkLost:
      return "link_lost";
    case GateStopCause::kManualInput:
      return "manual_input";
    case GateStopCause::kTableFault:
      return "table_fault";
    case GateStopCause::kTableStopped:
      return "table_stopped";
    case GateStopCause::kOverspeed:
      return "overspeed";
    case GateStopCause::kWrongDirection:
      return "wrong_direction";
    case GateStopCause::kOvershoot:
      return "overshoot";
    case GateStopCause::kTimeout:
      return "timeout";
    case GateStopCause::kStall:
      return "stall";
    case GateStopCause::kNotAtTarget:
      return "not_at_target";
    case GateStopCause::kOther:
      return "other";
  }
  return "unknown";
}

const char* GateEventKindName(GateEventKind k) {
  switch (k) {
    case GateEventKind::kCommand:
      return "command";
    case GateEventKind::kRefused:
      return "refused";
    case GateEventKind::kArrived:
      return "arrived";
    case GateEventKind::kStop:
      return "stop";
    case GateEventKind::kStopFailed:
      return "stop_failed";
    case GateEventKind::kReset:
      return "reset";
    case GateEventKind::kResetRefused:
      return "reset_refused";
    case GateEventKind::kLinkError:
      return "link_error";
  }
  return "unknown";
}

std::string GateEvent::ToString() const {
  return Fmt("%.6f s %s: ", t.seconds(), GateEventKindName(kind)) + detail;
}

TableState MotionGate::TargetFor(const TableState& table, const Vec3d& p) {
  return TableState{table.position_mm - p.z(), table.height_mm - p.y()};
}

StatusOr<MotionGate> MotionGate::Create(TableController* table, MotionGateOptions options) {
  if (table == nullptr) return InvalidArgumentError("gate: no table controller given");
  GPOS_RETURN_IF_ERROR(options.Validate());
  return MotionGate(table, std::move(options));
}

MotionGate::MotionGate(TableController* table, MotionGateOptions options)
    : table_(table), options_(std::move(options)) {
  next_id_ = options_.first_command_id;
  next_sequence_ = 1;
}

void MotionGate::AddEvent(Timestamp now, GateEventKind kind, std::string detail) {
  events_.push_back(GateEvent{now, kind, std::move(detail)});
}

std::vector<GateEvent> MotionGate::TakeEvents() {
  std::vector<GateEvent> out;
  out.swap(events_);
  return out;
}

Status MotionGate::Refuse(Timestamp now, Status s) {
  AddEvent(now, GateEventKind::kRefused, s.ToString());
  return s;
}

double MotionGate::ExpectedSeconds(const TableState& from, const TableState& to,
                                   const TableLimits& l) const {
  const double v_fast = l.speed_limit_mm_s > 0 ? l.speed_limit_mm_s : options_.max_speed_mm_s;
  const double v_slow =
      l.slow_zone_speed_mm_s > 0 ? l.slow_zone_speed_mm_s : options_.slow_zone_speed_mm_s;
  const double v_hgt =
      l.height_speed_limit_mm_s > 0 ? l.height_speed_limit_mm_s : options_.max_speed_mm_s;
  const double dist = std::fabs(to.position_mm - from.position_mm);
  double slow = 0;
  if (l.slow_zone_mm > 0) {
    slow = Overlap(from.position_mm, to.position_mm, l.bore_face_mm - l.slow_zone_mm,
                   l.bore_face_mm + l.slow_zone_mm);
  }
  const double t_lon = slow / v_slow + (dist - slow) / v_fast;
  const double t_hgt = std::fabs(to.height_mm - from.height_mm) / v_hgt;
  return std::max(t_lon, t_hgt);
}

Status MotionGate::CheckIdle(Timestamp now, const char* again) {
  // Rule 17: latched until a deliberate reset; no second command while one is running.
  if (state_ == GateState::kLatched) {
    return Refuse(now, FailedPreconditionError(std::string("gate: latched after a stop (") +
                                               GateStopCauseName(latched_cause_) + "): reset and " +
                                               again));
  }
  if (state_ == GateState::kMoving) {
    return Refuse(now, FailedPreconditionError(
                           "gate: already moving (command " +
                           std::to_string(expected_ ? expected_->command_id : 0) +
                           "): no second target; stop, reset and " + again));
  }
  return OkStatus();
}

StatusOr<TableStatus> MotionGate::ReadTableForStart(Timestamp now) {
  // Rule 12: link and table, read fresh.
  Status hb = table_->Heartbeat();
  if (!hb.ok()) return Refuse(now, hb.WithContext("gate: link not healthy (heartbeat)"));
  StatusOr<TableStatus> read = table_->ReadStatus();
  if (read.ok()) last_status_ = *read;
  if (!read.ok()) return Refuse(now, read.status().WithContext("gate: link not healthy (status)"));
  const TableStatus& s = *read;
  if (!StatusFinite(s)) {
    return Refuse(
        now, InvalidArgumentError("gate: table status has non-finite numbers: " + s.ToString()));
  }
  if (s.manual) return Refuse(now, FailedPreconditionError("gate: table manual input latched"));
  if (s.fault != FaultCode::kNone || s.state == TableMotionState::kFault) {
    return Refuse(
        now, FailedPreconditionError(std::string("gate: table fault: ") + FaultCodeName(s.fault)));
  }
  if (s.state == TableMotionState::kStopped) {
    return Refuse(now, FailedPreconditionError(std::string("gate: table stop latched (") +
                                               StopCauseName(s.stop_cause) + "): reset first"));
  }
  if (s.state != TableMotionState::kIdle || !s.AtStandstill()) {
    return Refuse(now,
                  FailedPreconditionError(
                      Fmt("gate: table not at standstill (state %s, v = %.3f, %.3f mm/s)",
                          TableMotionStateName(s.state), s.velocity_mm_s, s.height_velocity_mm_s)));
  }
  return s;
}

Status MotionGate::CheckInTravel(Timestamp now, const TableState& to, const TableLimits& l) {
  // Rule 10: inside the travel with a margin; refused, never clamped.
  const double m = options_.travel_margin_mm;
  if (to.position_mm < l.longitudinal_min_mm + m || to.position_mm > l.longitudinal_max_mm - m) {
    return Refuse(now, OutOfRangeError(Fmt(
                           "gate: target longitudinal %.3f mm outside travel [%.3f, %.3f] mm less "
                           "a %.1f mm margin (refused, not clamped)",
                           to.position_mm, l.longitudinal_min_mm, l.longitudinal_max_mm, m)));
  }
  if (to.height_mm < l.height_min_mm + m || to.height_mm > l.height_max_mm - m) {
    return Refuse(now, OutOfRangeError(
                           Fmt("gate: target height %.3f mm outside travel [%.3f, %.3f] mm less a "
                               "%.1f mm margin (refused, not clamped)",
                               to.height_mm, l.height_min_mm, l.height_max_mm, m)));
  }
  return OkStatus();
}

Status MotionGate::SendStart(Timestamp now, const TableStatus& s, ExpectedMotion e,
                             const std::string& why) {
  // Rule 1: one absolute target, fresh id and sequence (also above anything the table accepted).
  next_id_ = std::max(next_id_, s.last_accepted_id + 1);
  next_sequence_ = std::max(next_sequence_, s.last_accepted_sequence + 1);
  if (next_id_ == 0) next_id_ = 1;
  if (next_sequence_ == 0) next_sequence_ = 1;
  AbsoluteTarget cmd;
  cmd.longitudinal_mm = e.target.position_mm;
  cmd.height_mm = e.target.height_mm;
  cmd.command_id = next_id_++;
  cmd.sequence = next_sequence_++;
  cmd.issued = now;
  cmd.expiry = Timestamp{now.us + static_cast<int64_t>(options_.command_lifetime_ms) * 1000};

  e.start = s.position();
  e.command_id = cmd.command_id;
  e.sequence = cmd.sequence;
  e.sent_at = now;
  e.expected_s = ExpectedSeconds(e.start, e.target, s.limits);
  e.timeout_s = options_.duration_factor * e.expected_s + options_.duration_slack_s;
  const std::string what =
      Fmt("command %u seq %u: (%.3f, %.3f) -> (%.3f, %.3f) mm ", cmd.command_id, cmd.sequence,
          e.start.position_mm, e.start.height_mm, e.target.position_mm, e.target.height_mm) +
      why + Fmt(", expected %.3f s, timeout %.3f s", e.expected_s, e.timeout_s);

  Status sent = table_->SendTarget(cmd);
  if (!sent.ok()) {
    // Was it accepted after all (e.g. a timeout after the write)? If we cannot prove it was not,
    // stop the table: never leave an unknown motion behind.
    StatusOr<TableStatus> after = table_->ReadStatus();
    const bool maybe_accepted = !after.ok() || after->last_accepted_id == cmd.command_id ||
                                after->state == TableMotionState::kMoving;
    if (maybe_accepted) {
      expected_ = e;
      Stop(now, GateStopCause::kLinkLost, "send failed, command state unknown: " + sent.ToString());
      return Status(sent.code(),
                    "gate: " + what + " not confirmed, table stopped: " + sent.message());
    }
    return Refuse(now, sent.WithContext("gate: table refused " + what));
  }
  expected_ = e;
  best_progress_[0] = best_progress_[1] = 0.0;
  stall_ref_mm_ = 0.0;
  stall_ref_t_ = now;
  state_ = GateState::kMoving;
  AddEvent(now, GateEventKind::kCommand, what);
  return OkStatus();
}

Status MotionGate::Start(Timestamp now, const GateRequest& req) {
  GPOS_RETURN_IF_ERROR(CheckIdle(now, "confirm again"));
  // Rule 4.
  const Vec3d& p = req.target_scanner_mm;
  if (!Finite(p.x()) || !Finite(p.y()) || !Finite(p.z())) {
    return Refuse(now, InvalidArgumentError(Fmt("gate: target must be finite, got (%g, %g, %g) mm",
                                                p.x(), p.y(), p.z())));
  }
  if (req.confirmed_at > now) {
    return Refuse(now,
                  InvalidArgumentError(Fmt("gate: confirmation time %.6f s is after now %.6f s",
                                           req.confirmed_at.seconds(), now.seconds())));
  }
  // Rules 9, 11.
  const std::string why = inputs_.reason.empty() ? "" : " (" + inputs_.reason + ")";
  if (!inputs_.calibration_ok)
    return Refuse(now, FailedPreconditionError("gate: calibration not ok" + why));
  if (!inputs_.models_ok)
    return Refuse(now, FailedPreconditionError("gate: models / config not ok" + why));
  if (!inputs_.audit_ok)
    return Refuse(now, FailedPreconditionError("gate: audit log not ok" + why));
  if (!inputs_.camera_healthy)
    return Refuse(now, FailedPreconditionError("gate: camera unhealthy" + why));
  if (std::fabs(p.x()) > options_.max_lateral_mm) {
    return Refuse(now, OutOfRangeError(Fmt(
                           "gate: target off the table's axis: lateral %.1f mm, at most %.1f mm",
                           p.x(), options_.max_lateral_mm)));
  }
  GPOS_ASSIGN_OR_RETURN(const TableStatus s, ReadTableForStart(now));
  ExpectedMotion e;
  e.target = TargetFor(s.position(), p);
  e.target_scanner_mm = p;
  e.track_id = req.track_id;
  GPOS_RETURN_IF_ERROR(CheckInTravel(now, e.target, s.limits));
  return SendStart(now, s, e,
                   Fmt("for point (%.1f, %.1f, %.1f) mm, track %d confirmed %.6f s", p.x(), p.y(),
                       p.z(), req.track_id, req.confirmed_at.seconds()));
}

Status MotionGate::StartCalibrationMove(Timestamp now, const TableState& target,
                                        const std::string& requested_by) {
  GPOS_RETURN_IF_ERROR(CheckIdle(now, "ask again"));
  if (!Finite(target.position_mm) || !Finite(target.height_mm)) {
    return Refuse(now, InvalidArgumentError(Fmt("gate: calibration target must be finite, got (%g, %g) mm",
                                                target.position_mm, target.height_mm)));
  }
  if (requested_by.empty()) {
    return Refuse(now, InvalidArgumentError(
                           "gate: a calibration move needs the installer's name or role (requested_by)"));
  }
  // Waived by name (there is no calibration yet, no gesture and no camera watch): calibration_ok,
  // models_ok, camera_healthy. Never waived: the audit log and everything the table reports.
  const std::string why = inputs_.reason.empty() ? "" : " (" + inputs_.reason + ")";
  if (!inputs_.audit_ok)
    return Refuse(now, FailedPreconditionError("gate: audit log not ok" + why));
  GPOS_ASSIGN_OR_RETURN(const TableStatus s, ReadTableForStart(now));
  ExpectedMotion e;
  e.target = target;
  e.calibration = true;
  GPOS_RETURN_IF_ERROR(CheckInTravel(now, e.target, s.limits));
  return SendStart(now, s, e,
                   "as a calibration move requested by " + requested_by +
                       " (waived: calibration, models, camera)");
}

Timestamp MotionGate::Stop(Timestamp now, GateStopCause cause, const std::string& detail) {
  const Status s = table_->Stop();  // first, before any bookkeeping
  const GateState before = state_;
  state_ = GateState::kLatched;
  if (latched_cause_ == GateStopCause::kNone) latched_cause_ = cause;
  std::string d = std::string(GateStopCauseName(cause)) + (detail.empty() ? "" : ": " + detail) +
                  " (was " + GateStateName(before) + ")";
  if (s.ok()) {
    stop_pending_ = false;
    AddEvent(now, GateEventKind::kStop, d);
  } else {
    stop_pending_ = true;
    AddEvent(now, GateEventKind::kStopFailed,
             d + "; " + s.ToString() + "; retrying, heartbeats withheld");
  }
  return now;
}

TickResult MotionGate::StopFromTick(Timestamp now, GateStopCause cause, const std::string& detail) {
  Stop(now, cause, detail);
  TickResult r;
  r.state = state_;
  r.stopped = true;
  r.cause = cause;
  r.detail = detail;
  return r;
}

std::optional<std::pair<GateStopCause, std::string>> MotionGate::CheckMotion(Timestamp now,
                                                                             const TableStatus& s) {
  using R = std::pair<GateStopCause, std::string>;
  const ExpectedMotion& e = *expected_;
  if (!StatusFinite(s)) return R{GateStopCause::kLinkLost, "non-finite table status"};
  if (!e.calibration && !inputs_.camera_healthy)
    return R{GateStopCause::kCameraUnhealthy, inputs_.reason};
  if (s.manual) return R{GateStopCause::kManualInput, "table reports manual input"};
  if (s.fault != FaultCode::kNone || s.state == TableMotionState::kFault) {
    return R{GateStopCause::kTableFault, std::string("fault ") + FaultCodeName(s.fault)};
  }
  if (s.state == TableMotionState::kStopped) {
    return R{GateStopCause::kTableStopped,
             std::string("table stopped: ") + StopCauseName(s.stop_cause)};
  }
  // Speed (rule 16).
  double lon_limit = options_.max_speed_mm_s;
  bool slow = false;
  if (s.limits.slow_zone_mm > 0 &&
      std::fabs(s.position_mm - s.limits.bore_face_mm) <= options_.slow_zone_mm) {
    lon_limit = options_.slow_zone_speed_mm_s;
    slow = true;
  }
  if (std::fabs(s.velocity_mm_s) > lon_limit + options_.speed_tolerance_mm_s) {
    return R{GateStopCause::kOverspeed,
             Fmt("longitudinal %.3f mm/s > %.1f mm/s%s at %.3f mm", s.velocity_mm_s, lon_limit,
                 slow ? " (slow zone)" : "", s.position_mm)};
  }
  if (std::fabs(s.height_velocity_mm_s) > options_.max_speed_mm_s + options_.speed_tolerance_mm_s) {
    return R{GateStopCause::kOverspeed, Fmt("vertical %.3f mm/s > %.1f mm/s",
                                            s.height_velocity_mm_s, options_.max_speed_mm_s)};
  }
  // Direction and overshoot, per axis, against the expected motion.
  struct Axis {
    const char* name;
    double start, target, pos;
  };
  const Axis axes[2] = {{"longitudinal", e.start.position_mm, e.target.position_mm, s.position_mm},
                        {"height", e.start.height_mm, e.target.height_mm, s.height_mm}};
  for (int i = 0; i < 2; ++i) {
    const Axis& a = axes[i];
    const double dir = Sign(a.target - a.start);
    if (dir == 0) {
      if (std::fabs(a.pos - a.start) > options_.wrong_direction_mm) {
        return R{GateStopCause::kWrongDirection,
                 Fmt("%s moved %.3f mm, none expected", a.name, a.pos - a.start)};
      }
      continue;
    }
    // Movement against the expected direction, from the furthest point reached so far (a table
    // that reverses half-way is caught within wrong_direction_mm, not only behind its start).
    const double progress = (a.pos - a.start) * dir;
    best_progress_[i] = std::max(best_progress_[i], progress);
    const double back = best_progress_[i] - progress;
    if (back > options_.wrong_direction_mm) {
      return R{GateStopCause::kWrongDirection,
               Fmt("%s %.3f mm against the expected direction (%.3f -> %.3f mm, now %.3f mm)",
                   a.name, back, a.start, a.target, a.pos)};
    }
    const double past = (a.pos - a.target) * dir;
    if (past > options_.overshoot_mm) {
      return R{GateStopCause::kOvershoot,
               Fmt("%s %.3f mm past the target %.3f mm", a.name, past, a.target)};
    }
  }
  const double elapsed = SecondsBetween(e.sent_at, now);
  const double progress_mm = best_progress_[0] + best_progress_[1];
  if (progress_mm >= stall_ref_mm_ + options_.stall_progress_mm) {
    stall_ref_mm_ = progress_mm;
    stall_ref_t_ = now;
  }
  const bool there =
      std::fabs(s.position_mm - e.target.position_mm) <= options_.arrival_tolerance_mm &&
      std::fabs(s.height_mm - e.target.height_mm) <= options_.arrival_tolerance_mm;
  if (!there && s.state == TableMotionState::kIdle) {
    return R{GateStopCause::kNotAtTarget,
             Fmt("table idle at (%.3f, %.3f) mm, target (%.3f, %.3f) mm", s.position_mm,
                 s.height_mm, e.target.position_mm, e.target.height_mm)};
  }
  if (!there && SecondsBetween(stall_ref_t_, now) > options_.stall_s) {
    return R{GateStopCause::kStall,
             Fmt("no progress for %.3f s (< %.1f mm) at (%.3f, %.3f) mm, target (%.3f, %.3f) mm",
                 SecondsBetween(stall_ref_t_, now), options_.stall_progress_mm, s.position_mm,
                 s.height_mm, e.target.position_mm, e.target.height_mm)};
  }
  if (!(there && s.AtStandstill()) && elapsed > e.timeout_s) {
    return R{GateStopCause::kTimeout,
             Fmt("%.3f s > %.3f s (expected %.3f s) at (%.3f, %.3f) mm, target (%.3f, %.3f) mm",
                 elapsed, e.timeout_s, e.expected_s, s.position_mm, s.height_mm,
                 e.target.position_mm, e.target.height_mm)};
  }
  return std::nullopt;
}

TickResult MotionGate::Tick(Timestamp now) {
  TickResult r;
  if (stop_pending_) {
    // The stop did not get through: retry, and send no heartbeat so the table stops by itself.
    const Status s = table_->Stop();
    if (s.ok()) {
      stop_pending_ = false;
      AddEvent(now, GateEventKind::kStop, "stop delivered on retry");
    }
    r.state = state_;
    return r;
  }
  const Status hb = table_->Heartbeat();
  StatusOr<TableStatus> read = hb.ok() ? table_->ReadStatus() : StatusOr<TableStatus>(hb);
  if (read.ok()) last_status_ = *read;
  if (state_ != GateState::kMoving) {
    if (!read.ok() && link_ok_) AddEvent(now, GateEventKind::kLinkError, read.status().ToString());
    link_ok_ = read.ok();
    r.state = state_;
    return r;
  }
  if (!hb.ok()) return StopFromTick(now, GateStopCause::kLinkLost, "heartbeat: " + hb.ToString());
  if (!read.ok()) {
    return StopFromTick(now, GateStopCause::kLinkLost, "status: " + read.status().ToString());
  }
  if (auto stop = CheckMotion(now, *read)) return StopFromTick(now, stop->first, stop->second);
  const TableStatus& s = *read;
  const ExpectedMotion& e = *expected_;
  if (std::fabs(s.position_mm - e.target.position_mm) <= options_.arrival_tolerance_mm &&
      std::fabs(s.height_mm - e.target.height_mm) <= options_.arrival_tolerance_mm &&
      s.AtStandstill()) {
    state_ = GateState::kIdle;
    AddEvent(now, GateEventKind::kArrived,
             Fmt("command %u at (%.3f, %.3f) mm after %.3f s", e.command_id, s.position_mm,
                 s.height_mm, SecondsBetween(e.sent_at, now)));
    r.arrived = true;
  }
  r.state = state_;
  return r;
}

Status MotionGate::Reset(Timestamp now) {
  if (state_ == GateState::kMoving) {
    Status s = FailedPreconditionError("gate: reset while moving: stop first");
    AddEvent(now, GateEventKind::kResetRefused, s.ToString());
    return s;
  }
  if (stop_pending_) {
    // Never clear a latch whose stop did not reach the table.
    Status s = FailedPreconditionError("gate: reset: the stop has not been delivered yet");
    AddEvent(now, GateEventKind::kResetRefused, s.ToString());
    return s;
  }
  StatusOr<TableStatus> read = table_->ReadStatus();
  if (read.ok()) last_status_ = *read;
  if (!read.ok()) {
    Status s = read.status().WithContext("gate: reset: cannot read the table");
    AddEvent(now, GateEventKind::kResetRefused, s.ToString());
    return s;
  }
  if (read->state == TableMotionState::kStopped || read->state == TableMotionState::kFault ||
      read->manual || read->fault != FaultCode::kNone) {
    Status t = table_->Reset();
    if (!t.ok()) {
      Status s = t.WithContext("gate: reset: the table refused");
      AddEvent(now, GateEventKind::kResetRefused, s.ToString());
      return s;
    }
  }
  AddEvent(now, GateEventKind::kReset,
           std::string("was ") + GateStateName(state_) + " (" + GateStopCauseName(latched_cause_) +
               "); idle, nothing pending");
  state_ = GateState::kIdle;
  latched_cause_ = GateStopCause::kNone;
  expected_.reset();
  return OkStatus();
}

}  // namespace gpos::control
