// apps/gpos/cmd_calibrate.cc: `gpos calibrate` — solve T_scanner_camera from views of a ChArUco
// board lying in its jig on the table at several table positions (a recording whose index carries
// the table state of every frame), write the calibration file (with its sha256), and
// `gpos calibrate --check`: verify a stored calibration against one new view, failing loudly when
// the camera has moved by more than 2 mm at the table. docs/calibration.md.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "apps/gpos/calibrate_live.h"
#include "apps/gpos/commands.h"
#include "apps/gpos/motion_link.h"
#include "gpos/calib/calibration_file.h"
#include "gpos/calib/charuco_calibration.h"
#include "gpos/calib/depth_reference.h"
#include "gpos/calib/room_pose.h"
#include "gpos/io/recording.h"

namespace gpos::cli {

namespace {

struct CalibrateArgs {
  std::string views, out, board_file, camera_file, calib;
  std::vector<size_t> frames;
  size_t frame = 0;
  bool check = false, overwrite = false;
  calib::BoardSpec board;
  calib::SolveOptions solve;
  double max_mm = calib::kMaxCheckDisplacementMm;
  double max_residual_mm = calib::kMaxAcceptedResidualMm;
  // From a live table (calibrate_live.h): the views are taken, then solved or checked as above.
  std::string table, source, tables, key_file, audit, installer = "installer";
  double settle_s = 0.5;
};

std::string Fixed(double v, int digits = 3) {
  std::ostringstream os;
  os << std::fixed << std::setprecision(digits) << v;
  return os.str();
}

void PrintTransform(const Isometry3d& T) {
  const Eigen::Matrix4d m = T.matrix();
  for (int r = 0; r < 4; ++r) {
    std::cout << "    [";
    for (int c = 0; c < 4; ++c)
      std::cout << std::setw(12) << ((c == 3 && r < 3) ? Fixed(m(r, c) * 1000.0, 3) : Fixed(m(r, c), 7))
                << (c < 3 ? "," : "");
    std::cout << "]\n";
  }
}

// --camera FILE: a camera object (core/json.h) or any JSON file with a "camera" object (a
// recording.json, a calibration file).
StatusOr<PinholeCamera> LoadCamera(const std::string& path) {
  GPOS_ASSIGN_OR_RETURN(Json j, ReadJsonFile(path));
  if (j.is_object() && j.contains("camera")) return CameraFromJson(j["camera"], path + ": \"camera\"");
  return CameraFromJson(j, path);
}

// The depth images of the recording's frames (all, or `frames`); empty when it has no depth.
StatusOr<std::vector<cv::Mat>> RecordingDepths(const std::string& dir, const std::vector<size_t>& frames) {
  GPOS_ASSIGN_OR_RETURN(auto rec, io::RecordingReader::Open(dir));
  std::vector<cv::Mat> out;
  if (!rec->has_depth()) return out;
  std::vector<size_t> idx = frames;
  if (idx.empty())
    for (size_t i = 0; i < rec->size(); ++i) idx.push_back(i);
  for (size_t i : idx) {
    GPOS_ASSIGN_OR_RETURN(Frame f, rec->Read(i));
    if (!f.depth.empty()) out.push_back(f.depth);
  }
  return out;
}

Status RunCalibrate(const CalibrateArgs& a) {
  if (a.views.empty()) return InvalidArgumentError("calibrate: --views DIR (a recording of the board) is required");
  if (a.out.empty()) return InvalidArgumentError("calibrate: --out FILE is required");
  GPOS_RETURN_IF_ERROR(a.board.Validate());
  PinholeCamera camera, given;
  std::cout << "board: " << a.board.Describe() << "\n";
  if (!a.camera_file.empty()) {
    GPOS_ASSIGN_OR_RETURN(given, LoadCamera(a.camera_file));
  }
  GPOS_ASSIGN_OR_RETURN(std::vector<calib::BoardView> views,
                        calib::DetectViewsInRecording(a.views, a.board, a.frames, &camera,
                                                      a.camera_file.empty() ? nullptr : &given));
  if (!a.camera_file.empty()) camera = given;
  std::cout << "camera: " << camera.width_px << "x" << camera.height_px << ", fx " << Fixed(camera.fx, 2) << " fy "
            << Fixed(camera.fy, 2) << " cx " << Fixed(camera.cx, 2) << " cy " << Fixed(camera.cy, 2) << " k1 "
            << camera.distortion.k1 << " k2 " << camera.distortion.k2
            << (a.camera_file.empty() ? " (the recording's)" : " (" + a.camera_file + ")") << "\n";
  for (const calib::BoardView& v : views)
    std::cout << "  " << v.source << ": table " << v.table.position_mm << " / " << v.table.height_mm << " mm, "
              << v.markers << " markers, " << v.ids.size() << " corners\n";
  GPOS_ASSIGN_OR_RETURN(calib::SolveResult r, calib::SolveTScannerCamera(a.board, camera, views, a.solve));
  for (const std::string& s : r.skipped) std::cout << "  " << s << "\n";
  calib::Calibration cal = calib::MakeCalibration(a.board, camera, views, r, a.solve);
  std::cout << "solved: " << r.views_used << " views, " << r.inliers << " of " << r.corners_total
            << " corners inliers; residual " << Fixed(r.residual_mm) << " mm RMS, " << Fixed(r.residual_px)
            << " px RMS\n"
            << "  T_scanner_camera (camera -> scanner, translation mm):\n";
  PrintTransform(r.T_scanner_camera);
  const Vec3d c = r.T_scanner_camera.translation() * 1000.0;
  std::cout << "  camera centre in the scanner frame: (" << Fixed(c.x(), 1) << ", " << Fixed(c.y(), 1) << ", "
            << Fixed(c.z(), 1) << ") mm\n";
  // The room's depth for the runtime's depth-scale check (calib/depth_reference.h).
  GPOS_ASSIGN_OR_RETURN(std::vector<cv::Mat> depths, RecordingDepths(a.views, a.frames));
  if (depths.size() >= 2) {
    auto ref = calib::BuildDepthReference(depths);
    if (ref.ok()) {
      std::cout << "depth reference: " << ref->static_cells() << " room cells of " << ref->cols * ref->rows
                << " stayed put across " << depths.size() << " views (the depth-scale check at run time)\n";
      cal.depth_reference = std::move(*ref);
    } else {
      std::cout << "warning: no depth reference (" << ref.status().message()
                << "): gpos run cannot verify the depth scale with this file, and nothing will move\n";
    }
  } else {
    std::cout << "warning: no depth reference (the views need depth, at least 2 of them): gpos run cannot verify "
                 "the depth scale with this file, and nothing will move\n";
  }
  Status accepted = calib::CheckAccepted(cal, a.max_residual_mm);
  if (!accepted.ok()) return accepted.WithContext("calibrate: not written");
  GPOS_RETURN_IF_ERROR(calib::SaveCalibration(a.out, cal));
  GPOS_ASSIGN_OR_RETURN(calib::Calibration back, calib::LoadCalibration(a.out));  // read back: checksum
  std::cout << "wrote " << a.out << " (accepted: residual " << Fixed(back.residual_mm) << " mm <= "
            << a.max_residual_mm << " mm, SAFETY 9; sha256 " << CalibrationToJson(back)["sha256"].get<std::string>().substr(0, 16)
            << "...)\n";
  return OkStatus();
}

Status RunCheck(const CalibrateArgs& a) {
  if (a.calib.empty()) return InvalidArgumentError("calibrate --check: --calib FILE is required");
  if (a.views.empty()) return InvalidArgumentError("calibrate --check: --views DIR (a recording of the board) is required");
  GPOS_ASSIGN_OR_RETURN(calib::Calibration cal, calib::LoadCalibration(a.calib));
  GPOS_RETURN_IF_ERROR(calib::CheckAccepted(cal, a.max_residual_mm).WithContext(a.calib));
  std::cout << "calibration " << a.calib << ": " << cal.date << ", " << cal.views << " views, residual "
            << Fixed(cal.residual_mm) << " mm (checksum ok, accepted)\n"
            << "board: " << a.board.Describe() << "\n";
  PinholeCamera rec_camera;
  // Detection with the stored intrinsics (refused when the frame size differs from them).
  GPOS_ASSIGN_OR_RETURN(std::vector<calib::BoardView> views,
                        calib::DetectViewsInRecording(a.views, a.board, {a.frame}, &rec_camera, &cal.camera));
  const calib::BoardView& v = views[0];
  std::cout << "  " << v.source << ": table " << v.table.position_mm << " / " << v.table.height_mm << " mm, "
            << v.markers << " markers, " << v.ids.size() << " corners\n";
  GPOS_ASSIGN_OR_RETURN(calib::CheckResult r, calib::CheckView(cal, a.board, v, a.max_mm));
  std::cout << "board seen vs where the calibration and the table put it: max " << Fixed(r.max_displacement_mm)
            << " mm, mean " << Fixed(r.mean_displacement_mm) << " mm over " << r.corners << " corners (shift "
            << Fixed(r.mean_shift_mm.x(), 2) << ", " << Fixed(r.mean_shift_mm.y(), 2) << ", "
            << Fixed(r.mean_shift_mm.z(), 2) << " mm, scanner frame); reprojection " << Fixed(r.reprojection_px)
            << " px RMS\n";
  std::string depth_fail;
  if (cal.depth_reference) {
    GPOS_ASSIGN_OR_RETURN(std::vector<cv::Mat> depths, RecordingDepths(a.views, {a.frame}));
    if (depths.empty()) {
      depth_fail = "the view has no depth";
    } else {
      const calib::DepthScaleEstimate e = calib::EstimateDepthScale(depths[0], *cal.depth_reference);
      std::cout << "depth scale against the room: " << (e.valid ? Fixed(e.scale, 4) : std::string("unverified")) << " ("
                << e.n_cells << " room cells, " << Fixed(100 * e.support, 0) << " % agree)\n";
      if (!e.ok) depth_fail = e.reason;
      // The camera's pose against the room (room_pose.h, what gpos run checks on every frame),
      // with the board's corners as the points at the table.
      std::vector<Vec3d> pts;
      const Isometry3d cam_from_board = cal.T_scanner_camera.inverse() * calib::T_scanner_board(a.board, v.table);
      for (int id = 0; id < a.board.corner_count(); ++id) pts.push_back(cam_from_board * a.board.Corner(id));
      const calib::CameraMotionEstimate m =
          calib::EstimateCameraMotion(depths[0], *cal.depth_reference, cal.camera, pts);
      if (m.valid)
        std::cout << "camera pose against the room: moved " << Fixed(m.displacement_mm) << " mm at the board ("
                  << Fixed(m.translation_mm) << " mm, " << Fixed(m.rotation_deg, 4) << " deg; " << m.n_inliers << " of "
                  << m.n_cells << " room cells, " << Fixed(m.rms_mm, 2) << " mm RMS)\n";
      else
        std::cout << "camera pose against the room: " << m.reason << "\n";
    }
  } else {
    std::cout << "depth scale: " << a.calib << " has no depth reference (re-run gpos calibrate)\n";
  }
  if (!r.passed)
    return FailedPreconditionError(
        "calibration check FAILED: the board is seen " + Fixed(r.max_displacement_mm) +
        " mm (max over the corners) from where " + a.calib + " and the table position put it, more than " +
        Fixed(a.max_mm, 1) + " mm: the camera (or the jig) has moved; do not position patients, recalibrate");
  if (!depth_fail.empty())
    return FailedPreconditionError("calibration check FAILED: " + depth_fail +
                                   ": the depth camera's scale has changed; do not position patients");
  std::cout << "check passed: within " << Fixed(a.max_mm, 1) << " mm at the table\n";
  return OkStatus();
}


// Rotation angle (degrees) and translation (mm) of a^-1 b.
std::pair<double, double> TransformError(const Isometry3d& a, const Isometry3d& b) {
  const Isometry3d d = a.inverse() * b;
  const double c = std::clamp((d.rotation().trace() - 1.0) * 0.5, -1.0, 1.0);
  return {std::acos(c) * 180.0 / M_PI, d.translation().norm() * 1000.0};
}

// gpos calibrate --table T --source S: take the views from the live table, then solve (or check).
Status RunLive(CalibrateArgs a) {
  LiveViewsOptions o;
  o.table = a.table;
  o.source = a.source;
  o.settle_s = a.settle_s;
  o.installer = a.installer;
  o.views_dir = a.views;
  o.overwrite = a.overwrite;
  o.board = a.board;
  if (!a.key_file.empty()) {
    GPOS_ASSIGN_OR_RETURN(o.mac_key, ReadKeyFile(a.key_file));
  }
  if (a.tables == "auto") {
    if (a.check) return InvalidArgumentError("calibrate --check --table: --tables auto is for calibrating (one view checks)");
    o.auto_tables = true;
  } else if (!a.tables.empty()) {
    GPOS_ASSIGN_OR_RETURN(o.tables, ParseTableStates(a.tables, "--tables"));
  }
  if (!a.check && o.tables.empty() && !o.auto_tables)
    return InvalidArgumentError("calibrate --table: --tables POSITION:HEIGHT,... (mm) is required: the table states "
                                "where the camera sees the whole board (at least --min-views of them)");
  if (!a.check && !o.auto_tables && static_cast<int>(o.tables.size()) < a.solve.min_views)
    return InvalidArgumentError("calibrate --table: --tables gives " + std::to_string(o.tables.size()) +
                                " table states, fewer than --min-views " + std::to_string(a.solve.min_views));
  if (a.check && o.tables.size() > 1)
    return InvalidArgumentError("calibrate --check --table: at most one table state in --tables (the check's view)");
  if (a.views.empty())
    return InvalidArgumentError("calibrate --table: --views DIR (where the views taken are written) is required");
  if (!a.check && a.out.empty()) return InvalidArgumentError("calibrate: --out FILE is required");
  if (a.check && a.calib.empty()) return InvalidArgumentError("calibrate --check: --calib FILE is required");
  o.audit_path = a.audit.empty() ? a.views + ".audit.jsonl" : a.audit;
  GPOS_ASSIGN_OR_RETURN(LiveViewsResult r, CaptureLiveViews(o));
  std::cout << r.moves << " calibration moves, " << Fixed(r.motion_s, 1) << " s of table motion\n";
  a.frames.clear();
  a.frame = 0;
  Status s = a.check ? RunCheck(a) : RunCalibrate(a);
  if (s.ok() && !a.check && r.twin_truth) {
    GPOS_ASSIGN_OR_RETURN(calib::Calibration cal, calib::LoadCalibration(a.out));
    const auto [deg, mm] = TransformError(*r.twin_truth, cal.T_scanner_camera);
    std::cout << "against the twin's true camera: " << Fixed(mm) << " mm, " << Fixed(deg, 4) << " deg\n";
  }
  return s;
}

}  // namespace

void AddCalibrateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand(
      "calibrate", "Camera-to-scanner calibration from a ChArUco board on the table (and --check it)");
  static CalibrateArgs a;
  static std::string frames_csv;
  cmd->add_option("--views", a.views, "recording of the board at several table positions (per-frame table state)");
  cmd->add_option("--out", a.out, "calibration file to write (JSON with sha256)");
  cmd->add_flag("--check", a.check, "verify --calib against one view of --views instead of calibrating");
  cmd->add_option("--calib", a.calib, "--check: the stored calibration file");
  cmd->add_option("--frame", a.frame, "--check: the frame (0-based index) of --views to check with")->capture_default_str();
  cmd->add_option("--frames", frames_csv, "calibrate: only these frames, e.g. 0,2,5 (default: all)");
  cmd->add_option("--camera", a.camera_file,
                  "intrinsics JSON (a camera object, or a file with one under \"camera\"); default: the recording's");
  auto* board_file = cmd->add_option("--board", a.board_file, "board + jig JSON (keys as the options below)");
  auto* sx = cmd->add_option("--squares-x", a.board.squares_x, "board squares along the table")->capture_default_str();
  auto* sy = cmd->add_option("--squares-y", a.board.squares_y, "board squares across the table")->capture_default_str();
  auto* sq = cmd->add_option("--square-mm", a.board.square_mm, "chessboard square side, mm")->capture_default_str();
  auto* mk = cmd->add_option("--marker-mm", a.board.marker_mm, "ArUco marker side, mm")->capture_default_str();
  auto* dc = cmd->add_option("--dictionary", a.board.dictionary, "ArUco dictionary")->capture_default_str();
  auto* gap = cmd->add_option("--jig-gap-mm", a.board.jig_head_gap_mm, "table head end -> board edge, mm")
                  ->capture_default_str();
  auto* lat = cmd->add_option("--jig-lateral-mm", a.board.jig_lateral_mm, "board centre line offset along x, mm")
                  ->capture_default_str();
  auto* th = cmd->add_option("--thickness-mm", a.board.thickness_mm, "board face above the table top, mm")
                 ->capture_default_str();
  cmd->add_option("--ransac-px", a.solve.ransac_px, "RANSAC inlier threshold, px")->capture_default_str();
  cmd->add_option("--inlier-px", a.solve.inlier_px, "final inlier threshold, px")->capture_default_str();
  cmd->add_option("--min-views", a.solve.min_views, "views needed")->capture_default_str();
  cmd->add_option("--min-corners-per-view", a.solve.min_corners_per_view, "corners for a view to count")
      ->capture_default_str();
  cmd->add_option("--max-residual-mm", a.max_residual_mm, "acceptance (SAFETY 9): residual RMS at most, mm")
      ->capture_default_str();
  cmd->add_option("--max-mm", a.max_mm, "--check: largest board displacement at the table, mm")->capture_default_str();
  cmd->add_option("--table", a.table,
                  "take the views from a live table instead: modbus://HOST:PORT, or sim (a simulated table that the "
                  "twin's --source sim:calibration sees); the table is moved through the motion gate");
  cmd->add_option("--source", a.source,
                  "--table: the camera (a frame source, see gpos run --help), or the twin's board: "
                  "sim:calibration[?seed=S][&camera_shift_mm=X,Y,Z][&resolution=WxH]");
  cmd->add_option("--tables", a.tables,
                  "--table: where to take the views, POSITION:HEIGHT mm, comma separated (-450:-325,-1000:-600,...), "
                  "or auto (8 states over the travel the table reports; views without the board are skipped); "
                  "--check: at most one (default: where the table is)");
  cmd->add_option("--settle-s", a.settle_s, "--table: standstill before each view, s")->capture_default_str();
  cmd->add_option("--installer", a.installer, "--table: who moves the table (audit log, gate)")->capture_default_str();
  cmd->add_option("--key-file", a.key_file, "--table: the table's command MAC key (default: table-sim's development key)");
  cmd->add_option("--audit", a.audit, "--table: the audit log to append to (default: VIEWS.audit.jsonl)");
  cmd->add_flag("--overwrite", a.overwrite, "--table: replace an existing --views recording");
  cmd->footer(
      "Examples:\n"
      "  gpos simulate calibration --seed 1 --positions 8 --out runs/calib_views\n"
      "  gpos calibrate --views runs/calib_views --out runs/calib.json\n"
      "  gpos simulate calibration --seed 1 --tables=-600:-300 --out runs/calib_check\n"
      "  gpos calibrate --check --calib runs/calib.json --views runs/calib_check\n"
      "  gpos simulate calibration --seed 1 --tables=-600:-300 --camera-shift-mm 3,0,0 --out runs/calib_moved\n"
      "  gpos calibrate --check --calib runs/calib.json --views runs/calib_moved     # fails: moved 3 mm\n"
      "  gpos calibrate --views DIR --out calib.json --board board.json --camera factory_intrinsics.json\n"
      "From a live table (the table moves to each --tables state; the views get the states it reports):\n"
      "  gpos calibrate --table sim --source \"sim:calibration?seed=1\" --views runs/calib_live --out runs/calib.json \\\n"
      "      --tables=-450:-325,-975:-575,-975:-125,-150:-500,-150:-175,-975:-450\n"
      "  gpos calibrate --table sim --source \"sim:calibration?seed=1\" --tables auto --views runs/calib_auto --out runs/calib.json\n"
      "  gpos calibrate --check --calib runs/calib.json --table sim --views runs/calib_live_check \\\n"
      "      --source \"sim:calibration?seed=1&camera_shift_mm=3,0,0\" --tables=-600:-300          # fails: moved 3 mm\n"
      "  gpos calibrate --table modbus://10.0.0.5:502 --key-file table.key --source openni2: --views DIR --out calib.json \\\n"
      "      --tables=-450:-325,-975:-575,-150:-500,-150:-175\n"
      "The board lies face up in its jig (docs/calibration.md): x along the table away from the bore,\n"
      "its first edge --jig-gap-mm from the table's head end, centred across the table.");
  cmd->callback([sx, sy, sq, mk, dc, gap, lat, th, board_file] {
    (void)board_file;
    if (!a.board_file.empty()) {
      // The file, then any board option given on the command line on top of it.
      calib::BoardSpec cli = a.board;
      auto b = calib::LoadBoardFile(a.board_file);
      if (!b.ok()) return Fail(b.status());
      a.board = *b;
      if (sx->count()) a.board.squares_x = cli.squares_x;
      if (sy->count()) a.board.squares_y = cli.squares_y;
      if (sq->count()) a.board.square_mm = cli.square_mm;
      if (mk->count()) a.board.marker_mm = cli.marker_mm;
      if (dc->count()) a.board.dictionary = cli.dictionary;
      if (gap->count()) a.board.jig_head_gap_mm = cli.jig_head_gap_mm;
      if (lat->count()) a.board.jig_lateral_mm = cli.jig_lateral_mm;
      if (th->count()) a.board.thickness_mm = cli.thickness_mm;
    }
    a.frames.clear();
    if (!frames_csv.empty()) {
      std::stringstream ss(frames_csv);
      std::string item;
      while (std::getline(ss, item, ',')) {
        try {
          size_t used = 0;
          const long v = std::stol(item, &used);
          if (used != item.size() || v < 0) throw std::invalid_argument(item);
          a.frames.push_back(static_cast<size_t>(v));
        } catch (...) {
          return Fail(InvalidArgumentError("--frames: '" + item + "' is not a frame index (0-based)"));
        }
      }
    }
    if (a.table.empty() && (!a.source.empty() || !a.tables.empty() || !a.key_file.empty() || !a.audit.empty()))
      return Fail(InvalidArgumentError(
          "calibrate: --source, --tables, --key-file and --audit take the views from a live table: give --table too"));
    Status s = !a.table.empty() ? RunLive(a) : a.check ? RunCheck(a) : RunCalibrate(a);
    if (!s.ok()) return Fail(s);
  });
}

}  // namespace gpos::cli
