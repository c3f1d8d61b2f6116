// apps/gpos/calibrate_live.h: the board views of `gpos calibrate --table`, taken from a live table
// (docs/calibration.md "From a live table"): the table is moved to each --tables state through the
// motion gate (control/motion_gate.h StartCalibrationMove, the only sender of table commands), and
// at standstill one frame is captured with the table state the TABLE reports, read over its link;
// the frames are written as a recording (the same format as `gpos simulate calibration` and
// `gpos record`), which gpos calibrate then solves as it solves any recording of the board.
//
// Sources: any frame source (io/frame_source.h) with a real table ("modbus://HOST:PORT", steady
// clock, the gate ticked every 50 ms), or the twin's board, "sim:calibration[?seed=S]
// [&camera_shift_mm=X,Y,Z][&resolution=WxH]" (sim::PanelFrameSource), which draws the board where the
// table last reported itself: with "--table sim" (a simulated table in this process behind a real
// Modbus TCP server) the twin and the table share one virtual time, so a 10 s move costs no 10 s
// of waiting; with "modbus://" (e.g. a `gpos table-sim` in another terminal) it runs in real time.
// The twin renders only the captured frames.
//
// Safety (SAFETY.md; the gate's StartCalibrationMove): a calibration move waives, by name, the
// calibration, the models and the camera watch, nothing else: the audit log must be open, the
// table idle, at standstill, fault-free, without manual input and inside its travel (refused, never
// clamped), and every supervision rule and stop holds. The board lies on the table, so no patient
// does. Ctrl-C is the operator stop. Any stop or refusal ends the capture with an error: nothing
// is written, nothing moves again (no automatic resume).
//
// Inputs: LiveViewsOptions. Outputs: the recording in views_dir, an audit log (JSON lines, every
// gate event), LiveViewsResult. Failure modes: bad options (kInvalidArgument, naming the option),
// an unreachable table or source (kUnavailable), a refused move or a stop (the gate's message), a
// table that moved while a frame was taken (kFailedPrecondition).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "gpos/calib/charuco_calibration.h"
#include "gpos/core/geometry.h"
#include "gpos/core/status.h"
#include "gpos/sim/calibration_views.h"

namespace gpos::cli {

// The board as the twin prints it: the board image (calib::DrawBoard at texels_per_mm) as a panel
// texture pre-filtered by print_blur_mm, in its jig on the table.
StatusOr<sim::TablePanel> BoardPanel(const calib::BoardSpec& board, double texels_per_mm = 2.0,
                                     double print_blur_mm = 3.0);

// "-600:-300,-1000:-450" -> table states (POSITION:HEIGHT mm); a clear error naming `option`.
StatusOr<std::vector<TableState>> ParseTableStates(const std::string& list, const std::string& option);

struct LiveViewsOptions {
  std::string table;          // "sim" | "modbus://HOST:PORT"
  std::string source;         // a frame source, or the twin's "sim:calibration?seed=S..."
  std::string mac_key;        // the table's command MAC key (empty: the development key)
  std::vector<TableState> tables;  // where to take the views; empty: one view where the table is
  // Instead of `tables`: a grid over the travel the table reports (auto_positions positions x 2
  // heights, 25 mm inside every limit, in a serpentine order); views that do not show the board are
  // skipped by the solve (`--tables auto`).
  bool auto_tables = false;
  int auto_positions = 4;
  double settle_s = 0.5;      // standstill this long before a frame is taken
  std::string installer = "installer";  // who asked for the moves (the audit log, the gate)
  std::string audit_path;     // the audit log (appended)
  std::string views_dir;      // the recording to write
  bool overwrite = false;
  calib::BoardSpec board;     // the twin's board (sim:calibration)
  Status Validate() const;
};

struct LiveViewsResult {
  std::vector<TableState> reported;       // per view, as the table reported it at the capture
  int moves = 0;                          // calibration moves made
  double motion_s = 0;                    // table time spent moving (source clock)
  std::optional<Isometry3d> twin_truth;   // the twin's true T_scanner_camera (sim:calibration)
  std::string table_description, source_description;
};

StatusOr<LiveViewsResult> CaptureLiveViews(const LiveViewsOptions& o);

}  // namespace gpos::cli
