// gpos/control/table_types.cc: names of the table's codes.
#include "gpos/control/table_types.h"

#include <cstdio>

namespace gpos::control {

const char* TableMotionStateName(TableMotionState s) {
  switch (s) {
    case TableMotionState::kIdle:
      return "idle";
    case TableMotionState::kMoving:
      return "moving";
    case TableMotionState::kStopped:
      return "stopped";
    case TableMotionState::kFault:
      return "fault";
  }
  return "unknown";
}

const char* FaultCodeName(FaultCode f) {
  switch (f) {
    case FaultCode::kNone:
      return "none";
    case FaultCode::kDrive:
      return "drive";
    case FaultCode::kEndOfTravel:
      return "end_of_travel";
  }
  return "unknown";
}

const char* StopCauseName(StopCause c) {
  switch (c) {
    case StopCause::kNone:
      return "none";
    case StopCause::kStopCommand:
      return "stop_command";
    case StopCause::kHeartbeatLost:
      return "heartbeat_lost";
    case StopCause::kManualInput:
      return "manual_input";
    case StopCause::kFault:
      return "fault";
  }
  return "unknown";
}

const char* RejectReasonName(RejectReason r) {
  switch (r) {
    case RejectReason::kNone:
      return "none";
    case RejectReason::kBadMac:
      return "bad_mac";
    case RejectReason::kReservedValue:
      return "reserved_value";
    case RejectReason::kDuplicateSequence:
      return "duplicate_sequence";
    case RejectReason::kOutOfOrderSequence:
      return "out_of_order_sequence";
    case RejectReason::kDuplicateCommandId:
      return "duplicate_command_id";
    case RejectReason::kBadLifetime:
      return "bad_lifetime";
    case RejectReason::kFromFuture:
      return "from_future";
    case RejectReason::kExpired:
      return "expired";
    case RejectReason::kOutOfRange:
      return "out_of_range";
    case RejectReason::kStopLatched:
      return "stop_latched";
    case RejectReason::kManualLatched:
      return "manual_latched";
    case RejectReason::kFaultLatched:
      return "fault_latched";
    case RejectReason::kBusy:
      return "busy";
    case RejectReason::kNoHeartbeat:
      return "no_heartbeat";
    case RejectReason::kHeartbeatUnchanged:
      return "heartbeat_unchanged";
    case RejectReason::kBadResetCode:
      return "bad_reset_code";
    case RejectReason::kResetWhileMoving:
      return "reset_while_moving";
    case RejectReason::kFaultActive:
      return "fault_active";
  }
  return "unknown";
}

bool IsSecurityEvent(RejectReason r) {
  return r == RejectReason::kBadMac || r == RejectReason::kDuplicateSequence ||
         r == RejectReason::kOutOfOrderSequence || r == RejectReason::kDuplicateCommandId;
}

bool IsValidMotionState(uint16_t v) { return v <= 3; }
bool IsValidFaultCode(uint16_t v) { return v <= 2; }
bool IsValidStopCause(uint16_t v) { return v <= 4; }
bool IsValidRejectReason(uint16_t v) { return v < kNumRejectReasons; }

std::string TableStatus::ToString() const {
  char buf[512];
  std::snprintf(
      buf, sizeof(buf),
      "state=%s pos=%.3f mm height=%.3f mm v=%.3f mm/s vh=%.3f mm/s fault=%s stop_cause=%s "
      "manual=%d last_accepted=%u/%u last_rejection=%s (id %u) rejections=%u security=%u "
      "heartbeat_age=%u ms",
      TableMotionStateName(state), position_mm, height_mm, velocity_mm_s, height_velocity_mm_s,
      FaultCodeName(fault), StopCauseName(stop_cause), manual ? 1 : 0, last_accepted_id,
      last_accepted_sequence, RejectReasonName(last_rejection), last_rejected_id, rejection_count,
      security_event_count, heartbeat_age_ms);
  return buf;
}

}  // namespace gpos::control
