// gpos/sim/sim_source.cc
#include "gpos/sim/sim_source.h"

#include <cstdlib>

namespace gpos::sim {

StatusOr<std::unique_ptr<SimFrameSource>> SimFrameSource::Open(const std::string& rest, int threads) {
  std::string name = rest;
  uint64_t seed = 0;
  size_t q = rest.find('?');
  if (q != std::string::npos) {
    name = rest.substr(0, q);
    std::string query = rest.substr(q + 1);
    if (query.rfind("seed=", 0) != 0)
      return InvalidArgumentError("sim:" + rest + ": expected sim:NAME or sim:NAME?seed=S");
    char* end = nullptr;
    seed = std::strtoull(query.c_str() + 5, &end, 10);
    if (end == query.c_str() + 5 || *end != 0)
      return InvalidArgumentError("sim:" + rest + ": seed must be a non-negative integer");
  }
  GPOS_ASSIGN_OR_RETURN(ScenarioPlayer player, ScenarioPlayer::Create(name, seed, DomainOptions{}));
  auto src = std::unique_ptr<SimFrameSource>(new SimFrameSource());
  src->player_ = std::make_unique<ScenarioPlayer>(std::move(player));
  src->name_ = name;
  src->seed_ = seed;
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

std::string SimFrameSource::description() const {
  return "sim:" + name_ + "?seed=" + std::to_string(seed_) + " (" + std::to_string(player_->frame_count()) +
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
