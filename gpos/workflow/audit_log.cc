// gpos/workflow/audit_log.cc: append-only JSON-lines audit log.
#include "gpos/workflow/audit_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

#include "gpos/core/log.h"

namespace gpos::workflow {

std::string FormatIsoUtc(std::chrono::system_clock::time_point t) {
  using namespace std::chrono;
  const auto us_total = duration_cast<microseconds>(t.time_since_epoch()).count();
  int64_t secs = us_total / 1000000;
  int64_t us = us_total % 1000000;
  if (us < 0) {
    us += 1000000;
    secs -= 1;
  }
  const std::time_t tt = static_cast<std::time_t>(secs);
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%04d-%02d-%02dT%02d:%02d:%02d.%06lldZ", tm.tm_year + 1900,
                tm.tm_mon + 1, tm.tm_mday, tm.tm_hour, tm.tm_min, tm.tm_sec,
                static_cast<long long>(us));
  return buf;
}

StatusOr<std::unique_ptr<AuditLog>> AuditLog::Open(const std::string& path, Timestamp t,
                                                   const AuditHeader& header,
                                                   const AuditLogOptions& options) {
  if (path.empty()) return InvalidArgumentError("audit log: empty path");
  const int fd = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    const int err = errno;
    const std::string msg =
        "audit log: cannot open '" + path + "' for appending: " + std::strerror(err);
    if (err == ENOENT) return NotFoundError(msg);
    if (err == EACCES || err == EPERM) return Status(StatusCode::kPermissionDenied, msg);
    return UnavailableError(msg);
  }
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return UnavailableError("audit log: '" + path + "' is not a regular file");
  }
  std::unique_ptr<AuditLog> log(new AuditLog(path, fd, options));
  if (st.st_size > 0) {
    // Read the last byte through a separate read-only descriptor: the append one cannot read.
    const int rfd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    char last = '\n';
    if (rfd >= 0) {
      if (::pread(rfd, &last, 1, st.st_size - 1) != 1) last = '\n';
      ::close(rfd);
    }
    log->need_newline_ = last != '\n';
  }
  Json fields{{"schema", 1},
              {"software", header.software},
              {"models", header.models},
              {"calibration", header.calibration},
              {"config", header.config},
              {"pid", static_cast<int64_t>(::getpid())}};
  GPOS_RETURN_IF_ERROR(log->Append("header", t, fields));
  return log;
}

AuditLog::~AuditLog() {
  if (fd_ >= 0) ::close(fd_);
}

Status AuditLog::WriteLine(const std::string& line) {
  size_t done = 0;
  while (done < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + done, line.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      return DataLossError("audit log: write to '" + path_ +
                           "' failed: " + std::strerror(n < 0 ? errno : EIO));
    done += static_cast<size_t>(n);
  }
  if (options_.fsync && ::fsync(fd_) != 0)
    return DataLossError("audit log: fsync of '" + path_ + "' failed: " + std::strerror(errno));
  return OkStatus();
}

Status AuditLog::Append(const std::string& type, Timestamp t, const Json& fields) {
  if (!fields.is_object() && !fields.is_null())
    return InvalidArgumentError("audit log: a record must be a JSON object, got " +
                                std::string(fields.type_name()));
  const auto wall = options_.wall_clock ? options_.wall_clock() : std::chrono::system_clock::now();
  Json record{{"record", type}, {"seq", seq_}, {"mono_us", t.us}, {"wall", FormatIsoUtc(wall)}};
  if (fields.is_object())
    for (auto it = fields.begin(); it != fields.end(); ++it)
      if (!record.contains(it.key())) record[it.key()] = it.value();
  // Invalid UTF-8 (a reason string from a device) is replaced, never thrown.
  std::string line = record.dump(-1, ' ', false, Json::error_handler_t::replace) + "\n";
  if (need_newline_) line.insert(line.begin(), '\n');
  Status s = WriteLine(line);
  if (!s.ok()) {
    need_newline_ = true;  // part of the line may be in the file: the next record starts afresh
    if (status_.ok()) status_ = s;
    return s;
  }
  need_newline_ = false;
  ++seq_;
  return OkStatus();
}

Status AuditLog::Write(const WorkflowEvent& event) {
  return Append("event", event.t, event.ToJson());
}

void AuditLog::OnEvent(const WorkflowEvent& event) {
  const Status s = Write(event);
  if (!s.ok()) Log()->error("workflow: {}", s.message());
}

}  // namespace gpos::workflow
