// gpos/control/sim_table_controller.h: a TableController over a TableModel in the same process.
//
// For deterministic tests of the motion gate with injected time: the caller owns the model and
// advances its clock (TableModel::AdvanceTo); this adapter runs the same sender-side checks as
// ModbusTableClient (ValidateTarget, increasing sequence, MAC with the configured key) and hands
// the signed block to the model, so the table's own checks run exactly as behind the server.
// "now" for the sender-side checks is the model's clock.
//
// Inputs/outputs: as TableController (table_controller.h). Failure modes: as TableController;
// kFailedPrecondition "table: not connected" before Connect() or after Disconnect(). Not
// thread-safe (the model is single-threaded); the model must outlive the adapter.
//
//   TableModel model = *TableModel::Create(opts);
//   SimTableController table(&model, opts.mac_key);
//   GPOS_RETURN_IF_ERROR(table.Connect());
//   table.Heartbeat().IgnoreError();
//   Status s = table.SendTarget({100.0, -170.0, 1, 1, model.now(), {model.now().us + 100000}});
//   model.AdvanceTo(Timestamp::FromSeconds(2.0));
#pragma once

#include <string>

#include "gpos/control/table_controller.h"
#include "gpos/control/table_model.h"

namespace gpos::control {

class SimTableController final : public TableController {
 public:
  SimTableController(TableModel* model, std::string mac_key);

  Status Connect() override;
  void Disconnect() override { connected_ = false; }
  bool connected() const override { return connected_; }
  StatusOr<TableStatus> ReadStatus() override;
  Status SendTarget(const AbsoluteTarget& target) override;
  Status Heartbeat() override;
  Status Stop() override;
  Status Reset() override;

 private:
  Status CheckConnected() const;
  TableModel* model_;
  std::string mac_key_;
  bool connected_ = false;
  uint16_t heartbeat_counter_ = 0;
  uint32_t last_sequence_ = 0;
};

}  // namespace gpos::control
