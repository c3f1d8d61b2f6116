// One Euro filter: ramp lag at 30 FPS (regular and irregular spacing), jitter reduction at rest,
// first sample / repeated time / reset. HandTracker: steady id, two hands crossing, observation
// order, a 5-frame occlusion, the 10 / 11 missed-frame boundary, ids never reused (also after
// Reset), the patient flag, smoothing per track with fresh filters for new ids, bad input.
#include "gpos/pipeline/tracker.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "gpos/testing/status_matchers.h"

namespace gpos::pipeline {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kFps = 30.0;
constexpr double kDt = 1.0 / kFps;

double Std(const std::vector<double>& v) {
  double m = 0;
  for (double x : v) m += x;
  m /= v.size();
  double s = 0;
  for (double x : v) s += (x - m) * (x - m);
  return std::sqrt(s / v.size());
}

// Mean lag, in frames of 1/30 s, of the filter behind a ramp after a 1 s warm-up.
double RampLagFrames(double speed_px_s, bool irregular) {
  OneEuroFilter f(OneEuroOptions{});
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> dt(0.020, 0.050);
  double t = 0, lag_s = 0;
  int n = 0;
  for (int i = 0; i < 150; ++i) {
    const double x = 50.0 + speed_px_s * t;
    const double y = f.Filter(x, t);
    if (t > 1.0) {
      lag_s += (x - y) / speed_px_s;
      ++n;
    }
    t += irregular ? dt(rng) : kDt;
  }
  return lag_s / n / kDt;
}

TEST(OneEuroFilterTest, RampLagIsAtMostTwoFramesAt30Fps) {
  for (double speed : {30.0, 60.0, 150.0, 300.0, 600.0}) {
    const double lag = RampLagFrames(speed, /*irregular=*/false);
    EXPECT_GT(lag, 0.0) << speed;
    EXPECT_LE(lag, 2.0) << speed << " px/s";
    if (speed >= 100.0) {
      EXPECT_LE(lag, 1.0) << speed << " px/s";
    }
  }
}

TEST(OneEuroFilterTest, IrregularFrameSpacingKeepsTheLagInSeconds) {
  for (double speed : {60.0, 300.0})
    EXPECT_LE(RampLagFrames(speed, /*irregular=*/true), 2.0) << speed;
}

TEST(OneEuroFilterTest, JitterAtRestIsReducedAtLeastTwofold) {
  std::mt19937 rng(12);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  OneEuroFilter f(OneEuroOptions{});
  OneEuroFilter2d f2(OneEuroOptions{});
  std::vector<double> raw, out, raw2, out2;
  for (int i = 0; i < 900; ++i) {
    const double t = i * kDt;
    const double x = 200.0 + jitter(rng);
    const Vec2d p(100.0 + jitter(rng), 80.0 + jitter(rng));
    const double y = f.Filter(x, t);
    const Vec2d q = f2.Filter(p, t);
    if (i < 30) continue;
    raw.push_back(x);
    out.push_back(y);
    raw2.push_back(p.x());
    out2.push_back(q.x());
  }
  const double ratio = Std(out) / Std(raw), ratio2 = Std(out2) / Std(raw2);
  EXPECT_LE(ratio, 0.5) << "scalar std ratio";
  EXPECT_LE(ratio2, 0.5) << "2d std ratio";
  RecordProperty("jitter_std_ratio_scalar", std::to_string(ratio));
  RecordProperty("jitter_std_ratio_2d", std::to_string(ratio2));
}

TEST(OneEuroFilterTest, FirstSampleRepeatedTimeAndReset) {
  OneEuroFilter f(OneEuroOptions{});
  EXPECT_FALSE(f.initialized());
  EXPECT_EQ(f.Filter(7.0, 1.0), 7.0);
  const double y = f.Filter(9.0, 1.0 + kDt);
  EXPECT_GT(y, 7.0);
  EXPECT_LT(y, 9.0);
  EXPECT_EQ(f.Filter(100.0, 1.0 + kDt), y);  // time does not advance: ignored
  EXPECT_EQ(f.Filter(100.0, 0.5), y);        // backwards: ignored
  EXPECT_EQ(f.Filter(NAN, 2.0), y);          // not finite: ignored
  f.Reset();
  EXPECT_EQ(f.Filter(-3.0, 5.0), -3.0);
  EXPECT_DOUBLE_EQ(OneEuroAlpha(1.0, 2.0 * M_PI), 1.0 / (1.0 + 1.0 / (4.0 * M_PI * M_PI)));
  EXPECT_FALSE((OneEuroOptions{0.0, 0.1, 1.0}.Validate().ok()));
  EXPECT_FALSE((OneEuroOptions{1.0, -0.1, 1.0}.Validate().ok()));
}

HandObservation Obs(double cx, double cy, double size = 40.0, bool patient = false) {
  HandObservation o;
  o.box = Box2d::FromXywh(cx - size / 2, cy - size / 2, size, size);
  o.ring_px = Vec2d(cx + 3, cy - 4);
  o.score = 0.9;
  o.is_patient = patient;
  return o;
}

HandTracker MakeTracker(const TrackerOptions& o = {}) {
  StatusOr<HandTracker> t = HandTracker::Create(o);
  GPOS_CHECK(t.ok());
  return std::move(t).value();
}

TEST(HandTrackerTest, SteadyHandKeepsOneId) {
  HandTracker tracker = MakeTracker();
  for (int k = 0; k < 60; ++k) {
    GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(k * kDt, {Obs(100 + 6.0 * k, 200)}));
    ASSERT_EQ(u.ids.size(), 1u);
    EXPECT_EQ(u.ids[0], 1);
    ASSERT_EQ(u.tracks.size(), 1u);
    EXPECT_EQ(u.tracks[0].age_frames, k + 1);
    EXPECT_EQ(u.tracks[0].hits, k + 1);
    EXPECT_EQ(u.tracks[0].consecutive_misses, 0);
    EXPECT_EQ(u.tracks[0].observation_index, 0);
  }
  EXPECT_NEAR(tracker.tracks()[0].velocity_px_s.x(), 6.0 * kFps, 1e-6);
}

TEST(HandTrackerTest, TwoHandsCrossingKeepTheirIds) {
  // At 14 px/frame the hands are 28 px apart on either side of the meeting point: without the
  // constant-velocity prediction both are equally close to each track there.
  for (double dy : {0.0, 12.0})
    for (double step : {8.0, 14.0}) {
      SCOPED_TRACE(::testing::Message() << "vertical offset " << dy << ", px/frame " << step);
      HandTracker tracker = MakeTracker();
      std::mt19937 rng(13);
      std::uniform_real_distribution<double> jitter(-1.0, 1.0);
      int64_t id_a = 0, id_b = 0;
      for (int k = 0; k <= 50; ++k) {
        const double xa = 300 - 25 * step + step * k,
                     xb = 300 + 25 * step - step * k;  // meet at k = 25
        std::vector<HandObservation> obs = {Obs(xa + jitter(rng), 200 + jitter(rng)),
                                            Obs(xb + jitter(rng), 200 + dy + jitter(rng))};
        const bool swap_order = k % 3 == 1;  // the detector's order means nothing
        if (swap_order) std::swap(obs[0], obs[1]);
        GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(k * kDt, obs));
        const int64_t a = u.ids[swap_order ? 1 : 0], b = u.ids[swap_order ? 0 : 1];
        if (k == 0) {
          id_a = a;
          id_b = b;
          EXPECT_NE(a, b);
          continue;
        }
        if (dy == 0.0 && k == 25) continue;  // identical positions: either way is right
        EXPECT_EQ(a, id_a) << "frame " << k;
        EXPECT_EQ(b, id_b) << "frame " << k;
      }
      EXPECT_EQ(tracker.next_id(), 3);  // no track was ever lost
    }
}

TEST(HandTrackerTest, ADuplicateBoxsYoungTrackDoesNotTakeTheHandsId) {
  // A hand held at (100, 200) for 2 s; from frame 60 the detector also reports a second box,
  // shifted 12 px down-right, for 3 frames; then only that shifted box: the hand's own track
  // must continue on it (it is within the gate of both), the duplicate's track must not.
  for (int established : {5, 0}) {
    SCOPED_TRACE(::testing::Message() << "established_hits " << established);
    TrackerOptions o;
    o.established_hits = established;
    HandTracker tracker = MakeTracker(o);
    int k = 0;
    for (; k < 60; ++k) GPOS_ASSERT_OK(tracker.Update(k * kDt, {Obs(100, 200)}).status());
    int64_t dup = 0;
    for (; k < 63; ++k) {
      GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(k * kDt, {Obs(100, 200), Obs(112, 212)}));
      EXPECT_EQ(u.ids[0], 1);
      dup = u.ids[1];
    }
    ASSERT_NE(dup, 1);
    // Only the shifted box: it is the duplicate track's exact position, 17 px from the hand's.
    GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(k * kDt, {Obs(112, 212)}));
    if (established > 0)
      EXPECT_EQ(u.ids[0], 1) << "the hand's track keeps its identity";
    else
      EXPECT_EQ(u.ids[0], dup) << "one greedy pass: the cheaper, younger track takes it";
  }
  TrackerOptions bad;
  bad.established_hits = -1;
  EXPECT_THAT(HandTracker::Create(bad).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("established_hits")));
}

TEST(HandTrackerTest, FiveFrameOcclusionKeepsTheId) {
  HandTracker tracker = MakeTracker();
  for (int k = 0; k < 40; ++k) {
    std::vector<HandObservation> obs;
    const bool occluded = k >= 20 && k < 25;
    if (!occluded) obs.push_back(Obs(100 + 5.0 * k, 200));  // moving: the prediction carries it
    GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(k * kDt, obs));
    ASSERT_EQ(u.tracks.size(), 1u) << "frame " << k;
    const Track& t = u.tracks[0];
    EXPECT_EQ(t.id, 1);
    if (occluded) {
      EXPECT_EQ(t.consecutive_misses, k - 19);
      EXPECT_EQ(t.observation_index, -1);
      // The predicted box follows the motion.
      EXPECT_NEAR(t.predicted_box.center().x(), 100 + 5.0 * k, 1e-6);
    } else {
      EXPECT_EQ(u.ids[0], 1);
      EXPECT_EQ(t.consecutive_misses, 0);
    }
    if (k == 39) {
      EXPECT_EQ(t.hits, 35);
      EXPECT_EQ(t.age_frames, 40);
    }
  }
}

// A static hand seen for 10 frames, missed for `missed` frames, then seen again: its id.
int64_t IdAfterMisses(int missed) {
  HandTracker tracker = MakeTracker();
  int k = 0;
  for (; k < 10; ++k) GPOS_CHECK(tracker.Update(k * kDt, {Obs(300, 200)}).ok());
  for (int m = 0; m < missed; ++m, ++k) GPOS_CHECK(tracker.Update(k * kDt, {}).ok());
  StatusOr<TrackerUpdate> u = tracker.Update(k * kDt, {Obs(300, 200)});
  GPOS_CHECK(u.ok());
  return u->ids[0];
}

TEST(HandTrackerTest, TenMissesKeepTheIdElevenGiveANewOne) {
  EXPECT_EQ(IdAfterMisses(5), 1);
  EXPECT_EQ(IdAfterMisses(10), 1);
  EXPECT_EQ(IdAfterMisses(11), 2);
  // The track itself is gone after the 11th miss.
  HandTracker tracker = MakeTracker();
  ASSERT_TRUE(tracker.Update(0.0, {Obs(300, 200)}).ok());
  for (int m = 1; m <= 11; ++m) {
    GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(m * kDt, {}));
    EXPECT_EQ(u.tracks.size(), m <= 10 ? 1u : 0u) << m;
  }
}

TEST(HandTrackerTest, IdsAreNeverReused) {
  HandTracker tracker = MakeTracker();
  std::vector<int64_t> seen;
  double t = 0;
  // Hands appear in far-apart places, vanish for 11 frames, reappear: every time a new id.
  for (int round = 0; round < 4; ++round) {
    GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(t, {Obs(100, 100), Obs(500, 300)}));
    seen.insert(seen.end(), u.ids.begin(), u.ids.end());
    t += kDt;
    for (int m = 0; m < 11; ++m, t += kDt) ASSERT_TRUE(tracker.Update(t, {}).ok());
    if (round == 2) tracker.Reset();
  }
  EXPECT_EQ(seen, (std::vector<int64_t>{1, 2, 3, 4, 5, 6, 7, 8}));
  // After Reset the time may start again, ids still go on.
  tracker.Reset();
  GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(0.0, {Obs(100, 100)}));
  EXPECT_EQ(u.ids[0], 9);
}

TEST(HandTrackerTest, PatientObservationNeverContinuesATechnicianTrack) {
  HandTracker tracker = MakeTracker();
  ASSERT_TRUE(tracker.Update(0.0, {Obs(300, 200)}).ok());
  GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u,
                            tracker.Update(kDt, {Obs(300, 200, 40, /*patient=*/true)}));
  EXPECT_EQ(u.ids[0], 2);
  TrackerOptions o;
  o.keep_patient_flag = false;
  HandTracker loose = MakeTracker(o);
  ASSERT_TRUE(loose.Update(0.0, {Obs(300, 200)}).ok());
  GPOS_ASSERT_OK_AND_ASSIGN(u, loose.Update(kDt, {Obs(300, 200, 40, true)}));
  EXPECT_EQ(u.ids[0], 1);
  EXPECT_TRUE(u.tracks[0].is_patient);
}

TEST(HandTrackerTest, FarJumpIsANewHand) {
  HandTracker tracker = MakeTracker();
  ASSERT_TRUE(tracker.Update(0.0, {Obs(100, 100)}).ok());
  // 60 px away with 40 px boxes: IoU 0, 1.06 diagonals: outside the gate.
  GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(kDt, {Obs(160, 100)}));
  EXPECT_EQ(u.ids[0], 2);
  // 50 px: 0.88 diagonals: the same hand.
  HandTracker t2 = MakeTracker();
  ASSERT_TRUE(t2.Update(0.0, {Obs(100, 100)}).ok());
  GPOS_ASSERT_OK_AND_ASSIGN(u, t2.Update(kDt, {Obs(150, 100)}));
  EXPECT_EQ(u.ids[0], 1);
}

TEST(HandTrackerTest, RingAndPointAreSmoothedPerTrackWithFreshFilters) {
  HandTracker tracker = MakeTracker();
  OneEuroFilter2d ref(TrackerOptions{}.ring_filter);
  OneEuroFilter3d ref3(TrackerOptions{}.point_filter);
  std::mt19937 rng(14);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  for (int k = 0; k < 30; ++k) {
    const double t = k * kDt;
    HandObservation a = Obs(200 + jitter(rng), 150 + jitter(rng));
    a.target_scanner_mm = Vec3d(10 + 3 * jitter(rng), -120, -400 + 3 * jitter(rng));
    std::vector<HandObservation> obs = {a};
    HandObservation b = Obs(450, 300);
    if (k >= 20) obs.push_back(b);  // a second hand appears: its filter starts at its raw value
    GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(t, obs));
    const Track* ta = u.Find(u.ids[0]);
    ASSERT_NE(ta, nullptr);
    const Vec2d want = ref.Filter(a.ring_px, t);
    const Vec3d want3 = ref3.Filter(*a.target_scanner_mm, t);
    EXPECT_LT((ta->ring_px_smoothed - want).norm(), 1e-12);
    ASSERT_TRUE(ta->target_scanner_mm_smoothed.has_value());
    EXPECT_LT((*ta->target_scanner_mm_smoothed - want3).norm(), 1e-12);
    if (k == 20) {
      const Track* tb = u.Find(u.ids[1]);
      ASSERT_NE(tb, nullptr);
      EXPECT_EQ(tb->id, 2);
      EXPECT_EQ(tb->ring_px_smoothed, b.ring_px);
      EXPECT_FALSE(tb->target_scanner_mm_smoothed.has_value());
    }
  }
}

TEST(HandTrackerTest, BadInputIsRejectedAndLeavesTheStateAlone) {
  HandTracker tracker = MakeTracker();
  ASSERT_TRUE(tracker.Update(1.0, {Obs(100, 100)}).ok());
  EXPECT_THAT(tracker.Update(1.0, {Obs(100, 100)}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("does not advance")));
  EXPECT_THAT(tracker.Update(0.9, {}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("timestamp")));
  EXPECT_THAT(tracker.Update(NAN, {}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("finite")));
  HandObservation inverted = Obs(100, 100);
  std::swap(inverted.box.x0, inverted.box.x1);
  EXPECT_THAT(tracker.Update(1.1, {inverted}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("observation 0: box")));
  HandObservation nan_ring = Obs(100, 100);
  nan_ring.ring_px.x() = NAN;
  EXPECT_FALSE(tracker.Update(1.1, {Obs(100, 100), nan_ring}).ok());
  ASSERT_EQ(tracker.tracks().size(), 1u);
  EXPECT_EQ(tracker.tracks()[0].age_frames, 1);
  GPOS_ASSERT_OK_AND_ASSIGN(TrackerUpdate u, tracker.Update(1.1, {Obs(101, 100)}));
  EXPECT_EQ(u.ids[0], 1);

  TrackerOptions bad;
  bad.max_missed_frames = -1;
  EXPECT_THAT(HandTracker::Create(bad).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("max_missed_frames")));
  bad = TrackerOptions{};
  bad.ring_filter.min_cutoff_hz = 0;
  EXPECT_THAT(HandTracker::Create(bad).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("ring_filter")));
}

}  // namespace
}  // namespace gpos::pipeline
