// Register map: word order, command and status round trips, the MAC (with a golden value computed
// independently by Python's hmac module), the decoders' refusals, and the wrapping ms clock.
#include "gpos/control/register_map.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <set>
#include <vector>

#include "gpos/testing/status_matchers.h"

namespace gpos::control {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr char kKey[] = "test-key-0123456789abcdef";

std::string Hex(const Mac128& m) {
  std::string s;
  char b[3];
  for (uint8_t v : m) {
    std::snprintf(b, sizeof(b), "%02x", v);
    s += b;
  }
  return s;
}

TEST(RegisterMapTest, LayoutIsConsistent) {
  EXPECT_EQ(kRegCmdMac + kMacRegisters, kCommandBlockRegisters);
  EXPECT_EQ(kRegCmdCommit, kCommandBlockRegisters);
  EXPECT_EQ(kRegStatusClockSkew, kRegStatusBase + kStatusRegisters - 1);
  EXPECT_EQ(kRegisterCount, 112);
  EXPECT_LE(kStatusRegisters, 125);            // one read (FC 3 reads at most 125 registers)
  EXPECT_LE(kCommandBlockRegisters + 1, 123);  // one write (FC 16 writes at most 123)
  for (int a = 0; a <= kRegCmdCommit; ++a) EXPECT_TRUE(IsWritableRegister(a)) << a;
  for (int a = kRegCmdCommit + 1; a < kRegHeartbeat; ++a) EXPECT_FALSE(IsWritableRegister(a)) << a;
  EXPECT_TRUE(IsWritableRegister(kRegHeartbeat));
  EXPECT_TRUE(IsWritableRegister(kRegStop));
  EXPECT_TRUE(IsWritableRegister(kRegReset));
  for (int a = kRegReset + 1; a < kRegisterCount; ++a) EXPECT_FALSE(IsWritableRegister(a)) << a;
  EXPECT_FALSE(IsWritableRegister(-1));
}

TEST(RegisterMapTest, ThirtyTwoBitValuesAreHighWordFirst) {
  uint16_t r[2];
  PutU32(r, 0x12345678u);
  EXPECT_EQ(r[0], 0x1234);
  EXPECT_EQ(r[1], 0x5678);
  EXPECT_EQ(GetU32(r), 0x12345678u);
  PutI32(r, -170000);  // 0xFFFD67F0
  EXPECT_EQ(r[0], 0xFFFD);
  EXPECT_EQ(r[1], 0x67F0);
  EXPECT_EQ(GetI32(r), -170000);
  PutI32(r, std::numeric_limits<int32_t>::min());
  EXPECT_EQ(GetI32(r), std::numeric_limits<int32_t>::min());
}

TEST(RegisterMapTest, CommandRoundTripSeededSweep) {
  std::mt19937 rng(7767517);
  std::uniform_int_distribution<uint32_t> u32;
  for (int i = 0; i < 1000; ++i) {
    CommandBlock b;
    b.target_longitudinal_um = static_cast<int32_t>(u32(rng));
    b.target_height_um = static_cast<int32_t>(u32(rng));
    b.command_id = u32(rng);
    b.sequence = u32(rng);
    b.issued_ms = u32(rng);
    b.expires_ms = u32(rng);
    for (auto& m : b.mac) m = static_cast<uint8_t>(u32(rng));
    const CommandBlock d = DecodeCommand(EncodeCommand(b));
    EXPECT_EQ(d.target_longitudinal_um, b.target_longitudinal_um);
    EXPECT_EQ(d.target_height_um, b.target_height_um);
    EXPECT_EQ(d.command_id, b.command_id);
    EXPECT_EQ(d.sequence, b.sequence);
    EXPECT_EQ(d.issued_ms, b.issued_ms);
    EXPECT_EQ(d.expires_ms, b.expires_ms);
    EXPECT_EQ(d.mac, b.mac);
  }
}

CommandBlock GoldenBlock() {
  CommandBlock b;
  b.target_longitudinal_um = 150000;
  b.target_height_um = -170000;
  b.command_id = 7;
  b.sequence = 12;
  b.issued_ms = 1000;
  b.expires_ms = 1100;
  return b;
}

TEST(RegisterMapTest, MacMatchesIndependentHmacSha256) {
  // python3: hmac.new(b"test-key-0123456789abcdef", b"GPOS-TABLE-CMD-1" +
  //   struct.pack(">iiIIII", 150000, -170000, 7, 12, 1000, 1100), hashlib.sha256).hexdigest()[:32]
  EXPECT_EQ(Hex(ComputeCommandMac(kKey, GoldenBlock())), "3e2cab9a244cc39314a45d43da261900");
}

TEST(RegisterMapTest, MacCoversEveryFieldAndTheKey) {
  CommandBlock b = GoldenBlock();
  b.mac = ComputeCommandMac(kKey, b);
  EXPECT_TRUE(VerifyCommandMac(kKey, b));
  EXPECT_FALSE(VerifyCommandMac("another-key-0123456789", b));
  EXPECT_FALSE(VerifyCommandMac("", b));
  std::set<std::string> macs{Hex(b.mac)};
  for (int field = 0; field < 6; ++field) {
    CommandBlock t = b;
    switch (field) {
      case 0:
        t.target_longitudinal_um += 1;
        break;
      case 1:
        t.target_height_um -= 1;
        break;
      case 2:
        t.command_id ^= 1;
        break;
      case 3:
        t.sequence += 1;
        break;
      case 4:
        t.issued_ms += 1;
        break;
      case 5:
        t.expires_ms += 1;
        break;
    }
    EXPECT_FALSE(VerifyCommandMac(kKey, t)) << "field " << field;
    macs.insert(Hex(ComputeCommandMac(kKey, t)));
  }
  EXPECT_EQ(macs.size(), 7u);
  for (int bit = 0; bit < 128; ++bit) {
    CommandBlock t = b;
    t.mac[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    EXPECT_FALSE(VerifyCommandMac(kKey, t)) << "bit " << bit;
  }
}

TEST(RegisterMapTest, ShortKeysAreRefused) {
  EXPECT_THAT(ValidateMacKey("short"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("at least 16")));
  GPOS_EXPECT_OK(ValidateMacKey(kKey));
}

TableStatus SampleStatus() {
  TableStatus s;
  s.position_mm = -900.123;
  s.height_mm = -170.5;
  s.velocity_mm_s = -49.999;
  s.height_velocity_mm_s = 12.25;
  s.state = TableMotionState::kStopped;
  s.fault = FaultCode::kEndOfTravel;
  s.stop_cause = StopCause::kHeartbeatLost;
  s.manual = true;
  s.last_accepted_id = 0xDEADBEEF;
  s.last_accepted_sequence = 123456789;
  s.last_rejection = RejectReason::kFaultActive;
  s.last_rejected_id = 42;
  s.rejection_count = 70000;
  s.security_event_count = 3;
  s.heartbeat_age_ms = 151;
  s.table_time_ms = 0xFFFFFFF0u;
  s.limits.longitudinal_min_mm = -1000;
  s.limits.longitudinal_max_mm = 2000;
  s.limits.height_min_mm = -600;
  s.limits.height_max_mm = -100;
  s.limits.speed_limit_mm_s = 100;
  s.limits.slow_zone_speed_mm_s = 50;
  s.limits.bore_face_mm = -850;
  s.limits.slow_zone_mm = 300;
  s.limits.height_speed_limit_mm_s = 25;
  s.heartbeat_timeout_ms = 150;
  s.max_command_lifetime_ms = 200;
  s.clock_skew_ms = 10;
  return s;
}

TEST(RegisterMapTest, StatusRoundTrip) {
  const TableStatus s = SampleStatus();
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus d, DecodeStatus(EncodeStatus(s)));
  EXPECT_NEAR(d.position_mm, s.position_mm, 5e-4);
  EXPECT_NEAR(d.height_mm, s.height_mm, 5e-4);
  EXPECT_NEAR(d.velocity_mm_s, s.velocity_mm_s, 5e-4);
  EXPECT_NEAR(d.height_velocity_mm_s, s.height_velocity_mm_s, 5e-4);
  EXPECT_EQ(d.state, s.state);
  EXPECT_EQ(d.fault, s.fault);
  EXPECT_EQ(d.stop_cause, s.stop_cause);
  EXPECT_EQ(d.manual, s.manual);
  EXPECT_EQ(d.last_accepted_id, s.last_accepted_id);
  EXPECT_EQ(d.last_accepted_sequence, s.last_accepted_sequence);
  EXPECT_EQ(d.last_rejection, s.last_rejection);
  EXPECT_EQ(d.last_rejected_id, s.last_rejected_id);
  EXPECT_EQ(d.rejection_count, s.rejection_count);
  EXPECT_EQ(d.security_event_count, s.security_event_count);
  EXPECT_EQ(d.heartbeat_age_ms, s.heartbeat_age_ms);
  EXPECT_EQ(d.table_time_ms, s.table_time_ms);
  EXPECT_DOUBLE_EQ(d.limits.longitudinal_min_mm, -1000);
  EXPECT_DOUBLE_EQ(d.limits.longitudinal_max_mm, 2000);
  EXPECT_DOUBLE_EQ(d.limits.height_min_mm, -600);
  EXPECT_DOUBLE_EQ(d.limits.height_max_mm, -100);
  EXPECT_DOUBLE_EQ(d.limits.speed_limit_mm_s, 100);
  EXPECT_DOUBLE_EQ(d.limits.slow_zone_speed_mm_s, 50);
  EXPECT_DOUBLE_EQ(d.limits.bore_face_mm, -850);
  EXPECT_DOUBLE_EQ(d.limits.slow_zone_mm, 300);
  EXPECT_DOUBLE_EQ(d.limits.height_speed_limit_mm_s, 25);
  EXPECT_EQ(d.heartbeat_timeout_ms, 150u);
  EXPECT_EQ(d.max_command_lifetime_ms, 200u);
  EXPECT_EQ(d.clock_skew_ms, 10u);
  // Exact register values for two fields (the documented units).
  const StatusRegisters r = EncodeStatus(s);
  EXPECT_EQ(GetI32(&r[kRegStatusPosition - kRegStatusBase]), -900123);
  EXPECT_EQ(r[kRegStatusMapVersion - kRegStatusBase], kRegisterMapVersion);
}

TEST(RegisterMapTest, StatusEncodingSaturates) {
  TableStatus s = SampleStatus();
  s.position_mm = 1e12;
  s.velocity_mm_s = std::nan("");
  s.heartbeat_age_ms = 1u << 20;
  const StatusRegisters r = EncodeStatus(s);
  EXPECT_EQ(GetI32(&r[kRegStatusPosition - kRegStatusBase]), std::numeric_limits<int32_t>::max());
  EXPECT_EQ(GetI32(&r[kRegStatusVelocity - kRegStatusBase]), 0);
  EXPECT_EQ(r[kRegStatusHeartbeatAge - kRegStatusBase], 65535);
}

TEST(RegisterMapTest, DecodeStatusRefusesBadInput) {
  StatusRegisters r = EncodeStatus(SampleStatus());
  StatusRegisters bad = r;
  bad[kRegStatusMapVersion - kRegStatusBase] = 2;
  EXPECT_THAT(DecodeStatus(bad), StatusIs(StatusCode::kDataLoss, HasSubstr("map version 2")));
  bad = r;
  bad[kRegStatusState - kRegStatusBase] = 4;
  EXPECT_THAT(DecodeStatus(bad), StatusIs(StatusCode::kDataLoss, HasSubstr("undefined state 4")));
  bad = r;
  bad[kRegStatusFault - kRegStatusBase] = 99;
  EXPECT_THAT(DecodeStatus(bad), StatusIs(StatusCode::kDataLoss, HasSubstr("fault code")));
  bad = r;
  bad[kRegStatusStopCause - kRegStatusBase] = 5;
  EXPECT_THAT(DecodeStatus(bad), StatusIs(StatusCode::kDataLoss, HasSubstr("stop cause")));
  bad = r;
  bad[kRegStatusManual - kRegStatusBase] = 2;
  EXPECT_THAT(DecodeStatus(bad), StatusIs(StatusCode::kDataLoss, HasSubstr("manual")));
  bad = r;
  bad[kRegStatusLastRejection - kRegStatusBase] = kNumRejectReasons;
  EXPECT_THAT(DecodeStatus(bad), StatusIs(StatusCode::kDataLoss, HasSubstr("rejection reason")));
  TableStatus inverted = SampleStatus();
  inverted.limits.longitudinal_min_mm = 3000;
  EXPECT_THAT(DecodeStatus(EncodeStatus(inverted)),
              StatusIs(StatusCode::kDataLoss, HasSubstr("inverted travel limits")));
}

TEST(RegisterMapTest, MmToUmChecksFiniteAndRange) {
  GPOS_ASSERT_OK_AND_ASSIGN(int32_t um, MmToUm(-900.0004, "x"));
  EXPECT_EQ(um, -900000);
  GPOS_ASSERT_OK_AND_ASSIGN(um, MmToUm(0.0006, "x"));
  EXPECT_EQ(um, 1);
  EXPECT_THAT(
      MmToUm(std::nan(""), "target longitudinal"),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("target longitudinal must be a finite")));
  EXPECT_THAT(MmToUm(std::numeric_limits<double>::infinity(), "h"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("finite")));
  EXPECT_THAT(MmToUm(2.2e6, "h"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("int32")));
  EXPECT_DOUBLE_EQ(UmToMm(-170000), -170.0);
}

TEST(RegisterMapTest, WireMillisecondsFloorAndWrap) {
  EXPECT_EQ(ToWireMs(Timestamp{1999}), 1u);
  EXPECT_EQ(ToWireMs(Timestamp{2000}), 2u);
  EXPECT_EQ(ToWireMs(Timestamp{-1}), 0xFFFFFFFFu);  // floor(-0.001) = -1
  EXPECT_EQ(ToWireMs(Timestamp{(int64_t{1} << 32) * 1000 + 5000}), 5u);
  EXPECT_EQ(WireMsDiff(5u, 0xFFFFFFFBu), 10);  // across the wrap
  EXPECT_EQ(WireMsDiff(0xFFFFFFFBu, 5u), -10);
  EXPECT_EQ(WireMsDiff(1100, 1000), 100);
}

TEST(RegisterMapTest, NamesAreStable) {
  EXPECT_STREQ(RejectReasonName(RejectReason::kBadMac), "bad_mac");
  EXPECT_STREQ(RejectReasonName(RejectReason::kFaultActive), "fault_active");
  EXPECT_STREQ(TableMotionStateName(TableMotionState::kStopped), "stopped");
  EXPECT_STREQ(FaultCodeName(FaultCode::kEndOfTravel), "end_of_travel");
  EXPECT_STREQ(StopCauseName(StopCause::kHeartbeatLost), "heartbeat_lost");
  std::set<std::string> names;
  for (int i = 0; i < kNumRejectReasons; ++i) {
    const std::string n = RejectReasonName(static_cast<RejectReason>(i));
    EXPECT_NE(n, "unknown") << i;
    names.insert(n);
  }
  EXPECT_EQ(names.size(), static_cast<size_t>(kNumRejectReasons));
  EXPECT_TRUE(IsSecurityEvent(RejectReason::kBadMac));
  EXPECT_TRUE(IsSecurityEvent(RejectReason::kDuplicateSequence));
  EXPECT_FALSE(IsSecurityEvent(RejectReason::kExpired));
}

std::vector<uint8_t> Adu(std::vector<uint8_t> pdu) {
  const size_t len = pdu.size() + 1;
  std::vector<uint8_t> f{
      0x12, 0x34, 0x00, 0x00, static_cast<uint8_t>(len >> 8), static_cast<uint8_t>(len & 0xFF),
      0xFF};
  f.reserve(f.size() + pdu.size());
  for (uint8_t b : pdu) f.push_back(b);  // (not insert(): GCC 12 -Warray-bounds false positive)
  return f;
}

ModbusRequest Check(const std::vector<uint8_t>& f) { return CheckRequest(f.data(), f.size()); }

TEST(CheckRequestTest, AcceptsTheRequestsTheClientSends) {
  ModbusRequest r = Check(Adu({0x03, 0x00, 64, 0x00, 48}));
  EXPECT_EQ(r.kind, ModbusRequest::Kind::kRead);
  EXPECT_EQ(r.address, kRegStatusBase);
  EXPECT_EQ(r.count, kStatusRegisters);
  r = Check(Adu({0x06, 0x00, kRegHeartbeat, 0xAB, 0xCD}));
  ASSERT_EQ(r.kind, ModbusRequest::Kind::kWrite);
  EXPECT_EQ(r.address, kRegHeartbeat);
  EXPECT_EQ(r.count, 1);
  EXPECT_EQ(r.values[0], 0xABCD);
  std::vector<uint8_t> pdu{0x10, 0x00, 0x00, 0x00, 21, 42};
  for (int i = 0; i < 21; ++i) {
    pdu.push_back(static_cast<uint8_t>(i));
    pdu.push_back(static_cast<uint8_t>(0xF0 + i));
  }
  r = Check(Adu(pdu));
  ASSERT_EQ(r.kind, ModbusRequest::Kind::kWrite);
  EXPECT_EQ(r.count, 21);
  EXPECT_EQ(r.values[20], (20 << 8) | 0x04);
}

TEST(CheckRequestTest, RefusesWithTheRightException) {
  auto code = [](const std::vector<uint8_t>& pdu) {
    const ModbusRequest r = Check(Adu(pdu));
    return r.kind == ModbusRequest::Kind::kException ? r.exception_code : -1;
  };
  EXPECT_EQ(code({0x01, 0x00, 0x00, 0x00, 0x08}), kExceptionIllegalFunction);
  EXPECT_EQ(code({0x17, 0x00}), kExceptionIllegalFunction);
  EXPECT_EQ(code({0x06, 0x00, kRegStatusState, 0x00, 0x00}), kExceptionIllegalAddress);
  EXPECT_EQ(code({0x06, 0x00, 21, 0x00, 0x00}), kExceptionIllegalAddress);
  EXPECT_EQ(code({0x03, 0x00, 0x00, 0x00, 0x00}), kExceptionIllegalValue);
  EXPECT_EQ(code({0x03, 0x00, 0x00, 0x00, 126}), kExceptionIllegalValue);
  EXPECT_EQ(code({0x03, 0x00, 100, 0x00, 13}), kExceptionIllegalAddress);
  EXPECT_EQ(code({0x10, 0x00, 20, 0x00, 0x02, 0x04, 0, 1, 0, 1}),
            kExceptionIllegalAddress);  // 20, 21
  EXPECT_EQ(code({0x10, 0x00, 0x00, 0x00, 0x02, 0x02, 0x00, 0x01}), kExceptionIllegalValue);
}

TEST(CheckRequestTest, MalformedFramesAreRecognised) {
  std::vector<uint8_t> f = Adu({0x03, 0x00, 0x00, 0x00, 0x01});
  f[2] = 1;  // protocol id
  EXPECT_EQ(Check(f).kind, ModbusRequest::Kind::kMalformed);
  f = Adu({0x03, 0x00, 0x00, 0x00, 0x01});
  f[5] += 1;  // MBAP length
  EXPECT_EQ(Check(f).kind, ModbusRequest::Kind::kMalformed);
  EXPECT_EQ(Check(Adu({0x03, 0x00, 0x00, 0x00})).kind, ModbusRequest::Kind::kMalformed);
  EXPECT_EQ(Check(Adu({0x10, 0x00, 0x00, 0x00, 0x01, 0x02, 0x00})).kind,
            ModbusRequest::Kind::kMalformed);  // byte count 2, one byte present
  EXPECT_EQ(CheckRequest(nullptr, 0).kind, ModbusRequest::Kind::kMalformed);
  EXPECT_EQ(CheckRequest(f.data(), 3).kind, ModbusRequest::Kind::kMalformed);
}

// The fuzz target's invariants (register_map_fuzz.cc) on a seeded sweep of random frames and
// mutations of valid ones, so that every build checks them (libFuzzer needs clang).
TEST(CheckRequestTest, RandomFramesNeverBreakTheInvariants) {
  std::mt19937 rng(7767517);
  const std::vector<std::vector<uint8_t>> seeds = {
      Adu({0x03, 0x00, 64, 0x00, 48}), Adu({0x06, 0x00, kRegStop, 0x00, 0x01}),
      Adu({0x10, 0x00, 0x00, 0x00, 0x02, 0x04, 1, 2, 3, 4})};
  int reads = 0, writes = 0;
  for (int i = 0; i < 200000; ++i) {
    std::vector<uint8_t> f;
    if (i % 2 == 0) {
      f.resize(rng() % 270);
      for (auto& b : f) b = static_cast<uint8_t>(rng());
      if (f.size() > 6 && rng() % 2) {  // often make the MBAP header plausible
        f[2] = f[3] = 0;
        f[4] = static_cast<uint8_t>((f.size() - 6) >> 8);
        f[5] = static_cast<uint8_t>((f.size() - 6) & 0xFF);
      }
    } else {
      f = seeds[rng() % seeds.size()];
      const int flips = 1 + rng() % 3;
      for (int k = 0; k < flips; ++k) f[7 + rng() % (f.size() - 7)] = static_cast<uint8_t>(rng());
    }
    const ModbusRequest r = CheckRequest(f.data(), f.size());
    switch (r.kind) {
      case ModbusRequest::Kind::kRead:
        ++reads;
        ASSERT_GE(r.count, 1);
        ASSERT_LE(r.count, kMaxReadRegisters);
        ASSERT_LE(r.address + r.count, kRegisterCount);
        break;
      case ModbusRequest::Kind::kWrite:
        ++writes;
        ASSERT_GE(r.count, 1);
        ASSERT_LE(r.count, kMaxWriteRegisters);
        for (int a = r.address; a < r.address + r.count; ++a) ASSERT_TRUE(IsWritableRegister(a));
        break;
      case ModbusRequest::Kind::kException:
        ASSERT_GE(r.exception_code, 1);
        ASSERT_LE(r.exception_code, 3);
        break;
      case ModbusRequest::Kind::kMalformed:
        break;
    }
  }
  EXPECT_GT(reads, 100);
  EXPECT_GT(writes, 100);
}

}  // namespace
}  // namespace gpos::control
