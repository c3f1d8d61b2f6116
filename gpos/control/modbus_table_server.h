// gpos/control/modbus_table_server.h: the simulated table (TableModel) behind a real Modbus TCP
// server (libmodbus), for the gate, the twin and `gpos table-sim`.
//
// Two background threads: the motion thread advances the model on steady_clock every step_ms
// (5 ms) — the table's own controller, so the heartbeat supervision and the stop braking run
// whatever the network does — and the I/O thread serves up to max_clients Modbus TCP connections
// (poll, modbus_receive, modbus_reply) on the register map of register_map.h. Every request is
// checked before libmodbus sees it: MBAP protocol id and length, function code (3, 6, 16 only,
// else exception 01), address range and count (exception 02 / 03), writes only to the command and
// control registers (exception 02 on the read-only status block). A refused command, heartbeat or
// reset answers exception 03 and its reason is in the status block. A broken frame (bad MBAP,
// too long, a byte gap over 20 ms) closes that connection; nothing a client sends can stop the
// motion thread or crash the server. The model's clock is steady_clock (µs), and the wire's
// millisecond times are that clock's, so clients on the same host share it.
//
// Inputs: TableServerOptions (address, port, model options incl. the installer's MAC key).
// Outputs: a running server; port() (the one picked when port = 0); status(), WithModel() for
// tests and the simulator (inject faults, manual input, read events), stats(), and
// SetLinkDown(): the network cable pulled at the table (fault runs, see below).
// Failure modes: Start returns kInvalidArgument for bad options, kUnavailable when it cannot
// listen ("table server: cannot listen on 127.0.0.1:1502: Address already in use").
//
//   TableServerOptions o;  o.port = 0;  o.model.mac_key = key;
//   GPOS_ASSIGN_OR_RETURN(auto server, StartTableServer(o));
//   std::printf("table on 127.0.0.1:%d\n", server->port());
//   server->WithModel([](TableModel& m) { m.InjectFault(InjectedFault::kStall); });
//   server->Shutdown();   // or let it go out of scope
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "gpos/control/table_model.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"

namespace gpos::control {

struct TableServerOptions {
  std::string address = "127.0.0.1";  // IPv4 address to listen on
  int port = 1502;                    // 0 = let the kernel pick a free port (see port())
  TableModelOptions model;            // model.start is ignored: the server's clock starts now
  int step_ms = 5;                    // real-time step of the model
  int max_clients = 4;                // simultaneous connections; more are closed at once
  // The table's clock (the model's time and the wire's millisecond times); nullptr = steady_clock.
  // A ManualClock shared with the digital twin runs table and twin on one virtual time (gpos demo):
  // the motion thread still steps every step_ms of real time, to the clock's present. Must
  // outlive the server.
  const Clock* clock = nullptr;
  Status Validate() const;
};

struct TableServerStats {
  uint64_t connections = 0;          // accepted
  uint64_t refused_connections = 0;  // over max_clients
  uint64_t requests = 0;             // complete frames received
  uint64_t exceptions = 0;           // answered with a Modbus exception
  uint64_t malformed = 0;            // frames that closed their connection
  uint64_t dropped = 0;              // requests lost while the link was down (SetLinkDown)
};

class ModbusTableServer {
 public:
  static StatusOr<std::unique_ptr<ModbusTableServer>> Start(const TableServerOptions& options);
  ~ModbusTableServer();
  ModbusTableServer(const ModbusTableServer&) = delete;
  ModbusTableServer& operator=(const ModbusTableServer&) = delete;

  // Stops both threads and closes every socket; idempotent.
  void Shutdown();
  int port() const { return port_; }
  const std::string& address() const { return options_.address; }
  // The model's report now (advances the model to the present first).
  TableStatus status();
  // The report as of the motion thread's last step (does not advance the model): what the table
  // did by itself.
  TableStatus last_status() const;
  // Runs f(model) under the model's lock, after advancing it to the present.
  template <typename F>
  auto WithModel(F&& f) {
    std::lock_guard<std::mutex> lock(model_mu_);
    model_.AdvanceTo(clock_->Now());
    return f(model_);
  }
  TableServerStats stats() const;
  // The network cable pulled (true) or plugged back in (false) at the table: while down, every
  // request that reaches the table is lost (read and dropped, never answered, never applied), so
  // clients see response timeouts, as on a real pulled cable. The table's own controller runs on:
  // without heartbeats a moving table stops by itself (heartbeat_lost, latched). Connections are
  // kept; a client that closed its link after a timeout must reconnect explicitly.
  void SetLinkDown(bool down) { link_down_ = down; }
  bool link_down() const { return link_down_; }

 private:
  struct Io;
  ModbusTableServer(const TableServerOptions& options, TableModel model);
  void MotionLoop();
  void IoLoop();

  TableServerOptions options_;
  SteadyClock steady_;
  const Clock* clock_;  // options_.clock or &steady_
  mutable std::mutex model_mu_;
  TableModel model_;
  std::unique_ptr<Io> io_;
  int port_ = 0;
  std::atomic<bool> stop_{false};
  std::atomic<bool> link_down_{false};
  bool shut_down_ = false;
  std::thread motion_thread_, io_thread_;
};

// One call to a running simulated table (see ModbusTableServer::Start).
StatusOr<std::unique_ptr<ModbusTableServer>> StartTableServer(const TableServerOptions& options);

}  // namespace gpos::control
