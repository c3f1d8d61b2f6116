// gpos/control/table_model.h: a deterministic simulated patient table with injected time.
//
// The table side of SAFETY.md, enforced on its own (two independent checks, ARCHITECTURE.md):
//   - absolute targets only; out-of-range targets are refused, never clamped (rule 10);
//   - each command must carry a valid MAC (rule 3), a fresh sequence number and an unused id
//     (duplicates and out-of-order messages are refused: a message sent ten times moves the table
//     once, rule 1), an expiry at most max_command_lifetime_ms (200) after its issue time, and
//     must reach the table before its expiry on the table's own clock; an issue time may lead the
//     table's clock by at most clock_skew_ms (10), and expiry has no grace (rule 1);
//   - it accepts a command only at rest (idle), fault-free, with no latch and a fresh heartbeat;
//   - it stops by itself when, while moving, no heartbeat has arrived for more than
//     heartbeat_timeout_ms (150): a gap of exactly 150 ms continues, 151 ms stops (rule 2);
//   - a stop wins over everything and is latched, as are manual input and faults; only Reset()
//     clears them, at standstill, and nothing resumes by itself (rules 15, 17);
//   - start-up is idle with nothing pending (rule 18);
//   - speed <= speed_limit_mm_s (100), <= slow_zone_speed_mm_s (50) while the head end is within
//     slow_zone_mm (300) of the bore face (|position - bore_face_mm| <= 300), acceleration
//     <= accel_mm_s2; trapezoidal profiles to the absolute target, exact on arrival (rule 16).
//
// Frame and units: scanner frame, mm (docs/coordinate-frames.md). position = scanner z of the
// table-top's head end (nearest the bore, + into the bore), height = scanner y of the mattress.
// The defaults match the digital twin (gpos/sim/twin.h): gantry front face (the bore face) at
// z = -850 mm, table at (-900, -170) mm; travel z in [-1000, 2000] mm (from loading to the foot
// end at the isocentre), height in [-600, -100] mm.
//
// Time: AdvanceTo(t) / Step(dt) run fixed 1 ms ticks of model time (deterministic: the result
// does not depend on how the caller slices time); the heartbeat supervision runs at every tick
// and at t. Inputs (SubmitCommand, Heartbeat, Stop, Reset, ManualInput, InjectFault) act at now().
//
// Faults injected on command (InjectFault) model what the table cannot see itself, for the
// motion gate to catch (SAFETY 16): kStall (commanded, no motion, state stays "moving"),
// kWrongDirection (moves away from the target, mirrored about where the fault began),
// kOverspeed (overspeed_factor x speed limit, slow zone ignored), kFrozenFeedback (the reported
// position/height/velocity stop updating while the table keeps moving). kDrive is a fault the
// table reports (state fault, FaultCode::kDrive). Reaching a hard end of travel while moving
// latches FaultCode::kEndOfTravel.
//
// Outputs: status() (what the table reports, exactly what the status registers carry),
// true_state() (the physical table), events() (a bounded list with reason codes), counters.
// Failure modes: Create() returns kInvalidArgument for inconsistent options (naming the field);
// afterwards nothing fails: refusals are RejectReason values, also recorded as events.
//
//   TableModelOptions o;  o.mac_key = installer_key;
//   GPOS_ASSIGN_OR_RETURN(TableModel table, TableModel::Create(o));
//   table.Heartbeat(1);
//   RejectReason r = table.SubmitCommand(signed_block);     // RejectReason::kNone = accepted
//   table.AdvanceTo(Timestamp::FromMillis(40));             // 1 ms ticks of motion
//   TableStatus s = table.status();                         // position, state, last ids, ...
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <optional>
#include <string>
#include <vector>

#include "gpos/control/register_map.h"
#include "gpos/control/table_types.h"
#include "gpos/core/hand.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"

namespace gpos::control {

struct TableModelOptions {
  // Travel (scanner frame, mm).
  double longitudinal_min_mm = -1000.0;
  double longitudinal_max_mm = 2000.0;
  double height_min_mm = -600.0;
  double height_max_mm = -100.0;
  TableState initial{-900.0, -170.0};  // must lie inside the travel
  // Slow zone around the bore face: |position - bore_face_mm| <= slow_zone_mm.
  double bore_face_mm = -850.0;
  double slow_zone_mm = 300.0;
  // Longitudinal motion.
  double speed_limit_mm_s = 100.0;
  double slow_zone_speed_mm_s = 50.0;
  double accel_mm_s2 = 200.0;
  // Vertical motion.
  double height_speed_limit_mm_s = 25.0;
  double height_accel_mm_s2 = 100.0;
  // Braking on a stop, fault or lost heartbeat (both axes).
  double stop_decel_mm_s2 = 500.0;
  // Speed multiple of the kOverspeed fault.
  double overspeed_factor = 1.5;
  // Link rules (ms).
  int heartbeat_timeout_ms = 150;
  int max_command_lifetime_ms = 200;
  int clock_skew_ms = 10;
  // Installer key for the command MAC (>= 16 bytes).
  std::string mac_key;
  // Model time at creation.
  Timestamp start{};
  // Length of the event list (oldest dropped first; counters keep counting).
  int max_events = 256;

  Status Validate() const;
  TableLimits limits() const;
};

enum class InjectedFault {
  kNone,
  kStall,
  kWrongDirection,
  kOverspeed,
  kFrozenFeedback,
  kDrive,
};
const char* InjectedFaultName(InjectedFault f);  // "none" | "stall" | "wrong_direction" | ...
// The inverse for the injectable faults (not "none"); kInvalidArgument naming `what` (the option)
// and listing the valid names otherwise.
StatusOr<InjectedFault> ParseInjectedFault(const std::string& s, const std::string& what);

enum class TableEventCode : uint16_t {
  kStartup = 0,
  kAccepted = 1,
  kRejected = 2,  // reason says why; IsSecurityEvent(reason) marks security events
  kArrived = 3,
  kStopCommand = 4,
  kHeartbeatLost = 5,
  kManualInput = 6,
  kFault = 7,  // a reported fault latched (fault says which)
  kReset = 8,
  kFaultInjected = 9,  // simulation only: InjectFault (detail names the mode)
  kStandstill = 10,    // braking after a stop/fault ended; detail carries the overtravel
};
inline constexpr int kNumTableEventCodes = 11;
const char* TableEventCodeName(TableEventCode c);  // "startup" | "accepted" | ...

struct TableEvent {
  Timestamp time;
  TableEventCode code = TableEventCode::kStartup;
  RejectReason reason = RejectReason::kNone;  // for kRejected
  FaultCode fault = FaultCode::kNone;         // for kFault
  uint32_t command_id = 0;
  uint32_t sequence = 0;
  std::string detail;
  // "12.345 s rejected bad_mac id=7 seq=12 ..."
  std::string ToString() const;
};

class TableModel {
 public:
  static StatusOr<TableModel> Create(const TableModelOptions& options);

  // ---- time ----
  // Runs 1 ms ticks up to t; earlier times are ignored (time never goes back).
  void AdvanceTo(Timestamp t);
  void Step(double dt_s);
  Timestamp now() const { return now_; }

  // ---- inputs, all at now() ----
  // Checks, in order: MAC, reserved values, sequence, id, lifetime, issue time, expiry, range,
  // state, heartbeat. A MAC-valid command consumes its sequence number even when refused later.
  RejectReason SubmitCommand(const CommandBlock& block);
  // Counts only when the counter differs from the previous one (else kHeartbeatUnchanged).
  RejectReason Heartbeat(uint16_t counter);
  // Latches a stop in every state and brakes at stop_decel_mm_s2.
  void Stop();
  // Clears stop, manual and fault latches and returns to idle; refused with a reason when
  // `code` != kResetMagic, the table is not at standstill, or an injected kDrive fault persists.
  RejectReason Reset(uint16_t code = kResetMagic);
  // An operator moves the table by hand by (dz, dy) mm (clamped to the travel): any command is
  // cancelled at once and the manual latch is set.
  void ManualInput(double longitudinal_mm, double height_mm);
  // Simulation: the fault mode from now on (kNone clears it).
  void InjectFault(InjectedFault fault);

  // ---- outputs ----
  TableStatus status() const;  // what the table reports
  TableState true_state() const { return TableState{lon_.x, hgt_.x}; }
  double true_velocity_mm_s() const { return lon_.v; }
  double true_height_velocity_mm_s() const { return hgt_.v; }
  TableMotionState state() const;
  InjectedFault injected_fault() const { return injected_; }
  // The commanded target of the motion in progress (nullopt when none).
  std::optional<TableState> target() const;
  const std::deque<TableEvent>& events() const { return events_; }
  // Events of this kind since creation (not bounded by max_events).
  uint64_t event_count(TableEventCode c) const { return event_counts_[static_cast<int>(c)]; }
  uint64_t rejection_count(RejectReason r) const { return reject_counts_[static_cast<int>(r)]; }
  Timestamp last_heartbeat_time() const { return last_heartbeat_; }
  // Longitudinal distance travelled between the last stop/fault and standstill (mm).
  std::optional<double> last_stop_overtravel_mm() const { return last_overtravel_mm_; }
  const TableModelOptions& options() const { return options_; }

 private:
  struct Axis {
    double x = 0;  // mm
    double v = 0;  // mm/s
  };
  explicit TableModel(const TableModelOptions& options);
  void Tick();
  void Supervise();
  void BeginBraking();
  void LatchStop(StopCause cause, const std::string& detail);
  void LatchFault(FaultCode fault, const std::string& detail);
  RejectReason Reject(RejectReason r, uint32_t id, uint32_t seq, const std::string& detail);
  void AddEvent(TableEvent e);
  double EffectiveLongitudinalTarget() const;
  bool HeartbeatFresh() const;

  TableModelOptions options_;
  Timestamp now_;
  Timestamp last_tick_;
  Axis lon_, hgt_;
  // Motion in progress.
  bool moving_ = false;
  double target_lon_ = 0, target_hgt_ = 0;
  double mirror_about_ = 0;  // kWrongDirection: position the fault began at
  // Latches.
  bool stop_latched_ = false;
  StopCause stop_cause_ = StopCause::kNone;
  bool manual_ = false;
  FaultCode fault_ = FaultCode::kNone;
  bool braking_ = false;
  double brake_start_x_ = 0;
  std::optional<double> last_overtravel_mm_;
  // Link.
  bool have_heartbeat_ = false;
  uint16_t last_counter_ = 0;
  Timestamp last_heartbeat_;
  bool have_sequence_ = false;
  uint32_t last_sequence_ = 0;
  std::array<uint32_t, 64> recent_ids_{};
  int recent_ids_next_ = 0;
  uint32_t last_accepted_id_ = 0, last_accepted_seq_ = 0;
  RejectReason last_rejection_ = RejectReason::kNone;
  uint32_t last_rejected_id_ = 0;
  uint64_t rejections_ = 0, security_events_ = 0;
  // Simulation.
  InjectedFault injected_ = InjectedFault::kNone;
  TableStatus frozen_;  // kFrozenFeedback: the report at the moment the fault began
  // Records.
  std::deque<TableEvent> events_;
  std::array<uint64_t, kNumTableEventCodes> event_counts_{};
  std::array<uint64_t, kNumRejectReasons> reject_counts_{};
};

}  // namespace gpos::control
