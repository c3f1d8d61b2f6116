// gpos/sim/calibration_views.h: digital-twin views of a printed panel (the calibration board) lying
// on the table top at several table positions and heights, written as a recording
// (`gpos simulate calibration`, docs/calibration.md). The twin knows nothing of calibration maths:
// it renders the panel it is given (sim::TablePanel, twin.h) on an empty table.
//
//   PanelViewsOptions o;  o.seed = 1;  o.positions = 6;
//   GPOS_ASSIGN_OR_RETURN(PanelViews plan, PlanPanelViews(panel, o));        // room + table states
//   GPOS_RETURN_IF_ERROR(WritePanelRecording("runs/calib_views", panel, o, /*overwrite=*/true));
//
// The recording (io/recording.h): colour, depth, the table state of every frame in the index, the
// TRUE camera intrinsics and T_scanner_from_camera (after camera_motion), and truth.jsonl with the
// frame truth plus "T_scanner_camera_true" and "T_scanner_panel" (4x4, mm).
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gpos/core/status.h"
#include "gpos/core/time.h"
#include "gpos/io/frame_source.h"
#include "gpos/sim/twin.h"

namespace gpos::sim {

// A texture from a printed image (CV_8UC1 grey or CV_8UC3 BGR, sRGB-encoded), spanning
// extent_x_m x extent_y_m: printed ink and paper reflect `black` .. `white` (linear albedo), the
// image is blurred by a Gaussian of blur_sigma_texels first (pre-filtering, so that the one ray per
// pixel of the renderer does not alias fine print). InvalidArgument on an empty image or bad extent.
StatusOr<std::shared_ptr<const ImageTexture>> MakePanelTexture(const cv::Mat& image, double extent_x_m,
                                                               double extent_y_m, double blur_sigma_texels = 0.0,
                                                               float black = 0.03f, float white = 0.80f);

struct PanelViewsOptions {
  uint64_t seed = 1;      // the room (camera pose, intrinsics, lights, sensor) and the positions
  int positions = 6;      // table states (views), 1..200
  int width_px = 640, height_px = 480;
  double camera_height_m = 0.0;  // 0 = random in [2.0, 3.0] (as SampleScene)
  // The table's travel (gpos/control/table_model.h defaults): position = scanner z of the head end.
  double position_min_mm = -1000, position_max_mm = 2000;
  double height_min_mm = -600, height_max_mm = -100;
  double margin_px = 24;  // the whole panel projects at least this far inside the image
  // Applied to the sampled camera pose (world_from_camera' = camera_motion * world_from_camera,
  // a scanner-frame displacement): "the camera was knocked by 3 mm". The table states are chosen
  // with the unmoved camera, so the same seed gives the same states with or without it.
  Isometry3d camera_motion = Isometry3d::Identity();
  // When not empty: render exactly these table states (positions is ignored; no view check).
  std::vector<TableState> tables;
  uint64_t sensor_key = 1000;  // sensor noise of view i: Rng(seed).Fork(sensor_key + i)
  int threads = 1;
};

struct PanelViews {
  SceneSpec spec;                 // the room, the panel on the empty table (table = tables[0])
  std::vector<TableState> tables;  // one per view
};

// Samples the room (normal light, no people, empty table) and chooses the table states: on a 25 mm
// grid over the travel, those where the whole panel is in view (margin_px) and outside the bore,
// then `positions` of them spread as far apart as possible (farthest-point order in position and
// height). FailedPrecondition when fewer fit.
StatusOr<PanelViews> PlanPanelViews(const TablePanel& panel, const PanelViewsOptions& o);

// The frames of the plan (the panel moved with the table), rendered with the sensor models.
StatusOr<std::vector<SimFrame>> RenderPanelViews(const TablePanel& panel, const PanelViewsOptions& o,
                                                 PanelViews* plan_out = nullptr);

// Renders the views and writes them as a recording in `dir`.
Status WritePanelRecording(const std::string& dir, const TablePanel& panel, const PanelViewsOptions& o,
                           bool overwrite, PanelViews* plan_out = nullptr);

// The twin's camera watching the panel on the table the way a live camera would: for calibrating
// from a live table (gpos calibrate --table sim --source sim:calibration, docs/calibration.md
// "From a live table"). The room, the camera (after camera_motion) and the sensor are
// PlanPanelViews(panel, o)'s; the table is wherever SetTable last put it (the simulated table's
// report), starting at the plan's first state. Frame i: id i, sensor noise
// Rng(seed).Fork(sensor_key + i), timestamp clock->Now() when a clock is given (the twin and the
// table share one virtual time), else i / 30 s. Truth per frame as in WritePanelRecording
// (T_scanner_camera_true, T_scanner_panel). Never ends.
class PanelFrameSource final : public io::FrameSource {
 public:
  static StatusOr<std::unique_ptr<PanelFrameSource>> Create(const TablePanel& panel, const PanelViewsOptions& o,
                                                            const Clock* clock = nullptr);
  StatusOr<std::optional<Frame>> Next() override;
  const PinholeCamera& camera() const override { return plan_.spec.room.camera; }
  std::optional<Isometry3d> T_scanner_from_camera() const override { return plan_.spec.room.T_scanner_from_camera; }
  std::string description() const override;
  bool has_depth() const override { return true; }
  bool has_truth() const override { return true; }
  std::optional<Json> TruthForLastFrame() const override { return last_truth_; }

  void SetTable(const TableState& t) { plan_.spec.room.table = t; }
  const TableState& table() const { return plan_.spec.room.table; }
  const PanelViews& plan() const { return plan_; }

 private:
  PanelFrameSource() = default;
  PanelViewsOptions options_;
  PanelViews plan_;
  const Clock* clock_ = nullptr;
  FrameId next_id_ = 0;
  std::optional<Json> last_truth_;
};

}  // namespace gpos::sim
