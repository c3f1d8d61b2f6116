// gpos/control/control_bench.cc: exact timings for the table link (Google Benchmark).
//   build-ctl/bin/gpos_bench_control
// BM_StopRoundTrip: client Stop() -> server applied (state stopped) -> reply, over loopback TCP.
// BM_ReadStatusRoundTrip: one status-block read. BM_ModelSecond: the first second of model time
// (1000 ticks) of a motion, both axes moving.
#include <benchmark/benchmark.h>

#include "gpos/control/modbus_table_client.h"
#include "gpos/control/modbus_table_server.h"
#include "gpos/control/table_model.h"

namespace gpos::control {
namespace {

const char kKey[] = "bench-key-0123456789abcdef";

struct Link {
  std::unique_ptr<ModbusTableServer> server;
  std::unique_ptr<ModbusTableClient> client;
  bool ok = false;
  Link() {
    TableServerOptions so;
    so.port = 0;
    so.model.mac_key = kKey;
    auto s = StartTableServer(so);
    if (!s.ok()) return;
    server = std::move(s).value();
    ModbusTableClientOptions co;
    co.port = server->port();
    co.mac_key = kKey;
    auto c = ModbusTableClient::Create(co);
    if (!c.ok()) return;
    client = std::move(c).value();
    ok = client->Connect().ok();
  }
};

void BM_StopRoundTrip(benchmark::State& state) {
  Link link;
  if (!link.ok) {
    state.SkipWithError("cannot start the table server / connect");
    return;
  }
  for (auto _ : state) {
    Status s = link.client->Stop();
    if (!s.ok()) state.SkipWithError(s.ToString().c_str());
  }
}
BENCHMARK(BM_StopRoundTrip)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_ReadStatusRoundTrip(benchmark::State& state) {
  Link link;
  if (!link.ok) {
    state.SkipWithError("cannot start the table server / connect");
    return;
  }
  for (auto _ : state) {
    auto s = link.client->ReadStatus();
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_ReadStatusRoundTrip)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_ModelSecond(benchmark::State& state) {
  TableModelOptions o;
  o.mac_key = kKey;
  o.initial = {0.0, -170.0};
  o.heartbeat_timeout_ms = 10000;
  CommandBlock b;
  b.target_longitudinal_um = 1900000;
  b.target_height_um = -150000;
  b.command_id = 1;
  b.sequence = 1;
  b.issued_ms = 0;
  b.expires_ms = 100;
  b.mac = ComputeCommandMac(kKey, b);
  for (auto _ : state) {
    state.PauseTiming();
    TableModel m = *TableModel::Create(o);
    m.Heartbeat(1);
    if (m.SubmitCommand(b) != RejectReason::kNone) state.SkipWithError("command refused");
    state.ResumeTiming();
    m.AdvanceTo(Timestamp{1000000});  // 1000 ticks, both axes moving
    benchmark::DoNotOptimize(m.true_state());
  }
}
BENCHMARK(BM_ModelSecond)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace gpos::control

BENCHMARK_MAIN();
