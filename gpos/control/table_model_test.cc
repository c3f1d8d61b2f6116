// TableModel with injected time: the motion profile (speed, acceleration, slow zone, arrival),
// the command checks (range, expiry, sequence, MAC), heartbeat boundaries, latches, manual input
// and every injected fault. Times are exact (ManualClock-style Timestamps), never slept.
#include "gpos/control/table_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include "gpos/testing/status_matchers.h"

namespace gpos::control {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr char kKey[] = "test-key-0123456789abcdef";
constexpr double kEps = 1e-9;

Timestamp Ms(double ms) { return Timestamp::FromMillis(ms); }

struct Sample {
  double t_s, x, v, y, vy;
};

class TableModelTest : public ::testing::Test {
 protected:
  void SetUp() override {
    opts_.mac_key = kKey;
    opts_.initial = {0.0, -170.0};  // outside the slow zone [-1150, -550]
  }
  TableModel Make() {
    auto m = TableModel::Create(opts_);
    EXPECT_TRUE(m.ok()) << m.status().ToString();
    return std::move(m).value();
  }
  // A signed command issued now with the given lifetime.
  CommandBlock Cmd(const TableModel& m, double z_mm, double y_mm, uint32_t id, uint32_t seq,
                   int lifetime_ms = 100) {
    CommandBlock b;
    b.target_longitudinal_um = static_cast<int32_t>(std::lround(z_mm * 1000));
    b.target_height_um = static_cast<int32_t>(std::lround(y_mm * 1000));
    b.command_id = id;
    b.sequence = seq;
    b.issued_ms = ToWireMs(m.now());
    b.expires_ms = b.issued_ms + static_cast<uint32_t>(lifetime_ms);
    b.mac = ComputeCommandMac(kKey, b);
    return b;
  }
  CommandBlock Next(const TableModel& m, double z_mm, double y_mm) {
    const uint32_t n = next_++;
    return Cmd(m, z_mm, y_mm, 1000 + n, n);
  }
  void Beat(TableModel& m) { EXPECT_EQ(m.Heartbeat(++counter_), RejectReason::kNone); }
  // Runs 1 ms at a time until `until_s` (or arrival when stop_on_idle), with a heartbeat every
  // period_ms (20 Hz by default); records every tick.
  std::vector<Sample> Run(TableModel& m, double until_s, bool stop_on_idle = true,
                          int period_ms = 50) {
    std::vector<Sample> out;
    int64_t since_beat_ms = 0;
    while (m.now().seconds() < until_s - 1e-9) {
      m.AdvanceTo(Timestamp{m.now().us + 1000});
      if (++since_beat_ms >= period_ms) {
        Beat(m);
        since_beat_ms = 0;
      }
      out.push_back({m.now().seconds(), m.true_state().position_mm, m.true_velocity_mm_s(),
                     m.true_state().height_mm, m.true_height_velocity_mm_s()});
      if (stop_on_idle && m.state() == TableMotionState::kIdle) break;
    }
    return out;
  }
  // Checks speed and acceleration limits over a run; returns the peak longitudinal speed.
  double CheckLimits(const std::vector<Sample>& s, double v0 = 0, double vy0 = 0) {
    double peak = 0, pv = v0, pvy = vy0;
    const double face = opts_.bore_face_mm;
    for (const Sample& p : s) {
      peak = std::max(peak, std::fabs(p.v));
      EXPECT_LE(std::fabs(p.v), opts_.speed_limit_mm_s + kEps) << "t=" << p.t_s;
      if (std::fabs(p.x - face) <= opts_.slow_zone_mm) {
        EXPECT_LE(std::fabs(p.v), opts_.slow_zone_speed_mm_s + kEps)
            << "in the slow zone at x=" << p.x << " t=" << p.t_s;
      }
      EXPECT_LE(std::fabs(p.v - pv), opts_.accel_mm_s2 * 1e-3 + kEps) << "t=" << p.t_s;
      EXPECT_LE(std::fabs(p.vy), opts_.height_speed_limit_mm_s + kEps) << "t=" << p.t_s;
      EXPECT_LE(std::fabs(p.vy - pvy), opts_.height_accel_mm_s2 * 1e-3 + kEps) << "t=" << p.t_s;
      pv = p.v;
      pvy = p.vy;
    }
    return peak;
  }

  TableModelOptions opts_;
  uint32_t next_ = 1;
  uint16_t counter_ = 0;
};

// ---- start-up and options ----

TEST_F(TableModelTest, StartsIdleWithNothingPending) {
  TableModel m = Make();
  const TableStatus s = m.status();
  EXPECT_EQ(s.state, TableMotionState::kIdle);
  EXPECT_EQ(s.last_accepted_id, 0u);
  EXPECT_EQ(s.heartbeat_age_ms, kHeartbeatAgeNever);
  EXPECT_FALSE(m.target().has_value());
  ASSERT_EQ(m.events().size(), 1u);
  EXPECT_EQ(m.events().front().code, TableEventCode::kStartup);
  m.AdvanceTo(Ms(5000));
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 0.0);
}

TEST_F(TableModelTest, OptionsAreValidated) {
  opts_.initial.position_mm = 2500;
  EXPECT_THAT(TableModel::Create(opts_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("outside the travel")));
  opts_.initial.position_mm = 0;
  opts_.mac_key = "short";
  EXPECT_THAT(TableModel::Create(opts_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("at least 16 bytes")));
  opts_.mac_key = kKey;
  opts_.slow_zone_speed_mm_s = 150;
  EXPECT_THAT(TableModel::Create(opts_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("slow_zone_speed_mm_s")));
}

TEST_F(TableModelTest, CommandBeforeAnyHeartbeatIsRefused) {
  TableModel m = Make();
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -170)), RejectReason::kNoHeartbeat);
  Beat(m);
  m.AdvanceTo(Ms(151));
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -170)), RejectReason::kNoHeartbeat);
  Beat(m);
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -170)), RejectReason::kNone);
}

TEST_F(TableModelTest, UnchangedHeartbeatCounterDoesNotCount) {
  TableModel m = Make();
  EXPECT_EQ(m.Heartbeat(5), RejectReason::kNone);
  m.AdvanceTo(Ms(100));
  EXPECT_EQ(m.Heartbeat(5), RejectReason::kHeartbeatUnchanged);
  EXPECT_EQ(m.status().heartbeat_age_ms, 100u);
  EXPECT_EQ(m.Heartbeat(6), RejectReason::kNone);
  EXPECT_EQ(m.status().heartbeat_age_ms, 0u);
}

// ---- motion profile ----

TEST_F(TableModelTest, TrapezoidRespectsLimitsAndArrivesExactly) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Next(m, 500, -150)), RejectReason::kNone);
  EXPECT_EQ(m.state(), TableMotionState::kMoving);
  const std::vector<Sample> s = Run(m, 20.0);
  const double peak = CheckLimits(s);
  EXPECT_NEAR(peak, 100.0, 1e-9);  // cruises at the limit
  EXPECT_EQ(m.state(), TableMotionState::kIdle);
  EXPECT_NEAR(m.true_state().position_mm, 500.0, 0.5);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 500.0);  // exact, in fact
  EXPECT_DOUBLE_EQ(m.true_state().height_mm, -150.0);
  EXPECT_EQ(m.true_velocity_mm_s(), 0.0);
  // Trapezoid: d / v + v / a = 5 + 0.5 s (+ a tick or two of discretisation).
  EXPECT_NEAR(s.back().t_s, 5.5, 0.005);
  std::printf("[   info   ] 500 mm trapezoid: %.3f s (continuous 5.500 s), peak %.6f mm/s\n",
              s.back().t_s, peak);
  // Monotonic: never beyond the target.
  for (const Sample& p : s) EXPECT_LE(p.x, 500.0 + kEps);
  EXPECT_EQ(m.event_count(TableEventCode::kArrived), 1u);
}

TEST_F(TableModelTest, ShortMoveIsATriangleWithinLimits) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Next(m, 10, -170)), RejectReason::kNone);
  const std::vector<Sample> s = Run(m, 5.0);
  const double peak = CheckLimits(s);
  // Triangle: peak sqrt(a d) = sqrt(200 * 10) = 44.7 mm/s, time 2 sqrt(d / a) = 0.447 s.
  EXPECT_NEAR(peak, std::sqrt(200.0 * 10.0), 0.3);
  EXPECT_NEAR(s.back().t_s, 2 * std::sqrt(10.0 / 200.0), 0.005);
  std::printf("[   info   ] 10 mm triangle: %.3f s (continuous %.3f s), peak %.3f mm/s (%.3f)\n",
              s.back().t_s, 2 * std::sqrt(10.0 / 200.0), peak, std::sqrt(2000.0));
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 10.0);
}

TEST_F(TableModelTest, SlowZoneNearTheBoreFaceEnteringAndLeaving) {
  // In: from 0 to -1000 crosses the zone edge at -550 (bore face -850, half width 300).
  {
    TableModel m = Make();
    Beat(m);
    ASSERT_EQ(m.SubmitCommand(Next(m, -1000, -170)), RejectReason::kNone);
    const std::vector<Sample> s = Run(m, 30.0);
    EXPECT_NEAR(CheckLimits(s), 100.0, 1e-9);  // full speed before the zone
    EXPECT_DOUBLE_EQ(m.true_state().position_mm, -1000.0);
    // Already at the zone speed when entering: the first sample inside is <= 50 mm/s.
    bool seen = false;
    for (const Sample& p : s) {
      if (!seen && p.x <= -550.0) {
        seen = true;
        EXPECT_LE(std::fabs(p.v), 50.0 + kEps);
        EXPECT_GE(std::fabs(p.v), 49.0);  // and not slower than it must be
        std::printf("[   info   ] first sample in the slow zone: x=%.3f mm v=%.3f mm/s\n", p.x,
                    p.v);
      }
    }
    EXPECT_TRUE(seen);
  }
  // Out: from -900 (inside) to 500: 50 mm/s until -550, then up to 100.
  {
    opts_.initial = {-900.0, -170.0};
    TableModel m = Make();
    Beat(m);
    ASSERT_EQ(m.SubmitCommand(Next(m, 500, -170)), RejectReason::kNone);
    const std::vector<Sample> s = Run(m, 30.0);
    EXPECT_NEAR(CheckLimits(s), 100.0, 1e-9);
    EXPECT_DOUBLE_EQ(m.true_state().position_mm, 500.0);
  }
}

TEST_F(TableModelTest, ResultDoesNotDependOnHowTimeIsSliced) {
  opts_.heartbeat_timeout_ms = 10000;
  TableModel a = Make(), b = Make();
  a.Heartbeat(1);
  b.Heartbeat(1);
  ASSERT_EQ(a.SubmitCommand(Cmd(a, 300, -160, 1, 1)), RejectReason::kNone);
  ASSERT_EQ(b.SubmitCommand(Cmd(b, 300, -160, 1, 1)), RejectReason::kNone);
  for (int i = 1; i <= 3000; ++i) a.AdvanceTo(Ms(i));
  for (int i = 1; i * 37 <= 3000; ++i) b.AdvanceTo(Ms(i * 37));
  b.AdvanceTo(Ms(3000));
  EXPECT_EQ(a.true_state().position_mm, b.true_state().position_mm);
  EXPECT_EQ(a.true_velocity_mm_s(), b.true_velocity_mm_s());
  EXPECT_EQ(a.true_state().height_mm, b.true_state().height_mm);
}

// ---- command checks ----

TEST_F(TableModelTest, OutOfRangeTargetsAreRefusedNotClamped) {
  TableModel m = Make();
  Beat(m);
  EXPECT_EQ(m.SubmitCommand(Next(m, 2000.001, -170)), RejectReason::kOutOfRange);
  EXPECT_EQ(m.SubmitCommand(Next(m, -1000.001, -170)), RejectReason::kOutOfRange);
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -99.999)), RejectReason::kOutOfRange);
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -600.001)), RejectReason::kOutOfRange);
  EXPECT_EQ(m.status().last_rejection, RejectReason::kOutOfRange);
  Run(m, 1.0, /*stop_on_idle=*/false);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 0.0);  // nothing moved toward the limit
  EXPECT_EQ(m.event_count(TableEventCode::kAccepted), 0u);
  // The limits themselves are inside the travel.
  ASSERT_EQ(m.SubmitCommand(Next(m, 2000, -100)), RejectReason::kNone);
  Run(m, 40.0);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 2000.0);
  EXPECT_EQ(m.state(), TableMotionState::kIdle);
  EXPECT_EQ(m.status().fault, FaultCode::kNone);
}

TEST_F(TableModelTest, ExpiryAndLifetimeBoundaries) {
  TableModel m = Make();
  m.AdvanceTo(Ms(1000));
  Beat(m);
  // Both issued at 1000 ms, expiring at 1100 ms: accepted at 1100, refused at 1101.
  const CommandBlock a = Cmd(m, 100, -170, 1, 1, 100);
  const CommandBlock b = Cmd(m, 100, -170, 2, 2, 100);
  m.AdvanceTo(Ms(1100));
  Beat(m);
  EXPECT_EQ(m.SubmitCommand(a), RejectReason::kNone);
  m.AdvanceTo(Ms(1101));
  EXPECT_EQ(m.SubmitCommand(b), RejectReason::kExpired);
  EXPECT_EQ(m.status().last_rejected_id, 2u);

  TableModel k = Make();
  k.Heartbeat(1);
  EXPECT_EQ(k.SubmitCommand(Cmd(k, 100, -170, 3, 3, 201)), RejectReason::kBadLifetime);
  EXPECT_EQ(k.SubmitCommand(Cmd(k, 100, -170, 4, 4, 0)), RejectReason::kBadLifetime);
  CommandBlock back = Cmd(k, 100, -170, 5, 5, 100);
  back.expires_ms = back.issued_ms - 1;
  back.mac = ComputeCommandMac(kKey, back);
  EXPECT_EQ(k.SubmitCommand(back), RejectReason::kBadLifetime);
  // Issue time ahead of the table's clock: 10 ms allowed, 11 ms not.
  CommandBlock ahead = Cmd(k, 100, -170, 6, 6, 100);
  ahead.issued_ms += 11;
  ahead.expires_ms += 11;
  ahead.mac = ComputeCommandMac(kKey, ahead);
  EXPECT_EQ(k.SubmitCommand(ahead), RejectReason::kFromFuture);
  CommandBlock ok = Cmd(k, 100, -170, 7, 7, 200);
  ok.issued_ms += 10;
  ok.expires_ms += 10;
  ok.mac = ComputeCommandMac(kKey, ok);
  EXPECT_EQ(k.SubmitCommand(ok), RejectReason::kNone);  // lifetime 200 is the maximum
}

TEST_F(TableModelTest, MessageSentTenTimesMovesOnce) {
  TableModel m = Make();
  Beat(m);
  const CommandBlock b = Next(m, 200, -170);
  int accepted = 0;
  for (int i = 0; i < 10; ++i) {
    const RejectReason r = m.SubmitCommand(b);
    if (r == RejectReason::kNone) {
      ++accepted;
    } else {
      EXPECT_EQ(r, RejectReason::kDuplicateSequence);
    }
  }
  EXPECT_EQ(accepted, 1);
  Run(m, 10.0);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 200.0);
  // Replayed after arrival: still refused, still one motion.
  EXPECT_EQ(m.SubmitCommand(b), RejectReason::kDuplicateSequence);
  Run(m, m.now().seconds() + 1.0, false);
  EXPECT_EQ(m.event_count(TableEventCode::kAccepted), 1u);
  EXPECT_EQ(m.event_count(TableEventCode::kArrived), 1u);
  EXPECT_EQ(m.rejection_count(RejectReason::kDuplicateSequence), 10u);
  EXPECT_EQ(m.status().security_event_count, 10u);  // replays are security events
  EXPECT_EQ(m.status().last_accepted_id, b.command_id);
  EXPECT_EQ(m.status().last_accepted_sequence, b.sequence);
}

TEST_F(TableModelTest, OutOfOrderAndReusedIdsAreIgnored) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Cmd(m, 50, -170, 10, 5)), RejectReason::kNone);
  Run(m, 5.0);
  EXPECT_EQ(m.SubmitCommand(Cmd(m, 300, -170, 11, 4)), RejectReason::kOutOfOrderSequence);
  EXPECT_EQ(m.SubmitCommand(Cmd(m, 300, -170, 10, 6)), RejectReason::kDuplicateCommandId);
  EXPECT_EQ(m.SubmitCommand(Cmd(m, 300, -170, 0, 7)), RejectReason::kReservedValue);
  Run(m, m.now().seconds() + 2.0, false);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 50.0);
  EXPECT_EQ(m.status().last_accepted_sequence, 5u);
  // The next fresh sequence and id work.
  EXPECT_EQ(m.SubmitCommand(Cmd(m, 60, -170, 12, 8)), RejectReason::kNone);
}

TEST_F(TableModelTest, BadMacIsRefusedAsASecurityEvent) {
  TableModel m = Make();
  Beat(m);
  CommandBlock flipped = Next(m, 200, -170);
  flipped.mac[3] ^= 0x10;
  EXPECT_EQ(m.SubmitCommand(flipped), RejectReason::kBadMac);
  CommandBlock tampered = Next(m, 200, -170);
  tampered.target_longitudinal_um += 100000;  // MAC was computed for 200 mm
  EXPECT_EQ(m.SubmitCommand(tampered), RejectReason::kBadMac);
  CommandBlock wrong_key = Next(m, 200, -170);
  wrong_key.mac = ComputeCommandMac("not-the-installer-key", wrong_key);
  EXPECT_EQ(m.SubmitCommand(wrong_key), RejectReason::kBadMac);
  const TableStatus s = m.status();
  EXPECT_EQ(s.last_rejection, RejectReason::kBadMac);
  EXPECT_EQ(s.last_rejected_id, wrong_key.command_id);
  EXPECT_EQ(s.security_event_count, 3u);
  EXPECT_EQ(s.rejection_count, 3u);
  Run(m, 1.0, false);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 0.0);
  EXPECT_EQ(m.events().back().code, TableEventCode::kRejected);
  EXPECT_THAT(m.events().back().ToString(), HasSubstr("bad_mac (security)"));
  // A forged message does not consume the sequence: the genuine one with that number still works.
  CommandBlock genuine = Cmd(m, 200, -170, wrong_key.command_id, wrong_key.sequence);
  EXPECT_EQ(m.SubmitCommand(genuine), RejectReason::kNone);
}

TEST_F(TableModelTest, BusyWhileMovingNoRetargeting) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Next(m, 500, -170)), RejectReason::kNone);
  Run(m, 1.0, false);
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -170)), RejectReason::kBusy);
  Run(m, 20.0);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 500.0);
}

// ---- heartbeat supervision ----

TEST_F(TableModelTest, HeartbeatGapOf150MsContinuesAnd151MsStops) {
  TableModel m = Make();
  Beat(m);  // t = 0
  ASSERT_EQ(m.SubmitCommand(Next(m, 1000, -170)), RejectReason::kNone);
  m.AdvanceTo(Ms(100));  // 100 ms gap: continue
  EXPECT_EQ(m.state(), TableMotionState::kMoving);
  Beat(m);               // t = 100
  m.AdvanceTo(Ms(250));  // exactly 150 ms: continue
  EXPECT_EQ(m.state(), TableMotionState::kMoving);
  EXPECT_EQ(m.status().heartbeat_age_ms, 150u);
  m.AdvanceTo(Ms(251));  // 151 ms: stop
  EXPECT_EQ(m.state(), TableMotionState::kStopped);
  EXPECT_EQ(m.status().stop_cause, StopCause::kHeartbeatLost);
  bool found = false;
  for (const TableEvent& e : m.events()) {
    if (e.code == TableEventCode::kHeartbeatLost) {
      found = true;
      EXPECT_EQ(e.time.us, Ms(251).us);
    }
  }
  EXPECT_TRUE(found);
  // Heartbeats coming back do not resume anything.
  for (int i = 0; i < 20; ++i) {
    m.AdvanceTo(Timestamp{m.now().us + 50000});
    Beat(m);
  }
  EXPECT_EQ(m.state(), TableMotionState::kStopped);
  EXPECT_EQ(m.true_velocity_mm_s(), 0.0);
}

TEST_F(TableModelTest, HeartbeatEvery100MsCompletesTheMotion) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Next(m, 300, -170)), RejectReason::kNone);
  Run(m, 20.0, true, /*period_ms=*/100);
  EXPECT_EQ(m.state(), TableMotionState::kIdle);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 300.0);
  EXPECT_EQ(m.event_count(TableEventCode::kHeartbeatLost), 0u);
}

TEST_F(TableModelTest, NoHeartbeatAtAllStopsAt151Ms) {
  TableModel m = Make();
  m.AdvanceTo(Ms(20));
  Beat(m);  // t = 20
  ASSERT_EQ(m.SubmitCommand(Next(m, 300, -170)), RejectReason::kNone);
  m.AdvanceTo(Ms(170));
  EXPECT_EQ(m.state(), TableMotionState::kMoving);
  m.AdvanceTo(Ms(171));
  EXPECT_EQ(m.state(), TableMotionState::kStopped);
}

// ---- stop, reset, manual input ----

TEST_F(TableModelTest, StopIsLatchedUntilResetAndNothingResumes) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Next(m, 1500, -170)), RejectReason::kNone);
  Run(m, 3.0, false);  // cruising at 100 mm/s
  ASSERT_NEAR(m.true_velocity_mm_s(), 100.0, 1e-9);
  const double x_stop = m.true_state().position_mm;
  m.Stop();
  EXPECT_EQ(m.state(), TableMotionState::kStopped);
  EXPECT_EQ(m.status().stop_cause, StopCause::kStopCommand);
  EXPECT_EQ(m.SubmitCommand(Next(m, 200, -170)), RejectReason::kStopLatched);
  EXPECT_EQ(m.Reset(), RejectReason::kResetWhileMoving);  // still braking
  Run(m, 4.0, false);
  EXPECT_EQ(m.true_velocity_mm_s(), 0.0);
  // Overtravel: v^2 / (2 d) = 100^2 / 1000 = 10 mm (+ one tick).
  ASSERT_TRUE(m.last_stop_overtravel_mm().has_value());
  EXPECT_NEAR(*m.last_stop_overtravel_mm(), 10.0, 0.15);
  std::printf("[   info   ] stop from 100 mm/s at 500 mm/s^2: overtravel %.3f mm\n",
              *m.last_stop_overtravel_mm());
  EXPECT_NEAR(m.true_state().position_mm - x_stop, *m.last_stop_overtravel_mm(), 1e-9);
  EXPECT_EQ(m.state(), TableMotionState::kStopped);  // heartbeats did not clear it
  EXPECT_EQ(m.Reset(0x1234), RejectReason::kBadResetCode);
  EXPECT_EQ(m.state(), TableMotionState::kStopped);
  EXPECT_EQ(m.Reset(), RejectReason::kNone);
  EXPECT_EQ(m.state(), TableMotionState::kIdle);
  const double x_rest = m.true_state().position_mm;
  Run(m, 10.0, false);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, x_rest);  // no automatic resume
  EXPECT_FALSE(m.target().has_value());
  // A new command is needed (and works).
  ASSERT_EQ(m.SubmitCommand(Next(m, 1500, -170)), RejectReason::kNone);
  Run(m, 30.0);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, 1500.0);
}

TEST_F(TableModelTest, StopAtIdleLatchesToo) {
  TableModel m = Make();
  Beat(m);
  m.Stop();
  EXPECT_EQ(m.state(), TableMotionState::kStopped);
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -170)), RejectReason::kStopLatched);
  EXPECT_EQ(m.Reset(), RejectReason::kNone);
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -170)), RejectReason::kNone);
}

TEST_F(TableModelTest, StopWinsOverAFaultyDrive) {
  TableModel m = Make();
  Beat(m);
  m.InjectFault(InjectedFault::kOverspeed);
  ASSERT_EQ(m.SubmitCommand(Next(m, 1500, -170)), RejectReason::kNone);
  Run(m, 2.0, false);
  m.Stop();
  Run(m, 3.0, false);
  EXPECT_EQ(m.true_velocity_mm_s(), 0.0);
  EXPECT_EQ(m.state(), TableMotionState::kStopped);
}

TEST_F(TableModelTest, ManualInputCancelsTheCommandLatched) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Next(m, 800, -170)), RejectReason::kNone);
  Run(m, 2.0, false);
  const double x = m.true_state().position_mm;
  m.ManualInput(-5.0, 2.0);
  EXPECT_EQ(m.state(), TableMotionState::kStopped);
  EXPECT_TRUE(m.status().manual);
  EXPECT_EQ(m.status().stop_cause, StopCause::kManualInput);
  EXPECT_EQ(m.true_velocity_mm_s(), 0.0);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, x - 5.0);
  EXPECT_DOUBLE_EQ(m.true_state().height_mm, -168.0);
  Run(m, 5.0, false);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, x - 5.0);  // the command is gone
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -170)), RejectReason::kManualLatched);
  EXPECT_EQ(m.Reset(), RejectReason::kNone);
  EXPECT_FALSE(m.status().manual);
  EXPECT_EQ(m.state(), TableMotionState::kIdle);
  EXPECT_EQ(m.event_count(TableEventCode::kManualInput), 1u);
}

// ---- injected faults ----

TEST_F(TableModelTest, StallNoMotionWhileReportingMoving) {
  TableModel m = Make();
  Beat(m);
  m.InjectFault(InjectedFault::kStall);
  ASSERT_EQ(m.SubmitCommand(Next(m, 300, -170)), RejectReason::kNone);
  Run(m, 3.0, false);
  const TableStatus s = m.status();
  EXPECT_EQ(s.state, TableMotionState::kMoving);
  EXPECT_EQ(s.fault, FaultCode::kNone);  // the table does not see it
  EXPECT_DOUBLE_EQ(s.position_mm, 0.0);
  EXPECT_EQ(s.velocity_mm_s, 0.0);
}

TEST_F(TableModelTest, WrongDirectionMovesAwayFromTheTarget) {
  TableModel m = Make();
  Beat(m);
  m.InjectFault(InjectedFault::kWrongDirection);
  ASSERT_EQ(m.SubmitCommand(Next(m, 200, -170)), RejectReason::kNone);
  Run(m, 1.0, false);
  const TableStatus s = m.status();
  EXPECT_LT(s.position_mm, -5.0);  // > 5 mm the wrong way (SAFETY 16 threshold)
  EXPECT_LT(s.velocity_mm_s, 0.0);
  EXPECT_EQ(s.state, TableMotionState::kMoving);
  Run(m, 10.0);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, -200.0);  // mirrored target
}

TEST_F(TableModelTest, WrongDirectionIntoTheEndOfTravelLatchesAFault) {
  TableModel m = Make();
  Beat(m);
  m.InjectFault(InjectedFault::kWrongDirection);
  ASSERT_EQ(m.SubmitCommand(Next(m, 1500, -170)), RejectReason::kNone);  // mirror: -1500
  Run(m, 40.0, false);
  EXPECT_EQ(m.state(), TableMotionState::kFault);
  EXPECT_EQ(m.status().fault, FaultCode::kEndOfTravel);
  EXPECT_DOUBLE_EQ(m.true_state().position_mm, -1000.0);
}

TEST_F(TableModelTest, OverspeedExceedsTheLimit) {
  TableModel m = Make();
  Beat(m);
  m.InjectFault(InjectedFault::kOverspeed);
  ASSERT_EQ(m.SubmitCommand(Next(m, 1500, -170)), RejectReason::kNone);
  double peak = 0;
  for (const Sample& p : Run(m, 30.0)) peak = std::max(peak, std::fabs(p.v));
  EXPECT_NEAR(peak, 150.0, 1e-6);
  EXPECT_GT(peak, 100.0);
  EXPECT_EQ(m.status().fault, FaultCode::kNone);  // not reported: the gate must catch it
}

TEST_F(TableModelTest, FrozenFeedbackStopsUpdatingWhileTheTableMoves) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Next(m, 800, -170)), RejectReason::kNone);
  Run(m, 1.0, false);
  const TableStatus before = m.status();
  m.InjectFault(InjectedFault::kFrozenFeedback);
  Run(m, 3.0, false);
  const TableStatus after = m.status();
  EXPECT_EQ(after.position_mm, before.position_mm);
  EXPECT_EQ(after.velocity_mm_s, before.velocity_mm_s);
  EXPECT_GT(m.true_state().position_mm, before.position_mm + 150.0);  // it kept moving
  EXPECT_EQ(after.state, TableMotionState::kMoving);
  m.InjectFault(InjectedFault::kNone);
  EXPECT_DOUBLE_EQ(m.status().position_mm, m.true_state().position_mm);
}

TEST_F(TableModelTest, DriveFaultIsReportedAndBlocksResetWhilePresent) {
  TableModel m = Make();
  Beat(m);
  ASSERT_EQ(m.SubmitCommand(Next(m, 800, -170)), RejectReason::kNone);
  Run(m, 2.0, false);
  m.InjectFault(InjectedFault::kDrive);
  EXPECT_EQ(m.state(), TableMotionState::kFault);
  EXPECT_EQ(m.status().fault, FaultCode::kDrive);
  EXPECT_EQ(m.status().stop_cause, StopCause::kFault);
  Run(m, 3.0, false);
  EXPECT_EQ(m.true_velocity_mm_s(), 0.0);  // braked
  EXPECT_EQ(m.SubmitCommand(Next(m, 100, -170)), RejectReason::kFaultLatched);
  EXPECT_EQ(m.Reset(), RejectReason::kFaultActive);
  m.InjectFault(InjectedFault::kNone);
  EXPECT_EQ(m.state(), TableMotionState::kFault);  // still latched
  EXPECT_EQ(m.Reset(), RejectReason::kNone);
  EXPECT_EQ(m.state(), TableMotionState::kIdle);
}

TEST_F(TableModelTest, EventListIsBoundedButCountersKeepCounting) {
  opts_.max_events = 4;
  TableModel m = Make();
  Beat(m);
  for (int i = 0; i < 10; ++i) {
    CommandBlock b = Next(m, 100, -170);
    b.mac[0] ^= 1;
    EXPECT_EQ(m.SubmitCommand(b), RejectReason::kBadMac);
  }
  EXPECT_EQ(m.events().size(), 4u);
  EXPECT_EQ(m.event_count(TableEventCode::kRejected), 10u);
  EXPECT_EQ(m.rejection_count(RejectReason::kBadMac), 10u);
  EXPECT_EQ(m.status().security_event_count, 10u);
}

}  // namespace
}  // namespace gpos::control
