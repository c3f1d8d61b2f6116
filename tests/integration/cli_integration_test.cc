// The gpos command line as a user runs it: help, version, the simulate commands, and bad input
// (clear message, exit code 2, nothing left that looks complete).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "gpos/core/json.h"
#include "gpos/testing/status_matchers.h"

namespace {
namespace fs = std::filesystem;
using ::gpos::testing::TempDir;
using ::testing::HasSubstr;

struct CliRun {
  int code;
  std::string out;
};

CliRun Gpos(const std::string& args) {
  const char* bin = std::getenv("GPOS_BIN");
  std::string cmd = std::string(bin ? bin : "bin/gpos") + " " + args + " 2>&1";
  CliRun r{-1, ""};
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof(buf), p)) > 0) r.out.append(buf, n);
  int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(CliTest, HelpShowsEveryCommandWithExamples) {
  CliRun r = Gpos("--help");
  EXPECT_EQ(r.code, 0);
  for (const char* c : {"simulate", "record", "version", "demo", "Examples"}) EXPECT_THAT(r.out, HasSubstr(c));
  for (const char* sub : {"simulate scenario", "simulate dataset", "simulate preview", "record", "demo",
                          "train detector", "train landmarks", "train pose", "train gesture", "eval detector",
                          "eval hands", "eval benchmark", "export", "bench models", "bench pipeline", "bench scenarios",
                          "bench faults", "run", "table-sim", "calibrate", "simulate calibration"}) {
    CliRun h = Gpos(std::string(sub) + " --help");
    EXPECT_EQ(h.code, 0) << sub;
    EXPECT_THAT(h.out, HasSubstr("Example")) << sub;
  }
  CliRun d = Gpos("simulate dataset --help");
  EXPECT_THAT(d.out, HasSubstr("--lighting"));
  EXPECT_THAT(d.out, HasSubstr("=random"));  // defaults are shown
  EXPECT_THAT(d.out, HasSubstr("--camera-height"));
}

TEST(CliTest, HandCommandsNameBadInput) {
  CliRun r = Gpos("train pose --data /nonexistent/hands --out /tmp/x.pt");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("--landmarks"));
  r = Gpos("train landmarks --data /nonexistent/hands --out /tmp/gpos_cli_lm.pt --quiet");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("/nonexistent/hands"));
  r = Gpos("eval hands --data /nonexistent/hands --models /nonexistent/models");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("/nonexistent/models/landmarks.onnx"));
  CliRun h = Gpos("train landmarks --help");
  for (const char* o : {"--no-low-res-low-light", "--no-rotation", "--no-gloves", "--rotation-deg", "--input-size"})
    EXPECT_THAT(h.out, HasSubstr(o));
}

TEST(CliTest, RunOnTheIdleRoomSavesComputeAndWritesItsOutputs) {
  // The idle scenario (no technician for 10 s): the duty cycle runs the pipeline on 1 frame in 6.
  TempDir dir;
  const std::string out = dir.str() + "/idle";
  const char* src = std::getenv("GPOS_SOURCE_DIR");
  const std::string models = std::string(src ? src : ".") + "/models";
  CliRun r = Gpos("run --source 'sim:idle?seed=2' --limit 90 --quiet --models " + models + " --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  for (const char* f : {"annotated.avi", "results.jsonl", "summary.json"}) EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  auto summary = gpos::ReadJsonFile(out + "/summary.json");
  ASSERT_TRUE(summary.ok());
  EXPECT_EQ((*summary)["frames"].get<int>(), 90);
  EXPECT_EQ((*summary)["pipeline_runs"].get<int>(), 15);
  EXPECT_NEAR((*summary)["compute_saved_fraction"].get<double>(), 5.0 / 6.0, 1e-9);
  EXPECT_EQ((*summary)["ok_frames"].get<int>(), 0);
}

TEST(CliTest, PipelineCommandsNameBadInput) {
  CliRun r = Gpos("run --source sim:no_such_scenario --quiet");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("no_such_scenario"));
  r = Gpos("run --source openni2: --quiet");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("openni2"));
  r = Gpos("run --source sim:ok_hold --models /nonexistent/models --quiet");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("/nonexistent/models"));
  r = Gpos("eval benchmark --data /nonexistent/bench --quiet");
  EXPECT_NE(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("/nonexistent/bench"));
  r = Gpos("table-sim --key short --duration 0.1");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("at least 16 bytes"));
  r = Gpos("table-sim --port 0 --key 0123456789abcdef --duration 0.3 --status-hz 0 --fault no_such_fault");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("no_such_fault"));
  r = Gpos("table-sim --port 0 --key 0123456789abcdef --duration 0.3 --status-hz 0");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("Modbus TCP on 127.0.0.1:"));
  EXPECT_THAT(r.out, HasSubstr("shut down"));
  r = Gpos("bench pipeline --hands 9");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("--hands"));
  // gpos run options refused before any work: exit code 2 and the message.
  const auto refused_run = [](const std::string& args, const std::string& message) {
    CliRun run = Gpos("run --source sim:ok_hold " + args + " --limit 1 --quiet");
    EXPECT_EQ(run.code, 2) << args << ": " << run.out;
    EXPECT_THAT(run.out, HasSubstr(message)) << args;
  };
  // The hand-path options (pipeline_flags.h) are checked where they are used, before any work.
  refused_run("--continue-threshold 0.5", "continue threshold");
  // bench scenarios with options that must be refused before any run.
  const auto bad_bench = [](const std::string& args) {
    return Gpos("bench scenarios --stop-probes 0 " + args + " --out " + ::testing::TempDir() + "/bench_bad");
  };
  r = bad_bench("--positive 1 --negative 0 --dedup-iou 1.5");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("dedup min IoU"));
  EXPECT_THAT(r.out, ::testing::Not(HasSubstr("runs failed")));  // refused up front
  refused_run("--patient-hands -1", "max patient hands");
  // Rule 6's options (confirmation.h) name the field and the value.
  refused_run("--spread-quantile 0", "spread_quantile must be in (0, 1], got 0");
  refused_run("--max-drift-mm -1", "max_drift_mm must be finite and > 0, got -1");
  // --scenarios: an unknown name is named with the valid ones; a mix without the kind asked for.
  r = bad_bench("--positive 0 --negative 1 --scenarios patient_ok,no_such");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("no scenario 'no_such'"));
  EXPECT_THAT(r.out, HasSubstr("patient_ok"));
  r = bad_bench("--positive 1 --negative 0 --scenarios patient_ok");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("no scenario that must move"));
  // Negatable flags show their real default (CLI11's "{false}" is the value of --no-...).
  CliRun h = Gpos("run --help");
  EXPECT_THAT(h.out, HasSubstr("from its last keypoints (pipeline.h) [default: on]"));
  EXPECT_THAT(h.out, HasSubstr("--patient-hands INT=4"));
  EXPECT_THAT(h.out, HasSubstr("--spread-quantile FLOAT=0.8"));
  EXPECT_THAT(h.out, HasSubstr("--max-drift-mm FLOAT=10"));
}

TEST(CliTest, Version) {
  CliRun r = Gpos("version");
  EXPECT_EQ(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("gpos "));
}

TEST(CliTest, ScenarioListNamesEveryScenarioWithItsExpectation) {
  CliRun r = Gpos("simulate scenario --list");
  EXPECT_EQ(r.code, 0);
  for (const char* s : {"ok_hold", "ok_short", "patient_ok", "coil_adjust", "two_technicians", "two_ok",
                        "almost_ok", "partial_occlusion", "dark_room", "bore_reach", "photo_ok", "idle"})
    EXPECT_THAT(r.out, HasSubstr(s));
  EXPECT_THAT(r.out, HasSubstr("expects: move, 1 motion"));
  EXPECT_THAT(r.out, HasSubstr("expects: stop, 1 motion"));
  EXPECT_THAT(r.out, HasSubstr("expects: refuse, 0 motion"));
}

TEST(CliTest, BadInputGivesAClearErrorAndNoOutput) {
  TempDir dir;
  CliRun r = Gpos("simulate dataset --task segment --count 2 --out " + dir.str() + "/x");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("--task must be detect|hands|benchmark"));
  r = Gpos("simulate dataset --task detect --lighting twilight --count 2 --out " + dir.str() + "/x");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("--lighting"));
  r = Gpos("simulate dataset --task detect --resolution 640by480 --count 2 --out " + dir.str() + "/x");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("640x480"));
  r = Gpos("simulate scenario no_such --out " + dir.str() + "/y");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("unknown scenario"));
  EXPECT_FALSE(fs::exists(dir.path() / "x"));
  EXPECT_FALSE(fs::exists(dir.path() / "y"));
}

TEST(CliTest, DatasetRefusesToOverwriteWithoutTheFlag) {
  TempDir dir;
  std::string out = dir.str() + "/bench";
  CliRun r = Gpos("simulate dataset --task benchmark --count 2 --seed 3 --out " + out);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("frames/s"));
  EXPECT_TRUE(fs::exists(out + "/labels.jsonl"));
  EXPECT_TRUE(fs::exists(out + "/camera.json"));
  r = Gpos("simulate dataset --task benchmark --count 2 --seed 3 --out " + out);
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.out, HasSubstr("--overwrite"));
  r = Gpos("simulate dataset --task benchmark --count 2 --seed 3 --overwrite --out " + out);
  EXPECT_EQ(r.code, 0) << r.out;
}

TEST(CliTest, PreviewWritesAnImage) {
  TempDir dir;
  CliRun r = Gpos("simulate preview --seed 2 --count 2 --out " + dir.str() + "/p.png");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_GT(fs::file_size(dir.path() / "p.png"), 10000u);
  r = Gpos("simulate preview --seed 2 --count 0 --out " + dir.str() + "/q.png");
  EXPECT_EQ(r.code, 2);
  EXPECT_FALSE(fs::exists(dir.path() / "q.png"));
}

}  // namespace

// gpos calibrate (docs/calibration.md), end to end on the twin: simulate the board views,
// calibrate, --check an unmoved and a moved (3 mm) camera, and refuse a tampered file.
TEST(CliTest, CalibrateAndCheck) {
  TempDir dir;
  const std::string views = dir.str() + "/views", calib = dir.str() + "/calib.json";
  CliRun r = Gpos("simulate calibration --seed 1 --positions 8 --out " + views);
  ASSERT_EQ(r.code, 0) << r.out;
  r = Gpos("calibrate --views " + views + " --out " + calib);
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("8 views"));
  EXPECT_THAT(r.out, HasSubstr("wrote " + calib));
  auto j = gpos::ReadJsonFile(calib);
  ASSERT_TRUE(j.ok());
  EXPECT_LT((*j)["residual_mm"].get<double>(), 2.0);
  // The room's depth for the depth-scale check: most cells are room, the table's are not.
  EXPECT_THAT(r.out, HasSubstr("depth reference: "));
  ASSERT_TRUE(j->contains("depth_reference")) << r.out;
  const int room = (*j)["depth_reference"]["static_cells"].get<int>(),
            cells = (*j)["depth_reference"]["cols"].get<int>() * (*j)["depth_reference"]["rows"].get<int>();
  EXPECT_GT(room, cells / 2);
  EXPECT_LT(room, cells);
  r = Gpos("simulate calibration --seed 1 --tables=-600:-300 --out " + dir.str() + "/same");
  ASSERT_EQ(r.code, 0) << r.out;
  r = Gpos("calibrate --check --calib " + calib + " --views " + dir.str() + "/same");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("check passed"));
  EXPECT_THAT(r.out, HasSubstr("depth scale against the room: 1.00"));
  // The board-free estimate of the camera's pose against the room (room_pose.h) agrees.
  auto moved_mm = [](const std::string& out) {
    const size_t at = out.find("camera pose against the room: moved ");
    double mm = -1;
    if (at != std::string::npos) std::sscanf(out.c_str() + at, "camera pose against the room: moved %lf", &mm);
    return mm;
  };
  EXPECT_GE(moved_mm(r.out), 0.0) << r.out;
  EXPECT_LT(moved_mm(r.out), 1.0) << r.out;
  r = Gpos("simulate calibration --seed 1 --tables=-600:-300 --camera-shift-mm 3,0,0 --out " + dir.str() + "/moved");
  ASSERT_EQ(r.code, 0) << r.out;
  r = Gpos("calibrate --check --calib " + calib + " --views " + dir.str() + "/moved");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("calibration check FAILED"));
  EXPECT_GT(moved_mm(r.out), 2.0) << r.out;  // the 3 mm shift
  EXPECT_LT(moved_mm(r.out), 4.0) << r.out;
  (*j)["residual_mm"] = 0.001;  // an edit without a new checksum
  gpos::Status w = gpos::WriteJsonFile(calib, *j);
  ASSERT_TRUE(w.ok());
  r = Gpos("calibrate --check --calib " + calib + " --views " + dir.str() + "/same");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr(calib + ": checksum mismatch"));
  r = Gpos("calibrate --views " + dir.str() + "/nope --out " + dir.str() + "/c2.json");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_FALSE(fs::exists(dir.str() + "/c2.json"));
  CliRun h = Gpos("calibrate --help");
  for (const char* o : {"--views", "--check", "--board", "--square-mm", "=110", "Examples"}) EXPECT_THAT(h.out, HasSubstr(o));
}

// gpos calibrate --table (docs/calibration.md "From a live table"), end to end on the twin: the
// simulated table is moved through the motion gate to each --tables state, the twin's camera sees
// the board where the table reports itself, and the views solve to the twin's true camera within
// 1 mm and 0.1 deg. The views are a recording (solving it again gives the same transform), every
// move is in the audit log, and a moved camera fails the live --check.
TEST(CliTest, CalibrateFromALiveTable) {
  TempDir dir;
  const std::string views = dir.str() + "/live", calib = dir.str() + "/calib.json";
  CliRun r = Gpos("calibrate --table sim --source \"sim:calibration?seed=1\" --views " + views + " --out " + calib +
                  " --tables=-450:-325,-975:-575,-150:-500,-975:-125");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("4 calibration moves"));
  EXPECT_THAT(r.out, HasSubstr("as a calibration move requested by installer (waived: calibration, models, camera)"));
  EXPECT_THAT(r.out, HasSubstr("view 4 taken: the table reports -975.0 / -125.0 mm"));
  // "against the twin's true camera: 0.101 mm, 0.0025 deg" -> {mm, deg}; {99, 99} when missing.
  auto twin_error = [](const std::string& out) {
    std::pair<double, double> e{99, 99};
    const size_t at = out.find("against the twin's true camera: ");
    if (at != std::string::npos)
      std::sscanf(out.c_str() + at, "against the twin's true camera: %lf mm, %lf deg", &e.first, &e.second);
    return e;
  };
  EXPECT_LT(twin_error(r.out).first, 1.0) << r.out;
  EXPECT_LT(twin_error(r.out).second, 0.1) << r.out;
  // The audit log: the header, every gate event, one record per view with the reported state.
  std::ifstream audit(views + ".audit.jsonl");
  int commands = 0, arrivals = 0, view_records = 0;
  for (std::string line; std::getline(audit, line);) {
    const gpos::Json j = gpos::Json::parse(line);
    if (j["record"] == "gate" && j["kind"] == "command") ++commands;
    if (j["record"] == "gate" && j["kind"] == "arrived") ++arrivals;
    if (j["record"] == "view") ++view_records;
  }
  EXPECT_EQ(commands, 4);
  EXPECT_EQ(arrivals, 4);
  EXPECT_EQ(view_records, 4);
  // The views are an ordinary recording of the board: solved offline, the same camera.
  r = Gpos("calibrate --views " + views + " --out " + dir.str() + "/again.json");
  ASSERT_EQ(r.code, 0) << r.out;
  auto a = gpos::ReadJsonFile(calib), b = gpos::ReadJsonFile(dir.str() + "/again.json");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ((*a)["T_scanner_camera"], (*b)["T_scanner_camera"]);
  // The live check: where the table is (no move), and a camera knocked by 3 mm after a move.
  r = Gpos("calibrate --check --calib " + calib + " --table sim --source \"sim:calibration?seed=1\" --views " +
           dir.str() + "/same");
  EXPECT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("the table stays where it is"));
  EXPECT_THAT(r.out, HasSubstr("check passed"));
  r = Gpos("calibrate --check --calib " + calib + " --table sim --source \"sim:calibration?seed=1&camera_shift_mm=3,0,0\"" +
           " --tables=-600:-300 --views " + dir.str() + "/moved");
  EXPECT_EQ(r.code, 1) << r.out;
  EXPECT_THAT(r.out, HasSubstr("calibration check FAILED"));
  // --tables auto: a grid of 8 states over the travel the table reports; the views that do not show
  // the board are skipped, the rest still solve to the truth.
  r = Gpos("calibrate --table sim --source \"sim:calibration?seed=1\" --tables auto --views " + dir.str() + "/auto --out " +
           dir.str() + "/auto.json");
  ASSERT_EQ(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("tables auto: 8 states over the reported travel"));
  EXPECT_LT(twin_error(r.out).first, 1.0) << r.out;
  EXPECT_LT(twin_error(r.out).second, 0.1) << r.out;
  r = Gpos("calibrate --check --calib " + calib + " --table sim --source sim:calibration --tables auto --views " + dir.str() +
           "/x");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("--tables auto is for calibrating"));
  // Refusals: out of travel (refused, never clamped: nothing written), bad states, wrong pairings.
  r = Gpos("calibrate --table sim --source sim:calibration --views " + dir.str() + "/far --out " + dir.str() +
           "/far.json --tables=-450:-325,-975:-600,-150:-500");
  EXPECT_NE(r.code, 0) << r.out;
  EXPECT_THAT(r.out, HasSubstr("outside travel"));
  EXPECT_THAT(r.out, HasSubstr("refused, not clamped"));
  EXPECT_FALSE(fs::exists(dir.str() + "/far"));
  EXPECT_FALSE(fs::exists(dir.str() + "/far.json"));
  r = Gpos("calibrate --table sim --source sim:calibration --views " + dir.str() + "/x --out " + dir.str() +
           "/x.json --tables=-450:-325,-975:x,-150:-500");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("--tables: '-975:x' is not POSITION:HEIGHT"));
  r = Gpos("calibrate --table sim --source " + views + " --views " + dir.str() + "/x --out " + dir.str() +
           "/x.json --tables=-450:-325,-975:-575,-150:-500");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("only the twin's camera sees"));
  r = Gpos("calibrate --source sim:calibration --views " + dir.str() + "/x --out " + dir.str() + "/x.json");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("give --table too"));
  r = Gpos("calibrate --table sim --source \"sim:calibration?sed=1\" --views " + dir.str() + "/x --out " + dir.str() +
           "/x.json --tables=-450:-325,-975:-575,-150:-500");
  EXPECT_EQ(r.code, 2) << r.out;
  EXPECT_THAT(r.out, HasSubstr("unknown key 'sed'"));
  EXPECT_FALSE(fs::exists(dir.str() + "/x.json"));
}
