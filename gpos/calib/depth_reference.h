// gpos/calib/depth_reference.h: the depth camera's scale checked against the static room
// (SAFETY.md rule 8 and the fault matrix's "2-5 % scale bias"; docs/calibration.md "Depth scale").
//
// Why: a depth camera whose scale drifts (temperature, a firmware change, a damaged lens) still
// gives smooth, plausible, valid depth, so no per-pixel check sees it; yet every target it yields is
// wrong along the ray by the same fraction (3 % at 2.5 m: 75 mm). What does see it is the room: the
// floor, the walls and the gantry do not move, so their depth is known once it has been measured
// with the camera healthy (at calibration), and a scale error multiplies all of it at once.
//
// The reference (built at calibration from the board views, which show the room with the table
// at several positions and heights): the depth image is cut into cells of cell_px x cell_px; a
// cell's depth in one view is the median of its valid pixels (at least half of them valid); a cell
// is STATIC when it has a depth in every view and the views agree within max(static_tol_mm,
// static_tol_rel x depth). Whatever moved between the views (the table, the board) is left out;
// everything kept is the room. Its reference depth is the median over the views (mm; 0 = not
// static). Needs >= 2 views, and views that differ (the table moved), else the table top would
// count as room.
//
// The check (every frame): for each static cell with a depth in this frame, the ratio r = depth /
// reference. A scale error k makes every room cell's r = k; people, carts and the table moving in
// front of the room make some cells nearer (r < 1, each by its own amount). So the scale is the
// MODE of the ratios: the densest window of width 2 x mode_halfwidth over the sorted ratios
// (two pointers), its median the estimate, its share of the cells the support. Robust to any
// occlusion that covers less of the room than the room cells that agree.
//   ok when n_cells >= min_cells, support >= min_support and |scale - 1| <= max_scale_error;
//   else a reason: "depth scale 1.030 against the room (2917 cells, 96 % agree): |error| 3.0 % >
//   1.0 %", "depth scale unverified: 41 room cells visible < 150", "depth scale unverified: only
//   9 % of 1710 room cells agree on a scale (< 25 %)".
// DepthScaleMonitor adds hysteresis on top, as the camera health monitor does for the camera:
// unhealthy until `verify_frames` good checks in a row (start-up, "depth scale not yet verified"),
// unhealthy after `fault_frames` bad checks in a row, healthy again after `verify_frames` good ones.
//
// Inputs: CV_16UC1 depth in mm (0 = none) of the reference's size. Outputs: values, never
// exceptions; bad options or images give an error Status (Build) or an invalid estimate (Check).
//
//   GPOS_ASSIGN_OR_RETURN(DepthReference ref, BuildDepthReference(view_depths, {}));
//   cal.depth_reference = ref;                         // stored in the calibration file
//   DepthScaleMonitor mon(*cal.depth_reference, {});
//   DepthScaleVerdict v = mon.OnFrame(frame.depth);    // v.healthy, v.reason, v.estimate.scale
#pragma once

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gpos/calib/check_hysteresis.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::calib {

struct DepthReferenceOptions {
  int cell_px = 8;               // cell side, px; in [2, 64]
  // A cell's depth from every sample_step-th pixel in x and y (2: 16 of 64), here and in every
  // check against this reference (the same pixels: a depth gradient inside a cell cannot bias the
  // ratio). In [1, cell_px].
  int sample_step = 2;
  double min_valid_fraction = 0.5;  // a cell's depth needs this share of its pixels valid
  double static_tol_mm = 8.0;    // views agree within max(static_tol_mm, static_tol_rel x depth)
  double static_tol_rel = 0.004;
  Status Validate() const;
};

struct DepthReference {
  int width_px = 0, height_px = 0;  // the depth images it was built from
  int cell_px = 8;
  int sample_step = 2;              // DepthReferenceOptions::sample_step, used by every check
  int cols = 0, rows = 0;           // ceil(width / cell), ceil(height / cell)
  int views = 0;                    // views it was built from
  std::vector<uint16_t> mm;         // rows x cols, row-major; 0 = not a room (static) cell
  int static_cells() const;
  // {"width_px", "height_px", "cell_px", "sample_step", "cols", "rows", "views", "static_cells",
  //  "mm_rows": ["2481 2483 0 ...", ...]} (one string of cols integers per row of cells).
  Json ToJson() const;
};
// Parses ToJson()'s form; every error names `what` and the key.
StatusOr<DepthReference> DepthReferenceFromJson(const Json& j, const std::string& what);

// The reference from views of the room (CV_16UC1 mm, all the same size; >= 2). InvalidArgument on
// bad options, fewer than 2 views, wrong types or sizes; FailedPrecondition when no cell is static.
StatusOr<DepthReference> BuildDepthReference(const std::vector<cv::Mat>& depth_views,
                                             const DepthReferenceOptions& o = {});

// The depth (mm) of cell (cx, cy) of `depth_mm` as the reference reads its cells (the median of
// every sample_step-th pixel, 0 when fewer than min_valid_fraction are valid). `buf` is scratch;
// the image must be CV_16UC1 of the reference's size (not checked here).
uint16_t RoomCellDepth(const cv::Mat& depth_mm, const DepthReference& ref, int cx, int cy, double min_valid_fraction,
                       std::vector<uint16_t>& buf);

struct DepthScaleOptions {
  double min_valid_fraction = 0.5;  // a cell's depth in the frame needs this share of valid pixels
  int min_cells = 150;              // room cells with a depth in the frame
  double mode_halfwidth = 0.003;    // the mode's window: ratios within +-0.3 % of its centre
  double min_support = 0.25;        // share of the room cells in the mode's window
  double max_scale_error = 0.01;    // |scale - 1| allowed (1 %: the fault matrix's 2 % is caught)
  int fault_frames = 3;             // bad checks in a row that make the monitor unhealthy
  int verify_frames = 3;            // good checks in a row that make it healthy (start-up included)
  Status Validate() const;
};

struct DepthScaleEstimate {
  bool valid = false;    // enough cells and support for a scale
  bool ok = false;       // valid and within max_scale_error
  double scale = 0;      // the mode of depth / reference (1 = right)
  double support = 0;    // share of the cells in the mode's window
  int n_cells = 0;       // room cells with a depth in this frame
  std::string reason;    // "" when ok
  Json ToJson() const;
};

// One frame against the reference. Never throws; a wrong image gives valid = false with a reason.
DepthScaleEstimate EstimateDepthScale(const cv::Mat& depth_mm, const DepthReference& ref,
                                      const DepthScaleOptions& o = {});

struct DepthScaleVerdict {
  bool healthy = false;
  std::string reason;           // "" when healthy
  DepthScaleEstimate estimate;  // this frame's
};

class DepthScaleMonitor {
 public:
  // Invalid options are an error of Create; the reference must have static cells.
  static StatusOr<DepthScaleMonitor> Create(DepthReference ref, const DepthScaleOptions& o = {});
  DepthScaleVerdict OnFrame(const cv::Mat& depth_mm);
  const DepthScaleVerdict& last() const { return last_; }
  const DepthReference& reference() const { return ref_; }

 private:
  DepthScaleMonitor(DepthReference ref, const DepthScaleOptions& o)
      : ref_(std::move(ref)), o_(o), check_(o.verify_frames, o.fault_frames) {}
  DepthReference ref_;
  DepthScaleOptions o_;
  CheckHysteresis check_;
  DepthScaleVerdict last_;
};

}  // namespace gpos::calib
