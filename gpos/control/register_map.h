// gpos/control/register_map.h: the patient table's Modbus TCP register map (version 1) and its
// encoders / decoders. The full description, with the timing and security rules, is
// docs/table-modbus.md; this header is its single source in code.
//
// Holding registers only (function codes 3 read, 6 write single, 16 write multiple), 16-bit each.
// 32-bit values take two registers, high word first (big-endian word order, "ABCD"). Positions
// and heights are signed int32 micrometres (µm; ±2147 m), velocities signed int32 µm/s, times
// unsigned 32-bit milliseconds of the table's monotonic clock (wrapping; compared as signed
// differences).
//
//   addr  name                      type  unit   access
//   0     CMD_TARGET_LONGITUDINAL   i32   µm     w   absolute target, scanner z of the head end
//   2     CMD_TARGET_HEIGHT         i32   µm     w   absolute target, scanner y of the mattress
//   4     CMD_ID                    u32   -      w   unique command id (0 reserved)
//   6     CMD_SEQUENCE              u32   -      w   strictly increasing (0 reserved)
//   8     CMD_ISSUED_MS             u32   ms     w   issue time, table clock
//   10    CMD_EXPIRES_MS            u32   ms     w   expiry, table clock, 0 < expiry-issue <= 200
//   12    CMD_MAC                   8×u16 -      w   HMAC-SHA256(key, tag || regs 0..11)[0:16]
//   20    CMD_COMMIT                u16   -      w   any write submits registers 0..19
//   32    HEARTBEAT                 u16   -      w   counter, written >= 20 Hz, must change
//   33    STOP                      u16   -      w   any write stops at once, latched
//   34    RESET                     u16   -      w   write kResetMagic (0x5AFE) to clear latches
//   64..  status block (48 registers, read-only; kRegStatus* below)
// Writes outside 0..20 and 32..34 are refused with exception 02 (illegal data address); a
// refused command, heartbeat or reset answers exception 03 (illegal data value) and the reason
// is in STATUS_LAST_REJECTION.
//
// Inputs/outputs: CommandBlock (wire integers) <-> 20 registers; TableStatus (mm, mm/s)
// <-> 48 registers. Failure modes: DecodeStatus rejects a wrong map version, unknown enum values
// and inverted limits (kDataLoss); MmToUm rejects non-finite or out-of-int32 values
// (kInvalidArgument). Encoding a TableStatus saturates out-of-range numbers.
//
//   CommandBlock b;
//   b.target_longitudinal_um = 150000;  b.target_height_um = -170000;   // 150 mm, -170 mm
//   b.command_id = 7;  b.sequence = 12;  b.issued_ms = now_ms;  b.expires_ms = now_ms + 100;
//   b.mac = ComputeCommandMac(key, b);
//   CommandRegisters regs = EncodeCommand(b);   // write regs to 0..19, then any value to 20
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "gpos/control/table_types.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"

namespace gpos::control {

inline constexpr uint16_t kRegisterMapVersion = 1;

// Command block (client writes).
inline constexpr int kRegCmdTargetLongitudinal = 0;
inline constexpr int kRegCmdTargetHeight = 2;
inline constexpr int kRegCmdId = 4;
inline constexpr int kRegCmdSequence = 6;
inline constexpr int kRegCmdIssuedMs = 8;
inline constexpr int kRegCmdExpiresMs = 10;
inline constexpr int kRegCmdMac = 12;
inline constexpr int kMacRegisters = 8;            // 128 bits
inline constexpr int kMacSignedRegisters = 12;     // the MAC covers registers 0..11
inline constexpr int kCommandBlockRegisters = 20;  // 0..19
inline constexpr int kRegCmdCommit = 20;
// Control registers (client writes).
inline constexpr int kRegHeartbeat = 32;
inline constexpr int kRegStop = 33;
inline constexpr int kRegReset = 34;
inline constexpr uint16_t kResetMagic = 0x5AFE;
// Status block (read-only), absolute addresses.
inline constexpr int kRegStatusBase = 64;
inline constexpr int kRegStatusMapVersion = 64;         // u16
inline constexpr int kRegStatusState = 65;              // u16 TableMotionState
inline constexpr int kRegStatusFault = 66;              // u16 FaultCode
inline constexpr int kRegStatusStopCause = 67;          // u16 StopCause
inline constexpr int kRegStatusManual = 68;             // u16 0/1
inline constexpr int kRegStatusLastRejection = 69;      // u16 RejectReason
inline constexpr int kRegStatusPosition = 70;           // i32 µm
inline constexpr int kRegStatusHeight = 72;             // i32 µm
inline constexpr int kRegStatusVelocity = 74;           // i32 µm/s
inline constexpr int kRegStatusHeightVelocity = 76;     // i32 µm/s
inline constexpr int kRegStatusLastAcceptedId = 78;     // u32
inline constexpr int kRegStatusLastAcceptedSeq = 80;    // u32
inline constexpr int kRegStatusLastRejectedId = 82;     // u32
inline constexpr int kRegStatusRejectionCount = 84;     // u32
inline constexpr int kRegStatusSecurityCount = 86;      // u32
inline constexpr int kRegStatusHeartbeatAge = 88;       // u16 ms, 65535 = never / saturated
inline constexpr int kRegStatusHeartbeatTimeout = 89;   // u16 ms
inline constexpr int kRegStatusTableTime = 90;          // u32 ms
inline constexpr int kRegStatusLongitudinalMin = 92;    // i32 µm
inline constexpr int kRegStatusLongitudinalMax = 94;    // i32 µm
inline constexpr int kRegStatusHeightMin = 96;          // i32 µm
inline constexpr int kRegStatusHeightMax = 98;          // i32 µm
inline constexpr int kRegStatusSpeedLimit = 100;        // i32 µm/s
inline constexpr int kRegStatusSlowZoneSpeed = 102;     // i32 µm/s
inline constexpr int kRegStatusBoreFace = 104;          // i32 µm
inline constexpr int kRegStatusSlowZone = 106;          // i32 µm (half width)
inline constexpr int kRegStatusHeightSpeedLimit = 108;  // i32 µm/s
inline constexpr int kRegStatusMaxLifetime = 110;       // u16 ms
inline constexpr int kRegStatusClockSkew = 111;         // u16 ms
inline constexpr int kStatusRegisters = 48;             // 64..111
inline constexpr int kRegisterCount = kRegStatusBase + kStatusRegisters;  // 112

// True for addresses a client may write (0..20, 32..34).
bool IsWritableRegister(int addr);

using Mac128 = std::array<uint8_t, 16>;

// The command block as integers on the wire.
struct CommandBlock {
  int32_t target_longitudinal_um = 0;
  int32_t target_height_um = 0;
  uint32_t command_id = 0;
  uint32_t sequence = 0;
  uint32_t issued_ms = 0;
  uint32_t expires_ms = 0;
  Mac128 mac{};
};

using CommandRegisters = std::array<uint16_t, kCommandBlockRegisters>;
using StatusRegisters = std::array<uint16_t, kStatusRegisters>;

// 32-bit values in two registers, high word first.
void PutU32(uint16_t* regs, uint32_t v);
uint32_t GetU32(const uint16_t* regs);
void PutI32(uint16_t* regs, int32_t v);
int32_t GetI32(const uint16_t* regs);

CommandRegisters EncodeCommand(const CommandBlock& b);
CommandBlock DecodeCommand(const CommandRegisters& regs);

// The domain tag in front of the signed registers: "GPOS-TABLE-CMD-1" (16 bytes).
inline constexpr char kMacDomainTag[] = "GPOS-TABLE-CMD-1";
// Installer keys must have at least this many bytes.
inline constexpr size_t kMinMacKeyBytes = 16;
Status ValidateMacKey(const std::string& key);
// HMAC-SHA256(key, kMacDomainTag || registers 0..11 as big-endian bytes), first 16 bytes. The MAC
// field of `b` is ignored.
Mac128 ComputeCommandMac(const std::string& key, const CommandBlock& b);
// Constant-time comparison of b.mac with ComputeCommandMac(key, b).
bool VerifyCommandMac(const std::string& key, const CommandBlock& b);

// ---- Modbus TCP requests (the server's input parser) ----
inline constexpr int kMbapBytes = 7;  // transaction, protocol, length, unit id
inline constexpr int kFcReadHoldingRegisters = 3;
inline constexpr int kFcWriteSingleRegister = 6;
inline constexpr int kFcWriteMultipleRegisters = 16;
inline constexpr int kMaxReadRegisters = 125;
inline constexpr int kMaxWriteRegisters = 123;
inline constexpr int kExceptionIllegalFunction = 1;
inline constexpr int kExceptionIllegalAddress = 2;
inline constexpr int kExceptionIllegalValue = 3;

// One request frame (MBAP header + PDU) checked against this map, before anything acts on it.
struct ModbusRequest {
  enum class Kind {
    kMalformed,  // framing is wrong (protocol id, MBAP length, PDU size): close the connection
    kException,  // well framed but refused: answer exception_code
    kRead,       // FC 3 of [address, address + count) inside the map
    kWrite,      // FC 6 / 16 of `count` values, every address writable
  };
  Kind kind = Kind::kMalformed;
  int function = 0;
  int address = 0;
  int count = 0;
  std::array<uint16_t, kMaxWriteRegisters> values{};  // kWrite: the first `count` are used
  int exception_code = 0;                             // kException: 1, 2 or 3
  std::string why;                                    // kMalformed / kException
};
// Total: any bytes give a Kind, never a crash (fuzzed: register_map_fuzz.cc).
ModbusRequest CheckRequest(const uint8_t* adu, size_t len);

StatusRegisters EncodeStatus(const TableStatus& s);
// kDataLoss on a wrong map version, an undefined enum value or inverted limits.
StatusOr<TableStatus> DecodeStatus(const StatusRegisters& regs);

// mm -> µm, rounded; kInvalidArgument naming `what` when not finite or outside int32.
StatusOr<int32_t> MmToUm(double mm, const char* what);
// Saturating version for reporting (NaN -> 0).
int32_t MmToUmSaturated(double mm);
inline double UmToMm(int32_t um) { return static_cast<double>(um) * 1e-3; }

// Timestamp -> table-clock milliseconds on the wire (floor(us / 1000) modulo 2^32).
uint32_t ToWireMs(Timestamp t);
// a - b in ms on the wrapping 32-bit clock (valid while |a - b| < 24.8 days).
inline int32_t WireMsDiff(uint32_t a, uint32_t b) { return static_cast<int32_t>(a - b); }

}  // namespace gpos::control
