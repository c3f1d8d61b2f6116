// gpos/control/table_controller.cc: the checks every TableController runs before sending.
#include "gpos/control/table_controller.h"

#include <cmath>
#include <sstream>

namespace gpos::control {

Status ValidateTarget(const AbsoluteTarget& t, const TableStatus& table, Timestamp now) {
  std::ostringstream m;
  m.setf(std::ios::fixed);
  m.precision(3);
  if (!std::isfinite(t.longitudinal_mm) || !std::isfinite(t.height_mm)) {
    m << "table: target must be finite, got longitudinal " << t.longitudinal_mm << " mm, height "
      << t.height_mm << " mm";
    return InvalidArgumentError(m.str());
  }
  const TableLimits& l = table.limits;
  if (!l.ContainsLongitudinal(t.longitudinal_mm)) {
    m << "table: target longitudinal " << t.longitudinal_mm << " mm outside travel ["
      << l.longitudinal_min_mm << ", " << l.longitudinal_max_mm << "] mm (refused, not clamped)";
    return OutOfRangeError(m.str());
  }
  if (!l.ContainsHeight(t.height_mm)) {
    m << "table: target height " << t.height_mm << " mm outside travel [" << l.height_min_mm << ", "
      << l.height_max_mm << "] mm (refused, not clamped)";
    return OutOfRangeError(m.str());
  }
  if (t.command_id == 0 || t.sequence == 0) {
    return InvalidArgumentError("table: command id and sequence must be non-zero, got id " +
                                std::to_string(t.command_id) + ", sequence " +
                                std::to_string(t.sequence));
  }
  const int64_t lifetime_us = t.expiry.us - t.issued.us;
  const int64_t max_us = static_cast<int64_t>(table.max_command_lifetime_ms) * 1000;
  if (lifetime_us < 1000 || lifetime_us > max_us) {
    m << "table: command lifetime (expiry - issued) " << lifetime_us * 1e-3 << " ms must be in [1, "
      << table.max_command_lifetime_ms << "] ms";
    return InvalidArgumentError(m.str());
  }
  if (t.issued.us - now.us > static_cast<int64_t>(table.clock_skew_ms) * 1000) {
    m << "table: command issued " << (t.issued.us - now.us) * 1e-3
      << " ms in the future (clock mix-up?)";
    return InvalidArgumentError(m.str());
  }
  if (now.us > t.expiry.us) {
    m << "table: command " << t.command_id << " expired " << (now.us - t.expiry.us) * 1e-3
      << " ms before it could be sent";
    return DeadlineExceededError(m.str());
  }
  return OkStatus();
}

StatusOr<CommandBlock> MakeCommandBlock(const AbsoluteTarget& t, const std::string& mac_key) {
  GPOS_RETURN_IF_ERROR(ValidateMacKey(mac_key));
  CommandBlock b;
  GPOS_ASSIGN_OR_RETURN(b.target_longitudinal_um, MmToUm(t.longitudinal_mm, "target longitudinal"));
  GPOS_ASSIGN_OR_RETURN(b.target_height_um, MmToUm(t.height_mm, "target height"));
  b.command_id = t.command_id;
  b.sequence = t.sequence;
  b.issued_ms = ToWireMs(t.issued);
  b.expires_ms = ToWireMs(t.expiry);
  b.mac = ComputeCommandMac(mac_key, b);
  return b;
}

StatusCode RejectionCode(RejectReason reason) {
  switch (reason) {
    case RejectReason::kNone:
      return StatusCode::kOk;
    case RejectReason::kBadMac:
      return StatusCode::kUnauthenticated;
    case RejectReason::kDuplicateSequence:
    case RejectReason::kOutOfOrderSequence:
    case RejectReason::kDuplicateCommandId:
      return StatusCode::kAlreadyExists;
    case RejectReason::kExpired:
      return StatusCode::kDeadlineExceeded;
    case RejectReason::kOutOfRange:
      return StatusCode::kOutOfRange;
    case RejectReason::kReservedValue:
    case RejectReason::kBadLifetime:
    case RejectReason::kFromFuture:
    case RejectReason::kBadResetCode:
    case RejectReason::kHeartbeatUnchanged:
      return StatusCode::kInvalidArgument;
    case RejectReason::kStopLatched:
    case RejectReason::kManualLatched:
    case RejectReason::kFaultLatched:
    case RejectReason::kBusy:
    case RejectReason::kNoHeartbeat:
    case RejectReason::kResetWhileMoving:
    case RejectReason::kFaultActive:
      return StatusCode::kFailedPrecondition;
  }
  return StatusCode::kUnknown;
}

Status RejectionStatus(RejectReason reason, uint32_t command_id, uint32_t sequence) {
  std::string msg = "table: command " + std::to_string(command_id) + " (sequence " +
                    std::to_string(sequence) + ") rejected: " + RejectReasonName(reason);
  if (IsSecurityEvent(reason)) msg += " (security event)";
  return Status(RejectionCode(reason), msg);
}

}  // namespace gpos::control
