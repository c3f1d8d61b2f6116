// AuditLog: a header and event records appended as parseable JSON lines with monotonic and wall
// time; reopening appends (a new header) and keeps every earlier line byte for byte; a partial last
// line is left alone and the next record starts on a new line; the machine's events through the
// sink carry the confirmation evidence; ISO 8601 formatting; bad paths give clear errors.
#include "gpos/workflow/audit_log.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "gpos/testing/status_matchers.h"
#include "gpos/workflow/confirmation.h"

namespace gpos::workflow {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

std::vector<std::string> Lines(const fs::path& p) {
  std::vector<std::string> lines;
  std::istringstream is(ReadAll(p));
  for (std::string l; std::getline(is, l);) lines.push_back(l);
  return lines;
}

AuditHeader Header() {
  AuditHeader h;
  h.software = "gpos test";
  h.models = Json{{"pose", {{"version", "1.2.0"}, {"sha256", "abcd"}}}};
  h.calibration = Json{{"sha256", "c0ffee"}, {"residual_mm", 0.8}};
  h.config = ConfirmationOptions{}.ToJson();
  return h;
}

AuditLogOptions FixedWall() {
  AuditLogOptions o;
  o.wall_clock = [] {
    return std::chrono::system_clock::time_point(std::chrono::microseconds(1'700'000'000'123'456));
  };
  return o;
}

TEST(AuditLogTest, FormatsIsoUtc) {
  using std::chrono::microseconds;
  using std::chrono::system_clock;
  EXPECT_EQ(FormatIsoUtc(system_clock::time_point(microseconds(0))), "1970-01-01T00:00:00.000000Z");
  EXPECT_EQ(FormatIsoUtc(system_clock::time_point(microseconds(1'700'000'000'123'456))),
            "2023-11-14T22:13:20.123456Z");
}

TEST(AuditLogTest, AppendsParseableLinesAndReopenAppends) {
  const gpos::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  const fs::path path = dir / "audit.jsonl";
  {
    GPOS_ASSERT_OK_AND_ASSIGN(
        auto log, AuditLog::Open(path.string(), Timestamp{1000}, Header(), FixedWall()));
    GPOS_ASSERT_OK(
        log->Append("command", Timestamp{2000}, Json{{"id", 17}, {"target_mm", {1, 2, 3}}}));
    log->OnEvent(
        WorkflowEvent{Timestamp{3000}, "stop", "operator stop", Json{{"track", 4}}, "cancelled"});
    EXPECT_TRUE(log->ok());
    EXPECT_EQ(log->records_written(), 3);
    EXPECT_THAT(log->Append("command", Timestamp{4000}, Json::array({1})),
                StatusIs(StatusCode::kInvalidArgument, HasSubstr("object")));
  }
  const std::string first = ReadAll(path);
  std::vector<std::string> lines = Lines(path);
  ASSERT_EQ(lines.size(), 3u);
  const Json h = Json::parse(lines[0]);
  EXPECT_EQ(h["record"], "header");
  EXPECT_EQ(h["seq"], 0);
  EXPECT_EQ(h["mono_us"], 1000);
  EXPECT_EQ(h["wall"], "2023-11-14T22:13:20.123456Z");
  EXPECT_EQ(h["models"]["pose"]["version"], "1.2.0");
  EXPECT_EQ(h["calibration"]["sha256"], "c0ffee");
  EXPECT_EQ(h["config"]["hold_s"], 3.0);
  const Json c = Json::parse(lines[1]);
  EXPECT_EQ(c["record"], "command");
  EXPECT_EQ(c["id"], 17);
  const Json e = Json::parse(lines[2]);
  EXPECT_EQ(e["record"], "event");
  EXPECT_EQ(e["seq"], 2);
  EXPECT_EQ(e["mono_us"], 3000);
  EXPECT_EQ(e["kind"], "stop");
  EXPECT_EQ(e["reason"], "operator stop");
  EXPECT_EQ(e["state"], "cancelled");
  EXPECT_EQ(e["evidence"]["track"], 4);

  {  // Reopen: appended after the existing bytes, which are unchanged.
    GPOS_ASSERT_OK_AND_ASSIGN(auto log, AuditLog::Open(path.string(), Timestamp{9000}, Header()));
    GPOS_ASSERT_OK(log->Append("note", Timestamp{9001}, Json{{"text", "second session"}}));
  }
  const std::string second = ReadAll(path);
  ASSERT_GT(second.size(), first.size());
  EXPECT_EQ(second.substr(0, first.size()), first);
  lines = Lines(path);
  ASSERT_EQ(lines.size(), 5u);
  EXPECT_EQ(Json::parse(lines[3])["record"], "header");
  EXPECT_EQ(Json::parse(lines[3])["seq"], 0);
  EXPECT_THAT(Json::parse(lines[3])["wall"].get<std::string>(), HasSubstr("Z"));
  EXPECT_EQ(Json::parse(lines[4])["text"], "second session");
  fs::remove_all(dir);
}

TEST(AuditLogTest, PartialLastLineIsKeptAndTheNextRecordStartsANewLine) {
  const gpos::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  const fs::path path = dir / "audit.jsonl";
  { std::ofstream(path, std::ios::binary) << "{\"record\":\"event\",\"kind\":\"pend"; }
  {
    GPOS_ASSERT_OK_AND_ASSIGN(auto log, AuditLog::Open(path.string(), Timestamp{1}, Header()));
    GPOS_ASSERT_OK(log->Append("note", Timestamp{2}, Json::object()));
  }
  const std::vector<std::string> lines = Lines(path);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0], "{\"record\":\"event\",\"kind\":\"pend");
  EXPECT_EQ(Json::parse(lines[1])["record"], "header");
  EXPECT_EQ(Json::parse(lines[2])["record"], "note");
  fs::remove_all(dir);
}

TEST(AuditLogTest, InvalidUtf8IsReplacedNotThrown) {
  const gpos::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  const fs::path path = dir / "audit.jsonl";
  GPOS_ASSERT_OK_AND_ASSIGN(auto log, AuditLog::Open(path.string(), Timestamp{1}, Header()));
  GPOS_ASSERT_OK(
      log->Append("fault", Timestamp{2}, Json{{"reason", std::string("bad \xff byte")}}));
  const std::vector<std::string> lines = Lines(path);
  ASSERT_EQ(lines.size(), 2u);
  EXPECT_NO_THROW(Json::parse(lines[1]));
  fs::remove_all(dir);
}

TEST(AuditLogTest, RecordsTheMachinesEventsWithEvidence) {
  const gpos::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  const fs::path path = dir / "audit.jsonl";
  GPOS_ASSERT_OK_AND_ASSIGN(auto log, AuditLog::Open(path.string(), Timestamp{0}, Header()));
  GPOS_ASSERT_OK_AND_ASSIGN(ConfirmationMachine m, ConfirmationMachine::Create({}));
  m.AddSink(log.get());
  HandCandidate h;
  h.track_id = 5;
  h.technician = true;
  h.ok = true;
  h.ok_score = 0.95;
  h.target_scanner_mm = Vec3d(12, 40, -250);
  h.target_from_depth = true;
  h.depth_valid_fraction = 1.0;
  h.hand_height_mm = 55;
  int64_t t = 1'000'000;
  FrameId f = 0;
  for (int k = 0; k < 130; ++k) {
    Decision d = m.Observe(WorkflowObservation{Timestamp{t}, ++f, true, {h}});
    t += 33'333;
    if (d.kind == Decision::Kind::kStartMotion) break;
  }
  m.MotionStarted(Timestamp{t});
  m.OperatorStop(Timestamp{t + 10});
  m.Reset(Timestamp{t + 20}, "console");
  const std::vector<std::string> lines = Lines(path);
  std::vector<std::string> kinds;
  Json confirmed;
  for (size_t i = 1; i < lines.size(); ++i) {
    const Json j = Json::parse(lines[i]);
    EXPECT_EQ(j["record"], "event");
    EXPECT_EQ(j["seq"], static_cast<int64_t>(i));
    kinds.push_back(j["kind"]);
    if (j["kind"] == "confirmed") confirmed = j;
  }
  EXPECT_EQ(kinds, (std::vector<std::string>{"pending", "confirmed", "warning", "start_motion",
                                             "moving", "stop", "cancelled", "reset"}));
  EXPECT_EQ(confirmed["evidence"]["track"], 5);
  EXPECT_GE(confirmed["evidence"]["dwell_s"].get<double>(), 3.0);
  EXPECT_EQ(confirmed["evidence"]["spread_mm"], 0.0);
  EXPECT_EQ(confirmed["evidence"]["target_scanner_mm"], Json::array({12.0, 40.0, -250.0}));
  fs::remove_all(dir);
}

TEST(AuditLogTest, BadPathsGiveClearErrors) {
  const gpos::testing::TempDir tmp;
  const fs::path& dir = tmp.path();
  EXPECT_THAT(
      AuditLog::Open((dir / "missing" / "audit.jsonl").string(), Timestamp{}, Header()).status(),
      StatusIs(StatusCode::kNotFound, HasSubstr("missing/audit.jsonl")));
  EXPECT_THAT(AuditLog::Open(dir.string(), Timestamp{}, Header()).status(),
              StatusIs(StatusCode::kUnavailable, HasSubstr("cannot open")));
  EXPECT_THAT(AuditLog::Open("", Timestamp{}, Header()).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("empty path")));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace gpos::workflow
