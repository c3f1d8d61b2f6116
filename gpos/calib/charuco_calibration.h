// gpos/calib/charuco_calibration.h: solving T_scanner_camera from views of a ChArUco board lying on
// the patient table at several known table positions (docs/calibration.md), and checking a stored
// calibration against one new view.
//
// Frames (gpos/core/geometry.h; scanner frame metres in memory):
//   board frame  OpenCV's ChArUco object frame: origin at the board's first outer corner (the top-left
//                of the printed image), x along the squares_x direction (image columns), y along
//                squares_y (image rows), z = x × y pointing INTO the board; the printed face is z = 0
//                and faces -z. Chessboard corner id k sits at ((k % (sx-1) + 1) s, (k / (sx-1) + 1) s, 0).
//   table frame  origin on the table top's centre line at its head end, i.e. scanner
//                (0, height_mm, position_mm) for the TableState the table reports (position_mm =
//                scanner z of the table-top's head end, height_mm = scanner y of the table-top
//                surface: gpos/control/motion_gate.h, gpos/core/hand.h TableState); axes parallel to
//                the scanner's. The table moves rigidly: T_scanner_table = translation(0, h, p).
//   jig          the board lies face up on the table top in a fixed jig: its x axis along scanner -z
//                (away from the bore), its y axis along scanner +x, its face thickness_mm above the
//                table top; its first edge (the board origin) jig_head_gap_mm from the head end,
//                centred across the table (plus jig_lateral_mm along x). So
//                T_table_board = [x_b = -z, y_b = +x, z_b = -y | (-H/2 + lateral, thickness, -gap)]
//                with H = squares_y * square_mm the board's extent across the table.
//
// The solve: every detected corner k of view v has a known scanner point
//   P_kv = T_scanner_table(table_v) * T_table_board * C_k
// and a measured pixel; one robust PnP over all corners of all views (cv::solvePnPRansac, then
// Levenberg-Marquardt on the inliers, re-selected once) gives T_camera_scanner, inverted to
// T_scanner_camera. residual_px = RMS reprojection error of the inliers; residual_mm = RMS distance
// from each inlier's 3D point to where its pixel's ray meets that view's board plane.
//
//   BoardSpec board;                                          // 6 x 4 squares of 110 mm, jig at 700 mm
//   std::vector<BoardView> views;  // one per table position: DetectBoard(board, frame.color, camera)
//   GPOS_ASSIGN_OR_RETURN(SolveResult r, SolveTScannerCamera(board, camera, views));
//   Calibration cal = MakeCalibration(board, camera, views, r);   // then SaveCalibration
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gpos/calib/calibration_file.h"
#include "gpos/core/geometry.h"
#include "gpos/core/hand.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::calib {

struct BoardSpec {
  int squares_x = 6;         // squares along the board's x (along the table, scanner -z)
  int squares_y = 4;         // squares along the board's y (across the table, scanner +x)
  double square_mm = 110.0;  // chessboard square side
  double marker_mm = 70.0;   // ArUco marker side (< square_mm)
  std::string dictionary = "DICT_4X4_50";  // OpenCV predefined dictionary name
  // Jig (see the header comment).
  double jig_head_gap_mm = 700.0;  // table head end -> board origin edge, along scanner -z
  double jig_lateral_mm = 0.0;     // board centre line -> table centre line, along scanner x
  double thickness_mm = 3.0;       // printed face above the table-top surface

  Status Validate() const;
  int corner_count() const { return (squares_x - 1) * (squares_y - 1); }
  double width_mm() const { return squares_x * square_mm; }   // board x extent
  double height_mm() const { return squares_y * square_mm; }  // board y extent
  // Chessboard corner `id` in the board frame, metres.
  Vec3d Corner(int id) const;
  Isometry3d T_table_board() const;  // metres
  // "charuco 6x4 squares 110 mm, markers 85 mm, DICT_4X4_50, jig gap 700 mm lateral 0 mm thickness 3 mm"
  std::string Describe() const;
};

Json BoardToJson(const BoardSpec& b);
// Every key optional (defaults above); unknown keys, wrong types and non-finite numbers are errors
// naming `what`.
StatusOr<BoardSpec> BoardFromJson(const Json& j, const std::string& what);
StatusOr<BoardSpec> LoadBoardFile(const std::string& path);

// The table frame in the scanner frame for a table state (metres).
Isometry3d T_scanner_table(const TableState& t);
Isometry3d T_scanner_board(const BoardSpec& b, const TableState& t);

// The printable board, 8-bit grey, px_per_mm pixels per millimetre, no margin. Pixel (c, r) covers
// board points x in [c, c + 1) / px_per_mm mm, y in [r, r + 1) / px_per_mm mm (its top-left corner
// is the board origin).
StatusOr<cv::Mat> DrawBoard(const BoardSpec& b, double px_per_mm);

// One view: the chessboard corners found, and the table state at capture time.
struct BoardView {
  TableState table;
  std::vector<int> ids;          // chessboard corner ids
  std::vector<Vec2d> pixels;     // their pixel positions (OpenCV convention: pixel centres at integers)
  int markers = 0;               // ArUco markers found
  std::string source;            // "frame 3 of runs/calib_views" (for messages)
};

// Finds the board's markers and chessboard corners in a colour (CV_8UC3 BGR) or grey image, with
// sub-pixel refinement. A view without the board gives zero corners (not an error); a bad image
// or board spec is InvalidArgument.
StatusOr<BoardView> DetectBoard(const BoardSpec& b, const cv::Mat& image, const PinholeCamera& camera);

struct SolveOptions {
  int min_views = 3;             // views with >= min_corners_per_view corners needed
  int min_corners_per_view = 6;  // views with fewer corners are skipped (reported)
  int min_corners = 24;          // inlier corners needed in total
  double ransac_px = 4.0;        // RANSAC inlier threshold
  double inlier_px = 2.0;        // final inlier threshold after refinement
  int ransac_iterations = 500;
};

struct SolveResult {
  Isometry3d T_scanner_camera = Isometry3d::Identity();
  double residual_px = 0;   // RMS over the inliers
  double residual_mm = 0;   // RMS over the inliers
  int views_used = 0;
  int corners_total = 0;    // corners of the views used
  int inliers = 0;
  std::vector<int> used_views;           // indices into the input
  std::vector<int> view_inliers;         // per used view
  std::vector<std::vector<bool>> inlier; // per used view, per corner
  std::vector<std::string> skipped;      // "frame 7 of DIR: 3 corners (< 6)"
};

// The robust solve (see the header comment). Refuses (InvalidArgument / FailedPrecondition, with
// the numbers) with fewer than min_views usable views, when all usable views share one table
// position and height (degenerate: every view is the same), with too few inliers, or when the
// solve fails.
StatusOr<SolveResult> SolveTScannerCamera(const BoardSpec& b, const PinholeCamera& camera,
                                          const std::vector<BoardView>& views, const SolveOptions& o = {});

// The calibration record of a solve (date now; extra: table states, per-view corners/inliers,
// the board as JSON, the options).
Calibration MakeCalibration(const BoardSpec& b, const PinholeCamera& camera, const std::vector<BoardView>& views,
                            const SolveResult& r, const SolveOptions& o = {});

// --check: the board's pose in ONE view with the stored intrinsics, mapped through the stored
// T_scanner_camera, against where the table state says the board is.
struct CheckResult {
  double max_displacement_mm = 0;   // max over the detected corners
  double mean_displacement_mm = 0;
  Vec3d mean_shift_mm = Vec3d::Zero();  // measured - expected, scanner frame, mean over corners
  double reprojection_px = 0;       // RMS of detected vs expected corners projected with the calibration
  int corners = 0;
  bool passed = false;              // max_displacement_mm <= limit
  double limit_mm = 2.0;
};
inline constexpr double kMaxCheckDisplacementMm = 2.0;
// InvalidArgument when the view has too few corners (< min_corners) to solve the board pose.
StatusOr<CheckResult> CheckView(const Calibration& cal, const BoardSpec& b, const BoardView& view,
                                double limit_mm = kMaxCheckDisplacementMm, int min_corners = 8);

}  // namespace gpos::calib

namespace gpos::calib {

// The views of a recording (io/recording.h): detects the board in every frame (or only in
// `frames`, 0-based indices, when not empty). Each frame must carry its table state (the per-frame
// index's "table"); a frame without one is InvalidArgument naming the frame. `camera` receives the
// recording's intrinsics; detection uses `intrinsics` when given (e.g. --camera), else those.
StatusOr<std::vector<BoardView>> DetectViewsInRecording(const std::string& dir, const BoardSpec& b,
                                                        const std::vector<size_t>& frames,
                                                        PinholeCamera* camera,
                                                        const PinholeCamera* intrinsics = nullptr);

}  // namespace gpos::calib
