// gpos/sim/scenario.h: scripted scan-room scenarios over time, with what each one expects.
//
// A scenario samples one scene from its seed (room, people, camera), then animates hands along a
// timeline of keys (rest -> approach -> hold -> withdraw), with pose blending between gestures
// and a small physiological tremor. Frames come at 30 FPS on a monotonic clock.
//
//   GPOS_ASSIGN_OR_RETURN(auto player, ScenarioPlayer::Create("ok_hold", /*seed=*/3, DomainOptions{}));
//   for (int i = 0; i < player.frame_count(); ++i) {
//     SimFrame f = player.Render(i, player.initial_table(), /*threads=*/1);
//   }
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "gpos/sim/twin.h"

namespace gpos::sim {

struct ScenarioInfo {
  std::string name;
  std::string description;
  int expected_motions = 0;         // how many table motions a correct system makes
  std::string expected_outcome;     // "move" | "cancel" | "none" | "refuse"
  bool patient_originated = false;  // the only OK in view is the patient's
};

// Every scenario, in a fixed order.
const std::vector<ScenarioInfo>& ScenarioCatalog();
StatusOr<ScenarioInfo> FindScenario(const std::string& name);

// One animated hand: keys of (time, gesture, wrist) with linear blending between keys.
struct HandKey {
  double t_s = 0;
  Gesture gesture = Gesture::kRelaxed;
  std::optional<Isometry3d> wrist;  // nullopt = the body's resting pose
};
struct HandTrack {
  int person = 0;  // -1 patient, else technician index
  int side = 1;    // 0 left, 1 right
  std::vector<HandKey> keys;
  double tremor_mm = 1.5;
};

// Variations of a scenario that do not change its sampled scene (same seed, same room, people and
// hand poses).
struct ScenarioOptions {
  // The confirming technician's OK hold in seconds (0: the scenario's own, e.g. 4.0 s for ok_hold).
  // Only for the scenarios with a technician OK or almost-OK hold (ok_hold, ok_short, dark_room, almost_ok,
  // two_technicians, two_ok, partial_occlusion, bore_reach); hold-to-run (SAFETY 14) needs the hand to stay
  // through the whole table motion.
  double hold_s = 0;
  // The camera knocked: from camera_motion_at_s on, frames are rendered with world_from_camera' =
  // camera_motion * world_from_camera (a scanner-frame displacement, as PanelViewsOptions). The
  // base spec, the room's reference views and the source's T_scanner_from_camera keep the camera
  // where it was calibrated: the calibration is now stale (calib/room_pose.h must notice).
  Isometry3d camera_motion = Isometry3d::Identity();
  double camera_motion_at_s = 0;
};

class ScenarioPlayer {
 public:
  static StatusOr<ScenarioPlayer> Create(const std::string& name, uint64_t seed, const DomainOptions& domain,
                                         const ScenarioOptions& options = {});

  const ScenarioInfo& info() const { return info_; }
  double fps() const { return fps_; }
  double duration_s() const { return duration_s_; }
  int frame_count() const { return static_cast<int>(duration_s_ * fps_); }
  Timestamp TimeOf(int frame) const { return Timestamp::FromSeconds(frame / fps_); }
  uint64_t seed() const { return seed_; }
  const SceneSpec& base_spec() const { return base_; }
  TableState initial_table() const { return base_.room.table; }
  // When the confirming hand's OK hold starts and ends (seconds), if the scenario has one.
  std::optional<std::pair<double, double>> ok_hold_s() const { return ok_hold_; }
  // The truth target: the confirming hand's ring centre during its hold (scanner mm, at the
  // initial table position).
  std::optional<Vec3d> target_scanner_mm() const { return target_mm_; }

  // The scene at time t with the table at `table` (people and hands stay where they are in the
  // room; the patient, coil and table top move with the table).
  SceneSpec SpecAt(double t_s, const TableState& table) const;
  SimFrame Render(int frame, const TableState& table, int threads = 1) const;
  Json Describe() const;

 private:
  ScenarioInfo info_;
  uint64_t seed_ = 0;
  double fps_ = 30.0;
  double duration_s_ = 0;
  SceneSpec base_;
  std::vector<HandTrack> tracks_;
  // Rest wrist poses of every animated hand (from the body model with no target).
  std::vector<Isometry3d> rest_;
  std::optional<std::pair<double, double>> ok_hold_;
  std::optional<Vec3d> target_mm_;
  ScenarioOptions options_;
};

// A seed whose scene cannot play the scenario (e.g. photo_ok when the sampled OK hand is out of
// the camera's view), and why.
struct SkippedSeed {
  uint64_t seed = 0;
  std::string reason;
};

// ScenarioPlayer::Create, but a seed whose scene cannot play the scenario (Create's
// FailedPrecondition) is recorded in `skipped` and the next candidate tried: seed + k * seed_stride,
// k = 1 .. max_tries - 1. Any other error (unknown name, bad option) is returned at once; so is the
// last FailedPrecondition when every try failed. The player's seed is the one that played.
StatusOr<ScenarioPlayer> CreateFirstPlayable(const std::string& name, uint64_t seed, const DomainOptions& domain,
                                             const ScenarioOptions& options, int max_tries, uint64_t seed_stride,
                                             std::vector<SkippedSeed>* skipped);

}  // namespace gpos::sim
