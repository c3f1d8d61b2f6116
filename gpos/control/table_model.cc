// gpos/control/table_model.cc: the simulated table: command checks, latches, heartbeat
// supervision and a discrete-time trapezoidal motion with a slow zone (docs/table-modbus.md).
//
// Motion, per axis and 1 ms tick (dt): the velocity moves toward dir * allowed by at most
// accel * dt, where allowed is the least of
//   - the speed limit;
//   - the discrete braking speed a * (sqrt(dt^2/4 + 2 s / a) - dt/2) for the remaining distance
//     s, which is exactly the speed from which decelerating by a * dt per tick covers s (so the
//     profile stays within the acceleration limit to the end), and s / dt (land on the target);
//   - approaching the slow zone, the largest speed from which the ticks still outside it can bring
//     the speed down to the zone speed before the first position inside (ZoneApproachSteps), and
//     inside the zone the zone speed.
// A step that would cross the target lands on it (by at most accel * dt^2 / 8 = 25 nm at the
// defaults). The result is a trapezoid (or triangle) that reaches the target exactly.
#include "gpos/control/table_model.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace gpos::control {

namespace {

constexpr int64_t kTickUs = 1000;
constexpr double kTickS = 1e-3;
// The planner's slow zone is this much wider than the rule's on each side (floating-point margin).
constexpr double kZoneMarginMm = 0.05;

struct Zone {
  double lo, hi, v;
};

// Largest v from which decelerating by a*dt per tick (x += v*dt after each velocity update)
// stops within s: v^2/(2a) + v*dt/2 = s.
double BrakingSpeed(double s, double a, double dt) {
  return a * (std::sqrt(dt * dt / 4.0 + 2.0 * s / a) - dt / 2.0);
}

// Largest m >= 0 such that starting at vz + m*a*dt and decelerating by a*dt per tick, the ticks
// run faster than vz cover at most e (so none of them ends inside the zone):
//   D(m) = (j+1) vz dt + a dt^2 ((j+1) m - j(j+1)/2),  j = floor(m).
// From any m with D(m) <= e, one tick at that speed leaves e' >= D(m-1): the profile can always
// be followed within the acceleration limit.
double ZoneApproachSteps(double e, double vz, double a, double dt) {
  auto D = [&](double m) {
    const double j = std::floor(m);
    return (j + 1) * vz * dt + a * dt * dt * ((j + 1) * m - j * (j + 1) / 2.0);
  };
  if (D(0) > e) return 0.0;
  const double A = a * dt * dt / 2.0, B = vz * dt + A, C = vz * dt - e;
  double j = std::floor((-B + std::sqrt(std::max(0.0, B * B - 4 * A * C))) / (2 * A));
  if (!(j >= 0)) j = 0;
  while (D(j + 1) <= e) j += 1;
  while (j > 0 && D(j) > e) j -= 1;
  double f = (e - D(j)) / (a * dt * dt * (j + 1));
  f = std::clamp(f, 0.0, 1.0 - 1e-9);
  return j + f;
}

double ZoneSpeedLimit(double x, double dir, double target, const Zone& z, double a, double dt) {
  if (x >= z.lo && x <= z.hi) return z.v;
  double e;
  if (dir > 0 && x < z.lo && target > z.lo) {
    e = z.lo - x;
  } else if (dir < 0 && x > z.hi && target < z.hi) {
    e = x - z.hi;
  } else {
    return std::numeric_limits<double>::infinity();
  }
  return z.v + a * dt * ZoneApproachSteps(e, z.v, a, dt);
}

struct Profile {
  double vmax, accel;
  const Zone* zone;
};

// One tick toward `target`. Returns true when at rest on the target.
template <typename AxisT>
bool StepAxis(AxisT& ax, double target, const Profile& p, double dt) {
  const double d = target - ax.x;
  const double s = std::fabs(d);
  const double dir = d > 0 ? 1.0 : (d < 0 ? -1.0 : 0.0);
  double allowed = 0.0;
  if (s > 0) {
    allowed = std::min({p.vmax, BrakingSpeed(s, p.accel, dt), s / dt});
    if (p.zone != nullptr) {
      allowed = std::min(allowed, ZoneSpeedLimit(ax.x, dir, target, *p.zone, p.accel, dt));
    }
  }
  const double dv = p.accel * dt;
  const double v_new = std::clamp(dir * allowed, ax.v - dv, ax.v + dv);
  double x_new = ax.x + v_new * dt;
  if (dir == 0.0 || (target - x_new) * dir <= 0.0) x_new = target;  // on or across the target
  ax.x = x_new;
  ax.v = v_new;
  return ax.x == target && ax.v == 0.0;
}

template <typename AxisT>
void BrakeAxis(AxisT& ax, double decel, double dt) {
  if (ax.v > 0) {
    ax.v = std::max(0.0, ax.v - decel * dt);
  } else if (ax.v < 0) {
    ax.v = std::min(0.0, ax.v + decel * dt);
  }
  ax.x += ax.v * dt;
}

uint32_t SatU32(uint64_t v) { return v > 0xFFFFFFFFull ? 0xFFFFFFFFu : static_cast<uint32_t>(v); }

std::string Fmt(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c);
  return buf;
}

}  // namespace

const char* InjectedFaultName(InjectedFault f) {
  switch (f) {
    case InjectedFault::kNone:
      return "none";
    case InjectedFault::kStall:
      return "stall";
    case InjectedFault::kWrongDirection:
      return "wrong_direction";
    case InjectedFault::kOverspeed:
      return "overspeed";
    case InjectedFault::kFrozenFeedback:
      return "frozen_feedback";
    case InjectedFault::kDrive:
      return "drive";
  }
  return "unknown";
}

StatusOr<InjectedFault> ParseInjectedFault(const std::string& s, const std::string& what) {
  for (InjectedFault f : {InjectedFault::kStall, InjectedFault::kWrongDirection, InjectedFault::kOverspeed,
                          InjectedFault::kFrozenFeedback, InjectedFault::kDrive})
    if (s == InjectedFaultName(f)) return f;
  return InvalidArgumentError(what + ": '" + s +
                              "' is not one of stall, wrong_direction, overspeed, frozen_feedback, drive");
}

const char* TableEventCodeName(TableEventCode c) {
  switch (c) {
    case TableEventCode::kStartup:
      return "startup";
    case TableEventCode::kAccepted:
      return "accepted";
    case TableEventCode::kRejected:
      return "rejected";
    case TableEventCode::kArrived:
      return "arrived";
    case TableEventCode::kStopCommand:
      return "stop_command";
    case TableEventCode::kHeartbeatLost:
      return "heartbeat_lost";
    case TableEventCode::kManualInput:
      return "manual_input";
    case TableEventCode::kFault:
      return "fault";
    case TableEventCode::kReset:
      return "reset";
    case TableEventCode::kFaultInjected:
      return "fault_injected";
    case TableEventCode::kStandstill:
      return "standstill";
  }
  return "unknown";
}

std::string TableEvent::ToString() const {
  std::ostringstream o;
  char t[32];
  std::snprintf(t, sizeof(t), "%.3f s", time.seconds());
  o << t << " " << TableEventCodeName(code);
  if (code == TableEventCode::kRejected) {
    o << " " << RejectReasonName(reason);
    if (IsSecurityEvent(reason)) o << " (security)";
  }
  if (code == TableEventCode::kFault) o << " " << FaultCodeName(fault);
  if (command_id != 0 || sequence != 0) o << " id=" << command_id << " seq=" << sequence;
  if (!detail.empty()) o << ": " << detail;
  return o.str();
}

Status TableModelOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgumentError("table model: " + m); };
  const double nums[] = {longitudinal_min_mm,  longitudinal_max_mm, height_min_mm,
                         height_max_mm,        initial.position_mm, initial.height_mm,
                         bore_face_mm,         slow_zone_mm,        speed_limit_mm_s,
                         slow_zone_speed_mm_s, accel_mm_s2,         height_speed_limit_mm_s,
                         height_accel_mm_s2,   stop_decel_mm_s2,    overspeed_factor};
  for (double v : nums) {
    if (!std::isfinite(v)) return bad("every option must be a finite number");
    if (std::fabs(v) > 1e6)
      return bad("option value " + std::to_string(v) + " is out of range (|v| <= 1e6)");
  }
  if (!(longitudinal_min_mm < longitudinal_max_mm)) {
    return bad(Fmt("longitudinal_min_mm (%.3f) must be < longitudinal_max_mm (%.3f)",
                   longitudinal_min_mm, longitudinal_max_mm));
  }
  if (!(height_min_mm <= height_max_mm)) {
    return bad(
        Fmt("height_min_mm (%.3f) must be <= height_max_mm (%.3f)", height_min_mm, height_max_mm));
  }
  if (initial.position_mm < longitudinal_min_mm || initial.position_mm > longitudinal_max_mm ||
      initial.height_mm < height_min_mm || initial.height_mm > height_max_mm) {
    return bad(Fmt("initial position (%.3f, %.3f) mm is outside the travel", initial.position_mm,
                   initial.height_mm));
  }
  if (!(speed_limit_mm_s > 0)) return bad("speed_limit_mm_s must be > 0");
  if (!(slow_zone_speed_mm_s > 0 && slow_zone_speed_mm_s <= speed_limit_mm_s)) {
    return bad("slow_zone_speed_mm_s must be in (0, speed_limit_mm_s]");
  }
  if (!(slow_zone_mm >= 0)) return bad("slow_zone_mm must be >= 0");
  if (!(accel_mm_s2 > 0) || !(height_accel_mm_s2 > 0) || !(stop_decel_mm_s2 > 0)) {
    return bad("accelerations (accel_mm_s2, height_accel_mm_s2, stop_decel_mm_s2) must be > 0");
  }
  if (!(height_speed_limit_mm_s > 0)) return bad("height_speed_limit_mm_s must be > 0");
  if (!(overspeed_factor >= 1.0)) return bad("overspeed_factor must be >= 1");
  if (heartbeat_timeout_ms < 1 || heartbeat_timeout_ms > 10000) {
    return bad("heartbeat_timeout_ms must be in [1, 10000], got " +
               std::to_string(heartbeat_timeout_ms));
  }
  if (max_command_lifetime_ms < 1 || max_command_lifetime_ms > 60000) {
    return bad("max_command_lifetime_ms must be in [1, 60000], got " +
               std::to_string(max_command_lifetime_ms));
  }
  if (clock_skew_ms < 0 || clock_skew_ms > 1000) {
    return bad("clock_skew_ms must be in [0, 1000], got " + std::to_string(clock_skew_ms));
  }
  if (max_events < 1) return bad("max_events must be >= 1");
  Status k = ValidateMacKey(mac_key);
  if (!k.ok()) return k;
  return OkStatus();
}

TableLimits TableModelOptions::limits() const {
  TableLimits l;
  l.longitudinal_min_mm = longitudinal_min_mm;
  l.longitudinal_max_mm = longitudinal_max_mm;
  l.height_min_mm = height_min_mm;
  l.height_max_mm = height_max_mm;
  l.speed_limit_mm_s = speed_limit_mm_s;
  l.slow_zone_speed_mm_s = slow_zone_speed_mm_s;
  l.bore_face_mm = bore_face_mm;
  l.slow_zone_mm = slow_zone_mm;
  l.height_speed_limit_mm_s = height_speed_limit_mm_s;
  return l;
}

StatusOr<TableModel> TableModel::Create(const TableModelOptions& options) {
  Status s = options.Validate();
  if (!s.ok()) return s;
  return TableModel(options);
}

TableModel::TableModel(const TableModelOptions& options)
    : options_(options), now_(options.start), last_tick_(options.start) {
  lon_.x = options.initial.position_mm;
  hgt_.x = options.initial.height_mm;
  TableEvent e;
  e.time = now_;
  e.code = TableEventCode::kStartup;
  e.detail = Fmt("idle at (%.3f, %.3f) mm, nothing pending", lon_.x, hgt_.x);
  AddEvent(std::move(e));
}

void TableModel::AdvanceTo(Timestamp t) {
  if (t.us <= now_.us) return;
  while (last_tick_.us + kTickUs <= t.us) {
    last_tick_.us += kTickUs;
    now_ = last_tick_;
    Tick();
  }
  now_ = t;
  Supervise();
}

void TableModel::Step(double dt_s) {
  if (!(dt_s > 0) || !std::isfinite(dt_s)) return;
  AdvanceTo(Timestamp{now_.us + static_cast<int64_t>(std::llround(dt_s * 1e6))});
}

bool TableModel::HeartbeatFresh() const {
  return have_heartbeat_ &&
         now_.us - last_heartbeat_.us <= static_cast<int64_t>(options_.heartbeat_timeout_ms) * 1000;
}

void TableModel::Supervise() {
  if (injected_ == InjectedFault::kDrive && fault_ == FaultCode::kNone) {
    LatchFault(FaultCode::kDrive, "drive fault");
  }
  if (moving_ && !stop_latched_ && fault_ == FaultCode::kNone && !HeartbeatFresh()) {
    const double age_ms = have_heartbeat_ ? (now_.us - last_heartbeat_.us) * 1e-3 : -1.0;
    LatchStop(StopCause::kHeartbeatLost, Fmt("no heartbeat for %.3f ms (timeout %.0f ms)", age_ms,
                                             static_cast<double>(options_.heartbeat_timeout_ms)));
  }
}

void TableModel::Tick() {
  Supervise();
  if (moving_) {
    if (injected_ == InjectedFault::kStall) {
      lon_.v = 0;
      hgt_.v = 0;
    } else {
      const Zone zone{options_.bore_face_mm - options_.slow_zone_mm - kZoneMarginMm,
                      options_.bore_face_mm + options_.slow_zone_mm + kZoneMarginMm,
                      options_.slow_zone_speed_mm_s};
      Profile plon{options_.speed_limit_mm_s, options_.accel_mm_s2, &zone};
      if (injected_ == InjectedFault::kOverspeed) {
        plon.vmax = options_.speed_limit_mm_s * options_.overspeed_factor;
        plon.zone = nullptr;
      }
      const Profile phgt{options_.height_speed_limit_mm_s, options_.height_accel_mm_s2, nullptr};
      const bool lon_done = StepAxis(lon_, EffectiveLongitudinalTarget(), plon, kTickS);
      const bool hgt_done = StepAxis(hgt_, target_hgt_, phgt, kTickS);
      if (lon_done && hgt_done) {
        moving_ = false;
        TableEvent e;
        e.time = now_;
        e.code = TableEventCode::kArrived;
        e.command_id = last_accepted_id_;
        e.sequence = last_accepted_seq_;
        e.detail = Fmt("at (%.3f, %.3f) mm", lon_.x, hgt_.x);
        AddEvent(std::move(e));
      }
    }
  } else {
    BrakeAxis(lon_, options_.stop_decel_mm_s2, kTickS);
    BrakeAxis(hgt_, options_.stop_decel_mm_s2, kTickS);
    if (braking_ && lon_.v == 0 && hgt_.v == 0) {
      braking_ = false;
      last_overtravel_mm_ = std::fabs(lon_.x - brake_start_x_);
      TableEvent e;
      e.time = now_;
      e.code = TableEventCode::kStandstill;
      e.detail =
          Fmt("at (%.3f, %.3f) mm, overtravel %.3f mm", lon_.x, hgt_.x, *last_overtravel_mm_);
      AddEvent(std::move(e));
    }
  }
  // Hard ends of travel (reached only by a faulty motion).
  bool hit = false;
  if (lon_.x < options_.longitudinal_min_mm || lon_.x > options_.longitudinal_max_mm) {
    lon_.x = std::clamp(lon_.x, options_.longitudinal_min_mm, options_.longitudinal_max_mm);
    lon_.v = 0;
    hit = true;
  }
  if (hgt_.x < options_.height_min_mm || hgt_.x > options_.height_max_mm) {
    hgt_.x = std::clamp(hgt_.x, options_.height_min_mm, options_.height_max_mm);
    hgt_.v = 0;
    hit = true;
  }
  if (hit && fault_ == FaultCode::kNone) {
    LatchFault(FaultCode::kEndOfTravel, Fmt("end of travel at (%.3f, %.3f) mm", lon_.x, hgt_.x));
  }
}

double TableModel::EffectiveLongitudinalTarget() const {
  if (injected_ == InjectedFault::kWrongDirection) return 2.0 * mirror_about_ - target_lon_;
  return target_lon_;
}

// Ends any commanded motion; a table still in motion brakes (remembering where braking began, for
// the overtravel figure). Shared by every latched stop and fault.
void TableModel::BeginBraking() {
  if (moving_ || lon_.v != 0 || hgt_.v != 0) {
    if (!braking_) brake_start_x_ = lon_.x;
    braking_ = true;
  }
  moving_ = false;
}

void TableModel::LatchStop(StopCause cause, const std::string& detail) {
  if (!stop_latched_) {
    stop_latched_ = true;
    if (stop_cause_ == StopCause::kNone) stop_cause_ = cause;
  }
  BeginBraking();
  TableEvent e;
  e.time = now_;
  e.code = cause == StopCause::kHeartbeatLost ? TableEventCode::kHeartbeatLost
           : cause == StopCause::kManualInput ? TableEventCode::kManualInput
                                              : TableEventCode::kStopCommand;
  e.command_id = last_accepted_id_;
  e.sequence = last_accepted_seq_;
  e.detail = detail;
  AddEvent(std::move(e));
}

void TableModel::LatchFault(FaultCode fault, const std::string& detail) {
  if (fault_ != FaultCode::kNone) return;
  fault_ = fault;
  if (stop_cause_ == StopCause::kNone) stop_cause_ = StopCause::kFault;
  BeginBraking();
  TableEvent e;
  e.time = now_;
  e.code = TableEventCode::kFault;
  e.fault = fault;
  e.detail = detail;
  AddEvent(std::move(e));
}

RejectReason TableModel::Reject(RejectReason r, uint32_t id, uint32_t seq,
                                const std::string& detail) {
  last_rejection_ = r;
  last_rejected_id_ = id;
  ++rejections_;
  if (IsSecurityEvent(r)) ++security_events_;
  ++reject_counts_[static_cast<int>(r)];
  TableEvent e;
  e.time = now_;
  e.code = TableEventCode::kRejected;
  e.reason = r;
  e.command_id = id;
  e.sequence = seq;
  e.detail = detail;
  AddEvent(std::move(e));
  return r;
}

void TableModel::AddEvent(TableEvent e) {
  ++event_counts_[static_cast<int>(e.code)];
  events_.push_back(std::move(e));
  while (static_cast<int>(events_.size()) > options_.max_events) events_.pop_front();
}

RejectReason TableModel::SubmitCommand(const CommandBlock& b) {
  const uint32_t id = b.command_id, seq = b.sequence;
  if (!VerifyCommandMac(options_.mac_key, b)) {
    return Reject(RejectReason::kBadMac, id, seq, "MAC does not verify (unauthenticated command)");
  }
  if (id == 0 || seq == 0) {
    return Reject(RejectReason::kReservedValue, id, seq, "command id and sequence 0 are reserved");
  }
  if (have_sequence_ && seq == last_sequence_) {
    return Reject(RejectReason::kDuplicateSequence, id, seq,
                  "sequence " + std::to_string(seq) + " already seen");
  }
  if (have_sequence_ && seq < last_sequence_) {
    return Reject(RejectReason::kOutOfOrderSequence, id, seq,
                  "sequence " + std::to_string(seq) + " < last " + std::to_string(last_sequence_));
  }
  have_sequence_ = true;
  last_sequence_ = seq;
  if (std::find(recent_ids_.begin(), recent_ids_.end(), id) != recent_ids_.end()) {
    return Reject(RejectReason::kDuplicateCommandId, id, seq,
                  "command id " + std::to_string(id) + " used recently");
  }
  recent_ids_[recent_ids_next_] = id;
  recent_ids_next_ = (recent_ids_next_ + 1) % static_cast<int>(recent_ids_.size());

  const int32_t lifetime_ms = WireMsDiff(b.expires_ms, b.issued_ms);
  if (lifetime_ms <= 0 || lifetime_ms > options_.max_command_lifetime_ms) {
    return Reject(RejectReason::kBadLifetime, id, seq,
                  "expiry - issue = " + std::to_string(lifetime_ms) + " ms, must be in (0, " +
                      std::to_string(options_.max_command_lifetime_ms) + "]");
  }
  const uint32_t now_ms = ToWireMs(now_);
  const int32_t lead_ms = WireMsDiff(b.issued_ms, now_ms);
  if (lead_ms > options_.clock_skew_ms) {
    return Reject(RejectReason::kFromFuture, id, seq,
                  "issued " + std::to_string(lead_ms) + " ms ahead of the table clock (allowed " +
                      std::to_string(options_.clock_skew_ms) + ")");
  }
  const int32_t late_ms = WireMsDiff(now_ms, b.expires_ms);
  if (late_ms > 0) {
    return Reject(RejectReason::kExpired, id, seq,
                  "expired " + std::to_string(late_ms) + " ms ago (table clock)");
  }
  const double z = UmToMm(b.target_longitudinal_um), y = UmToMm(b.target_height_um);
  const TableLimits lim = options_.limits();
  if (!lim.ContainsLongitudinal(z) || !lim.ContainsHeight(y)) {
    return Reject(RejectReason::kOutOfRange, id, seq,
                  Fmt("target (%.3f, %.3f) mm outside the travel (refused, not clamped)", z, y));
  }
  if (fault_ != FaultCode::kNone) {
    return Reject(RejectReason::kFaultLatched, id, seq,
                  std::string("fault ") + FaultCodeName(fault_));
  }
  if (manual_) return Reject(RejectReason::kManualLatched, id, seq, "manual input latched");
  if (stop_latched_) {
    return Reject(RejectReason::kStopLatched, id, seq,
                  std::string("stop latched (") + StopCauseName(stop_cause_) + ")");
  }
  if (moving_) return Reject(RejectReason::kBusy, id, seq, "already moving");
  if (!HeartbeatFresh()) {
    return Reject(RejectReason::kNoHeartbeat, id, seq,
                  have_heartbeat_
                      ? Fmt("last heartbeat %.3f ms ago", (now_.us - last_heartbeat_.us) * 1e-3)
                      : std::string("no heartbeat yet"));
  }
  moving_ = true;
  target_lon_ = z;
  target_hgt_ = y;
  mirror_about_ = lon_.x;
  last_accepted_id_ = id;
  last_accepted_seq_ = seq;
  TableEvent e;
  e.time = now_;
  e.code = TableEventCode::kAccepted;
  e.command_id = id;
  e.sequence = seq;
  e.detail = Fmt("target (%.3f, %.3f) mm", z, y) + Fmt(" from (%.3f, %.3f) mm", lon_.x, hgt_.x);
  AddEvent(std::move(e));
  return RejectReason::kNone;
}

RejectReason TableModel::Heartbeat(uint16_t counter) {
  if (have_heartbeat_ && counter == last_counter_) {
    return Reject(RejectReason::kHeartbeatUnchanged, 0, 0,
                  "heartbeat counter " + std::to_string(counter) + " did not change");
  }
  have_heartbeat_ = true;
  last_counter_ = counter;
  last_heartbeat_ = now_;
  return RejectReason::kNone;
}

void TableModel::Stop() { LatchStop(StopCause::kStopCommand, "stop command"); }

RejectReason TableModel::Reset(uint16_t code) {
  if (code != kResetMagic) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "reset code 0x%04X, expected 0x%04X", code, kResetMagic);
    return Reject(RejectReason::kBadResetCode, 0, 0, buf);
  }
  if (moving_ || lon_.v != 0 || hgt_.v != 0) {
    return Reject(RejectReason::kResetWhileMoving, 0, 0,
                  Fmt("not at standstill (v = %.3f mm/s, %.3f mm/s)", lon_.v, hgt_.v));
  }
  if (injected_ == InjectedFault::kDrive) {
    return Reject(RejectReason::kFaultActive, 0, 0, "drive fault still present");
  }
  stop_latched_ = false;
  stop_cause_ = StopCause::kNone;
  manual_ = false;
  fault_ = FaultCode::kNone;
  braking_ = false;
  TableEvent e;
  e.time = now_;
  e.code = TableEventCode::kReset;
  e.detail = Fmt("idle at (%.3f, %.3f) mm; nothing resumes", lon_.x, hgt_.x);
  AddEvent(std::move(e));
  return RejectReason::kNone;
}

void TableModel::ManualInput(double longitudinal_mm, double height_mm) {
  if (!std::isfinite(longitudinal_mm)) longitudinal_mm = 0;
  if (!std::isfinite(height_mm)) height_mm = 0;
  manual_ = true;
  LatchStop(StopCause::kManualInput,
            Fmt("operator moved the table by (%.3f, %.3f) mm", longitudinal_mm, height_mm));
  braking_ = false;  // the operator's hand holds the table: no braking run-out
  lon_.v = 0;
  hgt_.v = 0;
  lon_.x = std::clamp(lon_.x + longitudinal_mm, options_.longitudinal_min_mm,
                      options_.longitudinal_max_mm);
  hgt_.x = std::clamp(hgt_.x + height_mm, options_.height_min_mm, options_.height_max_mm);
}

void TableModel::InjectFault(InjectedFault fault) {
  if (fault == injected_) return;
  if (fault == InjectedFault::kFrozenFeedback) frozen_ = status();
  if (fault == InjectedFault::kWrongDirection) mirror_about_ = lon_.x;
  injected_ = fault;
  TableEvent e;
  e.time = now_;
  e.code = TableEventCode::kFaultInjected;
  e.detail = InjectedFaultName(fault);
  AddEvent(std::move(e));
  if (fault == InjectedFault::kDrive) LatchFault(FaultCode::kDrive, "drive fault");
}

TableMotionState TableModel::state() const {
  if (fault_ != FaultCode::kNone) return TableMotionState::kFault;
  if (stop_latched_) return TableMotionState::kStopped;
  if (moving_) return TableMotionState::kMoving;
  return TableMotionState::kIdle;
}

std::optional<TableState> TableModel::target() const {
  if (!moving_) return std::nullopt;
  return TableState{target_lon_, target_hgt_};
}

TableStatus TableModel::status() const {
  TableStatus s;
  s.position_mm = lon_.x;
  s.height_mm = hgt_.x;
  s.velocity_mm_s = lon_.v;
  s.height_velocity_mm_s = hgt_.v;
  if (injected_ == InjectedFault::kFrozenFeedback) {
    s.position_mm = frozen_.position_mm;
    s.height_mm = frozen_.height_mm;
    s.velocity_mm_s = frozen_.velocity_mm_s;
    s.height_velocity_mm_s = frozen_.height_velocity_mm_s;
  }
  s.state = state();
  s.fault = fault_;
  s.stop_cause = stop_cause_;
  s.manual = manual_;
  s.last_accepted_id = last_accepted_id_;
  s.last_accepted_sequence = last_accepted_seq_;
  s.last_rejection = last_rejection_;
  s.last_rejected_id = last_rejected_id_;
  s.rejection_count = SatU32(rejections_);
  s.security_event_count = SatU32(security_events_);
  if (have_heartbeat_) {
    const int64_t age_ms = (now_.us - last_heartbeat_.us) / 1000;
    s.heartbeat_age_ms = static_cast<uint32_t>(std::min<int64_t>(age_ms, kHeartbeatAgeNever));
  } else {
    s.heartbeat_age_ms = kHeartbeatAgeNever;
  }
  s.table_time_ms = ToWireMs(now_);
  s.limits = options_.limits();
  s.heartbeat_timeout_ms = static_cast<uint32_t>(options_.heartbeat_timeout_ms);
  s.max_command_lifetime_ms = static_cast<uint32_t>(options_.max_command_lifetime_ms);
  s.clock_skew_ms = static_cast<uint32_t>(options_.clock_skew_ms);
  return s;
}

}  // namespace gpos::control
