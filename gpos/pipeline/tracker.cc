// gpos/pipeline/tracker.cc: greedy IoU + centre-distance association with constant-velocity
// prediction, track life cycle, One Euro smoothing per track.
#include "gpos/pipeline/tracker.h"

#include <algorithm>
#include <sstream>
#include <tuple>

namespace gpos::pipeline {
namespace {

Box2d Shifted(const Box2d& b, const Vec2d& d) {
  return {b.x0 + d.x(), b.y0 + d.y(), b.x1 + d.x(), b.y1 + d.y()};
}

double Diagonal(const Box2d& b) { return std::hypot(b.width(), b.height()); }

bool FiniteBox(const Box2d& b) {
  return std::isfinite(b.x0) && std::isfinite(b.y0) && std::isfinite(b.x1) && std::isfinite(b.y1);
}

}  // namespace

Status OneEuroOptions::Validate() const {
  std::ostringstream os;
  if (!(min_cutoff_hz > 0 && std::isfinite(min_cutoff_hz)))
    os << "min_cutoff_hz must be > 0, got " << min_cutoff_hz;
  else if (!(beta >= 0 && std::isfinite(beta)))
    os << "beta must be >= 0, got " << beta;
  else if (!(d_cutoff_hz > 0 && std::isfinite(d_cutoff_hz)))
    os << "d_cutoff_hz must be > 0, got " << d_cutoff_hz;
  else
    return OkStatus();
  return InvalidArgumentError("OneEuroOptions: " + os.str());
}

Status TrackerOptions::Validate() const {
  std::ostringstream os;
  if (max_missed_frames < 0)
    os << "max_missed_frames must be >= 0, got " << max_missed_frames;
  else if (!(min_iou >= 0 && min_iou <= 1))
    os << "min_iou must be in [0, 1], got " << min_iou;
  else if (!(max_center_distance_diag >= 0 && std::isfinite(max_center_distance_diag)))
    os << "max_center_distance_diag must be >= 0, got " << max_center_distance_diag;
  else if (!(velocity_smoothing > 0 && velocity_smoothing <= 1))
    os << "velocity_smoothing must be in (0, 1], got " << velocity_smoothing;
  else if (established_hits < 0)
    os << "established_hits must be >= 0, got " << established_hits;
  if (!os.str().empty()) return InvalidArgumentError("TrackerOptions: " + os.str());
  GPOS_RETURN_IF_ERROR(ring_filter.Validate().WithContext("TrackerOptions.ring_filter"));
  GPOS_RETURN_IF_ERROR(point_filter.Validate().WithContext("TrackerOptions.point_filter"));
  return OkStatus();
}

const Track* TrackerUpdate::Find(int64_t id) const {
  for (const Track& t : tracks)
    if (t.id == id) return &t;
  return nullptr;
}

StatusOr<HandTracker> HandTracker::Create(const TrackerOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  return HandTracker(options);
}

void HandTracker::Reset() {
  tracks_.clear();
  ring_filters_.clear();
  point_filters_.clear();
  last_t_s_.reset();
}

StatusOr<TrackerUpdate> HandTracker::Update(double t_s,
                                            const std::vector<HandObservation>& observations) {
  if (!std::isfinite(t_s)) return InvalidArgumentError("tracker: timestamp is not finite");
  if (last_t_s_ && !(t_s > *last_t_s_)) {
    std::ostringstream os;
    os << "tracker: timestamp " << t_s << " s does not advance past the previous " << *last_t_s_
       << " s";
    return InvalidArgumentError(os.str());
  }
  for (size_t i = 0; i < observations.size(); ++i) {
    const HandObservation& o = observations[i];
    std::ostringstream os;
    if (!FiniteBox(o.box) || !o.box.valid())
      os << "box is not finite or inverted (" << o.box.x0 << ", " << o.box.y0 << ", " << o.box.x1
         << ", " << o.box.y1 << ")";
    else if (!o.ring_px.allFinite())
      os << "ring centre is not finite";
    else if (o.target_scanner_mm && !o.target_scanner_mm->allFinite())
      os << "target point is not finite";
    if (!os.str().empty())
      return InvalidArgumentError("tracker: observation " + std::to_string(i) + ": " + os.str());
  }
  last_t_s_ = t_s;

  // 1. Predict.
  for (Track& t : tracks_) {
    t.predicted_box = Shifted(t.box, t.velocity_px_s * (t_s - t.last_seen_s));
    t.observation_index = -1;
  }

  // 2. Admissible pairs and their costs; tier 0 for the established tracks (options).
  struct Pair {
    int tier;
    double cost;
    size_t track, obs;
  };
  std::vector<Pair> pairs;
  for (size_t ti = 0; ti < tracks_.size(); ++ti) {
    const Track& t = tracks_[ti];
    for (size_t oi = 0; oi < observations.size(); ++oi) {
      const HandObservation& o = observations[oi];
      if (options_.keep_patient_flag && o.is_patient != t.is_patient) continue;
      const double iou = IoU(t.predicted_box, o.box);
      const double diag = 0.5 * (Diagonal(t.predicted_box) + Diagonal(o.box));
      const double dist = (t.predicted_box.center() - o.box.center()).norm();
      const double nd = diag > 0 ? dist / diag : (dist > 0 ? INFINITY : 0.0);
      if (!(iou >= options_.min_iou || nd <= options_.max_center_distance_diag)) continue;
      const bool established = options_.established_hits > 0 && t.hits >= options_.established_hits &&
                               t.consecutive_misses == 0;
      pairs.push_back({established ? 0 : 1, (1.0 - iou) + nd, ti, oi});
    }
  }
  // 3. Greedy, established tracks first, cheapest first; ties by track (creation order = id
  // order), then observation.
  std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) {
    return std::tie(a.tier, a.cost, a.track, a.obs) < std::tie(b.tier, b.cost, b.track, b.obs);
  });
  std::vector<int> track_of_obs(observations.size(), -1);
  std::vector<bool> track_used(tracks_.size(), false);
  for (const Pair& p : pairs) {
    if (track_used[p.track] || track_of_obs[p.obs] >= 0) continue;
    track_used[p.track] = true;
    track_of_obs[p.obs] = static_cast<int>(p.track);
  }

  // 4. Update matched tracks, age everyone.
  for (size_t ti = 0; ti < tracks_.size(); ++ti) {
    Track& t = tracks_[ti];
    ++t.age_frames;
    if (!track_used[ti]) ++t.consecutive_misses;
  }
  TrackerUpdate out;
  out.ids.assign(observations.size(), 0);
  for (size_t oi = 0; oi < observations.size(); ++oi) {
    const HandObservation& o = observations[oi];
    const int ti = track_of_obs[oi];
    if (ti < 0) continue;
    Track& t = tracks_[ti];
    const double dt = t_s - t.last_seen_s;
    const Vec2d v_sample = (o.box.center() - t.box.center()) / dt;
    const double a = options_.velocity_smoothing;
    t.velocity_px_s = (t.hits <= 1) ? v_sample : Vec2d(a * v_sample + (1.0 - a) * t.velocity_px_s);
    t.box = o.box;
    t.predicted_box = o.box;
    t.last_seen_s = t_s;
    t.consecutive_misses = 0;
    ++t.hits;
    t.observation_index = static_cast<int>(oi);
    t.score = o.score;
    t.is_patient = o.is_patient;
    t.ring_px = o.ring_px;
    t.ring_px_smoothed = ring_filters_[ti].Filter(o.ring_px, t_s);
    t.target_scanner_mm = o.target_scanner_mm;
    if (o.target_scanner_mm)
      t.target_scanner_mm_smoothed = point_filters_[ti].Filter(*o.target_scanner_mm, t_s);
    else
      t.target_scanner_mm_smoothed.reset();
    out.ids[oi] = t.id;
  }

  // 5. Drop tracks that missed too often (before adding new ones, so indices stay parallel).
  for (size_t ti = tracks_.size(); ti-- > 0;) {
    if (tracks_[ti].consecutive_misses <= options_.max_missed_frames) continue;
    tracks_.erase(tracks_.begin() + static_cast<std::ptrdiff_t>(ti));
    ring_filters_.erase(ring_filters_.begin() + static_cast<std::ptrdiff_t>(ti));
    point_filters_.erase(point_filters_.begin() + static_cast<std::ptrdiff_t>(ti));
  }

  // 6. New tracks, fresh filters.
  for (size_t oi = 0; oi < observations.size(); ++oi) {
    if (track_of_obs[oi] >= 0) continue;
    const HandObservation& o = observations[oi];
    Track t;
    t.id = next_id_++;
    t.age_frames = 1;
    t.hits = 1;
    t.observation_index = static_cast<int>(oi);
    t.first_seen_s = t.last_seen_s = t_s;
    t.box = t.predicted_box = o.box;
    t.score = o.score;
    t.is_patient = o.is_patient;
    t.ring_px = o.ring_px;
    ring_filters_.emplace_back(options_.ring_filter);
    point_filters_.emplace_back(options_.point_filter);
    t.ring_px_smoothed = ring_filters_.back().Filter(o.ring_px, t_s);
    t.target_scanner_mm = o.target_scanner_mm;
    if (o.target_scanner_mm)
      t.target_scanner_mm_smoothed = point_filters_.back().Filter(*o.target_scanner_mm, t_s);
    out.ids[oi] = t.id;
    tracks_.push_back(std::move(t));
  }
  out.tracks = tracks_;
  return out;
}

}  // namespace gpos::pipeline
