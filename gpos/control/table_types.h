// gpos/control/table_types.h: the vocabulary shared by the patient table, its Modbus register map
// and its clients: motion states, fault codes, stop causes, rejection reasons (each with a stable
// number on the wire and a snake_case name), the travel limits and the status the table reports.
//
// Units and frames: millimetres in the scanner frame (docs/coordinate-frames.md): position_mm is
// the scanner z of the table-top's head end (the end nearest the bore; positive into the bore),
// height_mm the scanner y of the mattress surface. Velocities in mm/s (signed, + = increasing
// position / height). Times on the wire are milliseconds of the table's monotonic clock.
//
// Failure modes: none here (plain data). The numbers of the enums are part of the wire protocol
// (docs/table-modbus.md): append, never renumber.
//
//   TableStatus s = ...;                        // from TableController::ReadStatus()
//   if (s.state != TableMotionState::kIdle || s.manual) refuse("table not ready");
//   std::printf("%s\n", RejectReasonName(s.last_rejection));   // e.g. "bad_mac"
#pragma once

#include <cstdint>
#include <string>

#include "gpos/core/hand.h"

namespace gpos::control {

// What the table is doing. kStopped and kFault are latched until an explicit reset (SAFETY 17).
enum class TableMotionState : uint16_t {
  kIdle = 0,     // at rest, no command, accepts a new command
  kMoving = 1,   // executing an accepted command
  kStopped = 2,  // latched stop (stop command, heartbeat lost, manual input); may still be braking
  kFault = 3,    // latched fault the table itself detected (fault code says which)
};

// Faults the table itself detects and reports. Faults it cannot see (stall, wrong direction,
// overspeed, frozen feedback) are not reported: the motion gate must catch them (SAFETY 16).
enum class FaultCode : uint16_t {
  kNone = 0,
  kDrive = 1,        // drive / amplifier fault
  kEndOfTravel = 2,  // the table reached a hard end of travel while moving
};

// Why the table stopped (the first cause since the last reset).
enum class StopCause : uint16_t {
  kNone = 0,
  kStopCommand = 1,    // a write to the stop register (or TableModel::Stop)
  kHeartbeatLost = 2,  // no heartbeat for longer than the heartbeat timeout while moving
  kManualInput = 3,    // an operator moved the table by hand
  kFault = 4,          // a reported fault
};

// Why the table refused a command, a heartbeat or a reset. kNone = accepted.
enum class RejectReason : uint16_t {
  kNone = 0,
  kBadMac = 1,               // MAC does not verify (security event)
  kReservedValue = 2,        // command id or sequence is 0
  kDuplicateSequence = 3,    // sequence equal to the last one seen (replay; security event)
  kOutOfOrderSequence = 4,   // sequence lower than the last one seen (replay; security event)
  kDuplicateCommandId = 5,   // command id used recently (replay; security event)
  kBadLifetime = 6,          // expiry <= issue time, or expiry more than the max lifetime after it
  kFromFuture = 7,           // issue time ahead of the table's clock by more than the allowed skew
  kExpired = 8,              // the table's clock is past the expiry
  kOutOfRange = 9,           // target outside the travel range (refused, never clamped)
  kStopLatched = 10,         // a stop is latched: reset first
  kManualLatched = 11,       // manual input is latched: reset first
  kFaultLatched = 12,        // a fault is latched: reset first
  kBusy = 13,                // already moving (no retargeting: stop, then a new command)
  kNoHeartbeat = 14,         // no fresh heartbeat: the link is not healthy
  kHeartbeatUnchanged = 15,  // heartbeat counter did not change (not counted)
  kBadResetCode = 16,        // reset register written with a value other than kResetMagic
  kResetWhileMoving = 17,    // reset refused: the table is not at standstill yet
  kFaultActive = 18,         // reset refused: the fault condition is still present
};
inline constexpr int kNumRejectReasons = 19;

const char* TableMotionStateName(TableMotionState s);  // "idle" | "moving" | "stopped" | "fault"
const char* FaultCodeName(FaultCode f);                // "none" | "drive" | "end_of_travel"
const char* StopCauseName(StopCause c);                // "none" | "stop_command" | ...
const char* RejectReasonName(RejectReason r);          // "none" | "bad_mac" | ...
// Bad MAC and replays (duplicate / out-of-order sequence, reused id) are security events (SAFETY
// 3).
bool IsSecurityEvent(RejectReason r);
// True when v is a defined number of the enum (decoders reject anything else).
bool IsValidMotionState(uint16_t v);
bool IsValidFaultCode(uint16_t v);
bool IsValidStopCause(uint16_t v);
bool IsValidRejectReason(uint16_t v);

// Travel and speed limits as the table reports them (scanner frame, mm, mm/s).
struct TableLimits {
  double longitudinal_min_mm = 0;
  double longitudinal_max_mm = 0;
  double height_min_mm = 0;
  double height_max_mm = 0;
  double speed_limit_mm_s = 0;         // longitudinal, outside the slow zone
  double slow_zone_speed_mm_s = 0;     // longitudinal, inside the slow zone
  double bore_face_mm = 0;             // scanner z of the gantry's front face
  double slow_zone_mm = 0;             // half width: slow while |position - bore_face| <= this
  double height_speed_limit_mm_s = 0;  // vertical
  bool ContainsLongitudinal(double z_mm) const {
    return z_mm >= longitudinal_min_mm && z_mm <= longitudinal_max_mm;
  }
  bool ContainsHeight(double y_mm) const { return y_mm >= height_min_mm && y_mm <= height_max_mm; }
};

// Heartbeat age reported before the first heartbeat (and for ages of 65.535 s or more).
inline constexpr uint32_t kHeartbeatAgeNever = 65535;

// Everything the table reports (the status block of the register map).
struct TableStatus {
  double position_mm = 0;           // measured longitudinal position (scanner z, head end)
  double height_mm = 0;             // measured height (scanner y, mattress surface)
  double velocity_mm_s = 0;         // measured longitudinal velocity
  double height_velocity_mm_s = 0;  // measured vertical velocity
  TableMotionState state = TableMotionState::kIdle;
  FaultCode fault = FaultCode::kNone;
  StopCause stop_cause = StopCause::kNone;
  bool manual = false;            // manual input latched since the last reset
  uint32_t last_accepted_id = 0;  // 0 = none yet
  uint32_t last_accepted_sequence = 0;
  RejectReason last_rejection = RejectReason::kNone;
  uint32_t last_rejected_id = 0;  // command id of the last rejected command (0 if not a command)
  uint32_t rejection_count = 0;   // everything refused since start-up
  uint32_t security_event_count = 0;               // bad MACs and replays since start-up
  uint32_t heartbeat_age_ms = kHeartbeatAgeNever;  // saturates at 65535
  uint32_t table_time_ms = 0;                      // the table's monotonic clock (wraps at 2^32)
  TableLimits limits;
  uint32_t heartbeat_timeout_ms = 0;     // the table stops when a heartbeat is older than this
  uint32_t max_command_lifetime_ms = 0;  // expiry - issue time must be in (0, this]
  uint32_t clock_skew_ms = 0;  // allowed lead of a command's issue time over the table clock

  TableState position() const { return TableState{position_mm, height_mm}; }
  bool AtStandstill() const { return velocity_mm_s == 0.0 && height_velocity_mm_s == 0.0; }
  // "state=moving pos=-900.000 mm height=-170.000 mm v=50.000 mm/s fault=none manual=0 ..."
  std::string ToString() const;
};

}  // namespace gpos::control
