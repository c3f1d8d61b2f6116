// gpos/control/register_map.cc: register packing, the command MAC (OpenSSL HMAC) and the status
// block codec.
#include "gpos/control/register_map.h"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

namespace gpos::control {

bool IsWritableRegister(int addr) {
  return (addr >= 0 && addr <= kRegCmdCommit) || (addr >= kRegHeartbeat && addr <= kRegReset);
}

void PutU32(uint16_t* regs, uint32_t v) {
  regs[0] = static_cast<uint16_t>(v >> 16);
  regs[1] = static_cast<uint16_t>(v & 0xFFFFu);
}
uint32_t GetU32(const uint16_t* regs) {
  return (static_cast<uint32_t>(regs[0]) << 16) | static_cast<uint32_t>(regs[1]);
}
void PutI32(uint16_t* regs, int32_t v) { PutU32(regs, static_cast<uint32_t>(v)); }
int32_t GetI32(const uint16_t* regs) { return static_cast<int32_t>(GetU32(regs)); }

CommandRegisters EncodeCommand(const CommandBlock& b) {
  CommandRegisters r{};
  PutI32(&r[kRegCmdTargetLongitudinal], b.target_longitudinal_um);
  PutI32(&r[kRegCmdTargetHeight], b.target_height_um);
  PutU32(&r[kRegCmdId], b.command_id);
  PutU32(&r[kRegCmdSequence], b.sequence);
  PutU32(&r[kRegCmdIssuedMs], b.issued_ms);
  PutU32(&r[kRegCmdExpiresMs], b.expires_ms);
  for (int i = 0; i < kMacRegisters; ++i) {
    r[kRegCmdMac + i] = static_cast<uint16_t>((b.mac[2 * i] << 8) | b.mac[2 * i + 1]);
  }
  return r;
}

CommandBlock DecodeCommand(const CommandRegisters& r) {
  CommandBlock b;
  b.target_longitudinal_um = GetI32(&r[kRegCmdTargetLongitudinal]);
  b.target_height_um = GetI32(&r[kRegCmdTargetHeight]);
  b.command_id = GetU32(&r[kRegCmdId]);
  b.sequence = GetU32(&r[kRegCmdSequence]);
  b.issued_ms = GetU32(&r[kRegCmdIssuedMs]);
  b.expires_ms = GetU32(&r[kRegCmdExpiresMs]);
  for (int i = 0; i < kMacRegisters; ++i) {
    b.mac[2 * i] = static_cast<uint8_t>(r[kRegCmdMac + i] >> 8);
    b.mac[2 * i + 1] = static_cast<uint8_t>(r[kRegCmdMac + i] & 0xFF);
  }
  return b;
}

Status ValidateMacKey(const std::string& key) {
  if (key.size() < kMinMacKeyBytes) {
    return InvalidArgumentError("table MAC key must have at least " +
                                std::to_string(kMinMacKeyBytes) + " bytes, got " +
                                std::to_string(key.size()) + " (the installer sets it)");
  }
  return OkStatus();
}

Mac128 ComputeCommandMac(const std::string& key, const CommandBlock& b) {
  const CommandRegisters regs = EncodeCommand(b);
  constexpr size_t kTagBytes = sizeof(kMacDomainTag) - 1;
  static_assert(kTagBytes == 16, "domain tag is 16 bytes");
  unsigned char msg[kTagBytes + 2 * kMacSignedRegisters];
  std::memcpy(msg, kMacDomainTag, kTagBytes);
  for (int i = 0; i < kMacSignedRegisters; ++i) {
    msg[kTagBytes + 2 * i] = static_cast<unsigned char>(regs[i] >> 8);
    msg[kTagBytes + 2 * i + 1] = static_cast<unsigned char>(regs[i] & 0xFF);
  }
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int md_len = 0;
  Mac128 mac{};
  if (HMAC(EVP_sha256(), key.data(), static_cast<int>(key.size()), msg, sizeof(msg), md, &md_len) ==
          nullptr ||
      md_len < mac.size()) {
    // Cannot happen with a working OpenSSL; an all-zero MAC never verifies against a real one.
    return mac;
  }
  std::memcpy(mac.data(), md, mac.size());
  return mac;
}

bool VerifyCommandMac(const std::string& key, const CommandBlock& b) {
  if (key.empty()) return false;
  const Mac128 expected = ComputeCommandMac(key, b);
  return CRYPTO_memcmp(expected.data(), b.mac.data(), expected.size()) == 0;
}

int32_t MmToUmSaturated(double mm) {
  if (!std::isfinite(mm))
    return mm > 0 ? std::numeric_limits<int32_t>::max()
                  : (mm < 0 ? std::numeric_limits<int32_t>::min() : 0);
  const double um = std::round(mm * 1000.0);
  if (um >= 2147483647.0) return std::numeric_limits<int32_t>::max();
  if (um <= -2147483648.0) return std::numeric_limits<int32_t>::min();
  return static_cast<int32_t>(um);
}

StatusOr<int32_t> MmToUm(double mm, const char* what) {
  if (!std::isfinite(mm)) {
    std::ostringstream m;
    m << what << " must be a finite number of mm, got " << mm;
    return InvalidArgumentError(m.str());
  }
  const double um = std::round(mm * 1000.0);
  if (um > 2147483647.0 || um < -2147483648.0) {
    std::ostringstream m;
    m << what << " " << mm << " mm does not fit the wire format (int32 µm, ±2147483 mm)";
    return InvalidArgumentError(m.str());
  }
  return static_cast<int32_t>(um);
}

uint32_t ToWireMs(Timestamp t) {
  int64_t ms = t.us / 1000;
  if (t.us < 0 && t.us % 1000 != 0) --ms;  // floor
  return static_cast<uint32_t>(static_cast<uint64_t>(ms));
}

ModbusRequest CheckRequest(const uint8_t* q, size_t len) {
  ModbusRequest r;
  auto malformed = [&r](const char* why) {
    r.kind = ModbusRequest::Kind::kMalformed;
    r.why = why;
    return r;
  };
  auto exception = [&r](int code, const char* why) {
    r.kind = ModbusRequest::Kind::kException;
    r.exception_code = code;
    r.why = why;
    return r;
  };
  const size_t h = kMbapBytes;
  if (q == nullptr || len < h + 1) return malformed("shorter than MBAP header + function code");
  if (len > 260) return malformed("longer than a Modbus TCP ADU (260 bytes)");
  const int protocol = (q[2] << 8) | q[3];
  const size_t mbap_len = static_cast<size_t>((q[4] << 8) | q[5]);
  if (protocol != 0) return malformed("MBAP protocol id is not 0");
  if (mbap_len != len - 6) return malformed("MBAP length does not match the frame");
  r.function = q[h];
  auto u16 = [&](size_t off) { return (q[h + off] << 8) | q[h + off + 1]; };
  switch (r.function) {
    case kFcReadHoldingRegisters: {
      if (len != h + 5) return malformed("read request must have 4 data bytes");
      r.address = u16(1);
      r.count = u16(3);
      if (r.count < 1 || r.count > kMaxReadRegisters) {
        return exception(kExceptionIllegalValue, "read count must be in [1, 125]");
      }
      if (r.address + r.count > kRegisterCount) {
        return exception(kExceptionIllegalAddress, "read past the end of the map");
      }
      r.kind = ModbusRequest::Kind::kRead;
      return r;
    }
    case kFcWriteSingleRegister: {
      if (len != h + 5) return malformed("write-single request must have 4 data bytes");
      r.address = u16(1);
      r.count = 1;
      r.values[0] = static_cast<uint16_t>(u16(3));
      if (!IsWritableRegister(r.address)) {
        return exception(kExceptionIllegalAddress, "register is not writable");
      }
      r.kind = ModbusRequest::Kind::kWrite;
      return r;
    }
    case kFcWriteMultipleRegisters: {
      if (len < h + 6) return malformed("write-multiple request shorter than its header");
      r.address = u16(1);
      r.count = u16(3);
      const size_t bytes = q[h + 5];
      if (len != h + 6 + bytes)
        return malformed("write-multiple byte count does not match the frame");
      if (r.count < 1 || r.count > kMaxWriteRegisters ||
          bytes != 2 * static_cast<size_t>(r.count)) {
        return exception(kExceptionIllegalValue,
                         "write count must be in [1, 123] with 2 bytes each");
      }
      for (int a = r.address; a < r.address + r.count; ++a) {
        if (!IsWritableRegister(a))
          return exception(kExceptionIllegalAddress, "register is not writable");
      }
      for (int i = 0; i < r.count; ++i) {
        r.values[i] = static_cast<uint16_t>((q[h + 6 + 2 * i] << 8) | q[h + 7 + 2 * i]);
      }
      r.kind = ModbusRequest::Kind::kWrite;
      return r;
    }
    default:
      return exception(kExceptionIllegalFunction, "only function codes 3, 6 and 16 are served");
  }
}

namespace {
uint16_t SatU16(uint32_t v) { return v > 0xFFFFu ? 0xFFFFu : static_cast<uint16_t>(v); }
}  // namespace

StatusRegisters EncodeStatus(const TableStatus& s) {
  StatusRegisters r{};
  auto at = [&r](int addr) { return &r[addr - kRegStatusBase]; };
  *at(kRegStatusMapVersion) = kRegisterMapVersion;
  *at(kRegStatusState) = static_cast<uint16_t>(s.state);
  *at(kRegStatusFault) = static_cast<uint16_t>(s.fault);
  *at(kRegStatusStopCause) = static_cast<uint16_t>(s.stop_cause);
  *at(kRegStatusManual) = s.manual ? 1 : 0;
  *at(kRegStatusLastRejection) = static_cast<uint16_t>(s.last_rejection);
  PutI32(at(kRegStatusPosition), MmToUmSaturated(s.position_mm));
  PutI32(at(kRegStatusHeight), MmToUmSaturated(s.height_mm));
  PutI32(at(kRegStatusVelocity), MmToUmSaturated(s.velocity_mm_s));
  PutI32(at(kRegStatusHeightVelocity), MmToUmSaturated(s.height_velocity_mm_s));
  PutU32(at(kRegStatusLastAcceptedId), s.last_accepted_id);
  PutU32(at(kRegStatusLastAcceptedSeq), s.last_accepted_sequence);
  PutU32(at(kRegStatusLastRejectedId), s.last_rejected_id);
  PutU32(at(kRegStatusRejectionCount), s.rejection_count);
  PutU32(at(kRegStatusSecurityCount), s.security_event_count);
  *at(kRegStatusHeartbeatAge) = SatU16(s.heartbeat_age_ms);
  *at(kRegStatusHeartbeatTimeout) = SatU16(s.heartbeat_timeout_ms);
  PutU32(at(kRegStatusTableTime), s.table_time_ms);
  PutI32(at(kRegStatusLongitudinalMin), MmToUmSaturated(s.limits.longitudinal_min_mm));
  PutI32(at(kRegStatusLongitudinalMax), MmToUmSaturated(s.limits.longitudinal_max_mm));
  PutI32(at(kRegStatusHeightMin), MmToUmSaturated(s.limits.height_min_mm));
  PutI32(at(kRegStatusHeightMax), MmToUmSaturated(s.limits.height_max_mm));
  PutI32(at(kRegStatusSpeedLimit), MmToUmSaturated(s.limits.speed_limit_mm_s));
  PutI32(at(kRegStatusSlowZoneSpeed), MmToUmSaturated(s.limits.slow_zone_speed_mm_s));
  PutI32(at(kRegStatusBoreFace), MmToUmSaturated(s.limits.bore_face_mm));
  PutI32(at(kRegStatusSlowZone), MmToUmSaturated(s.limits.slow_zone_mm));
  PutI32(at(kRegStatusHeightSpeedLimit), MmToUmSaturated(s.limits.height_speed_limit_mm_s));
  *at(kRegStatusMaxLifetime) = SatU16(s.max_command_lifetime_ms);
  *at(kRegStatusClockSkew) = SatU16(s.clock_skew_ms);
  return r;
}

StatusOr<TableStatus> DecodeStatus(const StatusRegisters& r) {
  auto at = [&r](int addr) { return &r[addr - kRegStatusBase]; };
  if (*at(kRegStatusMapVersion) != kRegisterMapVersion) {
    return DataLossError("table register map version " + std::to_string(*at(kRegStatusMapVersion)) +
                         ", expected " + std::to_string(kRegisterMapVersion));
  }
  auto bad = [](const char* what, uint16_t v) {
    return DataLossError(std::string("table status: undefined ") + what + " " + std::to_string(v));
  };
  if (!IsValidMotionState(*at(kRegStatusState))) return bad("state", *at(kRegStatusState));
  if (!IsValidFaultCode(*at(kRegStatusFault))) return bad("fault code", *at(kRegStatusFault));
  if (!IsValidStopCause(*at(kRegStatusStopCause)))
    return bad("stop cause", *at(kRegStatusStopCause));
  if (*at(kRegStatusManual) > 1) return bad("manual flag", *at(kRegStatusManual));
  if (!IsValidRejectReason(*at(kRegStatusLastRejection))) {
    return bad("rejection reason", *at(kRegStatusLastRejection));
  }
  TableStatus s;
  s.state = static_cast<TableMotionState>(*at(kRegStatusState));
  s.fault = static_cast<FaultCode>(*at(kRegStatusFault));
  s.stop_cause = static_cast<StopCause>(*at(kRegStatusStopCause));
  s.manual = *at(kRegStatusManual) == 1;
  s.last_rejection = static_cast<RejectReason>(*at(kRegStatusLastRejection));
  s.position_mm = UmToMm(GetI32(at(kRegStatusPosition)));
  s.height_mm = UmToMm(GetI32(at(kRegStatusHeight)));
  s.velocity_mm_s = UmToMm(GetI32(at(kRegStatusVelocity)));
  s.height_velocity_mm_s = UmToMm(GetI32(at(kRegStatusHeightVelocity)));
  s.last_accepted_id = GetU32(at(kRegStatusLastAcceptedId));
  s.last_accepted_sequence = GetU32(at(kRegStatusLastAcceptedSeq));
  s.last_rejected_id = GetU32(at(kRegStatusLastRejectedId));
  s.rejection_count = GetU32(at(kRegStatusRejectionCount));
  s.security_event_count = GetU32(at(kRegStatusSecurityCount));
  s.heartbeat_age_ms = *at(kRegStatusHeartbeatAge);
  s.heartbeat_timeout_ms = *at(kRegStatusHeartbeatTimeout);
  s.table_time_ms = GetU32(at(kRegStatusTableTime));
  s.limits.longitudinal_min_mm = UmToMm(GetI32(at(kRegStatusLongitudinalMin)));
  s.limits.longitudinal_max_mm = UmToMm(GetI32(at(kRegStatusLongitudinalMax)));
  s.limits.height_min_mm = UmToMm(GetI32(at(kRegStatusHeightMin)));
  s.limits.height_max_mm = UmToMm(GetI32(at(kRegStatusHeightMax)));
  s.limits.speed_limit_mm_s = UmToMm(GetI32(at(kRegStatusSpeedLimit)));
  s.limits.slow_zone_speed_mm_s = UmToMm(GetI32(at(kRegStatusSlowZoneSpeed)));
  s.limits.bore_face_mm = UmToMm(GetI32(at(kRegStatusBoreFace)));
  s.limits.slow_zone_mm = UmToMm(GetI32(at(kRegStatusSlowZone)));
  s.limits.height_speed_limit_mm_s = UmToMm(GetI32(at(kRegStatusHeightSpeedLimit)));
  s.max_command_lifetime_ms = *at(kRegStatusMaxLifetime);
  s.clock_skew_ms = *at(kRegStatusClockSkew);
  if (!(s.limits.longitudinal_min_mm < s.limits.longitudinal_max_mm) ||
      !(s.limits.height_min_mm <= s.limits.height_max_mm)) {
    std::ostringstream m;
    m << "table status: inverted travel limits: longitudinal [" << s.limits.longitudinal_min_mm
      << ", " << s.limits.longitudinal_max_mm << "] mm, height [" << s.limits.height_min_mm << ", "
      << s.limits.height_max_mm << "] mm";
    return DataLossError(m.str());
  }
  return s;
}

}  // namespace gpos::control
