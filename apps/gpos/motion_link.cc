// apps/gpos/motion_link.cc: see the header.
#include "apps/gpos/motion_link.h"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <sstream>

#include "gpos/control/modbus_table_client.h"
#include "gpos/core/parse.h"

namespace gpos::cli {

Status MotionLinkOptions::Validate() const {
  if (table != "sim" && table.rfind("modbus://", 0) != 0)
    return InvalidArgumentError("--table: '" + table + "' is not 'sim' or modbus://HOST:PORT");
  if (mac_key.size() < 16)
    return InvalidArgumentError("--table: the command MAC key must be at least 16 bytes, got " +
                                std::to_string(mac_key.size()));
  return gate.Validate();
}

StatusOr<std::string> ReadKeyFile(const std::string& path) {
  std::ifstream f(path);
  if (!f) return NotFoundError("--key-file: cannot read " + path);
  std::stringstream ss;
  ss << f.rdbuf();
  std::string key = ss.str();
  while (!key.empty() && (key.back() == '\n' || key.back() == '\r')) key.pop_back();
  if (key.size() < 16)
    return InvalidArgumentError("--key-file " + path + ": the command MAC key must be at least 16 bytes, got " +
                                std::to_string(key.size()));
  return key;
}

StatusOr<std::pair<std::string, int>> ParseModbusUrl(const std::string& url) {
  const std::string prefix = "modbus://";
  if (url.rfind(prefix, 0) != 0) return InvalidArgumentError("--table: '" + url + "' does not start with modbus://");
  const std::string rest = url.substr(prefix.size());
  const size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0 || colon + 1 == rest.size())
    return InvalidArgumentError("--table: '" + url + "': expected modbus://HOST:PORT, e.g. modbus://127.0.0.1:1502");
  const std::string host = rest.substr(0, colon), port_s = rest.substr(colon + 1);
  char* end = nullptr;
  const long port = std::strtol(port_s.c_str(), &end, 10);
  if (*end != 0 || port < 1 || port > 65535)
    return InvalidArgumentError("--table: '" + url + "': the port must be 1..65535, got '" + port_s + "'");
  return std::make_pair(host, static_cast<int>(port));
}

StatusOr<LinkFault> ParseLinkFault(const std::string& spec) {
  const std::string usage =
      "expected pull@START[:DURATION] or late@START:DURATION, times in s or ms, e.g. pull@6.5, pull@6.5:1, "
      "late@6.5:300ms";
  const size_t at = spec.find('@');
  if (at == std::string::npos) return InvalidArgumentError("--link-fault '" + spec + "': " + usage);
  const std::string kind = spec.substr(0, at), rest = spec.substr(at + 1);
  LinkFault f;
  if (kind == "pull") f.kind = LinkFault::Kind::kPull;
  else if (kind == "late") f.kind = LinkFault::Kind::kLate;
  else return InvalidArgumentError("--link-fault '" + spec + "': unknown fault '" + kind + "' (" + usage + ")");
  const size_t colon = rest.find(':');
  const std::optional<double> start = ParseSeconds(rest.substr(0, colon));
  if (!start || *start < 0)
    return InvalidArgumentError("--link-fault '" + spec + "': the start must be a time >= 0 (" + usage + ")");
  f.at_s = *start;
  f.duration_s = std::numeric_limits<double>::infinity();
  if (colon == std::string::npos && f.kind == LinkFault::Kind::kLate)
    return InvalidArgumentError("--link-fault '" + spec + "': late needs a duration (" + usage + ")");
  if (colon != std::string::npos) {
    const std::optional<double> d = ParseSeconds(rest.substr(colon + 1));
    if (!d || *d <= 0)
      return InvalidArgumentError("--link-fault '" + spec + "': the duration must be a time > 0 (" + usage + ")");
    f.duration_s = *d;
  }
  return f;
}

std::string LinkFault::ToString() const {
  std::ostringstream o;
  o << (kind == Kind::kPull ? "pull@" : "late@") << at_s;
  if (std::isfinite(duration_s)) o << ":" << duration_s;
  return o.str();
}

StatusOr<std::unique_ptr<MotionLink>> MotionLink::Open(const MotionLinkOptions& o, const Clock* clock) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  std::unique_ptr<MotionLink> link(new MotionLink());
  control::ModbusTableClientOptions co;
  co.mac_key = o.mac_key;
  co.clock = clock;
  if (o.table == "sim") {
    control::TableServerOptions so;
    so.address = "127.0.0.1";
    so.port = 0;
    so.model = o.sim_model;
    so.model.mac_key = o.mac_key;
    if (o.sim_initial) so.model.initial = *o.sim_initial;
    so.clock = clock;
    GPOS_ASSIGN_OR_RETURN(link->server_, control::ModbusTableServer::Start(so));
    co.address = so.address;
    co.port = link->server_->port();
    link->description_ = "simulated table, Modbus TCP on 127.0.0.1:" + std::to_string(co.port);
  } else {
    GPOS_ASSIGN_OR_RETURN(auto hp, ParseModbusUrl(o.table));
    co.address = hp.first;
    co.port = hp.second;
    link->description_ = "table at " + o.table;
  }
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<control::ModbusTableClient> client, control::ModbusTableClient::Create(co));
  GPOS_RETURN_IF_ERROR(client->Connect());
  link->client_ = std::move(client);
  GPOS_ASSIGN_OR_RETURN(control::MotionGate gate, control::MotionGate::Create(link->client_.get(), o.gate));
  link->gate_ = std::make_unique<control::MotionGate>(std::move(gate));
  return link;
}

MotionLink::~MotionLink() {
  gate_.reset();
  if (client_) client_->Disconnect();
  if (server_) server_->Shutdown();
}

std::string MotionLink::description() const { return description_; }

}  // namespace gpos::cli
