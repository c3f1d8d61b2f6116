// gpos/control/table_controller.h: the one interface through which gpos commands a patient table.
//
// The motion gate (SAFETY.md "Architecture") is its only user. Implementations:
// ModbusTableClient (modbus_table_client.h, the real link) and SimTableController
// (sim_table_controller.h, a TableModel in the same process with injected time, for tests).
//
// Inputs: AbsoluteTarget — an absolute table position in the scanner frame (mm; longitudinal =
// scanner z of the head end, height = scanner y of the mattress), a unique command id, a strictly
// increasing sequence number, and issue / expiry times on the monotonic clock shared with the
// table (Timestamp, µs; expiry - issued in (0, 200 ms]). No relative moves exist (SAFETY 1).
// Outputs: TableStatus (table_types.h): measured position, height and velocities, state, fault,
// stop cause, manual flag, limits, last accepted / rejected ids.
//
// Every number is checked before it is sent (SAFETY 4): finite, inside the travel the table
// reported on Connect (refused, never clamped), lifetime within the table's maximum, not expired,
// sequence above the last one sent. The table checks all of it again on its own.
//
// Failure modes (Status codes): kUnavailable — cannot connect / link lost ("table: cannot connect
// to 127.0.0.1:1502: Connection refused"; reconnecting is explicit, by Connect());
// kFailedPrecondition — not connected, or the table refused because of its state (stop / manual /
// fault latched, busy, no heartbeat); kInvalidArgument — a non-finite number, bad times or
// sequence; kOutOfRange — a target outside the travel; kUnauthenticated — the table could not
// verify the MAC; kAlreadyExists — the table saw the sequence or id before; kDeadlineExceeded — the
// command expired.
//
// Heartbeat(): must be called at >= 20 Hz by the deciding loop itself (no background thread does
// it for you: if the loop freezes, the heartbeats stop and the table stops within 150 ms).
// Stop(): latched on the table until Reset(); Reset() clears latches at standstill and never
// resumes a motion (SAFETY 17).
//
//   std::unique_ptr<TableController> table = ...;
//   GPOS_RETURN_IF_ERROR(table->Connect());
//   GPOS_RETURN_IF_ERROR(table->Heartbeat());
//   Timestamp now = SteadyClock().Now();
//   AbsoluteTarget t{150.0, -170.0, /*command_id=*/7, /*sequence=*/12, now, {now.us + 100000}};
//   GPOS_RETURN_IF_ERROR(table->SendTarget(t));          // accepted by the table, or why not
//   GPOS_ASSIGN_OR_RETURN(TableStatus s, table->ReadStatus());
//   if (stop_requested) table->Stop().IgnoreError();     // the table also stops on its own
#pragma once

#include <cstdint>
#include <string>

#include "gpos/control/register_map.h"
#include "gpos/control/table_types.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"

namespace gpos::control {

struct AbsoluteTarget {
  double longitudinal_mm = 0;  // scanner z of the table-top's head end
  double height_mm = 0;        // scanner y of the mattress surface
  uint32_t command_id = 0;     // unique, non-zero
  uint32_t sequence = 0;       // strictly increasing, non-zero
  Timestamp issued;            // shared monotonic clock
  Timestamp expiry;            // issued + 1 ms <= expiry <= issued + 200 ms
};

class TableController {
 public:
  virtual ~TableController() = default;
  // Opens the link and reads the table's limits and rules. Calling it again reconnects.
  virtual Status Connect() = 0;
  virtual void Disconnect() = 0;
  virtual bool connected() const = 0;
  virtual StatusOr<TableStatus> ReadStatus() = 0;
  // Validates, authenticates (MAC with the configured key) and submits; OK = accepted.
  virtual Status SendTarget(const AbsoluteTarget& target) = 0;
  virtual Status Heartbeat() = 0;
  virtual Status Stop() = 0;
  virtual Status Reset() = 0;
};

// SAFETY 4 at the sender: kInvalidArgument / kOutOfRange with a message naming the number when
// `t` is not fit to send to a table that reported `table` (limits and rules), at time `now`.
Status ValidateTarget(const AbsoluteTarget& t, const TableStatus& table, Timestamp now);
// The signed command block for `t` (after ValidateTarget).
StatusOr<CommandBlock> MakeCommandBlock(const AbsoluteTarget& t, const std::string& mac_key);
// The Status for a table's refusal of command `t` ("table: command 7 (sequence 12) rejected:
// bad_mac"), with the code listed above.
Status RejectionStatus(RejectReason reason, uint32_t command_id, uint32_t sequence);
StatusCode RejectionCode(RejectReason reason);

}  // namespace gpos::control
