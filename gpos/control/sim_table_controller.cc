// gpos/control/sim_table_controller.cc: TableController over an in-process TableModel.
#include "gpos/control/sim_table_controller.h"

#include <utility>

namespace gpos::control {

SimTableController::SimTableController(TableModel* model, std::string mac_key)
    : model_(model), mac_key_(std::move(mac_key)) {}

Status SimTableController::CheckConnected() const {
  if (!connected_) return FailedPreconditionError("table: not connected (call Connect)");
  return OkStatus();
}

Status SimTableController::Connect() {
  if (model_ == nullptr) return InvalidArgumentError("table: no simulated table given");
  GPOS_RETURN_IF_ERROR(ValidateMacKey(mac_key_));
  connected_ = true;
  return OkStatus();
}

StatusOr<TableStatus> SimTableController::ReadStatus() {
  GPOS_RETURN_IF_ERROR(CheckConnected());
  return model_->status();
}

Status SimTableController::SendTarget(const AbsoluteTarget& target) {
  GPOS_RETURN_IF_ERROR(CheckConnected());
  GPOS_RETURN_IF_ERROR(ValidateTarget(target, model_->status(), model_->now()));
  if (target.sequence <= last_sequence_) {
    return InvalidArgumentError("table: sequence " + std::to_string(target.sequence) +
                                " must be above the last one sent (" +
                                std::to_string(last_sequence_) + ")");
  }
  GPOS_ASSIGN_OR_RETURN(CommandBlock block, MakeCommandBlock(target, mac_key_));
  last_sequence_ = target.sequence;
  const RejectReason r = model_->SubmitCommand(block);
  if (r != RejectReason::kNone) return RejectionStatus(r, target.command_id, target.sequence);
  return OkStatus();
}

Status SimTableController::Heartbeat() {
  GPOS_RETURN_IF_ERROR(CheckConnected());
  ++heartbeat_counter_;
  const RejectReason r = model_->Heartbeat(heartbeat_counter_);
  if (r != RejectReason::kNone) {
    return Status(RejectionCode(r),
                  std::string("table: heartbeat rejected: ") + RejectReasonName(r));
  }
  return OkStatus();
}

Status SimTableController::Stop() {
  GPOS_RETURN_IF_ERROR(CheckConnected());
  model_->Stop();
  return OkStatus();
}

Status SimTableController::Reset() {
  GPOS_RETURN_IF_ERROR(CheckConnected());
  const RejectReason r = model_->Reset(kResetMagic);
  if (r != RejectReason::kNone) {
    return Status(RejectionCode(r), std::string("table: reset rejected: ") + RejectReasonName(r));
  }
  return OkStatus();
}

}  // namespace gpos::control
