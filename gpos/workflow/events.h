// gpos/workflow/events.h: the workflow's prompts and records as events, and the sinks that turn
// them into a log line, a sound and a light (ARCHITECTURE.md step 6 "prompt on: sound / light /
// console"; SAFETY.md rule 13: the pre-motion warning is a sound and a light event).
//
// The confirmation machine (confirmation.h) emits one WorkflowEvent per state change and per
// decision, in order, and hands each to every registered EventSink (and returns them in its
// Decision). Kinds:
//   pending    the dwell started (prompt on)        confirmed  the dwell completed
//   warning    the pre-motion warning started       start_motion  the machine asks for the motion
//   moving     the caller reported the motion started
//   done       the caller reported the motion ended     rearmed  the hand left; idle and armed
//   cancelled  a dwell or a request was cancelled (reason says why)
//   stop       the machine asks for a stop (reason)  fault  latched fault (reason)
//   reset      an explicit Reset                     refused  an OK sign that cannot confirm
// WorkflowEvent::state is the machine's state after the event ("idle", "pending", "confirmed",
// "warning", "moving", "done", "cancelled", "fault").
//
// Sinks (each is called synchronously from the machine; none blocks):
//   LogSink      one line per event through gpos::Log() (spdlog, stderr).
//   CommandSink  runs a shell command template per event kind (a sound: `espeak-ng '{text}'`,
//                `aplay /usr/share/sounds/gpos/warning.wav`) in the background: it never waits
//                for the command; finished children are reaped on the next event and in the
//                destructor, which does not wait for running ones. A template whose program (its
//                first word) is not found on PATH (or, with a '/', is not executable) is disabled
//                with one warning at Create: a machine without a speaker still runs. {text},
//                {kind} and {reason} are replaced by the event's texts, reduced to letters,
//                digits, spaces and , . - so an event can never inject shell syntax.
//   LightHook    the documented callback for a warning light: SetLight(state, cause) is called
//                once per change of LightState (derived from the machine's state: idle / done ->
//                off, pending, confirmed / warning -> warning, moving, cancelled -> stopped,
//                fault). FileLightHook implements it by writing the state's name and a newline
//                ("warning\n") atomically (temp file + rename) to a path, e.g. for a GPIO bridge
//                that watches the file; it writes "off" at Create (start-up is idle, rule 18).
//
// Inputs: events (t = monotonic microseconds, from the machine's injected time).
// Outputs: log lines, child processes, the light file.
// Failure modes: CommandSink::Create: an empty template (kInvalidArgument); a missing program is
// not an error (disabled, warned). FileLightHook::Create: the path cannot be written (kUnavailable,
// naming the path); later write errors are logged and kept in status(). A spawn failure is logged.
//
//   LogSink log;
//   CommandSinkOptions so;
//   so.commands["warning"] = "espeak-ng '{text}'";
//   GPOS_ASSIGN_OR_RETURN(auto sound, CommandSink::Create(so));
//   GPOS_ASSIGN_OR_RETURN(auto light, FileLightHook::Create("/run/gpos/light"));
//   machine.AddSink(&log); machine.AddSink(sound.get()); machine.AddSink(light.get());
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/core/time.h"

namespace gpos::workflow {

struct WorkflowEvent {
  Timestamp t;         // monotonic, microseconds (the time of the input that caused it)
  std::string kind;    // see the list above
  std::string reason;  // why ("withdrawn", "hold still", "enable lost", ...); "" when none
  Json evidence;       // track, dwell, target, spread, scores... (an object; may be empty)
  std::string state;   // the machine's state after the event
  // {"t_us", "kind", "reason", "state", "evidence"}
  Json ToJson() const;
};

class EventSink {
 public:
  virtual ~EventSink() = default;
  virtual void OnEvent(const WorkflowEvent& event) = 0;
};

// "workflow t=12.345678 kind=cancelled state=idle reason=withdrawn evidence={...}" at info level.
class LogSink final : public EventSink {
 public:
  void OnEvent(const WorkflowEvent& event) override;
};

// The spoken text per event kind used by CommandSink's {text} unless overridden.
std::map<std::string, std::string> DefaultPromptTexts();
// Keeps letters, digits, spaces and , . - (everything else becomes a space).
std::string SanitizePromptText(const std::string& text);
// The absolute path of program: searched in the ':'-separated path_env when it has no '/', else
// checked as given; nullopt when it is not an executable regular file.
std::optional<std::string> FindProgram(const std::string& program, const std::string& path_env);

struct CommandSinkOptions {
  std::map<std::string, std::string> commands;  // event kind -> shell command template
  std::map<std::string, std::string> texts = DefaultPromptTexts();  // event kind -> {text}
  std::optional<std::string> path_env;  // where to look for programs; nullopt: $PATH
};

class CommandSink final : public EventSink {
 public:
  static StatusOr<std::unique_ptr<CommandSink>> Create(const CommandSinkOptions& options);
  ~CommandSink() override;
  CommandSink(const CommandSink&) = delete;
  CommandSink& operator=(const CommandSink&) = delete;

  void OnEvent(const WorkflowEvent& event) override;
  // Whether events of this kind run a command (a template was given and its program found).
  bool enabled(const std::string& kind) const { return enabled_.count(kind) > 0; }
  // The command line the event would run (after substitution); "" when the kind is not enabled.
  std::string CommandFor(const WorkflowEvent& event) const;
  int launched() const { return launched_; }

 private:
  explicit CommandSink(CommandSinkOptions options) : options_(std::move(options)) {}
  void Reap();
  CommandSinkOptions options_;
  std::map<std::string, std::string> enabled_;  // kind -> template
  std::vector<int> children_;                   // pids not yet reaped
  int launched_ = 0;
};

enum class LightState { kOff, kPending, kWarning, kMoving, kStopped, kFault };
// "off", "pending", "warning", "moving", "stopped", "fault".
const char* LightStateName(LightState s);
// From the machine's state name; an unknown name gives kFault (fail loud).
LightState LightStateForMachineState(const std::string& state);

// The callback interface for a light. Derive and implement SetLight; it is called once per change.
class LightHook : public EventSink {
 public:
  void OnEvent(const WorkflowEvent& event) final;
  std::optional<LightState> light() const { return light_; }

 protected:
  virtual void SetLight(LightState state, const WorkflowEvent& cause) = 0;

 private:
  std::optional<LightState> light_;
};

class FileLightHook final : public LightHook {
 public:
  static StatusOr<std::unique_ptr<FileLightHook>> Create(const std::string& path);
  const Status& status() const { return status_; }  // the first write error, OK otherwise
  const std::string& path() const { return path_; }

 protected:
  void SetLight(LightState state, const WorkflowEvent& cause) override;

 private:
  explicit FileLightHook(std::string path) : path_(std::move(path)) {}
  std::string path_;
  Status status_;
};

}  // namespace gpos::workflow
