// gpos/pipeline/tracker.h: stable ids for detected hands across frames (SAFETY.md rule 5: "a
// change of track resets the confirmation"), and One Euro smoothing of each track's ring centre.
//
// HandTracker, per frame (Update):
//   1. predicts every live track's box at the frame time: the last observed box moved by a
//      constant-velocity estimate of its centre (so a hand keeps its id through a short occlusion
//      and two hands crossing are told apart by their motion);
//   2. scores each (track, observation) pair: IoU(predicted, observed) and the centre distance
//      divided by the mean box diagonal; a pair is admissible when IoU >= min_iou OR distance <=
//      max_center_distance_diag diagonals (and, with keep_patient_flag, both have the same
//      is_patient); cost = (1 - IoU) + distance / diagonal;
//   3. assigns greedily, cheapest admissible pair first (ties: lower track id, then lower
//      observation index, so the result is deterministic);
//   4. an unmatched observation starts a track with a new id (1, 2, 3, ...: never reused, not even
//      after Reset) and fresh filters; an unmatched track coasts, and is dropped after more than
//      max_missed_frames consecutive misses (default 10: ~0.33 s at 30 FPS).
// A matched track's ring centre (px) and, when the observation carries one, its 3D target point
// (scanner mm) are smoothed with One Euro filters (separate options: px vs mm).
//
// One Euro filter (Casiez, Roussel, Vogel, "1 Euro Filter", CHI 2012): an exponential low-pass
// whose cutoff rises with speed, fc = min_cutoff_hz + beta * |dx/dt| (dx/dt itself low-passed at
// d_cutoff_hz), alpha = 1 / (1 + 1 / (2 pi fc dt)). dt comes from the timestamps, so irregular
// frame spacing works. The derivative uses the previous RAW sample (as Casiez's reference C++
// code), so it is unbiased at constant speed. The vector version uses the norm of the derivative
// (one cutoff for all axes: a diagonal motion is smoothed as a horizontal one). A first-order
// low-pass lags a ramp by tau = 1 / (2 pi fc): the defaults (ring px: min_cutoff 1 Hz, beta
// 0.05 /px, d_cutoff 1 Hz) give fc ~ 1.3 Hz at rest under +-1 px uniform jitter (measured: output
// std 0.31 x input) and fc >= 2.5 Hz from 30 px/s (1 px/frame) up. Measured ramp lag at 30 FPS:
// 1.9 frames at 30 px/s, 1.2 at 60, 0.8 at 100, 0.3 at 300; below 30 px/s the lag in frames grows
// (3.2 at 10 px/s) but stays about 1 px. The lag in seconds, tau, does not depend on the frame
// spacing. The mm filter's beta is 0.02 /mm (1 px ~ 2.5 mm at 1.5 m with f ~ 600 px).
//
// Inputs:  Update(t_s, observations): t_s monotonic seconds, strictly increasing; observations in
//          image px (boxes xyxy, ring centre), score in [0, 1], optional target in scanner mm.
// Outputs: TrackerUpdate: the id of each observation (same order) and every live track's state.
// Failure modes: kInvalidArgument for a non-finite / non-increasing time, a non-finite or inverted
// box, or a non-finite ring centre / point; the tracker's state is then unchanged.
//
//   GPOS_ASSIGN_OR_RETURN(HandTracker tracker, HandTracker::Create(TrackerOptions{}));
//   GPOS_ASSIGN_OR_RETURN(TrackerUpdate u, tracker.Update(frame.timestamp.seconds(), obs));
//   for (size_t i = 0; i < obs.size(); ++i) confirm.Feed(u.ids[i], ...);
//   const Track* t = u.Find(u.ids[0]);  // t->ring_px_smoothed, t->hits, t->consecutive_misses
//
//   OneEuroFilter f(OneEuroOptions{});   double y = f.Filter(x, t_s);
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <optional>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"

namespace gpos::pipeline {

struct OneEuroOptions {
  double min_cutoff_hz = 1.0;  // cutoff at rest, Hz: lower = smoother at rest, more lag
  double beta = 0.05;          // cutoff increase per unit/s of speed (Hz per unit/s)
  double d_cutoff_hz = 1.0;    // cutoff of the derivative's low-pass, Hz
  // All finite; cutoffs > 0, beta >= 0.
  Status Validate() const;
};

// The exponential smoothing factor for a cutoff (Hz) and a time step (s).
inline double OneEuroAlpha(double cutoff_hz, double dt_s) {
  const double tau = 1.0 / (2.0 * M_PI * cutoff_hz);
  return 1.0 / (1.0 + tau / dt_s);
}

// One Euro filter over a fixed-size vector; N = 1 is the scalar filter's core.
// Filter(x, t): the first sample (or the first after Reset) is returned as is. A sample whose time
// does not advance (t <= previous) or that is not finite is ignored and the last output returned.
template <int N>
class OneEuroFilterVec {
 public:
  using Vec = Eigen::Matrix<double, N, 1>;
  explicit OneEuroFilterVec(const OneEuroOptions& options = {}) : options_(options) {}

  Vec Filter(const Vec& x, double t_s) {
    if (!x.allFinite() || !std::isfinite(t_s)) return initialized_ ? x_hat_ : x;
    if (!initialized_) {
      initialized_ = true;
      x_hat_ = x;
      x_prev_raw_ = x;
      dx_hat_.setZero();
      t_prev_ = t_s;
      return x_hat_;
    }
    const double dt = t_s - t_prev_;
    if (!(dt > 0)) return x_hat_;
    const Vec dx = (x - x_prev_raw_) / dt;
    const double a_d = OneEuroAlpha(options_.d_cutoff_hz, dt);
    dx_hat_ = a_d * dx + (1.0 - a_d) * dx_hat_;
    const double cutoff = options_.min_cutoff_hz + options_.beta * dx_hat_.norm();
    const double a = OneEuroAlpha(cutoff, dt);
    x_hat_ = a * x + (1.0 - a) * x_hat_;
    x_prev_raw_ = x;
    t_prev_ = t_s;
    return x_hat_;
  }
  void Reset() { initialized_ = false; }
  bool initialized() const { return initialized_; }
  const Vec& value() const { return x_hat_; }        // last output (valid when initialized)
  const Vec& derivative() const { return dx_hat_; }  // smoothed speed, units per second
  const OneEuroOptions& options() const { return options_; }

 private:
  OneEuroOptions options_;
  bool initialized_ = false;
  Vec x_hat_ = Vec::Zero();
  Vec x_prev_raw_ = Vec::Zero();
  Vec dx_hat_ = Vec::Zero();
  double t_prev_ = 0;
};

using OneEuroFilter2d = OneEuroFilterVec<2>;
using OneEuroFilter3d = OneEuroFilterVec<3>;

// The scalar One Euro filter.
class OneEuroFilter {
 public:
  explicit OneEuroFilter(const OneEuroOptions& options = {}) : f_(options) {}
  double Filter(double x, double t_s) { return f_.Filter(Eigen::Matrix<double, 1, 1>(x), t_s)(0); }
  void Reset() { f_.Reset(); }
  bool initialized() const { return f_.initialized(); }
  double value() const { return f_.value()(0); }
  double derivative() const { return f_.derivative()(0); }

 private:
  OneEuroFilterVec<1> f_;
};

// One detected hand in one frame.
struct HandObservation {
  Box2d box;                               // image px, xyxy
  Vec2d ring_px = Vec2d::Zero();           // centre of the "O", image px
  double score = 0;                        // detector / gesture score, [0, 1]
  bool is_patient = false;                 // by the association + bed rule
  std::optional<Vec3d> target_scanner_mm;  // 3D ring centre in the scanner frame, mm, when known
};

struct TrackerOptions {
  int max_missed_frames = 10;                   // a track survives this many consecutive misses
  double min_iou = 0.1;                         // gate: IoU(predicted, observed) >= this ...
  double max_center_distance_diag = 1.0;        // ... or centre distance <= this many box diagonals
  bool keep_patient_flag = true;                // a patient observation never continues a
                                                // technician's track, and vice versa
  double velocity_smoothing = 0.5;              // weight of the newest velocity sample, (0, 1]
  // Tracks with at least this many matches, matched in the previous frame, are matched first
  // (cheapest first among them), then the others: a short-lived track born on a second, shifted
  // box of the same hand (the detector's boxes jump between two positions on a hand held still)
  // does not take the hand's identity, and with it the confirmation and the hold-to-run enable,
  // from the track that has followed it for seconds. 0 = one greedy pass over all tracks.
  int established_hits = 5;
  OneEuroOptions ring_filter{1.0, 0.05, 1.0};   // ring centre, px
  OneEuroOptions point_filter{1.0, 0.02, 1.0};  // 3D target, mm
  Status Validate() const;
};

struct Track {
  int64_t id = 0;              // >= 1, never reused
  int age_frames = 0;          // Update calls since creation, the creation frame included
  int hits = 0;                // frames with a matched observation
  int consecutive_misses = 0;  // 0 when matched this frame
  int observation_index = -1;  // index of this frame's observation, -1 when coasting
  double first_seen_s = 0, last_seen_s = 0;
  Box2d box;                            // last observed box, px
  Box2d predicted_box;                  // box predicted at this frame's time (== box when matched)
  Vec2d velocity_px_s = Vec2d::Zero();  // box-centre velocity estimate, px/s
  double score = 0;                     // of the last matched observation
  bool is_patient = false;              // of the last matched observation
  Vec2d ring_px = Vec2d::Zero();        // last observed ring centre, px
  Vec2d ring_px_smoothed = Vec2d::Zero();           // One Euro output, px
  std::optional<Vec3d> target_scanner_mm;           // last observed 3D target, when it had one
  std::optional<Vec3d> target_scanner_mm_smoothed;  // One Euro output, mm
};

struct TrackerUpdate {
  std::vector<int64_t> ids;   // per observation, in the order given
  std::vector<Track> tracks;  // every live track after this frame, by increasing id
  // The track with this id, or nullptr.
  const Track* Find(int64_t id) const;
};

class HandTracker {
 public:
  static StatusOr<HandTracker> Create(const TrackerOptions& options);

  StatusOr<TrackerUpdate> Update(double t_s, const std::vector<HandObservation>& observations);
  // Drops every track and forgets the last time; ids keep increasing.
  void Reset();
  const std::vector<Track>& tracks() const { return tracks_; }
  int64_t next_id() const { return next_id_; }
  const TrackerOptions& options() const { return options_; }

 private:
  explicit HandTracker(const TrackerOptions& options) : options_(options) {}
  TrackerOptions options_;
  std::vector<Track> tracks_;                   // by increasing id
  std::vector<OneEuroFilter2d> ring_filters_;   // parallel to tracks_
  std::vector<OneEuroFilter3d> point_filters_;  // parallel to tracks_
  int64_t next_id_ = 1;
  std::optional<double> last_t_s_;
};

}  // namespace gpos::pipeline
