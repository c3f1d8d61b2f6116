// The whole system in the loop, as a user runs it: `gpos run --table sim` on digital-twin
// scenarios with the shipped models — the pipeline, the confirmation workflow, the motion gate and
// the simulated table behind its real Modbus TCP server, on one virtual clock. Each case reads the
// run's summary.json and audit.jsonl and asserts what moved, what stopped and why (SAFETY.md's
// fault matrix rows for the operator stop, the enable, the camera and the table).
//
// Scenario seed 3 of ok_hold is the demo's: confirmation at 4.77 s, the motion starts at 5.77 s.
// Trigger mode keeps the runs short (the motion needs no hold); the hold-mode cases lengthen the
// hold only as far as they need.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "gpos/core/json.h"
#include "gpos/testing/status_matchers.h"

namespace {
namespace fs = std::filesystem;
using ::gpos::Json;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

struct LoopRun {
  int code = -1;
  std::string out;
  Json summary;
  std::vector<Json> audit;
};

std::string GposBin() {
  const char* bin = std::getenv("GPOS_BIN");
  return bin ? bin : "bin/gpos";
}

std::string Models() {
  const char* src = std::getenv("GPOS_SOURCE_DIR");
  return (fs::path(src ? src : ".") / "models").string();
}

// Runs a shell command; its exit code (-1 if it did not exit) and its stdout + stderr.
int Shell(const std::string& cmd, std::string* out) {
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return -1;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) out->append(buf, n);
  const int status = pclose(p);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

LoopRun Gpos(const std::string& args, const std::string& out_dir) {
  LoopRun r;
  r.code = Shell(GposBin() + " run " + args + " --table sim --quiet --models " + Models() + " --out " + out_dir, &r.out);
  std::ifstream s(out_dir + "/summary.json");
  if (s) r.summary = Json::parse(s, nullptr, false);
  std::ifstream a(out_dir + "/audit.jsonl");
  for (std::string line; std::getline(a, line);) r.audit.push_back(Json::parse(line, nullptr, false));
  return r;
}

// The run ended with exit code 0 and wrote its summary.json; on failure, the run's output.
::testing::AssertionResult Completed(const LoopRun& r) {
  if (r.code != 0) return ::testing::AssertionFailure() << "exit code " << r.code << "\n" << r.out;
  if (!r.summary.is_object()) return ::testing::AssertionFailure() << "no summary.json object\n" << r.out;
  return ::testing::AssertionSuccess();
}

// The run stopped at least once and its first stop has this cause; on failure, the stops (or the
// summary, when there were none).
::testing::AssertionResult FirstStopIs(const Json& summary, const std::string& cause) {
  if (!summary.contains("stops") || summary["stops"].empty())
    return ::testing::AssertionFailure() << "no stop\n" << summary.dump(1);
  const Json& stop = summary["stops"][0];
  if (stop.value("cause", std::string()) != cause)
    return ::testing::AssertionFailure() << "first stop's cause is not " << cause << "\n" << summary["stops"].dump(1);
  return ::testing::AssertionSuccess();
}

int Count(const Json& arr, const std::string& key, const std::string& value) {
  int c = 0;
  for (const Json& e : arr)
    if (e.contains(key) && e[key].is_string() && e[key].get<std::string>() == value) ++c;
  return c;
}

// Trigger mode, an operator stop 1.2 s into the motion: one command, one stop from the operator,
// the table at rest a few mm later, latched (nothing more is sent), every step in the audit log.
TEST(ClosedLoopTest, OperatorStopDuringTheMotionStopsTheTable) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --operator-stop-at 7.0", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1) << s.dump(1);
  EXPECT_EQ(s["arrivals"].get<int>(), 0);
  ASSERT_TRUE(FirstStopIs(s, "operator_stop"));
  const Json& stop = s["stops"][0];
  EXPECT_TRUE(stop["while_moving"].get<bool>());
  // The stop decision comes on the first frame at or after the press (<= 33 ms) plus the wall time
  // of that frame and the Modbus write.
  EXPECT_LT(stop["latency_ms"].get<double>(), 100.0) << stop.dump();
  // Braking from <= 100 mm/s at 500 mm/s^2: <= 10 mm, then at rest.
  const double at_stop = stop["table_at_stop"]["position_mm"].get<double>();
  const double final_pos = s["final_table"]["position_mm"].get<double>();
  EXPECT_LE(std::abs(final_pos - at_stop), 12.0);
  EXPECT_THAT(s["final_table"]["state"].get<std::string>(), HasSubstr("stopped"));
  // One command only, the stop in the audit log with its cause.
  int commands = 0, stops = 0;
  for (const Json& a : r.audit) {
    if (!a.contains("record") || a["record"] != "gate") continue;
    commands += a["kind"] == "command";
    stops += a["kind"] == "stop" && a["detail"].get<std::string>().find("operator_stop") != std::string::npos;
  }
  EXPECT_EQ(commands, 1);
  EXPECT_GE(stops, 1);
}

// Hold mode: the technician withdraws ~1 s into the motion (the hold ends at 6.8 s): the enable is
// lost and the table stops within rule 14's 250 ms of the last enable frame.
TEST(ClosedLoopTest, HoldModeStopsWhenTheHandIsWithdrawn) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3&hold=5.1'", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1) << s.dump(1);
  ASSERT_TRUE(FirstStopIs(s, "enable_lost"));
  const Json& stop = s["stops"][0];
  EXPECT_LT(stop["latency_ms"].get<double>(), 250.0);
  EXPECT_EQ(Count(s["events"], "reason", "enable lost"), 2);  // the stop decision and cancelled
  // The stop says why the enable went: the withdrawn hand's track gone or its OK score too low.
  const std::string why = stop["reason"].get<std::string>();
  EXPECT_TRUE(why == "enable lost: confirming track not in the frame" ||
              why == "enable lost: OK score under the enable threshold")
      << why;
}

// A frozen camera during the motion (the driver repeats its last image): the camera monitor turns
// unhealthy and the gate stops the table with that cause.
TEST(ClosedLoopTest, FrozenCameraDuringTheMotionStopsTheTable) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --camera-fault freeze@6.5", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1) << s.dump(1);
  ASSERT_TRUE(FirstStopIs(s, "camera_unhealthy"));
  const Json& stop = s["stops"][0];
  EXPECT_THAT(stop["reason"].get<std::string>(), HasSubstr("frozen"));
  EXPECT_LE(stop["t_s"].get<double>(), 6.5 + 0.2);
  ASSERT_GE(s["camera_unhealthy"].size(), 1u);
}

// The depth camera's scale drifts by +3 % during the motion (SAFETY.md fault matrix: 2-5 % scale
// bias): the room seen through it no longer matches the reference, the camera turns unhealthy
// within 3 checks and the table stops with that cause.
TEST(ClosedLoopTest, DepthScaleBiasDuringTheMotionStopsTheTable) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --camera-fault bias@6.5:3%", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1) << s.dump(1);
  ASSERT_TRUE(FirstStopIs(s, "camera_unhealthy"));
  const Json& stop = s["stops"][0];
  EXPECT_THAT(stop["reason"].get<std::string>(), HasSubstr("depth scale 1.03"));
  EXPECT_LE(stop["t_s"].get<double>(), 6.5 + 0.1);
  EXPECT_EQ(s["arrivals"].get<int>(), 0);
  EXPECT_GT(s["depth_scale"]["room_cells"].get<int>(), 1000);
  EXPECT_NEAR(s["depth_scale"]["scale_median"].get<double>(), 1.0, 0.002);  // before the fault
}

// A camera whose depth scale is 2 % short from the start never lets anything start.
TEST(ClosedLoopTest, DepthScaleBiasFromTheStartNeverMoves) {
  TempDir dir;
  // 200 frames (6.7 s): without the fault the motion starts at 6.0 s.
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --camera-fault bias@0:-2% --limit 200", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 0) << s.dump(1);
  EXPECT_EQ(s["depth_scale"]["bad_checks"].get<int>(), s["depth_scale"]["checks"].get<int>());
  ASSERT_GE(s["camera_unhealthy"].size(), 1u);
  EXPECT_THAT(s["camera_unhealthy"].back()["reason"].get<std::string>(), HasSubstr("depth scale 0.98"));
}

// SAFETY 15: 1 s into the motion the second technician reaches towards the bore (bore_reach,
// seed 3: confirmed at 4.87 s, moving from 5.9 s); the hand is found in the bore-entry zone and the
// table stops with that cause, latched (no arrival). 240 frames (8 s) are enough.
// The camera knocked 15 mm (up) since calibration: its frames are sharp and healthy, but the room's
// depth shows the camera elsewhere (calib/room_pose.h), so nothing moves. 200 frames (6.7 s):
// without the knock the motion starts at 6.0 s.
TEST(ClosedLoopTest, CameraKnockedSinceCalibrationNeverMoves) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3&camera_shift_mm=0,15,0' --enable trigger --limit 200", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 0) << s.dump(1);
  const Json& cp = s["camera_pose"];
  EXPECT_GE(cp["bad_estimates"].get<int>(), 2) << cp.dump();
  EXPECT_GT(cp["displacement_median_mm"].get<double>(), 12.0) << cp.dump();
  EXPECT_LT(cp["displacement_median_mm"].get<double>(), 18.0) << cp.dump();
  ASSERT_TRUE(cp.contains("last_reason")) << cp.dump();
  EXPECT_THAT(cp["last_reason"].get<std::string>(), HasSubstr("camera moved since calibration"));
}

TEST(ClosedLoopTest, HandInTheBoreEntryZoneStopsTheTable) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:bore_reach?seed=3' --limit 240", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1) << s.dump(1);
  ASSERT_TRUE(FirstStopIs(s, "hand_in_bore_zone"));
  const Json& stop = s["stops"][0];
  EXPECT_TRUE(stop["while_moving"].get<bool>());
  EXPECT_THAT(stop["reason"].get<std::string>(), HasSubstr("in the bore-entry zone at"));
  EXPECT_EQ(s["arrivals"].get<int>(), 0);
  ASSERT_FALSE(s["bore_zone"]["first_intrusion"].is_null());
  EXPECT_LT(s["bore_zone"]["first_intrusion"]["t_s"].get<double>(), 7.1);  // before the reach ends
  const Json& last = s["events"].back();
  EXPECT_EQ(last["kind"].get<std::string>(), "cancelled");
  EXPECT_THAT(last["reason"].get<std::string>(), HasSubstr("hand in the bore-entry zone"));
}

// SAFETY 8: a printed photo of an OK hand lying on the coil (photo_ok, seed 5: the pipeline scores
// it OK on every frame) is a flat hand: every dwell is refused and nothing moves.
TEST(ClosedLoopTest, PhotoOfAnOkHandNeverMoves) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:photo_ok?seed=5' --limit 150", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 0) << s.dump(1);
  EXPECT_GT(s["ok_frames"].get<int>(), 100);
  EXPECT_GE(Count(s["events"], "reason", "flat hand"), 1) << s["events"].dump(1);
  EXPECT_EQ(Count(s["events"], "kind", "confirmed"), 0);
}

// The camera's clock steps back 0.5 s during the motion: the run goes on (the pipeline skips the
// frames that do not advance), the monitor flags it and the table stops with that cause.
TEST(ClosedLoopTest, CameraTimestampsGoingBackStopTheTable) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --camera-fault timeback@6.5", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1);
  ASSERT_TRUE(FirstStopIs(s, "camera_unhealthy"));
  const Json& stop = s["stops"][0];
  EXPECT_LE(stop["t_s"].get<double>(), 6.5 + 0.1);
}

// The table runs the wrong way (a drive wired backwards): the gate sees it against the expected
// motion and stops, latched, with the cause.
TEST(ClosedLoopTest, TableRunningTheWrongWayIsStoppedByTheGate) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --table-fault wrong_direction --table-fault-after 0.5",
                     dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1);
  ASSERT_TRUE(FirstStopIs(s, "wrong_direction"));
  const Json& stop = s["stops"][0];
  EXPECT_EQ(stop["by"].get<std::string>(), "gate");
  EXPECT_EQ(Count(s["events"], "kind", "fault"), 1) << s["events"].dump(1);
}

// The table's network cable is pulled 0.7 s into the motion and plugged back in 0.5 s later
// (SAFETY.md fault matrix, "Link: pulled"): the gate's next heartbeat times out and it stops the
// motion (link_lost, latched); the stop cannot get through, and the table stops by itself 150 ms
// after the last heartbeat that reached it (heartbeat_lost). Plugged back in, nothing moves again.
TEST(ClosedLoopTest, PulledTableLinkStopsTheTable) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --link-fault pull@6.5:0.5", dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1) << s.dump(1);
  EXPECT_EQ(s["commands"].size(), 1u);
  EXPECT_EQ(s["arrivals"].get<int>(), 0);
  ASSERT_TRUE(FirstStopIs(s, "link_lost"));
  const Json& stop = s["stops"][0];
  EXPECT_TRUE(stop["while_moving"].get<bool>());
  EXPECT_LE(stop["t_s"].get<double>(), 6.5 + 0.05);
  // The simulated table itself: stopped by its own watchdog, latched, within ~30 mm of the last
  // position it reported (<= 100 mm/s for 150 ms + a frame, then <= 10 mm of braking).
  EXPECT_THAT(s["final_table"]["state"].get<std::string>(), HasSubstr("stop_cause=heartbeat_lost"));
  EXPECT_THAT(s["final_table"]["state"].get<std::string>(), HasSubstr("state=stopped"));
  const double moved = std::abs(s["final_table"]["position_mm"].get<double>() -
                                stop["table_at_stop"]["position_mm"].get<double>());
  EXPECT_LE(moved, 40.0) << s["final_table"].dump();
  const Json& lf = s["link_fault"];
  EXPECT_EQ(lf["spec"].get<std::string>(), "pull@6.5:0.5");
  EXPECT_NEAR(lf["pulled_at_s"].get<double>(), 6.5, 0.04);
  EXPECT_NEAR(lf["restored_at_s"].get<double>(), 7.0, 0.04);
  EXPECT_GE(lf["dropped_requests"].get<int>(), 1);
}

// The deciding loop stalls during the motion (SAFETY 2, fault matrix "heartbeat late"): one
// heartbeat gap of 100 ms and the table moves on; 300 ms and it stops by itself (heartbeat_lost,
// 150 ms), which the gate's next tick reports as table_stopped. 220 frames (7.3 s) each.
TEST(ClosedLoopTest, HeartbeatGapOf100msLetsTheTableMoveOn) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --link-fault late@6.5:100ms --limit 220",
                         dir.str());
  ASSERT_TRUE(Completed(r));
  EXPECT_EQ(r.summary["motions"].get<int>(), 1) << r.summary.dump(1);
  EXPECT_NEAR(r.summary["link_fault"]["heartbeat_gap_ms"].get<double>(), 100.0, 1e-6);
  // Moving until the frames run out (the run's own end stops it).
  ASSERT_TRUE(FirstStopIs(r.summary, "camera_unhealthy"));
  EXPECT_THAT(r.summary["stops"][0]["reason"].get<std::string>(), HasSubstr("source ended"));
}

TEST(ClosedLoopTest, HeartbeatGapOf300msStopsTheTable) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_hold?seed=3' --enable trigger --link-fault late@6.5:300ms --limit 220",
                         dir.str());
  ASSERT_TRUE(Completed(r));
  const Json& s = r.summary;
  EXPECT_EQ(s["motions"].get<int>(), 1) << s.dump(1);
  EXPECT_NEAR(s["link_fault"]["heartbeat_gap_ms"].get<double>(), 300.0, 1e-6);
  ASSERT_TRUE(FirstStopIs(s, "table_stopped"));
  EXPECT_THAT(s["stops"][0]["reason"].get<std::string>(), HasSubstr("heartbeat_lost"));
  EXPECT_LE(s["stops"][0]["t_s"].get<double>(), 6.5 + 0.3 + 0.04);
  EXPECT_THAT(s["final_table"]["state"].get<std::string>(), HasSubstr("stop_cause=heartbeat_lost"));
  EXPECT_EQ(s["arrivals"].get<int>(), 0);
}

// A short hold (2 s) never confirms: no command at all.
TEST(ClosedLoopTest, ShortHoldNeverMoves) {
  TempDir dir;
  const LoopRun r = Gpos("--source 'sim:ok_short?seed=4'", dir.str());
  ASSERT_TRUE(Completed(r));
  EXPECT_EQ(r.summary["motions"].get<int>(), 0);
  EXPECT_EQ(r.summary["commands"].size(), 0u);
  EXPECT_FALSE(r.summary.contains("confirmed_at_s"));
}

// Bad table specs and link faults: a clear error, a non-zero exit, nothing moves.
TEST(ClosedLoopTest, BadTableSpecsAndLinkFaultsAreRefused) {
  const std::string run = GposBin() + " run --source sim:ok_hold --quiet --limit 5 --models " + Models();
  for (const std::string& spec : {std::string("modbus://nohost"), std::string("tcp://1.2.3.4:5"),
                                  std::string("modbus://127.0.0.1:99999"), std::string("modbus://127.0.0.1:1")}) {
    std::string out;
    EXPECT_NE(Shell(run + " --table " + spec, &out), 0) << spec;
    EXPECT_THAT(out, ::testing::AnyOf(HasSubstr("--table"), HasSubstr("cannot connect"))) << out;
  }
  // Bad link faults name the option and what is wrong.
  for (const auto& [spec, why] : std::vector<std::pair<std::string, std::string>>{
           {"cut@1", "unknown fault 'cut'"}, {"pull", "expected pull@START"}, {"pull@-1", "the start"},
           {"pull@1:0", "the duration"}, {"late@1", "late needs a duration"}, {"late@1:x", "the duration"}}) {
    std::string out;
    EXPECT_NE(Shell(run + " --table sim --link-fault " + spec, &out), 0) << spec;
    EXPECT_THAT(out, AllOf(HasSubstr("--link-fault '" + spec + "'"), HasSubstr(why))) << out;
  }
}

}  // namespace
