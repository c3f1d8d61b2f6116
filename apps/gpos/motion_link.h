// apps/gpos/motion_link.h: the table side of `gpos run --table` and `gpos demo`: the link to the
// table (a ModbusTableClient to "modbus://HOST:PORT", or for "sim" a simulated table started in
// this process behind a real Modbus TCP server on 127.0.0.1, on a free port), and the motion gate
// (control/motion_gate.h), the only sender of table commands, on top of it.
//
// Time: every call takes the caller's `now` on the clock the link was opened with. For "sim" the
// table's model runs on that same clock (a ManualClock the run loop sets to each frame's capture
// time: the digital twin and the table share one virtual time, so a twin that renders slower than
// real time still sees a table that moves at its real speed per frame). For "modbus://" the clock
// must be the steady clock the table shares (a table on this host) — the caller's choice.
//
// Inputs: MotionLinkOptions; the caller's GateInputs every frame; requests and stops.
// Outputs: the gate (state, expected motion, events), the table's last report, the simulated
// table's own event log (for "sim"), wall-clock latencies of every command and stop in ms.
// Failure modes: Open returns kInvalidArgument for a bad table spec or key, kUnavailable when the
// table cannot be reached ("table: cannot connect to 127.0.0.1:1502: Connection refused").
//
//   MotionLinkOptions o;  o.table = "sim";  o.mac_key = key;  o.sim_initial = initial_table;
//   GPOS_ASSIGN_OR_RETURN(auto link, MotionLink::Open(o, &clock));
//   link->gate().SetInputs(inputs);
//   Status s = link->gate().Start(now, request);
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "gpos/control/modbus_table_server.h"
#include "gpos/control/motion_gate.h"
#include "gpos/control/table_controller.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"

namespace gpos::cli {

// A development key for the simulated table; an installation sets its own (--key-file).
inline constexpr const char* kDevTableKey = "gpos-development-table-key-not-for-clinical-use";

struct MotionLinkOptions {
  std::string table;  // "sim" | "modbus://HOST:PORT"
  std::string mac_key = kDevTableKey;
  control::MotionGateOptions gate;
  control::TableModelOptions sim_model;     // "sim": travel, speeds (mac_key is set from mac_key)
  std::optional<TableState> sim_initial;    // "sim": where the table starts (the twin's table)
  Status Validate() const;
};

// The installer's MAC key from a file (trailing newlines dropped); a clear error when it cannot be
// read or is shorter than 16 bytes.
StatusOr<std::string> ReadKeyFile(const std::string& path);

// "modbus://127.0.0.1:1502" -> {"127.0.0.1", 1502}; a clear error otherwise.
StatusOr<std::pair<std::string, int>> ParseModbusUrl(const std::string& url);

// A link fault for fault runs on the simulated table (`--link-fault`, SAFETY.md's fault matrix,
// "Link: pulled, heartbeat late"), at source times:
//   pull@6.5       the cable pulled at the table at 6.5 s for the rest of the run;
//   pull@6.5:1     ... plugged back in 1 s later (ModbusTableServer::SetLinkDown);
//   late@6.5:300ms from 6.5 s the deciding loop stalls (no gate tick: no heartbeat, no
//                  supervision) until 300 ms after its last heartbeat: one heartbeat gap of 300 ms
//                  (SAFETY 2: the table continues after a 100 ms gap, stops itself after 300 ms).
struct LinkFault {
  enum class Kind { kPull, kLate };
  Kind kind = Kind::kPull;
  double at_s = 0;
  double duration_s = 0;  // +inf (pull only): never plugged back in
  bool ActiveAt(double t) const { return t >= at_s && t - at_s < duration_s; }
  std::string ToString() const;
};
// A clear error naming the option and the problem otherwise.
StatusOr<LinkFault> ParseLinkFault(const std::string& spec);

class MotionLink {
 public:
  static StatusOr<std::unique_ptr<MotionLink>> Open(const MotionLinkOptions& options, const Clock* clock);
  ~MotionLink();

  control::MotionGate& gate() { return *gate_; }
  const control::MotionGate& gate() const { return *gate_; }
  // The simulated table (nullptr unless table == "sim"): fault injection, manual input, its log.
  control::ModbusTableServer* sim_table() { return server_.get(); }
  std::string description() const;

 private:
  MotionLink() = default;
  std::unique_ptr<control::ModbusTableServer> server_;
  std::unique_ptr<control::TableController> client_;
  std::unique_ptr<control::MotionGate> gate_;
  std::string description_;
};

}  // namespace gpos::cli
