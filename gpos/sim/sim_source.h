// gpos/sim/sim_source.h: the digital twin as a live frame source, "sim:SCENARIO[?seed=S][&hold=H]"
// (hold: the confirming technician's OK lasts H s instead of the scenario's own, e.g. to keep the
// hold-to-run enable through a whole table motion; see ScenarioOptions)
// [&camera_shift_mm=X,Y,Z[&camera_shift_at=S]] (the camera knocked by X,Y,Z mm, scanner frame, from
// S s on (default 0): frames show the moved camera while T_scanner_from_camera and the room's
// reference views keep the calibrated one — a stale calibration, for calib/room_pose.h).
//
// Each Next() renders the scenario's next frame (30 FPS timeline) with its ground truth. The
// table position used for rendering can be changed between frames (SetTable), so a closed loop
// with the simulated table moves the patient and coil in the picture.
//   RegisterSimFrameSource();   // once, at program start: adds the "sim" scheme to io
//   auto src = io::OpenFrameSource("sim:ok_hold?seed=3");
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "gpos/io/frame_source.h"
#include "gpos/sim/scenario.h"

namespace gpos::sim {

class SimFrameSource : public io::FrameSource {
 public:
  // rest: "NAME", "NAME?seed=S", "NAME?seed=S&hold=H".
  static StatusOr<std::unique_ptr<SimFrameSource>> Open(const std::string& rest, int threads = 1);
  StatusOr<std::optional<Frame>> Next() override;
  const PinholeCamera& camera() const override { return player_->base_spec().room.camera; }
  std::optional<Isometry3d> T_scanner_from_camera() const override {
    return player_->base_spec().room.T_scanner_from_camera;
  }
  std::string description() const override;
  bool has_depth() const override { return true; }
  std::optional<int64_t> frame_count() const override { return player_->frame_count(); }
  bool has_truth() const override { return true; }
  std::optional<Json> TruthForLastFrame() const override { return last_truth_; }

  void SetTable(const TableState& t) { table_ = t; }
  // The installer's views of this scenario's room for the depth-scale reference
  // (calib/depth_reference.h), as `gpos calibrate` takes them: the room with nobody in it and an
  // empty table at `n` table states (the scenario's first, then alternately 500 mm further out and
  // 150 mm higher / lower; within the travel), through the same depth sensor model, with sensor noise
  // of their own. CV_16UC1 mm, one per state.
  std::vector<cv::Mat> RenderRoomDepthViews(int n = 3) const;
  const ScenarioPlayer& player() const { return *player_; }

 private:
  std::unique_ptr<ScenarioPlayer> player_;
  std::string name_;
  uint64_t seed_ = 0;
  double hold_s_ = 0;
  std::string extra_;  // the camera shift options, for description()
  int next_ = 0;
  int threads_ = 1;
  TableState table_;
  std::optional<Json> last_truth_;
};

// Registers the "sim" scheme with io::OpenFrameSource (idempotent).
void RegisterSimFrameSource();

}  // namespace gpos::sim
