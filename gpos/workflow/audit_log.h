// gpos/workflow/audit_log.h: the append-only motion audit log (SAFETY.md rule 19), JSON lines.
//
// One record per line, each a JSON object with
//   "record"  "header" | "event" | a caller's own type ("command", "gate", ...)
//   "seq"     0, 1, 2, ... within this opening of the file (a header starts each opening at 0)
//   "mono_us" the monotonic time of the record (the injected Timestamp, microseconds)
//   "wall"    wall time, ISO 8601 UTC with microseconds ("2025-03-01T12:34:56.789012Z")
// and the record's own fields. The header (written by Open) carries "schema" (1), "software",
// "models" and "calibration" (versions / checksums as the caller gives them), "config" and "pid".
// An event record carries "kind", "state", "reason" and "evidence" (WorkflowEvent::ToJson): the
// confirmation machine emits one per state change, decision (start_motion, stop), fault, refusal
// and reset, with the evidence (track, dwell, target and its spread). Register the log as an
// EventSink on the machine; write the gate's commands with Append.
//
// The file is opened with O_APPEND (created 0644 if missing) and never truncated or rewritten:
// each record is serialised first and written whole with one write() call (a line ending in
// '\n'), then fsync'ed (AuditLogOptions::fsync, default on: records come only on state changes).
// If the file does not end in '\n' (a crash in the middle of a line), Open starts a new line and
// leaves the partial one as it is. Wall time comes from an injectable clock; nothing else here
// reads a clock. Images are never written (rule 19).
//
// Inputs: records (Json objects), events; Timestamps (monotonic us).
// Outputs: lines appended to the file.
// Failure modes: Open: an empty path (kInvalidArgument), a missing directory (kNotFound), no
// permission (kPermissionDenied), a directory or any other open error (kUnavailable), each naming
// the path and the system's message. Append: a record that is not an object (kInvalidArgument),
// a failed or short write or fsync (kDataLoss). Errors from OnEvent (which cannot return one) are
// logged and kept: status() is the first error. A motion gate should refuse motion while the audit
// log is not ok (no motion without evidence).
//
//   AuditHeader h;
//   h.software = "gpos 0.3.0 (abc1234)";
//   h.models = model_set.Describe();  h.calibration = {{"sha256", calib_sha}, {"date", date}};
//   h.config = fsm.options().ToJson();
//   GPOS_ASSIGN_OR_RETURN(auto audit, AuditLog::Open("runs/audit.jsonl", clock.Now(), h));
//   fsm.AddSink(audit.get());
//   GPOS_RETURN_IF_ERROR(audit->Append("command", now, {{"id", id}, {"target_mm", ...}}));
#pragma once

#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"
#include "gpos/workflow/events.h"

namespace gpos::workflow {

struct AuditHeader {
  std::string software;  // program name and version
  Json models;           // model names, versions, sha256 (as the caller describes them)
  Json calibration;      // calibration version / checksum / date / residual
  Json config;           // the effective workflow options (ConfirmationOptions::ToJson)
};

struct AuditLogOptions {
  bool fsync = true;  // fsync after every record
  // Wall clock for the "wall" field; empty: std::chrono::system_clock::now.
  std::function<std::chrono::system_clock::time_point()> wall_clock;
};

// "2025-03-01T12:34:56.789012Z" (UTC, microseconds).
std::string FormatIsoUtc(std::chrono::system_clock::time_point t);

class AuditLog final : public EventSink {
 public:
  // Opens (creates) path for appending and writes the header record.
  static StatusOr<std::unique_ptr<AuditLog>> Open(const std::string& path, Timestamp t,
                                                  const AuditHeader& header,
                                                  const AuditLogOptions& options = {});
  ~AuditLog() override;
  AuditLog(const AuditLog&) = delete;
  AuditLog& operator=(const AuditLog&) = delete;

  // Writes {"record": type, "seq", "mono_us": t.us, "wall", ...fields} as one line.
  Status Append(const std::string& type, Timestamp t, const Json& fields);
  Status Write(const WorkflowEvent& event);           // Append("event", event.t, event.ToJson())
  void OnEvent(const WorkflowEvent& event) override;  // Write; an error goes to status()

  const Status& status() const { return status_; }
  bool ok() const { return status_.ok(); }
  const std::string& path() const { return path_; }
  int64_t records_written() const { return seq_; }

 private:
  AuditLog(std::string path, int fd, AuditLogOptions options)
      : path_(std::move(path)), fd_(fd), options_(std::move(options)) {}
  Status WriteLine(const std::string& line);
  std::string path_;
  int fd_ = -1;
  AuditLogOptions options_;
  int64_t seq_ = 0;
  bool need_newline_ = false;  // the file ended in a partial line when opened
  Status status_;
};

}  // namespace gpos::workflow
