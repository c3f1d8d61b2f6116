// gpos/control/modbus_table_client.h: TableController over Modbus TCP (libmodbus), speaking the
// register map of register_map.h / docs/table-modbus.md.
//
// Connect(): modbus_new_tcp + connect within connect_timeout_ms, then every request has
// response_timeout_ms (50 ms) to answer. It reads the status block once, checks the map version,
// keeps the table's limits and rules for the sender-side checks (SAFETY 4), and checks that the
// table's clock agrees with ours within the table's allowed skew (the wire times are shared
// monotonic milliseconds; on one host both are steady_clock). Any I/O error or timeout closes
// the link: calls then answer kUnavailable until Connect() is called again (reconnecting is
// explicit, and nothing is resent after it: SAFETY 17, 18).
//
// SendTarget(): ValidateTarget (finite, inside the travel, 1..200 ms lifetime, not expired),
// sequence above the last one sent, MAC (HMAC-SHA256/128) with the installer's key, then one
// write of registers 0..20 (block + commit). The table answers at once: OK = accepted; a refusal
// (Modbus exception 03) is followed by a status read and reported with its reason, e.g.
// kUnauthenticated "table: command 7 (sequence 12) rejected: bad_mac (security event)".
// Heartbeat(): writes the next counter value to HEARTBEAT; call it at >= 20 Hz from the loop
// that decides (no background thread does it). Stop(): writes STOP (latched on the table; returns
// after the table has applied it). Reset(): writes kResetMagic to RESET; a refusal (not at
// standstill, fault present) is reported with its reason.
//
// Thread-safe: one mutex serialises the calls (each is at most one or two round trips).
// Failure modes: see table_controller.h; connection errors read
// "table: cannot connect to 127.0.0.1:1502: Connection refused".
//
//   ModbusTableClientOptions o;  o.port = server->port();  o.mac_key = key;
//   GPOS_ASSIGN_OR_RETURN(auto table, ModbusTableClient::Create(o));
//   GPOS_RETURN_IF_ERROR(table->Connect());
//   GPOS_RETURN_IF_ERROR(table->Heartbeat());
//   Timestamp now = SteadyClock().Now();
//   GPOS_RETURN_IF_ERROR(table->SendTarget({150.0, -170.0, 1, 1, now, {now.us + 100000}}));
#pragma once

#include <memory>
#include <mutex>
#include <string>

#include "gpos/control/table_controller.h"
#include "gpos/core/time.h"

namespace gpos::control {

struct ModbusTableClientOptions {
  std::string address = "127.0.0.1";  // IPv4 address of the table
  int port = 1502;
  std::string mac_key;  // the installer's key (>= 16 bytes), as on the table
  int connect_timeout_ms = 500;
  int response_timeout_ms = 50;
  // The shared monotonic clock of AbsoluteTarget times; nullptr = steady_clock. Must outlive
  // the client.
  const Clock* clock = nullptr;
  Status Validate() const;
};

class ModbusTableClient final : public TableController {
 public:
  static StatusOr<std::unique_ptr<ModbusTableClient>> Create(
      const ModbusTableClientOptions& options);
  ~ModbusTableClient() override;
  ModbusTableClient(const ModbusTableClient&) = delete;
  ModbusTableClient& operator=(const ModbusTableClient&) = delete;

  Status Connect() override;
  void Disconnect() override;
  bool connected() const override;
  StatusOr<TableStatus> ReadStatus() override;
  Status SendTarget(const AbsoluteTarget& target) override;
  Status Heartbeat() override;
  Status Stop() override;
  Status Reset() override;

  // The status read at Connect() (limits and rules used for the sender-side checks).
  TableStatus connect_status() const;

 private:
  struct Link;
  explicit ModbusTableClient(const ModbusTableClientOptions& options);
  // Callers hold mu_.
  Status CheckConnectedLocked() const;
  StatusOr<TableStatus> ReadStatusLocked();
  Status WriteRegisterLocked(int addr, uint16_t value, const char* what, bool* refused);
  Status LinkErrorLocked(const char* what, int err);
  void CloseLocked();
  std::string where() const;

  ModbusTableClientOptions options_;
  SteadyClock steady_;
  const Clock* clock_;
  mutable std::mutex mu_;
  std::unique_ptr<Link> link_;
  TableStatus connect_status_;
  uint16_t heartbeat_counter_ = 0;
  uint32_t last_sequence_ = 0;
};

}  // namespace gpos::control
