// The simulated table behind the real Modbus TCP server on 127.0.0.1, driven by the real client:
// connect and limits, a motion with 20 Hz heartbeats, the table stopping by itself when the
// heartbeats stop, a forged MAC, stop latency (loosely; exact numbers: gpos_bench_control),
// duplicates over the wire, explicit reconnection and malformed requests.
#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <random>
#include <thread>
#include <vector>

#include "gpos/control/modbus_table_client.h"
#include "gpos/control/modbus_table_server.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::control {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;
using Clock = std::chrono::steady_clock;

constexpr char kKey[] = "integration-key-0123456789";

double MsSince(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}

// Heartbeats at 20 Hz from their own thread until Stop(); remembers when the last one was
// answered.
class Heartbeats {
 public:
  explicit Heartbeats(TableController* c) : c_(c), thread_([this] { Loop(); }) {}
  ~Heartbeats() { Stop(); }
  void Stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }
  Clock::time_point last_ok() const { return Clock::time_point(Clock::duration(last_ok_.load())); }
  int failures() const { return failures_; }

 private:
  void Loop() {
    auto next = Clock::now();
    while (!stop_) {
      if (c_->Heartbeat().ok()) {
        last_ok_ = Clock::now().time_since_epoch().count();
      } else {
        ++failures_;
      }
      next += std::chrono::milliseconds(50);
      std::this_thread::sleep_until(next);
    }
  }
  TableController* c_;
  std::atomic<bool> stop_{false};
  std::atomic<Clock::rep> last_ok_{0};
  std::atomic<int> failures_{0};
  std::thread thread_;
};

class ModbusTableIntegrationTest : public ::testing::Test {
 protected:
  void SetUp() override {
    options_.port = 0;
    options_.model.mac_key = kKey;
    options_.model.initial = {0.0, -170.0};
    GPOS_ASSERT_OK_AND_ASSIGN(server_, StartTableServer(options_));
    ASSERT_GT(server_->port(), 0);
    GPOS_ASSERT_OK_AND_ASSIGN(client_, MakeClient(kKey));
    GPOS_ASSERT_OK(client_->Connect());
  }
  StatusOr<std::unique_ptr<ModbusTableClient>> MakeClient(const std::string& key, int port = 0) {
    ModbusTableClientOptions o;
    o.port = port != 0 ? port : server_->port();
    o.mac_key = key;
    return ModbusTableClient::Create(o);
  }
  AbsoluteTarget Target(double z, double y) {
    AbsoluteTarget t;
    t.longitudinal_mm = z;
    t.height_mm = y;
    t.command_id = 9000 + next_;
    t.sequence = next_++;
    t.issued = steady_.Now();
    t.expiry = Timestamp{t.issued.us + 100000};
    return t;
  }
  // Polls until pred(status) or timeout; returns the last status.
  // advance = false: only what the server's motion thread did by itself.
  template <typename P>
  TableStatus WaitFor(P pred, double timeout_ms, bool advance = true) {
    const auto t0 = Clock::now();
    auto read = [&] { return advance ? server_->status() : server_->last_status(); };
    TableStatus s = read();
    while (!pred(s) && MsSince(t0) < timeout_ms) {
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
      s = read();
    }
    return s;
  }

  TableServerOptions options_;
  SteadyClock steady_;
  std::unique_ptr<ModbusTableServer> server_;
  std::unique_ptr<ModbusTableClient> client_;
  uint32_t next_ = 1;
};

TEST_F(ModbusTableIntegrationTest, ConnectsAndReadsTheLimits) {
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus s, client_->ReadStatus());
  EXPECT_EQ(s.state, TableMotionState::kIdle);
  EXPECT_DOUBLE_EQ(s.position_mm, 0.0);
  EXPECT_DOUBLE_EQ(s.height_mm, -170.0);
  EXPECT_DOUBLE_EQ(s.limits.longitudinal_min_mm, -1000.0);
  EXPECT_DOUBLE_EQ(s.limits.longitudinal_max_mm, 2000.0);
  EXPECT_DOUBLE_EQ(s.limits.height_min_mm, -600.0);
  EXPECT_DOUBLE_EQ(s.limits.height_max_mm, -100.0);
  EXPECT_DOUBLE_EQ(s.limits.speed_limit_mm_s, 100.0);
  EXPECT_DOUBLE_EQ(s.limits.slow_zone_speed_mm_s, 50.0);
  EXPECT_DOUBLE_EQ(s.limits.bore_face_mm, -850.0);
  EXPECT_DOUBLE_EQ(s.limits.slow_zone_mm, 300.0);
  EXPECT_EQ(s.heartbeat_timeout_ms, 150u);
  EXPECT_EQ(s.max_command_lifetime_ms, 200u);
  EXPECT_EQ(s.heartbeat_age_ms, kHeartbeatAgeNever);
  EXPECT_TRUE(client_->connected());
}

TEST_F(ModbusTableIntegrationTest, ConnectionRefusedIsUnavailableWithAClearMessage) {
  TableServerOptions o = options_;
  GPOS_ASSERT_OK_AND_ASSIGN(auto other, StartTableServer(o));
  const int port = other->port();
  other->Shutdown();
  GPOS_ASSERT_OK_AND_ASSIGN(auto c, MakeClient(kKey, port));
  EXPECT_THAT(c->Connect(), StatusIs(StatusCode::kUnavailable,
                                     HasSubstr("table: cannot connect to 127.0.0.1:" +
                                               std::to_string(port) + ": Connection refused")));
  EXPECT_FALSE(c->connected());
  EXPECT_THAT(c->Heartbeat(), StatusIs(StatusCode::kUnavailable, HasSubstr("not connected")));
}

TEST_F(ModbusTableIntegrationTest, MovesAndArrivesWithHeartbeatsAt20Hz) {
  GPOS_ASSERT_OK(client_->Heartbeat());
  Heartbeats hb(client_.get());
  const auto t0 = Clock::now();
  GPOS_ASSERT_OK(client_->SendTarget(Target(60.0, -165.0)));
  // Trapezoid: 60 mm at 100 mm/s, 200 mm/s^2 -> 1.1 s.
  TableStatus s =
      WaitFor([](const TableStatus& st) { return st.state != TableMotionState::kMoving; }, 5000);
  const double took_ms = MsSince(t0);
  hb.Stop();
  EXPECT_EQ(s.state, TableMotionState::kIdle) << s.ToString();
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus c, client_->ReadStatus());  // over the wire (µm)
  EXPECT_NEAR(c.position_mm, 60.0, 0.5);
  EXPECT_NEAR(c.height_mm, -165.0, 0.5);
  EXPECT_EQ(c.last_accepted_sequence, next_ - 1);
  EXPECT_EQ(hb.failures(), 0);
  EXPECT_GT(took_ms, 1000.0);
  EXPECT_LT(took_ms, 2500.0);
  std::printf("[   info   ] 60 mm + 5 mm move took %.0f ms over Modbus TCP (model: 1100 ms)\n",
              took_ms);
}

TEST_F(ModbusTableIntegrationTest, TableStopsByItselfWhenHeartbeatsStop) {
  GPOS_ASSERT_OK(client_->Heartbeat());
  auto hb = std::make_unique<Heartbeats>(client_.get());
  GPOS_ASSERT_OK(client_->SendTarget(Target(1000.0, -170.0)));
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_EQ(server_->status().state, TableMotionState::kMoving);
  hb->Stop();  // the process "freezes": no more heartbeats
  const Clock::time_point last = hb->last_ok();
  const TableStatus s =
      WaitFor([](const TableStatus& st) { return st.state != TableMotionState::kMoving; }, 2000,
              /*advance=*/false);
  const double wall_ms = std::chrono::duration<double, std::milli>(Clock::now() - last).count();
  EXPECT_EQ(s.state, TableMotionState::kStopped);
  EXPECT_EQ(s.stop_cause, StopCause::kHeartbeatLost);
  // On the table's clock: exactly one tick after the 150 ms timeout.
  const double model_gap_ms = server_->WithModel([](TableModel& m) {
    for (const TableEvent& e : m.events()) {
      if (e.code == TableEventCode::kHeartbeatLost)
        return (e.time.us - m.last_heartbeat_time().us) * 1e-3;
    }
    return -1.0;
  });
  EXPECT_GT(model_gap_ms, 150.0);
  EXPECT_LE(model_gap_ms, 151.0);
  // Wall clock, seen from outside: 150 ms + one 5 ms step (+ scheduling slack on a busy CI box).
  EXPECT_LE(wall_ms, 150.0 + options_.step_ms + 25.0);
  std::printf("[   info   ] heartbeat loss -> stop: %.3f ms on the table clock, %.1f ms observed\n",
              model_gap_ms, wall_ms);
  // It brakes to standstill and stays stopped.
  const TableStatus rest = WaitFor([](const TableStatus& st) { return st.AtStandstill(); }, 1000);
  EXPECT_TRUE(rest.AtStandstill());
  EXPECT_EQ(rest.state, TableMotionState::kStopped);
}

TEST_F(ModbusTableIntegrationTest, ForgedMacIsRejectedWithTheReasonInTheStatus) {
  GPOS_ASSERT_OK_AND_ASSIGN(auto forger, MakeClient("attacker-key-0123456789"));
  GPOS_ASSERT_OK(forger->Connect());
  GPOS_ASSERT_OK(forger->Heartbeat());
  const AbsoluteTarget t = Target(500.0, -170.0);
  EXPECT_THAT(forger->SendTarget(t), StatusIs(StatusCode::kUnauthenticated, HasSubstr("bad_mac")));
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus s, client_->ReadStatus());
  EXPECT_EQ(s.last_rejection, RejectReason::kBadMac);
  EXPECT_EQ(s.last_rejected_id, t.command_id);
  EXPECT_EQ(s.security_event_count, 1u);
  EXPECT_EQ(s.state, TableMotionState::kIdle);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_DOUBLE_EQ(server_->status().position_mm, 0.0);
}

TEST_F(ModbusTableIntegrationTest, StopIsFastLatchedAndNeedsAReset) {
  GPOS_ASSERT_OK(client_->Heartbeat());
  Heartbeats hb(client_.get());
  GPOS_ASSERT_OK(client_->SendTarget(Target(1500.0, -170.0)));
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  ASSERT_EQ(server_->status().state, TableMotionState::kMoving);
  const auto t0 = Clock::now();
  GPOS_ASSERT_OK(client_->Stop());
  const double latency_ms = MsSince(t0);
  // Applied before the reply: the table is stopped when Stop() returns.
  EXPECT_EQ(server_->status().state, TableMotionState::kStopped);
  EXPECT_LT(latency_ms, 100.0);
  std::vector<double> lat;
  for (int i = 0; i < 50; ++i) {
    const auto a = Clock::now();
    GPOS_ASSERT_OK(client_->Stop());
    lat.push_back(MsSince(a));
  }
  std::sort(lat.begin(), lat.end());
  std::printf("[   info   ] stop round trip: first %.3f ms, p50 %.3f ms, p99 %.3f ms (n=50)\n",
              latency_ms, lat[25], lat[49]);
  EXPECT_LT(lat[49], 100.0);
  EXPECT_THAT(client_->SendTarget(Target(100.0, -170.0)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("stop_latched")));
  const TableStatus rest = WaitFor([](const TableStatus& st) { return st.AtStandstill(); }, 1000);
  ASSERT_TRUE(rest.AtStandstill());
  const double overtravel =
      server_->WithModel([](TableModel& m) { return m.last_stop_overtravel_mm().value_or(-1.0); });
  std::printf("[   info   ] overtravel after the stop: %.3f mm\n", overtravel);
  EXPECT_LE(overtravel, 10.5);
  GPOS_ASSERT_OK(client_->Reset());
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus idle, client_->ReadStatus());
  EXPECT_EQ(idle.state, TableMotionState::kIdle);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_DOUBLE_EQ(server_->status().position_mm, rest.position_mm);  // nothing resumed
  hb.Stop();
}

TEST_F(ModbusTableIntegrationTest, MessageWrittenTenTimesOverTheWireMovesOnce) {
  GPOS_ASSERT_OK(client_->Heartbeat());
  Heartbeats hb(client_.get());
  const AbsoluteTarget t = Target(30.0, -170.0);
  GPOS_ASSERT_OK_AND_ASSIGN(CommandBlock b, MakeCommandBlock(t, kKey));
  const CommandRegisters cr = EncodeCommand(b);
  uint16_t regs[kCommandBlockRegisters + 1];
  std::copy(cr.begin(), cr.end(), regs);
  regs[kRegCmdCommit] = 1;
  modbus_t* ctx = modbus_new_tcp("127.0.0.1", server_->port());
  ASSERT_NE(ctx, nullptr);
  ASSERT_EQ(modbus_connect(ctx), 0) << modbus_strerror(errno);
  int ok = 0, refused = 0;
  for (int i = 0; i < 10; ++i) {
    if (modbus_write_registers(ctx, 0, kCommandBlockRegisters + 1, regs) ==
        kCommandBlockRegisters + 1) {
      ++ok;
    } else if (errno == EMBXILVAL) {
      ++refused;
    }
  }
  modbus_close(ctx);
  modbus_free(ctx);
  EXPECT_EQ(ok, 1);
  EXPECT_EQ(refused, 9);
  const TableStatus s =
      WaitFor([](const TableStatus& st) { return st.state == TableMotionState::kIdle; }, 3000);
  hb.Stop();
  EXPECT_NEAR(s.position_mm, 30.0, 0.5);
  EXPECT_EQ(s.last_rejection, RejectReason::kDuplicateSequence);
  EXPECT_EQ(
      server_->WithModel([](TableModel& m) { return m.event_count(TableEventCode::kAccepted); }),
      1u);
}

TEST_F(ModbusTableIntegrationTest, ReconnectionIsExplicitAndResendsNothing) {
  const int port = server_->port();
  server_->Shutdown();
  EXPECT_THAT(client_->ReadStatus().status(),
              StatusIs(StatusCode::kUnavailable, HasSubstr("call Connect")));
  EXPECT_FALSE(client_->connected());
  EXPECT_THAT(client_->Stop(), StatusIs(StatusCode::kUnavailable, HasSubstr("not connected")));
  TableServerOptions o = options_;
  o.port = port;
  GPOS_ASSERT_OK_AND_ASSIGN(server_, StartTableServer(o));
  GPOS_ASSERT_OK(client_->Connect());
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus s, client_->ReadStatus());
  EXPECT_EQ(s.state, TableMotionState::kIdle);
  EXPECT_EQ(s.last_accepted_id, 0u);
  EXPECT_EQ(s.rejection_count, 0u);
}

TEST_F(ModbusTableIntegrationTest, LinkLossStopsTheTableAndReconnectingResumesNothing) {
  GPOS_ASSERT_OK(client_->Heartbeat());
  auto hb = std::make_unique<Heartbeats>(client_.get());
  GPOS_ASSERT_OK(client_->SendTarget(Target(1500.0, -170.0)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  hb->Stop();
  client_->Disconnect();  // the cable is pulled
  const TableStatus s =
      WaitFor([](const TableStatus& st) { return st.AtStandstill(); }, 2000, false);
  EXPECT_EQ(s.state, TableMotionState::kStopped);
  GPOS_ASSERT_OK(client_->Connect());
  GPOS_ASSERT_OK(client_->Heartbeat());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus after, client_->ReadStatus());
  EXPECT_EQ(after.state, TableMotionState::kStopped);  // still latched
  EXPECT_EQ(after.stop_cause, StopCause::kHeartbeatLost);
  EXPECT_NEAR(after.position_mm, s.position_mm, 1e-3);  // nothing moved after the reconnection
  EXPECT_THAT(client_->SendTarget(Target(100.0, -170.0)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("stop_latched")));
}

// The cable pulled at the table during a motion (SetLinkDown): the client's next request times out
// (50 ms) and closes its link; nothing the client sends arrives, the stop included, and the table
// stops by itself 150 ms after the last heartbeat that reached it. Plugged back in, an explicit
// reconnection finds it stopped and latched where it braked.
TEST_F(ModbusTableIntegrationTest, PulledCableStopsTheTableByItself) {
  GPOS_ASSERT_OK(client_->Heartbeat());
  auto hb = std::make_unique<Heartbeats>(client_.get());
  GPOS_ASSERT_OK(client_->SendTarget(Target(1500.0, -170.0)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(server_->status().state, TableMotionState::kMoving);
  server_->SetLinkDown(true);
  EXPECT_TRUE(server_->link_down());
  const TableStatus s = WaitFor([](const TableStatus& st) { return st.AtStandstill(); }, 2000, false);
  hb->Stop();
  EXPECT_GE(hb->failures(), 1);
  EXPECT_EQ(s.state, TableMotionState::kStopped);
  EXPECT_EQ(s.stop_cause, StopCause::kHeartbeatLost);
  // The client gave up on the link: calls answer kUnavailable at once, the stop included.
  EXPECT_THAT(client_->Heartbeat(), StatusIs(StatusCode::kUnavailable, HasSubstr("not connected")));
  EXPECT_THAT(client_->Stop(), StatusIs(StatusCode::kUnavailable, HasSubstr("not connected")));
  EXPECT_GE(server_->stats().dropped, 1u);
  const uint64_t dropped = server_->stats().dropped;
  server_->SetLinkDown(false);
  GPOS_ASSERT_OK(client_->Connect());
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus after, client_->ReadStatus());
  EXPECT_EQ(after.state, TableMotionState::kStopped);
  EXPECT_EQ(after.stop_cause, StopCause::kHeartbeatLost);
  EXPECT_NEAR(after.position_mm, s.position_mm, 1e-3);
  EXPECT_EQ(server_->stats().dropped, dropped);  // plugged in: nothing more is lost
}

TEST_F(ModbusTableIntegrationTest, SecondServerOnABusyPortFailsClearly) {
  TableServerOptions o = options_;
  o.port = server_->port();
  EXPECT_THAT(StartTableServer(o).status(),
              StatusIs(StatusCode::kUnavailable,
                       HasSubstr("cannot listen on 127.0.0.1:" + std::to_string(o.port) +
                                 ": Address already in use")));
}

TEST_F(ModbusTableIntegrationTest, ClientRefusesATableWhoseClockDisagrees) {
  ManualClock wrong(Timestamp::FromSeconds(-3600.0));
  ModbusTableClientOptions o;
  o.port = server_->port();
  o.mac_key = kKey;
  o.clock = &wrong;
  GPOS_ASSERT_OK_AND_ASSIGN(auto c, ModbusTableClient::Create(o));
  EXPECT_THAT(c->Connect(), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("disagree")));
  EXPECT_FALSE(c->connected());
}

// ---- malformed input ----

int RawConnect(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

void SendBytes(int fd, const std::vector<uint8_t>& b) {
  ASSERT_EQ(::send(fd, b.data(), b.size(), MSG_NOSIGNAL), static_cast<ssize_t>(b.size()));
}

// Bytes received within timeout_ms; *closed when the server closed the connection.
std::vector<uint8_t> Receive(int fd, int timeout_ms, bool* closed) {
  std::vector<uint8_t> out;
  *closed = false;
  const auto t0 = Clock::now();
  while (MsSince(t0) < timeout_ms) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 5) <= 0) continue;
    uint8_t buf[512];
    const ssize_t n = ::recv(fd, buf, sizeof(buf), 0);
    if (n <= 0) {
      *closed = true;
      break;
    }
    out.insert(out.end(), buf, buf + n);
    if (out.size() >= 9) break;  // an exception reply is 9 bytes
  }
  return out;
}

std::vector<uint8_t> Frame(std::vector<uint8_t> pdu) {
  const size_t len = pdu.size() + 1;
  std::vector<uint8_t> f{
      0x00, 0x2A, 0x00, 0x00, static_cast<uint8_t>(len >> 8), static_cast<uint8_t>(len & 0xFF),
      0xFF};
  f.reserve(f.size() + pdu.size());
  for (uint8_t b : pdu) f.push_back(b);  // (not insert(): GCC 12 -Warray-bounds false positive)
  return f;
}

// Sends a well-framed request and expects Modbus exception `code` for function `fc`.
void ExpectException(int port, const std::vector<uint8_t>& pdu, int code) {
  const int fd = RawConnect(port);
  ASSERT_GE(fd, 0);
  SendBytes(fd, Frame(pdu));
  bool closed = false;
  const std::vector<uint8_t> r = Receive(fd, 500, &closed);
  ::close(fd);
  ASSERT_EQ(r.size(), 9u) << "closed=" << closed;
  EXPECT_EQ(r[1], 0x2A);  // transaction id echoed
  EXPECT_EQ(r[7], pdu[0] | 0x80);
  EXPECT_EQ(r[8], code);
}

TEST_F(ModbusTableIntegrationTest, MalformedRequestsAreRefusedAndNeverCrashTheServer) {
  const int port = server_->port();
  // Well framed, but refused with the right exception.
  ExpectException(port, {0x01, 0x00, 0x00, 0x00, 0x08},
                  MODBUS_EXCEPTION_ILLEGAL_FUNCTION);  // coils
  ExpectException(port, {0x06, 0x00, kRegStatusPosition, 0x12, 0x34},
                  MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);  // write to the read-only status
  ExpectException(port, {0x06, 0x00, 0x19, 0x00, 0x01},
                  MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);  // gap
  ExpectException(port, {0x03, 0x00, 0x00, 0x00, 126},
                  MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);  // > 125
  ExpectException(port, {0x03, 0x00, 100, 0x00, 20},
                  MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS);  // past end
  ExpectException(port, {0x10, 0x00, 0x00, 0x00, 0x02, 0x02, 0x00, 0x01},
                  MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);  // byte count != 2 * count
  ExpectException(port, {0x06, 0x00, kRegReset, 0x00, 0x01},
                  MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);  // wrong reset code
  ExpectException(port, {0x10, 0x00, kRegCmdCommit, 0x00, 0x01, 0x02, 0x00, 0x01},
                  MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE);  // commit of an empty block: bad MAC

  // Garbage, a wrong protocol id, a frame cut short and left hanging: the connection is closed.
  std::mt19937 rng(7767517);
  for (int round = 0; round < 5; ++round) {
    const int fd = RawConnect(port);
    ASSERT_GE(fd, 0);
    std::vector<uint8_t> junk(300);
    for (auto& b : junk) b = static_cast<uint8_t>(rng());
    junk[2] = 0x13;  // protocol id != 0
    SendBytes(fd, junk);
    bool closed = false;
    Receive(fd, 1000, &closed);
    EXPECT_TRUE(closed) << "round " << round;
    ::close(fd);
  }
  {
    const int fd = RawConnect(port);
    ASSERT_GE(fd, 0);
    SendBytes(fd, {0x00, 0x01, 0x00});  // 3 of 7 header bytes, then silence
    // Meanwhile the good client is served.
    GPOS_EXPECT_OK(client_->ReadStatus().status());
    bool closed = false;
    Receive(fd, 1000, &closed);
    EXPECT_TRUE(closed);
    ::close(fd);
  }
  // More connections than max_clients: the extra ones are closed, the server keeps serving.
  std::vector<int> fds;
  for (int i = 0; i < 8; ++i) fds.push_back(RawConnect(port));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  for (int fd : fds)
    if (fd >= 0) ::close(fd);

  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus s, client_->ReadStatus());
  EXPECT_EQ(s.state, TableMotionState::kIdle);
  EXPECT_DOUBLE_EQ(s.position_mm, 0.0);
  const TableServerStats st = server_->stats();
  EXPECT_GE(st.malformed, 6u);
  EXPECT_GE(st.exceptions, 8u);
  EXPECT_GE(st.refused_connections, 1u);
  std::printf(
      "[   info   ] server stats: %llu connections (%llu refused), %llu requests, %llu exceptions, "
      "%llu malformed\n",
      static_cast<unsigned long long>(st.connections),
      static_cast<unsigned long long>(st.refused_connections),
      static_cast<unsigned long long>(st.requests), static_cast<unsigned long long>(st.exceptions),
      static_cast<unsigned long long>(st.malformed));
}

}  // namespace
}  // namespace gpos::control
