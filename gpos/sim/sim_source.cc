// gpos/sim/sim_source.cc
#include "gpos/sim/sim_source.h"

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <cstdlib>

#include "gpos/core/parse.h"
#include "gpos/sim/rng.h"
#include "gpos/sim/twin.h"

namespace gpos::sim {

StatusOr<std::unique_ptr<SimFrameSource>> SimFrameSource::Open(const std::string& rest, int threads) {
  GPOS_ASSIGN_OR_RETURN(io::SourceQuery q, io::ParseSourceQuery(rest, {"seed", "hold", "camera_shift_mm", "camera_shift_at"}));
  const std::string name = q.target;
  uint64_t seed = 0;
  if (auto it = q.options.find("seed"); it != q.options.end()) {
    const std::string& v = it->second;
    char* end = nullptr;
    seed = std::strtoull(v.c_str(), &end, 10);
    if (v.empty() || v[0] == '-' || end == v.c_str() || *end != 0)
      return InvalidArgumentError("sim:" + rest + ": seed must be a non-negative integer, got '" + v + "'");
  }
  ScenarioOptions so;
  GPOS_ASSIGN_OR_RETURN(so.hold_s, q.Number("hold", 0.0));
  if (so.hold_s < 0 || so.hold_s > 600)
    return InvalidArgumentError("sim:" + rest + ": hold must be in [0, 600] s (0: the scenario's own)");
  std::string shift_text;
  if (auto it = q.options.find("camera_shift_mm"); it != q.options.end()) {
    shift_text = it->second;
    const auto t = ParseFiniteTriple(shift_text);
    if (!t || std::fabs((*t)[0]) > 100 || std::fabs((*t)[1]) > 100 || std::fabs((*t)[2]) > 100)
      return InvalidArgumentError("sim:" + rest + ": camera_shift_mm must be X,Y,Z in mm (each within 100), got '" +
                                  shift_text + "'");
    so.camera_motion.translation() = Vec3d((*t)[0], (*t)[1], (*t)[2]) * 1e-3;
  }
  GPOS_ASSIGN_OR_RETURN(so.camera_motion_at_s, q.Number("camera_shift_at", 0.0));
  if (so.camera_motion_at_s < 0) return InvalidArgumentError("sim:" + rest + ": camera_shift_at must be >= 0 s");
  if (q.options.count("camera_shift_at") && shift_text.empty())
    return InvalidArgumentError("sim:" + rest + ": camera_shift_at needs camera_shift_mm");
  GPOS_ASSIGN_OR_RETURN(ScenarioPlayer player, ScenarioPlayer::Create(name, seed, DomainOptions{}, so));
  auto src = std::unique_ptr<SimFrameSource>(new SimFrameSource());
  src->player_ = std::make_unique<ScenarioPlayer>(std::move(player));
  src->name_ = name;
  src->seed_ = seed;
  src->hold_s_ = so.hold_s;
  if (!shift_text.empty()) {
    char at[48] = "";
    if (so.camera_motion_at_s > 0) std::snprintf(at, sizeof(at), "&camera_shift_at=%g", so.camera_motion_at_s);
    src->extra_ = "&camera_shift_mm=" + shift_text + at;
  }
  src->threads_ = threads;
  src->table_ = src->player_->initial_table();
  return src;
}

StatusOr<std::optional<Frame>> SimFrameSource::Next() {
  if (next_ >= player_->frame_count()) {
    last_truth_.reset();
    return std::optional<Frame>();
  }
  SimFrame f = player_->Render(next_++, table_, threads_);
  last_truth_ = f.truth.ToJson();
  return std::optional<Frame>(std::move(f.frame));
}

std::vector<cv::Mat> SimFrameSource::RenderRoomDepthViews(int n) const {
  SceneSpec s = player_->base_spec();
  s.room.empty_table = true;
  s.room.clutter.clear();
  s.room.panel.reset();
  s.technicians.clear();
  s.ok_technician = -1;
  const TableState t0 = player_->initial_table();
  Rng base(seed_ ^ 0x5eedf00dULL);
  std::vector<cv::Mat> out;
  for (int i = 0; i < n; ++i) {
    s.room.table = t0;
    s.room.table.position_mm = std::max(-1500.0, t0.position_mm - 500.0 * i);
    s.room.table.height_mm = std::clamp(t0.height_mm + (i % 2 ? 150.0 : -150.0) * (i > 0), -600.0, -100.0);
    Rng sensor = base.Fork(static_cast<uint64_t>(i));
    out.push_back(RenderSimFrame(s, static_cast<FrameId>(i), Timestamp{static_cast<int64_t>(i) * 1000000}, sensor,
                                 threads_)
                      .frame.depth);
  }
  return out;
}

std::string SimFrameSource::description() const {
  char hold[32] = "";
  if (hold_s_ > 0) std::snprintf(hold, sizeof(hold), "&hold=%g", hold_s_);
  return "sim:" + name_ + "?seed=" + std::to_string(seed_) + hold + extra_ + " (" + std::to_string(player_->frame_count()) +
         " frames, digital twin)";
}

void RegisterSimFrameSource() {
  static bool done = [] {
    io::RegisterFrameSourceScheme("sim", [](const std::string& rest) -> StatusOr<std::unique_ptr<io::FrameSource>> {
      GPOS_ASSIGN_OR_RETURN(auto s, SimFrameSource::Open(rest));
      return std::unique_ptr<io::FrameSource>(std::move(s));
    });
    return true;
  }();
  (void)done;
}

}  // namespace gpos::sim
