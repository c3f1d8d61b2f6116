// Workflow event sinks: the event's JSON form; LogSink writes a line; CommandSink substitutes and
// sanitises its template, runs it in the background (a real `echo` into a file), skips programs
// missing from PATH and rejects empty templates; FindProgram; LightHook calls once per light
// change and FileLightHook writes the state to its file (off at start-up); a bad light path.
#include "gpos/workflow/events.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include "gpos/testing/status_matchers.h"

namespace gpos::workflow {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

WorkflowEvent Ev(const std::string& kind, const std::string& state,
                 const std::string& reason = "") {
  return WorkflowEvent{Timestamp{1'500'000}, kind, reason, Json{{"track", 3}}, state};
}

TEST(EventsTest, EventJson) {
  const Json j = Ev("cancelled", "idle", "hold still").ToJson();
  EXPECT_EQ(j["t_us"], 1'500'000);
  EXPECT_EQ(j["kind"], "cancelled");
  EXPECT_EQ(j["reason"], "hold still");
  EXPECT_EQ(j["state"], "idle");
  EXPECT_EQ(j["evidence"]["track"], 3);
  WorkflowEvent e = Ev("reset", "idle");
  e.evidence = Json();
  EXPECT_TRUE(e.ToJson()["evidence"].is_object());
  LogSink log;
  log.OnEvent(Ev("pending", "pending"));  // a line on stderr; must not throw
}

TEST(EventsTest, SanitizeAndFindProgram) {
  EXPECT_EQ(SanitizePromptText("it's $(rm -rf /); ok"), "it s   rm -rf     ok");
  EXPECT_EQ(SanitizePromptText("table will move, 2.5 s"), "table will move, 2.5 s");
  EXPECT_TRUE(FindProgram("sh", "/nonexistent:/bin:/usr/bin").has_value());
  EXPECT_FALSE(FindProgram("sh", "/nonexistent").has_value());
  EXPECT_FALSE(FindProgram("gpos-no-such-program-xyz", "/bin:/usr/bin").has_value());
  EXPECT_TRUE(FindProgram("/bin/sh", "").has_value());
  EXPECT_FALSE(FindProgram("/bin", "").has_value());  // a directory is not a program
  EXPECT_FALSE(FindProgram("", "/bin").has_value());
}

TEST(EventsTest, CommandSinkRunsTheTemplateInTheBackground) {
  const gpos::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  const fs::path out = dir / "said.txt";
  CommandSinkOptions o;
  o.commands["warning"] = "echo '{text}|{kind}|{reason}' >> " + out.string();
  o.commands["pending"] = "gpos-no-such-player-xyz '{text}'";
  o.texts["warning"] = "table will move; $(touch " + (dir / "pwned").string() + ")";
  GPOS_ASSERT_OK_AND_ASSIGN(auto sink, CommandSink::Create(o));
  EXPECT_TRUE(sink->enabled("warning"));
  EXPECT_FALSE(sink->enabled("pending"));  // program missing: disabled, not an error
  EXPECT_FALSE(sink->enabled("done"));
  const WorkflowEvent warn = Ev("warning", "warning", "it's time");
  EXPECT_THAT(sink->CommandFor(warn), HasSubstr("echo 'table will move    touch "));
  EXPECT_EQ(sink->CommandFor(Ev("pending", "pending")), "");

  const auto t0 = std::chrono::steady_clock::now();
  sink->OnEvent(warn);
  sink->OnEvent(Ev("pending", "pending"));
  sink->OnEvent(Ev("done", "done"));
  const double call_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_LT(call_ms, 200.0);  // never waits for the command
  EXPECT_EQ(sink->launched(), 1);
  for (int i = 0; i < 500 && ReadAll(out).empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const std::string said = ReadAll(out);
  EXPECT_THAT(said, HasSubstr("|warning|it s time"));
  EXPECT_THAT(said, HasSubstr("table will move"));
  EXPECT_FALSE(fs::exists(dir / "pwned"));  // the text cannot inject a command
  fs::remove_all(dir);
}

TEST(EventsTest, CommandSinkRejectsEmptyTemplates) {
  CommandSinkOptions o;
  o.commands["warning"] = "   ";
  EXPECT_THAT(CommandSink::Create(o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("'warning'")));
}

struct RecordingLight : LightHook {
  std::vector<LightState> calls;
  void SetLight(LightState s, const WorkflowEvent&) override { calls.push_back(s); }
};

TEST(EventsTest, LightHookCallsOncePerChange) {
  RecordingLight light;
  for (const char* state : {"pending", "pending", "confirmed", "warning", "warning", "moving",
                            "done", "idle", "cancelled", "fault", "no-such-state"})
    light.OnEvent(Ev("x", state));
  EXPECT_EQ(light.calls, (std::vector<LightState>{LightState::kPending, LightState::kWarning,
                                                  LightState::kMoving, LightState::kOff,
                                                  LightState::kStopped, LightState::kFault}));
  EXPECT_EQ(light.light(), LightState::kFault);
}

TEST(EventsTest, FileLightHookWritesTheState) {
  const gpos::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  const fs::path path = dir / "light";
  GPOS_ASSERT_OK_AND_ASSIGN(auto hook, FileLightHook::Create(path.string()));
  EXPECT_EQ(ReadAll(path), "off\n");  // start-up: off
  hook->OnEvent(Ev("warning", "warning"));
  EXPECT_EQ(ReadAll(path), "warning\n");
  hook->OnEvent(Ev("stop", "cancelled", "operator stop"));
  EXPECT_EQ(ReadAll(path), "stopped\n");
  GPOS_EXPECT_OK(hook->status());
  EXPECT_FALSE(fs::exists(path.string() + ".tmp"));
  EXPECT_THAT(FileLightHook::Create((dir / "no" / "such" / "light").string()).status(),
              StatusIs(StatusCode::kUnavailable, HasSubstr("no/such/light")));
  EXPECT_THAT(FileLightHook::Create("").status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("empty")));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gpos::workflow
