// gpos/control/motion_gate.h: the one and only sender of patient-table commands (SAFETY.md
// "Architecture").
//
// What it does: turns one confirmed target point into one absolute table command, after checking
// every start condition it is responsible for (SAFETY 1-4, 9-12, 18), supervises the motion that
// follows against what it expected (SAFETY 16), stops the table at once on any cause (SAFETY 14,
// 15) and stays latched until a deliberate Reset (SAFETY 17). It is deterministic: no threads, no
// clocks, no images, no networks. Every method takes the caller's monotonic `now` (Timestamp, µs,
// the clock shared with the table, as TableController defines it), so all rules are unit-testable
// with injected time. It talks to the table only through a TableController* it does not own.
//
// Frames and units (docs/coordinate-frames.md): scanner frame, millimetres; origin at the
// isocentre, +z into the bore, +y up, x lateral. The table reports position_mm = scanner z of the
// table-top's head end and height_mm = scanner y of the mattress. The table moves the patient
// rigidly, so to bring a point P (scanner mm, on or in the patient) to the isocentre:
//   new position_mm = current position_mm - P.z    (the table moves longitudinally by -P.z)
//   new height_mm   = current height_mm   - P.y    (the table moves vertically by -P.y)
// e.g. P = (0, 40, -1500): the table moves 1500 mm into the bore and 40 mm down. x cannot be
// corrected by the table: it stays as a lateral offset (a knee or a shoulder coil lies off the axis),
// but a point further out than the table top's half width cannot be on the patient:
// |P.x| > max_lateral_mm (250) is refused ("target off the table's axis").
// "current" is the position the table reports when Start() reads its status.
//
// Inputs:
//   SetInputs(GateInputs): the caller's verdicts on calibration (SAFETY 9: present, checksum,
//     residual), models / config checksums (9), the audit log (writable), and the camera (11:
//     frame age <= 100 ms, counter advancing, rate, sync — all judged by the caller; the gate takes
//     a bool and a reason). Start() refuses unless all are true; Tick() stops a motion when the
//     camera turns unhealthy (15). Default: all false (start-up can never move, SAFETY 18).
//   Start(now, GateRequest): target_scanner_mm (the point to bring to the isocentre), track_id and
//     confirmed_at (the confirming hand and time, for the record; confirmed_at must not be after
//     now).
//   Tick(now): at >= 20 Hz, always (idle, moving or latched): heartbeat (SAFETY 2), status, checks.
//   Stop(now, cause, detail): operator stop, enable lost (hold mode, 14), hand in the bore-entry
//     zone, ... — from the caller; sent at once, whatever the state (15).
//   Reset(now): the deliberate reset (17); clears the gate's latch (and the table's, at
//     standstill); never moves the table.
// Outputs: Status of Start / Reset (a refusal says why; a refusal never sends a command), a
//   TickResult per Tick (state, arrived / stopped this tick and why), state(), the expected motion
//   of the current / last command, and events(): every command, refusal, stop, arrival and reset
//   as {t, kind, detail} for the caller's audit log (SAFETY 19; TakeEvents() drains them).
//
// Start() sends ONE absolute target (AbsoluteTarget: unique command id, increasing sequence,
// issued = now, expiry = now + command_lifetime_ms <= 200 ms) only if ALL hold:
//   - the gate is idle: not latched after a stop / fault (17), not already moving (no duplicate
//     or second start: a new target needs a stop, a reset and a new confirmation);
//   - every number is finite (4), confirmed_at <= now;
//   - calibration_ok, models_ok, audit_ok (9) and camera_healthy (11);
//   - |P.x| <= max_lateral_mm;
//   - the table answers a heartbeat and a fresh status read (12) whose numbers are finite, and
//     reports: state idle, at standstill, no fault, no stop latched, no manual input;
//   - the absolute target lies inside the reported travel shrunk by travel_margin_mm (5) on each
//     side (10): refused, never clamped;
//   - the table accepts the command. If SendTarget fails and a status read cannot prove the
//     command was NOT accepted, the gate stops the table and latches (never an unknown motion).
// Tick() during a motion stops the table (latched) with a cause on: heartbeat or status error
//   (link lost), non-finite status, camera unhealthy, manual input, table fault, table stopped by
//   itself, |speed| > 100 mm/s (> 50 mm/s while |position - bore face| <= 300 mm, when the table
//   reports a slow zone) + speed_tolerance_mm_s (1) on either axis; wrong direction: > 5 mm back
//   against the expected direction from the furthest point reached, on either axis (an axis not
//   meant to move may drift at most 5 mm); overshoot: > 5 mm past the target; a table reporting
//   idle while not at the target (frozen feedback, lost command); no progress (>= 1 mm summed over
//   the axes) for 1 s away from the target (stall, frozen feedback); duration > 1.5 x expected +
//   1 s. Arrival: within 1 mm on both axes and at standstill -> idle, done.
// Expected duration: per axis distance / speed (longitudinal: the part inside the slow zone at the
//   slow speed), axes in parallel, max of the two; speeds from the table's reported limits (the
//   gate's own limits where the table reports none).
//
// Failure modes: Create() → kInvalidArgument for a null controller or inconsistent options.
//   Start() refusals: kFailedPrecondition (latched, moving, preconditions, table state, link),
//   kInvalidArgument (non-finite numbers, confirmed in the future), kOutOfRange (lateral offset,
//   outside travel), or the table's own code. Reset(): kFailedPrecondition while moving, or the
//   table's refusal (e.g. not at standstill yet) — the gate then stays latched. Stop() cannot fail:
//   if the stop cannot be delivered it is recorded (kStopFailed), retried on every Tick, and no
//   heartbeats are sent meanwhile so the table's own watchdog stops it within 150 ms (SAFETY 2).
//
//   SimTableController table(&model, key);            // or ModbusTableClient
//   GPOS_RETURN_IF_ERROR(table.Connect());
//   GPOS_ASSIGN_OR_RETURN(MotionGate gate, MotionGate::Create(&table));
//   GateInputs in;  in.calibration_ok = in.models_ok = in.audit_ok = in.camera_healthy = true;
//   gate.SetInputs(in);                                // refreshed by the caller every cycle
//   Status s = gate.Start(now, {Vec3d(0, 40, -1500), /*track_id=*/3, confirmed_at});
//   if (!s.ok()) ShowOperator(s.message());            // nothing was sent
//   every 50 ms:  TickResult r = gate.Tick(now);       // r.arrived / r.stopped + r.cause
//   on the console's stop:  gate.Stop(now, GateStopCause::kOperatorStop);
//   for (const GateEvent& e : gate.TakeEvents()) audit.Append(e.ToString());
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gpos/control/table_controller.h"
#include "gpos/control/table_types.h"
#include "gpos/core/geometry.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"

namespace gpos::control {

struct MotionGateOptions {
  double max_lateral_mm = 250.0;          // |P.x| above this (off the table top): refused
  double travel_margin_mm = 5.0;          // target must lie this far inside the travel
  double max_speed_mm_s = 100.0;          // either axis
  double slow_zone_speed_mm_s = 50.0;     // longitudinal, near the bore face
  double slow_zone_mm = 300.0;            // |position - bore_face_mm| <= this is the slow zone
  double speed_tolerance_mm_s = 1.0;      // measurement allowance on the speed limits
  double wrong_direction_mm = 5.0;        // movement against the expected direction
  double overshoot_mm = 5.0;              // movement past the target
  double arrival_tolerance_mm = 1.0;      // both axes, at standstill
  double duration_factor = 1.5;           // timeout = factor x expected + slack
  double duration_slack_s = 1.0;
  // Stall / frozen feedback: a motion whose summed progress along the expected direction has not
  // grown by stall_progress_mm for stall_s (away from the target) is stopped at once, long before
  // the duration timeout of a 30 s motion.
  double stall_s = 1.0;
  double stall_progress_mm = 1.0;
  int command_lifetime_ms = 100;          // expiry - issued, in [1, 200]
  uint32_t first_command_id = 1;          // ids / sequences also start above the table's last

  Status Validate() const;
};

// The caller's verdicts (SAFETY 9, 11). All false by default: nothing moves at start-up.
struct GateInputs {
  bool calibration_ok = false;
  bool models_ok = false;
  bool audit_ok = false;
  bool camera_healthy = false;
  std::string reason;  // why something is false, quoted in the refusal / stop
};

// What to move: the point (scanner frame, mm) to bring to the isocentre.
struct GateRequest {
  Vec3d target_scanner_mm = Vec3d::Zero();
  int track_id = -1;
  Timestamp confirmed_at;
};

enum class GateState {
  kIdle = 0,     // ready; nothing pending
  kMoving = 1,   // one command sent and being supervised
  kLatched = 2,  // stopped; Start refused until Reset
};
const char* GateStateName(GateState s);  // "idle" | "moving" | "latched"

enum class GateStopCause {
  kNone = 0,
  kOperatorStop,     // console / command stop (wins over everything)
  kEnableLost,       // hold mode: the technician's OK is gone (SAFETY 14)
  kHandInBoreZone,   // a hand or arm entered the bore-entry zone
  kCameraUnhealthy,  // from the caller, or GateInputs.camera_healthy false during a motion
  kLinkLost,         // heartbeat / status / send error, non-finite status
  kManualInput,      // the table reports manual input
  kTableFault,       // the table reports a fault
  kTableStopped,     // the table stopped by itself (heartbeat lost, ...)
  kOverspeed,
  kWrongDirection,
  kOvershoot,
  kTimeout,          // longer than duration_factor x expected + slack
  kStall,            // no progress for stall_s (stall, frozen position feedback)
  kNotAtTarget,      // the table reports idle away from the target
  kOther,
};
const char* GateStopCauseName(GateStopCause c);  // "operator_stop" | "enable_lost" | ...

enum class GateEventKind {
  kCommand = 0,   // a target was sent and accepted
  kRefused,       // Start refused (nothing sent)
  kArrived,
  kStop,          // a stop was sent (detail: cause)
  kStopFailed,    // the stop could not be delivered (retried on each Tick)
  kReset,
  kResetRefused,
  kLinkError,     // while idle / latched (while moving a link error is a kStop)
};
const char* GateEventKindName(GateEventKind k);  // "command" | "refused" | ...

struct GateEvent {
  Timestamp t;
  GateEventKind kind = GateEventKind::kCommand;
  std::string detail;
  std::string ToString() const;  // "12.345678 s stop: wrong_direction: ..."
};

// The motion the gate expects after its last command (scanner frame, mm; seconds).
struct ExpectedMotion {
  TableState start;
  TableState target;
  Vec3d target_scanner_mm = Vec3d::Zero();  // zero for a calibration move
  int track_id = -1;
  bool calibration = false;  // StartCalibrationMove: an installer's move, no camera watch
  uint32_t command_id = 0;
  uint32_t sequence = 0;
  Timestamp sent_at;
  double expected_s = 0;  // nominal duration
  double timeout_s = 0;   // duration_factor x expected_s + duration_slack_s
};

struct TickResult {
  GateState state = GateState::kIdle;
  bool arrived = false;  // the motion completed in this Tick
  bool stopped = false;  // the gate stopped the table in this Tick
  GateStopCause cause = GateStopCause::kNone;
  std::string detail;
};

class MotionGate {
 public:
  static StatusOr<MotionGate> Create(TableController* table, MotionGateOptions options = {});

  void SetInputs(const GateInputs& inputs) { inputs_ = inputs; }
  const GateInputs& inputs() const { return inputs_; }

  Status Start(Timestamp now, const GateRequest& request);
  // An installer's move to an absolute table state while calibrating (gpos calibrate --table):
  // there is no calibration yet, no gesture and nothing for the camera pipeline to watch, so
  // calibration_ok, models_ok and camera_healthy are WAIVED for this move (by name, in the command
  // event: "calibration move requested by <requested_by> (waived: calibration, models, camera)"),
  // and a camera turning unhealthy does not stop it. Everything else of Start() holds: idle and
  // not latched, finite numbers, audit_ok, the link and a fresh status read (standstill, no fault,
  // no stop latched, no manual input), inside the travel with the margin (refused, never clamped),
  // one absolute command; and every supervision rule of Tick() (speed, direction, overshoot,
  // stall, timeout, link, manual input, table faults) and every Stop(). The board on the table
  // means no patient is on it (docs/calibration.md "From a live table"). InvalidArgument for a
  // non-finite target or an empty requested_by.
  Status StartCalibrationMove(Timestamp now, const TableState& target, const std::string& requested_by);
  TickResult Tick(Timestamp now);
  // Sends the stop at once (whatever the state) and latches; returns the time it was sent (now).
  Timestamp Stop(Timestamp now, GateStopCause cause, const std::string& detail = "");
  Status Reset(Timestamp now);

  GateState state() const { return state_; }
  GateStopCause latched_cause() const { return latched_cause_; }
  bool stop_pending() const { return stop_pending_; }  // a stop not yet delivered
  const std::optional<ExpectedMotion>& expected() const { return expected_; }
  // The table's report from the latest successful status read (Start, Tick, Reset); nullopt before
  // the first one. For displays and the twin's rendering of the table, never for decisions.
  const std::optional<TableStatus>& last_status() const { return last_status_; }
  const std::vector<GateEvent>& events() const { return events_; }
  std::vector<GateEvent> TakeEvents();
  const MotionGateOptions& options() const { return options_; }

  // The absolute table target for point p from the table at `table` (the formula above).
  static TableState TargetFor(const TableState& table, const Vec3d& p_scanner_mm);

 private:
  MotionGate(TableController* table, MotionGateOptions options);
  Status Refuse(Timestamp now, Status s);
  // The parts of Start() that StartCalibrationMove shares: idle and not latched (17); a fresh
  // heartbeat and status read of a table at standstill without faults (12); the travel (10); the
  // one absolute command and the motion to supervise (1).
  Status CheckIdle(Timestamp now, const char* again);
  StatusOr<TableStatus> ReadTableForStart(Timestamp now);
  Status CheckInTravel(Timestamp now, const TableState& to, const TableLimits& limits);
  Status SendStart(Timestamp now, const TableStatus& s, ExpectedMotion e, const std::string& why);
  void AddEvent(Timestamp now, GateEventKind kind, std::string detail);
  TickResult StopFromTick(Timestamp now, GateStopCause cause, const std::string& detail);
  double ExpectedSeconds(const TableState& from, const TableState& to,
                         const TableLimits& limits) const;
  std::optional<std::pair<GateStopCause, std::string>> CheckMotion(Timestamp now,
                                                                   const TableStatus& s);

  TableController* table_;
  MotionGateOptions options_;
  GateInputs inputs_;
  GateState state_ = GateState::kIdle;
  GateStopCause latched_cause_ = GateStopCause::kNone;
  bool stop_pending_ = false;
  bool link_ok_ = true;  // for de-duplicating kLinkError events while idle / latched
  uint32_t next_id_ = 1;
  uint32_t next_sequence_ = 1;
  std::optional<ExpectedMotion> expected_;
  double best_progress_[2] = {0, 0};  // furthest progress (mm) along the expected direction
  double stall_ref_mm_ = 0;           // summed progress when the stall clock last restarted
  Timestamp stall_ref_t_;
  std::vector<GateEvent> events_;
  std::optional<TableStatus> last_status_;
};

}  // namespace gpos::control
