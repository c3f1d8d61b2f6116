// gpos/control/modbus_table_client.cc: the Modbus TCP TableController (libmodbus).
#include "gpos/control/modbus_table_client.h"

#include <arpa/inet.h>
#include <modbus/modbus.h>

#include <cerrno>
#include <cstring>
#include <sstream>

#include "gpos/control/register_map.h"

namespace gpos::control {

struct ModbusTableClient::Link {
  modbus_t* ctx = nullptr;
  ~Link() {
    if (ctx != nullptr) {
      modbus_close(ctx);
      modbus_free(ctx);
    }
  }
};

namespace {

bool IsModbusException(int err) { return err >= EMBXILFUN && err <= EMBXGTAR; }

void SetTimeoutMs(modbus_t* ctx, int ms, bool response) {
  const uint32_t sec = static_cast<uint32_t>(ms / 1000);
  const uint32_t usec = static_cast<uint32_t>((ms % 1000) * 1000);
  if (response) {
    modbus_set_response_timeout(ctx, sec, usec);
  } else {
    modbus_set_byte_timeout(ctx, sec, usec);
  }
}

}  // namespace

Status ModbusTableClientOptions::Validate() const {
  in_addr a{};
  if (inet_pton(AF_INET, address.c_str(), &a) != 1) {
    return InvalidArgumentError("table: address must be an IPv4 address, got \"" + address + "\"");
  }
  if (port < 1 || port > 65535) {
    return InvalidArgumentError("table: port must be in [1, 65535], got " + std::to_string(port));
  }
  if (connect_timeout_ms < 1 || connect_timeout_ms > 60000) {
    return InvalidArgumentError("table: connect_timeout_ms must be in [1, 60000], got " +
                                std::to_string(connect_timeout_ms));
  }
  if (response_timeout_ms < 1 || response_timeout_ms > 10000) {
    return InvalidArgumentError("table: response_timeout_ms must be in [1, 10000], got " +
                                std::to_string(response_timeout_ms));
  }
  return ValidateMacKey(mac_key);
}

StatusOr<std::unique_ptr<ModbusTableClient>> ModbusTableClient::Create(
    const ModbusTableClientOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  return std::unique_ptr<ModbusTableClient>(new ModbusTableClient(options));
}

ModbusTableClient::ModbusTableClient(const ModbusTableClientOptions& options)
    : options_(options), clock_(options.clock != nullptr ? options.clock : &steady_) {}

ModbusTableClient::~ModbusTableClient() {
  std::lock_guard<std::mutex> lock(mu_);
  CloseLocked();
}

std::string ModbusTableClient::where() const {
  return options_.address + ":" + std::to_string(options_.port);
}

void ModbusTableClient::CloseLocked() { link_.reset(); }

bool ModbusTableClient::connected() const {
  std::lock_guard<std::mutex> lock(mu_);
  return link_ != nullptr;
}

void ModbusTableClient::Disconnect() {
  std::lock_guard<std::mutex> lock(mu_);
  CloseLocked();
}

TableStatus ModbusTableClient::connect_status() const {
  std::lock_guard<std::mutex> lock(mu_);
  return connect_status_;
}

Status ModbusTableClient::CheckConnectedLocked() const {
  if (link_ == nullptr) {
    return UnavailableError("table: not connected to " + where() + " (call Connect)");
  }
  return OkStatus();
}

Status ModbusTableClient::LinkErrorLocked(const char* what, int err) {
  if (IsModbusException(err)) {
    // The link works; the table refused the request itself (a bug on our side: wrong address).
    return InternalError(std::string("table: ") + what + " refused by the table at " + where() +
                         ": " + modbus_strerror(err));
  }
  CloseLocked();
  return UnavailableError(std::string("table: ") + what + " at " + where() + " failed: " +
                          modbus_strerror(err) + "; link closed, call Connect() to reconnect");
}

Status ModbusTableClient::Connect() {
  std::lock_guard<std::mutex> lock(mu_);
  CloseLocked();
  auto link = std::make_unique<Link>();
  link->ctx = modbus_new_tcp(options_.address.c_str(), options_.port);
  if (link->ctx == nullptr) {
    return InvalidArgumentError("table: cannot create a Modbus context for " + where() + ": " +
                                modbus_strerror(errno));
  }
  modbus_set_error_recovery(link->ctx, MODBUS_ERROR_RECOVERY_NONE);
  SetTimeoutMs(link->ctx, options_.connect_timeout_ms, /*response=*/true);  // bounds connect()
  if (modbus_connect(link->ctx) == -1) {
    const int err = errno;
    return UnavailableError("table: cannot connect to " + where() + ": " + modbus_strerror(err));
  }
  SetTimeoutMs(link->ctx, options_.response_timeout_ms, /*response=*/true);
  SetTimeoutMs(link->ctx, options_.response_timeout_ms, /*response=*/false);
  link_ = std::move(link);

  const Timestamp t0 = clock_->Now();
  StatusOr<TableStatus> st = ReadStatusLocked();
  const Timestamp t1 = clock_->Now();
  if (!st.ok()) {
    CloseLocked();
    return st.status();
  }
  // The table's clock must agree with ours: its time was read between t0 and t1.
  const int64_t skew = st->clock_skew_ms;
  const int32_t ahead = WireMsDiff(st->table_time_ms, ToWireMs(t1));
  const int32_t behind = WireMsDiff(ToWireMs(t0), st->table_time_ms);
  if (ahead > skew + 1 || behind > skew + 1) {
    CloseLocked();
    std::ostringstream m;
    m << "table: the table's clock (" << st->table_time_ms << " ms) and ours (" << ToWireMs(t0)
      << ".." << ToWireMs(t1) << " ms) disagree by more than the allowed skew (" << skew
      << " ms); every command would be refused";
    return FailedPreconditionError(m.str());
  }
  connect_status_ = *st;
  return OkStatus();
}

StatusOr<TableStatus> ModbusTableClient::ReadStatusLocked() {
  GPOS_RETURN_IF_ERROR(CheckConnectedLocked());
  StatusRegisters regs{};
  const int rc = modbus_read_registers(link_->ctx, kRegStatusBase, kStatusRegisters, regs.data());
  if (rc != kStatusRegisters) return LinkErrorLocked("read status", rc < 0 ? errno : EMBBADDATA);
  StatusOr<TableStatus> st = DecodeStatus(regs);
  if (!st.ok()) return st.status().WithContext("table " + where());
  return st;
}

StatusOr<TableStatus> ModbusTableClient::ReadStatus() {
  std::lock_guard<std::mutex> lock(mu_);
  return ReadStatusLocked();
}

Status ModbusTableClient::WriteRegisterLocked(int addr, uint16_t value, const char* what,
                                              bool* refused) {
  GPOS_RETURN_IF_ERROR(CheckConnectedLocked());
  *refused = false;
  if (modbus_write_register(link_->ctx, addr, value) == 1) return OkStatus();
  const int err = errno;
  if (err == EMBXILVAL) {
    *refused = true;
    return OkStatus();
  }
  return LinkErrorLocked(what, err);
}

Status ModbusTableClient::SendTarget(const AbsoluteTarget& target) {
  std::lock_guard<std::mutex> lock(mu_);
  GPOS_RETURN_IF_ERROR(CheckConnectedLocked());
  GPOS_RETURN_IF_ERROR(ValidateTarget(target, connect_status_, clock_->Now()));
  if (target.sequence <= last_sequence_) {
    return InvalidArgumentError("table: sequence " + std::to_string(target.sequence) +
                                " must be above the last one sent (" +
                                std::to_string(last_sequence_) + ")");
  }
  GPOS_ASSIGN_OR_RETURN(CommandBlock block, MakeCommandBlock(target, options_.mac_key));
  last_sequence_ = target.sequence;  // consumed whatever happens next: never sent twice
  const CommandRegisters cr = EncodeCommand(block);
  uint16_t regs[kCommandBlockRegisters + 1];
  std::memcpy(regs, cr.data(), sizeof(cr));
  regs[kRegCmdCommit] = 1;
  if (modbus_write_registers(link_->ctx, 0, kCommandBlockRegisters + 1, regs) ==
      kCommandBlockRegisters + 1) {
    return OkStatus();
  }
  const int err = errno;
  if (err != EMBXILVAL) return LinkErrorLocked("write command", err);
  StatusOr<TableStatus> st = ReadStatusLocked();
  if (!st.ok()) {
    return st.status().WithContext("table: command " + std::to_string(target.command_id) +
                                   " refused; reading the reason failed");
  }
  return RejectionStatus(st->last_rejection, target.command_id, target.sequence);
}

Status ModbusTableClient::Heartbeat() {
  std::lock_guard<std::mutex> lock(mu_);
  bool refused = false;
  ++heartbeat_counter_;
  GPOS_RETURN_IF_ERROR(
      WriteRegisterLocked(kRegHeartbeat, heartbeat_counter_, "heartbeat", &refused));
  if (refused) {
    return InvalidArgumentError("table: heartbeat " + std::to_string(heartbeat_counter_) +
                                " refused (counter unchanged)");
  }
  return OkStatus();
}

Status ModbusTableClient::Stop() {
  std::lock_guard<std::mutex> lock(mu_);
  bool refused = false;
  return WriteRegisterLocked(kRegStop, 1, "stop", &refused);
}

Status ModbusTableClient::Reset() {
  std::lock_guard<std::mutex> lock(mu_);
  bool refused = false;
  GPOS_RETURN_IF_ERROR(WriteRegisterLocked(kRegReset, kResetMagic, "reset", &refused));
  if (!refused) return OkStatus();
  StatusOr<TableStatus> st = ReadStatusLocked();
  if (!st.ok()) return st.status().WithContext("table: reset refused; reading the reason failed");
  return Status(RejectionCode(st->last_rejection),
                std::string("table: reset refused: ") + RejectReasonName(st->last_rejection));
}

}  // namespace gpos::control
