// gpos/control/modbus_table_server.cc: TableModel behind libmodbus (TCP), a motion thread and an
// I/O thread; every request validated before modbus_reply sees it.
#include "gpos/control/modbus_table_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <modbus/modbus.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <vector>

#include "gpos/control/register_map.h"

namespace gpos::control {

static_assert(kExceptionIllegalFunction == MODBUS_EXCEPTION_ILLEGAL_FUNCTION, "exception codes");
static_assert(kExceptionIllegalAddress == MODBUS_EXCEPTION_ILLEGAL_DATA_ADDRESS, "exception codes");
static_assert(kExceptionIllegalValue == MODBUS_EXCEPTION_ILLEGAL_DATA_VALUE, "exception codes");
static_assert(kMaxReadRegisters == MODBUS_MAX_READ_REGISTERS, "read limit");
static_assert(kMaxWriteRegisters == MODBUS_MAX_WRITE_REGISTERS, "write limit");
static_assert(MODBUS_TCP_MAX_ADU_LENGTH == 260, "ADU size");

struct ModbusTableServer::Io {
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int listen_fd = -1;
  std::vector<int> clients;
  std::atomic<uint64_t> connections{0}, refused{0}, requests{0}, exceptions{0}, malformed{0}, dropped{0};

  ~Io() {
    for (int fd : clients) ::close(fd);
    clients.clear();
    if (listen_fd >= 0) ::close(listen_fd);
    if (ctx != nullptr) {
      modbus_set_socket(ctx, -1);
      modbus_free(ctx);
    }
    if (map != nullptr) modbus_mapping_free(map);
  }
};

Status TableServerOptions::Validate() const {
  in_addr a{};
  if (inet_pton(AF_INET, address.c_str(), &a) != 1) {
    return InvalidArgumentError("table server: address must be an IPv4 address, got \"" + address +
                                "\"");
  }
  if (port < 0 || port > 65535) {
    return InvalidArgumentError("table server: port must be in [0, 65535], got " +
                                std::to_string(port));
  }
  if (step_ms < 1 || step_ms > 100) {
    return InvalidArgumentError("table server: step_ms must be in [1, 100], got " +
                                std::to_string(step_ms));
  }
  if (max_clients < 1 || max_clients > 64) {
    return InvalidArgumentError("table server: max_clients must be in [1, 64], got " +
                                std::to_string(max_clients));
  }
  return model.Validate();
}

ModbusTableServer::ModbusTableServer(const TableServerOptions& options, TableModel model)
    : options_(options), clock_(options.clock ? options.clock : &steady_), model_(std::move(model)) {}

StatusOr<std::unique_ptr<ModbusTableServer>> ModbusTableServer::Start(
    const TableServerOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  TableModelOptions mo = options.model;
  mo.start = options.clock ? options.clock->Now() : SteadyClock().Now();
  GPOS_ASSIGN_OR_RETURN(TableModel model, TableModel::Create(mo));
  std::unique_ptr<ModbusTableServer> s(new ModbusTableServer(options, std::move(model)));
  s->io_ = std::make_unique<Io>();
  Io& io = *s->io_;
  const std::string where = options.address + ":" + std::to_string(options.port);
  io.ctx = modbus_new_tcp(options.address.c_str(), options.port);
  if (io.ctx == nullptr) {
    return InternalError("table server: cannot create a Modbus context for " + where + ": " +
                         modbus_strerror(errno));
  }
  // A request must arrive whole: at most 20 ms between its bytes. The response timeout also
  // bounds libmodbus's internal flush sleeps.
  modbus_set_byte_timeout(io.ctx, 0, 20000);
  modbus_set_indication_timeout(io.ctx, 0, 20000);
  modbus_set_response_timeout(io.ctx, 0, 20000);
  modbus_set_error_recovery(io.ctx, MODBUS_ERROR_RECOVERY_NONE);
  io.listen_fd = modbus_tcp_listen(io.ctx, options.max_clients);
  if (io.listen_fd < 0) {
    return UnavailableError("table server: cannot listen on " + where + ": " +
                            modbus_strerror(errno));
  }
  sockaddr_in bound{};
  socklen_t len = sizeof(bound);
  if (getsockname(io.listen_fd, reinterpret_cast<sockaddr*>(&bound), &len) != 0) {
    return InternalError(std::string("table server: getsockname failed: ") + std::strerror(errno));
  }
  s->port_ = ntohs(bound.sin_port);
  fcntl(io.listen_fd, F_SETFL, fcntl(io.listen_fd, F_GETFL) | O_NONBLOCK);
  io.map = modbus_mapping_new(0, 0, kRegisterCount, 0);
  if (io.map == nullptr) {
    return InternalError(std::string("table server: cannot allocate the register map: ") +
                         modbus_strerror(errno));
  }
  s->motion_thread_ = std::thread([p = s.get()] { p->MotionLoop(); });
  s->io_thread_ = std::thread([p = s.get()] { p->IoLoop(); });
  return s;
}

StatusOr<std::unique_ptr<ModbusTableServer>> StartTableServer(const TableServerOptions& options) {
  return ModbusTableServer::Start(options);
}

ModbusTableServer::~ModbusTableServer() { Shutdown(); }

void ModbusTableServer::Shutdown() {
  if (shut_down_) return;
  shut_down_ = true;
  stop_ = true;
  if (motion_thread_.joinable()) motion_thread_.join();
  if (io_thread_.joinable()) io_thread_.join();
  io_.reset();
}

TableStatus ModbusTableServer::status() {
  return WithModel([](TableModel& m) { return m.status(); });
}

TableStatus ModbusTableServer::last_status() const {
  std::lock_guard<std::mutex> lock(model_mu_);
  return model_.status();
}

TableServerStats ModbusTableServer::stats() const {
  TableServerStats st;
  if (io_ == nullptr) return st;
  st.connections = io_->connections;
  st.refused_connections = io_->refused;
  st.requests = io_->requests;
  st.exceptions = io_->exceptions;
  st.malformed = io_->malformed;
  st.dropped = io_->dropped;
  return st;
}

void ModbusTableServer::MotionLoop() {
  using std::chrono::steady_clock;
  const auto step = std::chrono::milliseconds(options_.step_ms);
  auto next = steady_clock::now();
  while (!stop_) {
    next += step;
    std::this_thread::sleep_until(next);
    {
      std::lock_guard<std::mutex> lock(model_mu_);
      model_.AdvanceTo(clock_->Now());
    }
    const auto now = steady_clock::now();
    if (now - next > 10 * step) next = now;  // fell far behind (suspended): do not spin
  }
}

namespace {

// What to do with a connection after a request.
enum class Verdict { kKeep, kClose, kCloseMalformed };

}  // namespace

void ModbusTableServer::IoLoop() {
  Io& io = *io_;
  std::vector<pollfd> fds;
  uint8_t q[MODBUS_TCP_MAX_ADU_LENGTH];

  auto exception = [&](int code) {
    ++io.exceptions;
    return modbus_reply_exception(io.ctx, q, code) < 0 ? Verdict::kClose : Verdict::kKeep;
  };
  auto reply = [&](int len) {
    return modbus_reply(io.ctx, q, len, io.map) < 0 ? Verdict::kClose : Verdict::kKeep;
  };
  auto refresh_status = [&] {
    TableStatus st;
    {
      std::lock_guard<std::mutex> lock(model_mu_);
      model_.AdvanceTo(clock_->Now());
      st = model_.status();
    }
    const StatusRegisters regs = EncodeStatus(st);
    std::memcpy(io.map->tab_registers + kRegStatusBase, regs.data(), sizeof(regs));
  };
  auto apply_write = [&](int len, int addr, int nb, const uint16_t* values) {
    for (int i = 0; i < nb; ++i) io.map->tab_registers[addr + i] = values[i];
    auto covers = [&](int r) { return r >= addr && r < addr + nb; };
    bool refused = false;
    {
      std::lock_guard<std::mutex> lock(model_mu_);
      model_.AdvanceTo(clock_->Now());
      if (covers(kRegStop)) model_.Stop();  // first: a stop wins over everything
      if (covers(kRegHeartbeat) &&
          model_.Heartbeat(io.map->tab_registers[kRegHeartbeat]) != RejectReason::kNone) {
        refused = true;
      }
      if (covers(kRegReset) &&
          model_.Reset(io.map->tab_registers[kRegReset]) != RejectReason::kNone) {
        refused = true;
      }
      if (covers(kRegCmdCommit)) {
        CommandRegisters cr;
        std::memcpy(cr.data(), io.map->tab_registers, sizeof(cr));
        if (model_.SubmitCommand(DecodeCommand(cr)) != RejectReason::kNone) refused = true;
      }
    }
    if (refused) return exception(kExceptionIllegalValue);
    return reply(len);
  };
  auto handle = [&](int len) -> Verdict {
    const ModbusRequest r = CheckRequest(q, static_cast<size_t>(len));
    switch (r.kind) {
      case ModbusRequest::Kind::kMalformed:
        return Verdict::kCloseMalformed;
      case ModbusRequest::Kind::kException:
        return exception(r.exception_code);
      case ModbusRequest::Kind::kRead:
        refresh_status();
        return reply(len);
      case ModbusRequest::Kind::kWrite:
        return apply_write(len, r.address, r.count, r.values.data());
    }
    return Verdict::kCloseMalformed;
  };

  while (!stop_) {
    fds.clear();
    fds.push_back(pollfd{io.listen_fd, POLLIN, 0});
    for (int fd : io.clients) fds.push_back(pollfd{fd, POLLIN, 0});
    const int n = ::poll(fds.data(), fds.size(), 10);
    if (n <= 0) continue;  // timeout or EINTR: check stop_
    if (fds[0].revents & POLLIN) {
      const int fd = ::accept4(io.listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
      if (fd >= 0) {
        if (static_cast<int>(io.clients.size()) >= options_.max_clients) {
          ::close(fd);
          ++io.refused;
        } else {
          int one = 1;
          setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
          io.clients.push_back(fd);
          ++io.connections;
        }
      }
    }
    std::vector<int> to_close;
    for (size_t i = 1; i < fds.size(); ++i) {
      if ((fds[i].revents & (POLLIN | POLLHUP | POLLERR)) == 0) continue;
      modbus_set_socket(io.ctx, fds[i].fd);
      const int rc = modbus_receive(io.ctx, q);
      if (rc == 0) continue;  // not addressed to us
      if (rc < 0) {
        if (errno != ECONNRESET) ++io.malformed;
        to_close.push_back(fds[i].fd);
        continue;
      }
      ++io.requests;
      if (link_down_) {  // the cable is pulled: the request never reaches the table
        ++io.dropped;
        continue;
      }
      const Verdict v = handle(rc);
      if (v != Verdict::kKeep) {
        if (v == Verdict::kCloseMalformed) ++io.malformed;
        to_close.push_back(fds[i].fd);
      }
    }
    for (int fd : to_close) {
      ::close(fd);
      io.clients.erase(std::find(io.clients.begin(), io.clients.end(), fd));
    }
    modbus_set_socket(io.ctx, -1);
  }
}

}  // namespace gpos::control
