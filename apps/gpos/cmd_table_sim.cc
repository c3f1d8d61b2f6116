// apps/gpos/cmd_table_sim.cc: `gpos table-sim` — the simulated patient table as a real Modbus TCP
// server (gpos/control/modbus_table_server.h; register map docs/table-modbus.md), for running the
// system against a table on this machine. It prints the table's status at --status-hz and can
// inject a fault at a given time (stall, wrong_direction, overspeed, frozen_feedback, drive).
// Ctrl-C (or --duration) shuts it down cleanly.
#include <atomic>
#include <chrono>
#include <csignal>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "apps/gpos/commands.h"
#include "apps/gpos/motion_link.h"
#include "gpos/control/modbus_table_server.h"

namespace gpos::cli {

namespace {

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct TableSimArgs {
  control::TableServerOptions server;
  std::string key, key_file, fault;
  double fault_at_s = 1.0;
  double duration_s = 0;
  double status_hz = 2.0;
};

Status RunTableSim(TableSimArgs a) {
  if (!a.key_file.empty()) {
    GPOS_ASSIGN_OR_RETURN(a.key, ReadKeyFile(a.key_file));
  }
  if (a.key.size() < 16)
    return InvalidArgumentError("table-sim: the command MAC key must be at least 16 bytes (--key or --key-file), got " +
                                std::to_string(a.key.size()));
  std::optional<control::InjectedFault> fault;
  if (!a.fault.empty()) {
    GPOS_ASSIGN_OR_RETURN(control::InjectedFault f, control::ParseInjectedFault(a.fault, "--fault"));
    fault = f;
  }
  if (!(a.status_hz >= 0) || !(a.duration_s >= 0) || !(a.fault_at_s >= 0))
    return InvalidArgumentError("table-sim: --status-hz, --duration and --fault-at must be >= 0");
  a.server.model.mac_key = a.key;
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<control::ModbusTableServer> server, control::ModbusTableServer::Start(a.server));
  std::cout << "table-sim: Modbus TCP on " << server->address() << ":" << server->port() << " (register map v1, "
            << "docs/table-modbus.md); travel " << a.server.model.longitudinal_min_mm << ".."
            << a.server.model.longitudinal_max_mm << " mm, height " << a.server.model.height_min_mm << ".."
            << a.server.model.height_max_mm << " mm; stops by itself " << a.server.model.heartbeat_timeout_ms
            << " ms after the last heartbeat\n"
            << std::flush;
  g_stop = false;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const auto t0 = std::chrono::steady_clock::now();
  auto last_print = t0 - std::chrono::hours(1);
  bool fault_done = false;
  while (!g_stop) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    const auto now = std::chrono::steady_clock::now();
    const double t = std::chrono::duration<double>(now - t0).count();
    if (fault && !fault_done && t >= a.fault_at_s) {
      server->WithModel([&](control::TableModel& m) { m.InjectFault(*fault); });
      std::cout << "table-sim: fault " << control::InjectedFaultName(*fault) << " injected at " << t << " s\n";
      fault_done = true;
    }
    if (a.status_hz > 0 && std::chrono::duration<double>(now - last_print).count() >= 1.0 / a.status_hz) {
      std::cout << "t " << t << " s  " << server->status().ToString() << "\n" << std::flush;
      last_print = now;
    }
    if (a.duration_s > 0 && t >= a.duration_s) break;
  }
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  const control::TableServerStats st = server->stats();
  server->Shutdown();
  std::cout << "table-sim: shut down (" << st.connections << " connections, " << st.requests << " requests, "
            << st.exceptions << " answered with an exception, " << st.malformed << " malformed)\n";
  return OkStatus();
}

}  // namespace

void AddTableSimCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("table-sim", "A simulated patient table behind a real Modbus TCP server on this machine");
  static TableSimArgs a;
  cmd->add_option("--address", a.server.address, "IPv4 address to listen on")->capture_default_str();
  cmd->add_option("--port", a.server.port, "TCP port (0 = any free port, printed)")->capture_default_str();
  cmd->add_option("--key", a.key, "the installer's command MAC key (>= 16 bytes)");
  cmd->add_option("--key-file", a.key_file, "read the MAC key from this file instead");
  cmd->add_option("--duration", a.duration_s, "run this many seconds (0 = until Ctrl-C)")->capture_default_str();
  cmd->add_option("--status-hz", a.status_hz, "status lines per second (0 = none)")->capture_default_str();
  cmd->add_option("--fault", a.fault, "inject a fault: stall | wrong_direction | overspeed | frozen_feedback | drive");
  cmd->add_option("--fault-at", a.fault_at_s, "... this many seconds after start")->capture_default_str();
  cmd->add_option("--min-position", a.server.model.longitudinal_min_mm, "travel, scanner z, mm")->capture_default_str();
  cmd->add_option("--max-position", a.server.model.longitudinal_max_mm, "travel, scanner z, mm")->capture_default_str();
  cmd->add_option("--min-height", a.server.model.height_min_mm, "height, scanner y, mm")->capture_default_str();
  cmd->add_option("--max-height", a.server.model.height_max_mm, "height, scanner y, mm")->capture_default_str();
  cmd->add_option("--speed-limit", a.server.model.speed_limit_mm_s, "longitudinal speed limit, mm/s")
      ->capture_default_str();
  cmd->add_option("--heartbeat-timeout", a.server.model.heartbeat_timeout_ms, "stop by itself after this many ms "
                                                                              "without a heartbeat")
      ->capture_default_str();
  cmd->footer(
      "Example:\n"
      "  head -c 32 /dev/urandom | base64 > table.key\n"
      "  gpos table-sim --port 1502 --key-file table.key --fault stall --fault-at 5");
  cmd->callback([] {
    Status s = RunTableSim(a);
    if (!s.ok()) Fail(s);
  });
}

}  // namespace gpos::cli
