// gpos/workflow/events.cc: event records and the log, command (sound) and light sinks.
#include "gpos/workflow/events.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "gpos/core/log.h"

extern char** environ;

namespace gpos::workflow {

Json WorkflowEvent::ToJson() const {
  return Json{{"t_us", t.us},
              {"kind", kind},
              {"reason", reason},
              {"state", state},
              {"evidence", evidence.is_null() ? Json::object() : evidence}};
}

void LogSink::OnEvent(const WorkflowEvent& e) {
  const std::string evidence = (e.evidence.is_null() ? Json::object() : e.evidence)
                                   .dump(-1, ' ', false, Json::error_handler_t::replace);
  Log()->info("workflow t={:.6f} kind={} state={} reason={} evidence={}", e.t.seconds(), e.kind,
              e.state, e.reason.empty() ? "-" : e.reason, evidence);
}

std::map<std::string, std::string> DefaultPromptTexts() {
  return {{"pending", "hold the sign"},
          {"confirmed", "confirmed"},
          {"warning", "table will move"},
          {"moving", "table moving"},
          {"done", "table in position"},
          {"cancelled", "cancelled"},
          {"stop", "stop"},
          {"fault", "fault"},
          {"refused", "refused"},
          {"reset", "reset"},
          {"rearmed", "ready"},
          {"start_motion", "moving"}};
}

std::string SanitizePromptText(const std::string& text) {
  std::string out = text;
  for (char& c : out) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (!(std::isalnum(u) || c == ' ' || c == ',' || c == '.' || c == '-')) c = ' ';
  }
  return out;
}

namespace {

bool IsExecutableFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode) && ::access(path.c_str(), X_OK) == 0;
}

std::string FirstWord(const std::string& s) {
  std::istringstream is(s);
  std::string w;
  is >> w;
  return w;
}

void ReplaceAll(std::string& s, const std::string& from, const std::string& to) {
  for (size_t pos = 0; (pos = s.find(from, pos)) != std::string::npos; pos += to.size())
    s.replace(pos, from.size(), to);
}

}  // namespace

std::optional<std::string> FindProgram(const std::string& program, const std::string& path_env) {
  if (program.empty()) return std::nullopt;
  if (program.find('/') != std::string::npos) {
    if (IsExecutableFile(program)) return program;
    return std::nullopt;
  }
  std::string dir;
  std::istringstream is(path_env);
  while (std::getline(is, dir, ':')) {
    if (dir.empty()) dir = ".";
    const std::string candidate = dir + "/" + program;
    if (IsExecutableFile(candidate)) return candidate;
  }
  return std::nullopt;
}

StatusOr<std::unique_ptr<CommandSink>> CommandSink::Create(const CommandSinkOptions& options) {
  std::string path_env;
  if (options.path_env) {
    path_env = *options.path_env;
  } else if (const char* p = std::getenv("PATH")) {
    path_env = p;
  }
  std::unique_ptr<CommandSink> sink(new CommandSink(options));
  for (const auto& [kind, tmpl] : options.commands) {
    const std::string program = FirstWord(tmpl);
    if (program.empty())
      return InvalidArgumentError("CommandSink: the command for event kind '" + kind +
                                  "' is empty");
    if (!FindProgram(program, path_env)) {
      Log()->warn("workflow: prompt command for '{}' disabled: program '{}' not found on PATH",
                  kind, program);
      continue;
    }
    sink->enabled_[kind] = tmpl;
  }
  return sink;
}

CommandSink::~CommandSink() { Reap(); }

std::string CommandSink::CommandFor(const WorkflowEvent& e) const {
  auto it = enabled_.find(e.kind);
  if (it == enabled_.end()) return "";
  auto text_it = options_.texts.find(e.kind);
  std::string text = text_it != options_.texts.end() ? text_it->second : e.kind;
  std::string cmd = it->second;
  ReplaceAll(cmd, "{text}", SanitizePromptText(text));
  ReplaceAll(cmd, "{kind}", SanitizePromptText(e.kind));
  ReplaceAll(cmd, "{reason}", SanitizePromptText(e.reason));
  return cmd;
}

void CommandSink::Reap() {
  std::vector<int> running;
  for (int pid : children_) {
    int status = 0;
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == 0) running.push_back(pid);  // still running; r < 0: already gone
  }
  children_.swap(running);
}

void CommandSink::OnEvent(const WorkflowEvent& e) {
  Reap();
  const std::string cmd = CommandFor(e);
  if (cmd.empty()) return;
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
  std::string sh = "sh", dash_c = "-c", arg = cmd;
  char* argv[] = {sh.data(), dash_c.data(), arg.data(), nullptr};
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, "/bin/sh", &actions, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) {
    Log()->error("workflow: prompt command '{}' could not start: {}", cmd, std::strerror(rc));
    return;
  }
  children_.push_back(pid);
  ++launched_;
}

const char* LightStateName(LightState s) {
  switch (s) {
    case LightState::kOff:
      return "off";
    case LightState::kPending:
      return "pending";
    case LightState::kWarning:
      return "warning";
    case LightState::kMoving:
      return "moving";
    case LightState::kStopped:
      return "stopped";
    case LightState::kFault:
      return "fault";
  }
  return "fault";
}

LightState LightStateForMachineState(const std::string& state) {
  if (state == "idle" || state == "done") return LightState::kOff;
  if (state == "pending") return LightState::kPending;
  if (state == "confirmed" || state == "warning") return LightState::kWarning;
  if (state == "moving") return LightState::kMoving;
  if (state == "cancelled") return LightState::kStopped;
  return LightState::kFault;
}

void LightHook::OnEvent(const WorkflowEvent& event) {
  const LightState s = LightStateForMachineState(event.state);
  if (light_ && *light_ == s) return;
  light_ = s;
  SetLight(s, event);
}

StatusOr<std::unique_ptr<FileLightHook>> FileLightHook::Create(const std::string& path) {
  if (path.empty()) return InvalidArgumentError("FileLightHook: empty path");
  std::unique_ptr<FileLightHook> hook(new FileLightHook(path));
  const Status s = WriteTextFileAtomic(path, std::string(LightStateName(LightState::kOff)) + "\n");
  if (!s.ok())
    return UnavailableError("FileLightHook: cannot write the light state to '" + path +
                            "': " + s.message());
  return hook;
}

void FileLightHook::SetLight(LightState state, const WorkflowEvent& cause) {
  const Status s = WriteTextFileAtomic(path_, std::string(LightStateName(state)) + "\n");
  if (!s.ok()) {
    Log()->error("workflow: light state '{}' not written to {}: {}", LightStateName(state), path_,
                 s.message());
    if (status_.ok()) status_ = s;
  }
}

}  // namespace gpos::workflow
