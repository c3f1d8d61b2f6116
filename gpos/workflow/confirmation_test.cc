// ConfirmationMachine: the (state, event) -> state table; exact dwell boundaries in microseconds
// (2.999 s pending, 3.000 s confirmed); the frame-gap rule (2 missing frames continue, 3 reset);
// change of track, score under threshold; depth glitches confirm at the median, a 9.9 mm move
// confirms, 10.1 mm "hold still"; one
// operator only (a sustained weak second OK too); no dwell without the patient in view; patient
// hands, plane-fallback targets and flat hands never pend; re-arm only
// after the hand has left; the warning's 1 s; fault and cancel latched until Reset, which never
// leads to moving; operator stop; hold-mode enable lost after > max_gap_frames, trigger mode not;
// camera unhealthy / stale; sinks see every event; options; and a seeded randomized property test:
// every start_motion is backed, by an independent check of the observation log, by every
// precondition over the whole dwell and the warning.
#include "gpos/workflow/confirmation.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <limits>
#include <string>
#include <vector>

#include "gpos/testing/status_matchers.h"

namespace gpos::workflow {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;
using Kind = Decision::Kind;

constexpr int64_t kFrameUs = 33333;  // 30 FPS as a camera reports it
constexpr int64_t kTrack = 7;

HandCandidate Tech(int64_t track = kTrack, const Vec3d& target = Vec3d(10, 50, -300)) {
  HandCandidate h;
  h.track_id = track;
  h.technician = true;
  h.ok = true;
  h.ok_score = 0.9;
  h.target_scanner_mm = target;
  h.target_from_depth = true;
  h.depth_valid_fraction = 0.9;
  h.hand_height_mm = 60.0;
  return h;
}

ConfirmationMachine Make(const ConfirmationOptions& o = {}) {
  StatusOr<ConfirmationMachine> m = ConfirmationMachine::Create(o);
  GPOS_CHECK(m.ok());
  return std::move(m).value();
}

std::vector<std::string> Kinds(const Decision& d) {
  std::vector<std::string> k;
  for (const WorkflowEvent& e : d.events) k.push_back(e.kind);
  return k;
}

// Feeds frames at 30 FPS (or at chosen times) and keeps the frame id and time.
struct Driver {
  explicit Driver(const ConfirmationOptions& o = {}) : m(Make(o)) {}
  ConfirmationMachine m;
  FrameId frame = 100;
  int64_t t_us = 5'000'000;

  Decision Frame(std::vector<HandCandidate> hands, int dframe = 1, bool healthy = true) {
    frame += dframe;
    t_us += kFrameUs * dframe;
    return m.Observe(WorkflowObservation{Timestamp{t_us}, frame, healthy, std::move(hands)});
  }
  Decision FrameAt(int64_t at_us, std::vector<HandCandidate> hands) {
    frame += 1;
    t_us = at_us;
    return m.Observe(WorkflowObservation{Timestamp{t_us}, frame, true, std::move(hands)});
  }
  Timestamp now() const { return Timestamp{t_us}; }
  // OK frames from the current state until the machine confirms; returns the confirming decision.
  Decision HoldUntilConfirmed(const HandCandidate& h = Tech()) {
    for (int k = 0; k < 1000; ++k) {
      Decision d = Frame({h});
      if (d.has_event("confirmed")) return d;
    }
    ADD_FAILURE() << "never confirmed";
    return {};
  }
  Decision HoldUntilStart(const HandCandidate& h = Tech()) {
    for (int k = 0; k < 1000; ++k) {
      Decision d = Frame({h});
      if (d.kind == Kind::kStartMotion) return d;
    }
    ADD_FAILURE() << "never started";
    return {};
  }
};

// A technician's OK (track 1) beside `other` in its first frame, then alone: confirmed?
bool ConfirmsAfterAFrameBeside(const HandCandidate& other, const ConfirmationOptions& o = {}) {
  Driver dr(o);
  dr.Frame({Tech(1), other});
  return dr.HoldUntilConfirmed(Tech(1)).has_event("confirmed");
}

// ---- start-up and the dwell boundaries ---------------------------------------------------------

TEST(ConfirmationTest, StartsIdleArmedWithNothingPending) {
  ConfirmationMachine m = Make();
  EXPECT_EQ(m.state(), State::kIdle);
  EXPECT_TRUE(m.armed());
  EXPECT_FALSE(m.request().has_value());
  EXPECT_FALSE(m.track().has_value());
  Decision d = m.Tick(Timestamp{1'000'000});
  EXPECT_EQ(d.kind, Kind::kNone);
  EXPECT_TRUE(d.events.empty());
}

TEST(ConfirmationTest, HeldFor2999MsIsPendingAnd3000MsConfirms) {
  Driver dr;
  Decision first = dr.Frame({Tech()});
  EXPECT_EQ(Kinds(first), (std::vector<std::string>{"pending"}));
  const int64_t t0 = dr.t_us;
  for (int k = 1; k < 89; ++k) EXPECT_EQ(dr.Frame({Tech()}).kind, Kind::kNone);
  EXPECT_EQ(dr.FrameAt(t0 + 2'999'000, {Tech()}).events.size(), 0u);
  EXPECT_EQ(dr.m.state(), State::kPending);
  Decision d = dr.FrameAt(t0 + 3'000'000, {Tech()});
  EXPECT_EQ(Kinds(d), (std::vector<std::string>{"confirmed", "warning"}));
  EXPECT_EQ(d.kind, Kind::kNone);  // the motion is asked for only after the warning
  EXPECT_EQ(dr.m.state(), State::kWarning);
  ASSERT_TRUE(dr.m.request().has_value());
  const MotionRequest& r = *dr.m.request();
  EXPECT_EQ(r.dwell_s, 3.0);
  EXPECT_EQ(r.confirmed_at.us, t0 + 3'000'000);
  EXPECT_EQ(r.track_id, kTrack);
  EXPECT_EQ(r.samples, 91);
  EXPECT_EQ(r.spread_mm, 0.0);
  EXPECT_TRUE(r.target_scanner_mm.isApprox(Vec3d(10, 50, -300)));
  EXPECT_EQ(d.events[0].state, "confirmed");
  EXPECT_EQ(d.events[1].state, "warning");
  EXPECT_EQ(d.events[0].evidence["track"], kTrack);
}

TEST(ConfirmationTest, HoldIsConfigurable) {
  ConfirmationOptions o;
  o.hold_s = 1.5;
  Driver dr(o);
  dr.Frame({Tech()});
  const int64_t t0 = dr.t_us;
  EXPECT_FALSE(dr.FrameAt(t0 + 1'499'999, {Tech()}).has_event("confirmed"));
  EXPECT_TRUE(dr.FrameAt(t0 + 1'500'000, {Tech()}).has_event("confirmed"));
}

TEST(ConfirmationTest, WarningLastsOneSecondThenStartMotionOnce) {
  Driver dr;
  dr.HoldUntilConfirmed();
  const int64_t tc = dr.t_us;
  Decision before = dr.FrameAt(tc + 999'999, {Tech()});
  EXPECT_EQ(before.kind, Kind::kNone);
  EXPECT_EQ(dr.m.Tick(Timestamp{tc + 1'050'000}).kind, Kind::kNone);  // ticks never start it
  Decision start = dr.FrameAt(tc + 1'000'000 + 1, {Tech()});
  ASSERT_EQ(start.kind, Kind::kStartMotion);
  ASSERT_TRUE(start.request.has_value());
  EXPECT_EQ(start.request->track_id, kTrack);
  EXPECT_EQ(Kinds(start), (std::vector<std::string>{"start_motion"}));
  for (int k = 0; k < 30; ++k) EXPECT_EQ(dr.Frame({Tech()}).kind, Kind::kNone);  // only once
  Decision moving = dr.m.MotionStarted(dr.now());
  EXPECT_EQ(Kinds(moving), (std::vector<std::string>{"moving"}));
  EXPECT_EQ(dr.m.state(), State::kMoving);
}

TEST(ConfirmationTest, WarningOfExactlyOneSecondStarts) {
  Driver dr;
  dr.HoldUntilConfirmed();
  EXPECT_EQ(dr.FrameAt(dr.t_us + 1'000'000, {Tech()}).kind, Kind::kStartMotion);
}

// ---- the gap rule, track, score ----------------------------------------------------------------

TEST(ConfirmationTest, TwoFrameGapContinuesThreeFrameGapResets) {
  {
    Driver dr;
    for (int k = 0; k < 10; ++k) dr.Frame({Tech()});
    EXPECT_TRUE(dr.Frame({}).events.empty());
    EXPECT_TRUE(dr.Frame({}).events.empty());
    EXPECT_TRUE(dr.Frame({Tech()}).events.empty());  // 2 missing frames: the same dwell
    EXPECT_EQ(dr.m.state(), State::kPending);
  }
  {
    Driver dr;
    for (int k = 0; k < 10; ++k) dr.Frame({Tech()});
    dr.Frame({});
    dr.Frame({});
    Decision d = dr.Frame({});  // the third frame without the OK
    ASSERT_EQ(Kinds(d), (std::vector<std::string>{"cancelled"}));
    EXPECT_EQ(d.events[0].reason, "withdrawn");
    EXPECT_EQ(d.events[0].evidence["cause"], "gap");
    EXPECT_EQ(dr.m.state(), State::kIdle);
  }
}

TEST(ConfirmationTest, DroppedFrameIdsCountAsGap) {
  {
    Driver dr;
    for (int k = 0; k < 10; ++k) dr.Frame({Tech()});
    EXPECT_TRUE(dr.Frame({Tech()}, /*dframe=*/3).events.empty());  // ids 11, 12 never came
    EXPECT_EQ(dr.m.state(), State::kPending);
  }
  {
    Driver dr;
    dr.Frame({Tech()});
    const int64_t t0 = dr.t_us;
    for (int k = 0; k < 9; ++k) dr.Frame({Tech()});
    Decision d = dr.Frame({Tech()}, /*dframe=*/4);  // 3 ids missing: reset, a new dwell here
    EXPECT_EQ(Kinds(d), (std::vector<std::string>{"cancelled", "pending"}));
    EXPECT_EQ(d.events[0].reason, "withdrawn");
    // The new dwell is timed from this frame: 3 s after t0 is not enough.
    EXPECT_FALSE(dr.FrameAt(t0 + 3'000'000, {Tech()}).has_event("confirmed"));
  }
}

TEST(ConfirmationTest, ZeroGapToleranceResetsOnFirstMissedFrame) {
  ConfirmationOptions o;
  o.max_gap_frames = 0;
  Driver dr(o);
  dr.Frame({Tech()});
  EXPECT_TRUE(dr.Frame({}).has_event("cancelled"));
}

TEST(ConfirmationTest, ChangeOfTrackInterruptsAndRestarts) {
  Driver dr;
  for (int k = 0; k < 30; ++k) dr.Frame({Tech(kTrack)});
  Decision d = dr.Frame({Tech(kTrack + 1)});
  ASSERT_EQ(Kinds(d), (std::vector<std::string>{"cancelled", "pending"}));
  EXPECT_EQ(d.events[0].reason, "interrupted");
  EXPECT_EQ(d.events[0].evidence["new_track"], kTrack + 1);
  EXPECT_EQ(dr.m.track(), kTrack + 1);
}

TEST(ConfirmationTest, ScoreDipsOfTwoFramesContinueAThirdResets) {
  Driver dr;
  for (int k = 0; k < 30; ++k) dr.Frame({Tech()});
  HandCandidate low = Tech();
  low.ok_score = 0.49;
  HandCandidate not_ok = Tech();
  not_ok.ok = false;  // the perception's flag counts too
  // Two frames without the OK (under threshold, not ok) from the dwell's track: still pending.
  EXPECT_TRUE(dr.Frame({low}).events.empty());
  EXPECT_TRUE(dr.Frame({not_ok}).events.empty());
  EXPECT_EQ(dr.m.state(), State::kPending);
  EXPECT_TRUE(dr.Frame({Tech()}).events.empty());
  // A dip and a missed frame count together: the third frame without the OK in a row resets.
  dr.Frame({low});
  dr.Frame({});
  Decision d = dr.Frame({low});
  ASSERT_EQ(Kinds(d), (std::vector<std::string>{"cancelled"}));
  EXPECT_EQ(d.events[0].reason, "withdrawn");
  EXPECT_EQ(d.events[0].evidence["cause"], "score");
  EXPECT_EQ(d.events[0].evidence["frames_without_ok"], 3);
  EXPECT_EQ(dr.m.state(), State::kIdle);
}

TEST(ConfirmationTest, DipFramesAreNotSampledAndTheDwellStillEndsAtHoldS) {
  Driver dr;
  const Vec3d p0(10, 50, -300);
  HandCandidate low = Tech(kTrack, p0 + Vec3d(0, 0, 100));  // a dip's target is far off: not sampled
  low.ok_score = 0.3;
  dr.Frame({Tech(kTrack, p0)});
  const int64_t t0 = dr.t_us;
  Decision d;
  for (int k = 1; k <= 90; ++k) d = dr.Frame({k % 10 == 5 ? low : Tech(kTrack, p0)});
  ASSERT_EQ(dr.t_us - t0, 90 * kFrameUs);  // 2.99997 s
  EXPECT_FALSE(d.has_event("confirmed"));
  d = dr.FrameAt(t0 + 3'000'000, {Tech(kTrack, p0)});
  ASSERT_TRUE(d.has_event("confirmed"));
  const Json& c = d.events[0].evidence;
  EXPECT_EQ(c["samples"], 92 - 9);  // 92 frames, 9 dips
  EXPECT_EQ(c["dwell_frames"], 92);
  EXPECT_NEAR(c["spread_mm"].get<double>(), 0.0, 1e-9);
}

TEST(ConfirmationTest, NonFiniteScoreOrPatientFlagEndsTheDwellAtOnce) {
  Driver dr;
  for (int k = 0; k < 30; ++k) dr.Frame({Tech()});
  HandCandidate nan = Tech();
  nan.ok_score = std::nan("");
  Decision d = dr.Frame({nan});
  ASSERT_TRUE(d.has_event("cancelled"));
  EXPECT_EQ(d.events[0].reason, "withdrawn");
  for (int k = 0; k < 30; ++k) dr.Frame({Tech()});
  HandCandidate patient = Tech();
  patient.technician = false;
  EXPECT_TRUE(dr.Frame({patient}).has_event("cancelled"));
}

TEST(ConfirmationTest, DepthDropoutsAndFlatReadingsOfSixFramesContinueTheSeventhCancels) {
  Driver dr;
  for (int k = 0; k < 30; ++k) dr.Frame({Tech()});
  HandCandidate no_target = Tech();
  no_target.target_scanner_mm.reset();
  HandCandidate holes = Tech();
  holes.depth_valid_fraction = 0.1;
  // max_depth_gap_frames (6) frames in a row without a sample while the OK is seen continue; the
  // 7th cancels with its reason.
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(dr.Frame({no_target}).events.empty());
    EXPECT_TRUE(dr.Frame({holes}).events.empty());
  }
  EXPECT_EQ(dr.m.state(), State::kPending);
  Decision d = dr.Frame({holes});
  ASSERT_TRUE(d.has_event("cancelled"));
  EXPECT_EQ(d.events[0].reason, "depth invalid");
  // Within such a run the OK itself may be missing for max_gap_frames (2), not 3.
  {
    Driver g;
    for (int k = 0; k < 30; ++k) g.Frame({Tech()});
    EXPECT_TRUE(g.Frame({holes}).events.empty());
    EXPECT_TRUE(g.Frame({}).events.empty());
    EXPECT_TRUE(g.Frame({}).events.empty());
    EXPECT_TRUE(g.Frame({holes}).events.empty());  // 4 frames without a sample, the OK seen again
    EXPECT_TRUE(g.Frame({}).events.empty());
    EXPECT_TRUE(g.Frame({}).events.empty());
    EXPECT_EQ(g.m.state(), State::kPending);
    Driver g2;
    for (int k = 0; k < 30; ++k) g2.Frame({Tech()});
    EXPECT_TRUE(g2.Frame({holes}).events.empty());
    EXPECT_TRUE(g2.Frame({}).events.empty());
    EXPECT_TRUE(g2.Frame({}).events.empty());
    d = g2.Frame({});  // the OK missing 3 frames in a row (4 without a sample)
    ASSERT_TRUE(d.has_event("cancelled"));
    EXPECT_EQ(d.events[0].reason, "withdrawn");
  }
  // A flat reading inside a dwell (the ring's depth on a finger) is a frame without a sample too;
  // the 7th in a row cancels "flat hand".
  for (int k = 0; k < 30; ++k) dr.Frame({Tech()});
  HandCandidate flat = Tech();
  flat.hand_height_mm = 3.0;
  for (int k = 0; k < 3; ++k) {
    EXPECT_TRUE(dr.Frame({flat}).events.empty());
    EXPECT_TRUE(dr.Frame({holes}).events.empty());
  }
  d = dr.Frame({flat});
  ASSERT_TRUE(d.has_event("cancelled"));
  EXPECT_EQ(d.events[0].reason, "flat hand");
  // And a flat hand never starts a dwell (a photo reads flat in every frame).
  EXPECT_EQ(dr.m.state(), State::kIdle);
  for (int k = 0; k < 10; ++k) EXPECT_FALSE(dr.Frame({flat}).has_event("pending"));
  // Without the options the first dropout, or the first flat frame, cancels.
  {
    ConfirmationOptions o;
    o.depth_dropouts_are_gaps = false;
    Driver strict(o);
    for (int k = 0; k < 30; ++k) strict.Frame({Tech()});
    d = strict.Frame({holes});
    ASSERT_TRUE(d.has_event("cancelled"));
    EXPECT_EQ(d.events[0].reason, "depth invalid");
  }
  {
    ConfirmationOptions o;
    o.flat_frames_are_gaps = false;
    Driver strict(o);
    for (int k = 0; k < 30; ++k) strict.Frame({Tech()});
    d = strict.Frame({flat});
    ASSERT_TRUE(d.has_event("cancelled"));
    EXPECT_EQ(d.events[0].reason, "flat hand");
  }
}

TEST(ConfirmationTest, StrictScoreRuleWhenDipsAreNotGaps) {
  ConfirmationOptions o;
  o.score_dips_are_gaps = false;
  Driver dr(o);
  for (int k = 0; k < 30; ++k) dr.Frame({Tech()});
  HandCandidate low = Tech();
  low.ok_score = 0.49;
  Decision d = dr.Frame({low});
  ASSERT_EQ(Kinds(d), (std::vector<std::string>{"cancelled"}));
  EXPECT_EQ(d.events[0].evidence["cause"], "score");
  EXPECT_EQ(dr.m.state(), State::kIdle);
}

TEST(ConfirmationTest, AnotherHandsOkDuringADipInterrupts) {
  Driver dr;
  for (int k = 0; k < 30; ++k) dr.Frame({Tech()});
  HandCandidate low = Tech();
  low.ok_score = 0.3;
  Decision d = dr.Frame({low, Tech(kTrack + 1)});
  ASSERT_TRUE(d.has_event("cancelled"));
  EXPECT_EQ(d.events[0].reason, "interrupted");
  EXPECT_EQ(dr.m.track(), kTrack + 1);  // a new dwell from the other hand
}

TEST(ConfirmationTest, TooFewOkFramesInTheDwellDoNotConfirm) {
  // Two dips in every five frames: never three in a row, but 60 % OK < min_ok_fraction 0.8.
  Driver dr;
  HandCandidate low = Tech();
  low.ok_score = 0.3;
  bool cancelled = false;
  for (int k = 0; k < 95; ++k) {
    Decision d = dr.Frame({(k % 5 == 1 || k % 5 == 2) ? low : Tech()});
    EXPECT_FALSE(d.has_event("confirmed")) << k;
    for (const WorkflowEvent& e : d.events)
      if (e.kind == "cancelled") {
        cancelled = true;
        EXPECT_EQ(e.evidence["cause"], "ok fraction");
        EXPECT_LT(e.evidence["ok_frames"].get<double>() / e.evidence["dwell_frames"].get<double>(), 0.8);
      }
  }
  EXPECT_TRUE(cancelled);
  // The same pattern with min_ok_fraction and min_sample_fraction 0.5 confirms.
  ConfirmationOptions o;
  o.min_ok_fraction = 0.5;
  o.min_sample_fraction = 0.5;
  Driver lax(o);
  bool confirmed = false;
  for (int k = 0; k < 95 && !confirmed; ++k) confirmed = lax.Frame({(k % 5 == 1 || k % 5 == 2) ? low : Tech()}).has_event("confirmed");
  EXPECT_TRUE(confirmed);
  // Depth holes in three frames of five: the OK in all of them, but 40 % samples <
  // min_sample_fraction 0.6.
  HandCandidate holes = Tech();
  holes.depth_valid_fraction = 0.1;
  Driver dh;
  bool sample_cancel = false;
  for (int k = 0; k < 95; ++k) {
    Decision d = dh.Frame({(k % 5 >= 2) ? holes : Tech()});
    EXPECT_FALSE(d.has_event("confirmed")) << k;
    for (const WorkflowEvent& e : d.events)
      if (e.kind == "cancelled") {
        sample_cancel = true;
        EXPECT_EQ(e.evidence["cause"], "ok fraction");
        EXPECT_EQ(e.evidence["ok_frames"], e.evidence["dwell_frames"]);
        EXPECT_LT(e.evidence["sample_frames"].get<double>() / e.evidence["dwell_frames"].get<double>(), 0.6);
      }
  }
  EXPECT_TRUE(sample_cancel);
}

// ---- spread ------------------------------------------------------------------------------------

// MeasureDwell by hand: the median, the quantile's element, the thirds and the latest samples.
TEST(MeasureDwellTest, MedianQuantileAndDrift) {
  EXPECT_EQ(MeasureDwell({}, 0.8, 5).spread_mm, 0.0);
  {
    const DwellSpread m = MeasureDwell({Vec3d(1, 2, 3)}, 0.8, 5);
    EXPECT_EQ(m.centre, Vec3d(1, 2, 3));
    EXPECT_EQ(m.spread_mm, 0.0);
    EXPECT_EQ(m.drift_mm, 0.0);
  }
  {
    // Even count: the mean of the middle two, per axis.
    const DwellSpread m = MeasureDwell({Vec3d(0, 0, 0), Vec3d(2, 0, 4), Vec3d(4, 0, 0), Vec3d(6, 0, 8)}, 1.0, 30);
    EXPECT_EQ(m.centre, Vec3d(3, 0, 2));
    EXPECT_NEAR(m.spread_mm, std::hypot(3.0, 6.0), 1e-12);  // (6, 0, 8) is the farthest
  }
  // Ten samples at the origin, one 40 mm off (a depth reading through a finger): distances
  // 0 x 10, 40. The 0.8 quantile is element floor(0.8 * 10) = 8: 0; the 1.0 quantile is 40.
  std::vector<Vec3d> v(10, Vec3d::Zero());
  v.insert(v.begin() + 4, Vec3d(0, 0, 40));
  EXPECT_EQ(MeasureDwell(v, 0.8, 5).spread_mm, 0.0);
  EXPECT_EQ(MeasureDwell(v, 1.0, 5).spread_mm, 40.0);
  EXPECT_EQ(MeasureDwell(v, 0.8, 5).drift_mm, 0.0);  // one sample moves no median
  // The latest three of eleven 12 mm off: the latest five's median moves (the thirds count from
  // 15 samples on).
  std::vector<Vec3d> w(8, Vec3d::Zero());
  for (int k = 0; k < 3; ++k) w.push_back(Vec3d(12, 0, 0));
  const DwellSpread mw = MeasureDwell(w, 0.8, 5);
  EXPECT_EQ(mw.centre, Vec3d::Zero());
  EXPECT_EQ(mw.drift_mm, 12.0);
  EXPECT_EQ(MeasureDwell(w, 0.8, 1).drift_mm, 12.0);
  // With recent = 3 the thirds count (11 >= 9; sizes 3, 5, 3): the last third is all off too.
  EXPECT_EQ(MeasureDwell(w, 0.8, 3).drift_mm, 12.0);
  // A glitch alone in a short last third is no drift: 5 samples, the last 40 mm off.
  std::vector<Vec3d> g(4, Vec3d::Zero());
  g.push_back(Vec3d(0, 0, 40));
  EXPECT_EQ(MeasureDwell(g, 0.8, 5).drift_mm, 0.0);
  EXPECT_EQ(MeasureDwell(g, 0.8, 1).drift_mm, 40.0);  // recent 1: the latest sample itself
  // A linear drift of 0..D over n samples: the thirds' medians at about D/6 and 5D/6, the centre
  // at D/2, the latest five's at about D: drift ~ D/2, as the old largest-distance-from-the-mean.
  std::vector<Vec3d> lin;
  for (int k = 0; k <= 90; ++k) lin.push_back(Vec3d(0, 0, 20.0 * k / 90.0));
  const DwellSpread ml = MeasureDwell(lin, 0.8, 5);
  EXPECT_NEAR(ml.centre.z(), 10.0, 1e-9);
  EXPECT_NEAR(ml.drift_mm, 20.0 * 88 / 90.0 - 10.0, 1e-9);  // the latest five's median: sample 88
}

// 91 frames over 3.000 s at one target, every fifth (18 of them) read `glitch_mm` off, as a depth
// reading through a finger does; the request's target is the median and its spread the 0.8
// quantile, so they confirm at the target; with spread_quantile 1 (the largest) they do not.
Decision HoldWithGlitches(Driver& dr, double glitch_mm) {
  const Vec3d p0(10, 50, -300);
  dr.Frame({Tech(kTrack, p0)});
  const int64_t t0 = dr.t_us;
  Decision d;
  for (int k = 1; k <= 90; ++k) {
    const Vec3d t = k % 5 == 4 ? p0 + Vec3d(0, 0, glitch_mm) : p0;
    d = k < 90 ? dr.Frame({Tech(kTrack, t)}) : dr.FrameAt(t0 + 3'000'000, {Tech(kTrack, t)});
    if (d.has_event("cancelled")) return d;
  }
  return d;
}

TEST(ConfirmationTest, OccasionalDepthGlitchesConfirmAtTheMedian) {
  {
    Driver dr;
    Decision d = HoldWithGlitches(dr, 40.0);
    ASSERT_TRUE(d.has_event("confirmed"));
    EXPECT_EQ(dr.m.request()->target_scanner_mm, Vec3d(10, 50, -300));  // the mean would be 7.9 mm off
    EXPECT_EQ(dr.m.request()->spread_mm, 0.0);
    EXPECT_EQ(dr.m.request()->drift_mm, 0.0);
  }
  {
    ConfirmationOptions o;
    o.spread_quantile = 1.0;
    Driver dr(o);
    Decision d = HoldWithGlitches(dr, 40.0);
    ASSERT_TRUE(d.has_event("cancelled"));
    EXPECT_EQ(d.events[0].reason, "hold still");
    EXPECT_EQ(d.events[0].evidence["cause"], "spread");
  }
}

// 88 frames at one target, then the hand moves by d for the last three (2.933-3.000 s): the
// latest five's median moves by d. 9.9 mm confirms (at the old target), 10.1 mm "hold still".
Decision ConfirmWithLastMove(Driver& dr, double d_mm) {
  const Vec3d p0(10, 50, -300);
  dr.Frame({Tech(kTrack, p0)});
  const int64_t t0 = dr.t_us;
  for (int k = 1; k < 88; ++k) dr.Frame({Tech(kTrack, p0)});
  dr.Frame({Tech(kTrack, p0 + Vec3d(0, 0, d_mm))});
  dr.Frame({Tech(kTrack, p0 + Vec3d(0, 0, d_mm))});
  return dr.FrameAt(t0 + 3'000'000, {Tech(kTrack, p0 + Vec3d(0, 0, d_mm))});
}

TEST(ConfirmationTest, AMove9p9ConfirmsAnd10p1SaysHoldStill) {
  {
    Driver dr;
    Decision d = ConfirmWithLastMove(dr, 9.9);
    ASSERT_TRUE(d.has_event("confirmed"));
    EXPECT_NEAR(dr.m.request()->drift_mm, 9.9, 1e-9);
    EXPECT_EQ(dr.m.request()->target_scanner_mm, Vec3d(10, 50, -300));  // the median
  }
  {
    Driver dr;
    Decision d = ConfirmWithLastMove(dr, 10.1);
    ASSERT_EQ(Kinds(d), (std::vector<std::string>{"cancelled", "pending"}));
    EXPECT_EQ(d.events[0].reason, "hold still");
    EXPECT_EQ(d.events[0].evidence["cause"], "drift");
    EXPECT_NEAR(d.events[0].evidence["drift_mm"].get<double>(), 10.1, 1e-9);
    EXPECT_EQ(dr.m.state(), State::kPending);  // restarted from this frame
    EXPECT_FALSE(dr.m.request().has_value());
  }
}

TEST(ConfirmationTest, SlowDriftDuringTheDwellSaysHoldStill) {
  Driver dr;
  bool hold_still = false;
  for (int k = 0; k < 90 && !hold_still; ++k) {
    Decision d = dr.Frame({Tech(kTrack, Vec3d(0, 0, 0.5 * k))});  // 15 mm/s
    for (const auto& e : d.events) hold_still = hold_still || e.reason == "hold still";
    EXPECT_FALSE(d.has_event("confirmed"));
  }
  EXPECT_TRUE(hold_still);
}

// ---- eligibility ------------------------------------------------------------------------------

TEST(ConfirmationTest, TwoEligibleOkHandsAreRefusedOneOperatorOnly) {
  Driver dr;
  Decision d = dr.Frame({Tech(1), Tech(2, Vec3d(200, 50, -100))});
  ASSERT_EQ(Kinds(d), (std::vector<std::string>{"refused"}));
  EXPECT_EQ(d.events[0].reason, "one operator only");
  for (int k = 0; k < 200; ++k) {
    Decision dk = dr.Frame({Tech(1), Tech(2, Vec3d(200, 50, -100))});
    EXPECT_TRUE(dk.events.empty());  // refused once per reason, not every frame
  }
  EXPECT_EQ(dr.m.state(), State::kIdle);
  // During a dwell, a second OK hand cancels it.
  Driver dr2;
  for (int k = 0; k < 30; ++k) dr2.Frame({Tech(1)});
  Decision c = dr2.Frame({Tech(1), Tech(2)});
  ASSERT_EQ(Kinds(c), (std::vector<std::string>{"cancelled"}));
  EXPECT_EQ(c.events[0].reason, "one operator only");
  // A non-eligible second OK hand (a photo) refuses too.
  HandCandidate photo = Tech(3);
  photo.hand_height_mm = 1.0;
  Driver dr3;
  EXPECT_EQ(dr3.Frame({Tech(1), photo}).events.at(0).reason, "one operator only");
}

TEST(ConfirmationTest, PatientHandOkNeverPends) {
  Driver dr;
  HandCandidate patient = Tech(3);
  patient.technician = false;
  int refused = 0;
  for (int k = 0; k < 300; ++k) {
    Decision d = dr.Frame({patient});
    for (const auto& e : d.events) {
      EXPECT_EQ(e.kind, "refused");
      EXPECT_EQ(e.reason, "patient hand");
      ++refused;
    }
    EXPECT_EQ(dr.m.state(), State::kIdle);
  }
  EXPECT_EQ(refused, 1);
  // A patient's OK on the body (under min_hand_height_mm) does not disturb a technician's dwell.
  HandCandidate lying = patient;
  lying.hand_height_mm = 10.0;
  Driver dr3;
  dr3.Frame({Tech(), lying});
  for (int k = 0; k < 95; ++k) dr3.Frame({Tech(), lying});
  EXPECT_EQ(dr3.m.state(), State::kWarning);
}

// Rule 7 against a wrong patient rule: a second technician's hand held over the patient is marked
// the patient's by the association (the twin's two_ok); raised and showing the OK, it is a second
// operator, before the dwell and during it, and it never confirms on its own.
// No patient body in view (the detector lost it: patient_ok 103001's raised arm): whose hands
// are whose is unknown, so no dwell starts, and a dwell counts such a frame as one without the OK.
TEST(ConfirmationTest, NoPatientInViewStartsNoDwell) {
  auto no_patient = [](Driver& dr, std::vector<HandCandidate> hands) {
    dr.frame += 1;
    dr.t_us += kFrameUs;
    WorkflowObservation o{Timestamp{dr.t_us}, dr.frame, true, std::move(hands)};
    o.patient_seen = false;
    return dr.m.Observe(o);
  };
  {
    Driver dr;
    Decision d = no_patient(dr, {Tech()});
    ASSERT_EQ(Kinds(d), (std::vector<std::string>{"refused"}));
    EXPECT_EQ(d.events[0].reason, "patient not seen");
    for (int k = 0; k < 200; ++k) EXPECT_FALSE(no_patient(dr, {Tech()}).has_event("pending"));
    EXPECT_EQ(dr.m.state(), State::kIdle);
  }
  {
    // In a dwell: two frames without the patient are tolerated, the third cancels.
    Driver dr;
    for (int k = 0; k < 30; ++k) dr.Frame({Tech()});
    EXPECT_TRUE(no_patient(dr, {Tech()}).events.empty());
    EXPECT_TRUE(no_patient(dr, {Tech()}).events.empty());
    Decision d = no_patient(dr, {Tech()});
    ASSERT_TRUE(d.has_event("cancelled"));
    EXPECT_EQ(d.events[0].reason, "patient not seen");
    EXPECT_EQ(dr.m.state(), State::kIdle);
    // Isolated frames without it (1 of 6, 83 % with the OK) still confirm.
    Driver ok;
    bool confirmed = false;
    for (int k = 0; k < 200 && !confirmed; ++k)
      confirmed = (k % 6 == 5 ? no_patient(ok, {Tech()}) : ok.Frame({Tech()})).has_event("confirmed");
    EXPECT_TRUE(confirmed);
  }
  {
    // Switched off: the old rule.
    ConfirmationOptions o;
    o.require_patient_seen = false;
    Driver dr(o);
    no_patient(dr, {Tech()});
    EXPECT_EQ(dr.m.state(), State::kPending);
  }
}

// A second hand whose OK the model scores low but steadily (two_ok 100277: 0.15-0.50 in 75 % of
// the frames): sustained over weak_second_ok_fraction (0.6) of the last 15 frames it is a second
// operator; isolated frames, a lying patient hand and the option off are not.
TEST(ConfirmationTest, SustainedWeakSecondOkIsASecondOperator) {
  HandCandidate weak = Tech(3, Vec3d(200, 50, -100));
  weak.technician = false;  // marked the patient's, raised 60 mm
  weak.ok = false;
  weak.ok_score = 0.3;
  {
    // From the first frame: it counts once the history is full (15 frames), and the dwell that
    // started on the first frame is cancelled on the 15th.
    Driver dr;
    Decision first = dr.Frame({Tech(1), weak});
    EXPECT_EQ(Kinds(first), (std::vector<std::string>{"pending"}));
    int cancelled_at = -1;
    Decision c;
    for (int k = 2; k <= 20 && cancelled_at < 0; ++k) {
      c = dr.Frame({Tech(1), weak});
      if (c.has_event("cancelled")) cancelled_at = k;
    }
    EXPECT_EQ(cancelled_at, 15);
    ASSERT_TRUE(c.has_event("cancelled"));
    EXPECT_EQ(c.events[0].reason, "one operator only");
    EXPECT_EQ(c.events[0].evidence["weak_second"]["tracks"], Json::array({3}));
    EXPECT_EQ(c.events[0].evidence["weak_second"]["frames"], 15);
    for (int k = 0; k < 200; ++k) EXPECT_FALSE(dr.Frame({Tech(1), weak}).has_event("pending"));
  }
  {
    // A technician's second hand counts at any height; 9 frames of 15 are enough.
    HandCandidate tech_weak = weak;
    tech_weak.technician = true;
    tech_weak.hand_height_mm.reset();
    Driver dr;
    bool refused = false;
    for (int k = 0; k < 300; ++k) {
      const bool with = k % 5 < 3;  // 3 frames of 5: 9 of 15
      Decision d = with ? dr.Frame({Tech(1), tech_weak}) : dr.Frame({Tech(1)});
      refused = refused || d.has_event("cancelled") || d.has_event("refused");
      EXPECT_FALSE(d.has_event("confirmed")) << "frame " << k;
    }
    EXPECT_TRUE(refused);
  }
  {
    // Isolated frames (2 of 5: 6 of 15), a patient hand lying on the body (10 mm) or over the
    // floor (900 mm) every frame, and a weak score under the threshold (0.14): confirmed.
    HandCandidate lying = weak;
    lying.hand_height_mm = 10.0;
    HandCandidate floor = weak;
    floor.hand_height_mm = 900.0;
    HandCandidate faint = weak;
    faint.ok_score = 0.14;
    for (int variant = 0; variant < 4; ++variant) {
      Driver dr;
      bool confirmed = false;
      for (int k = 0; k < 200 && !confirmed; ++k) {
        std::vector<HandCandidate> hands{Tech(1)};
        if (variant == 0 && k % 5 < 2) hands.push_back(weak);
        if (variant == 1) hands.push_back(lying);
        if (variant == 2) hands.push_back(floor);
        if (variant == 3) hands.push_back(faint);
        confirmed = dr.Frame(hands).has_event("confirmed");
      }
      EXPECT_TRUE(confirmed) << "variant " << variant;
    }
  }
  {
    // Switched off (threshold 0): the sustained weak hand is ignored.
    ConfirmationOptions o;
    o.weak_second_ok_threshold = 0;
    EXPECT_TRUE(ConfirmsAfterAFrameBeside(weak, o));
  }
}

TEST(ConfirmationTest, SecondOkScoreCountsASecondHandButNeverAnOperator) {
  // Dual-crop scoring: ok_score is the lower of a hand's two crops' scores, second_ok_score the
  // higher. A hand OK on one crop only never starts or keeps a dwell, yet beside an operator's OK
  // it is a second OK hand: refused, or a dwell cancelled, "one operator only".
  HandCandidate one_crop = Tech(2, Vec3d(200, 50, -100));
  one_crop.ok = false;
  one_crop.ok_score = 0.2;
  one_crop.second_ok_score = 0.8;
  {
    Driver dr;
    for (int k = 0; k < 300; ++k) {
      Decision d = dr.Frame({one_crop});
      EXPECT_FALSE(d.has_event("pending")) << "frame " << k;
    }
    EXPECT_EQ(dr.m.state(), State::kIdle);
  }
  {
    Driver dr;
    Decision d = dr.Frame({Tech(1), one_crop});
    ASSERT_EQ(Kinds(d), (std::vector<std::string>{"refused"}));
    EXPECT_EQ(d.events[0].reason, "one operator only");
    EXPECT_EQ(d.events[0].evidence["second_score"], Json::array({2}));
    for (int k = 0; k < 200; ++k) EXPECT_FALSE(dr.Frame({Tech(1), one_crop}).has_event("pending"));
  }
  {
    Driver dr;
    for (int k = 0; k < 30; ++k) dr.Frame({Tech(1)});
    Decision c = dr.Frame({Tech(1), one_crop});
    ASSERT_EQ(Kinds(c), (std::vector<std::string>{"cancelled"}));
    EXPECT_EQ(c.events[0].reason, "one operator only");
  }
  {
    // Raised and marked the patient's, OK on one crop: a second operator too; lying on the body
    // (10 mm): not, and the operator confirms.
    HandCandidate raised = one_crop;
    raised.technician = false;
    Driver dr;
    EXPECT_EQ(dr.Frame({Tech(1), raised}).events.at(0).reason, "one operator only");
    HandCandidate lying = raised;
    lying.hand_height_mm = 10.0;
    EXPECT_TRUE(ConfirmsAfterAFrameBeside(lying));
  }
  {
    // Both scores under the threshold, the higher one sustained over the weak second threshold:
    // a weak second OK, as the same score in ok_score would be.
    HandCandidate weak = one_crop;
    weak.second_ok_score = 0.3;
    weak.ok_score = 0.05;
    Driver dr;
    bool cancelled = false;
    for (int k = 0; k < 30; ++k) cancelled = dr.Frame({Tech(1), weak}).has_event("cancelled") || cancelled;
    EXPECT_TRUE(cancelled);
    // NaN (no second score): the hand counts with its ok_score (0.05: nothing), and the operator
    // confirms.
    HandCandidate none = weak;
    none.second_ok_score = std::numeric_limits<double>::quiet_NaN();
    Driver dr2;
    bool confirmed = false;
    for (int k = 0; k < 200 && !confirmed; ++k) confirmed = dr2.Frame({Tech(1), none}).has_event("confirmed");
    EXPECT_TRUE(confirmed);
  }
  {
    // The operator's own hand at ok_score under the threshold and second_ok_score over it, alone:
    // no second hand, the dwell does not grow (a frame without the OK), and nothing is refused.
    HandCandidate dip = Tech(1);
    dip.ok_score = 0.3;
    dip.ok = false;
    dip.second_ok_score = 0.9;
    Driver dr;
    for (int k = 0; k < 30; ++k) dr.Frame({Tech(1)});
    Decision d = dr.Frame({dip});
    EXPECT_FALSE(d.has_event("cancelled"));
    EXPECT_EQ(dr.m.state(), State::kPending);
  }
}

TEST(ConfirmationTest, RaisedPatientMarkedOkHandIsASecondOperator) {
  HandCandidate raised = Tech(3, Vec3d(200, 50, -100));
  raised.technician = false;  // hand_height_mm 60: off the body
  Driver dr;
  Decision d = dr.Frame({Tech(1), raised});
  ASSERT_EQ(Kinds(d), (std::vector<std::string>{"refused"}));
  EXPECT_EQ(d.events[0].reason, "one operator only");
  EXPECT_EQ(d.events[0].evidence["tracks"], Json::array({1}));
  EXPECT_EQ(d.events[0].evidence["patient_marked"], Json::array({3}));
  for (int k = 0; k < 300; ++k) {
    Decision dk = dr.Frame({Tech(1), raised});
    EXPECT_FALSE(dk.has_event("pending"));
    EXPECT_FALSE(dk.has_event("confirmed"));
  }
  EXPECT_EQ(dr.m.state(), State::kIdle);
  // During the dwell: one frame of it cancels.
  Driver dr2;
  for (int k = 0; k < 60; ++k) dr2.Frame({Tech(1)});
  Decision c = dr2.Frame({Tech(1), raised});
  ASSERT_TRUE(c.has_event("cancelled"));
  EXPECT_EQ(c.events[0].reason, "one operator only");
  EXPECT_EQ(dr2.m.state(), State::kIdle);
  // The second hand gone, a new dwell starts only operator_clear_s (0.5 s) after its last frame.
  const int64_t second_at = dr2.t_us;
  int64_t pending_at = -1;
  for (int k = 0; k < 40 && pending_at < 0; ++k)
    if (dr2.Frame({Tech(1)}).has_event("pending")) pending_at = dr2.t_us;
  ASSERT_GT(pending_at, 0);
  EXPECT_GE(pending_at - second_at, 500'000);
  EXPECT_LT(pending_at - second_at, 500'000 + kFrameUs + 1);
  // Flickering (in one frame of three): no dwell starts in its gaps, no prompt flickers.
  Driver dr3;
  for (int k = 0; k < 400; ++k) {
    Decision dk = k % 3 == 0 ? dr3.Frame({Tech(1), raised}) : dr3.Frame({Tech(1)});
    EXPECT_FALSE(dk.has_event("pending")) << "frame " << k;
    EXPECT_FALSE(dk.has_event("confirmed"));
  }
  // Its score under the threshold, or its height unknown: not an OK hand beside the technician's.
  HandCandidate weak = raised;
  weak.ok_score = 0.3;
  HandCandidate no_height = raised;
  no_height.hand_height_mm.reset();
  Driver dr4;
  dr4.Frame({Tech(1), weak});
  EXPECT_EQ(dr4.m.state(), State::kPending);
  EXPECT_TRUE(dr4.HoldUntilConfirmed(Tech(1)).has_event("confirmed"));
  Driver dr5;
  dr5.Frame({Tech(1), no_height});
  EXPECT_EQ(dr5.m.state(), State::kPending);
  // A patient's hand beside the table reads the floor through its ring (900 mm): not over the
  // patient, not a second operator; at raised_patient_max_height_mm (400) still one.
  HandCandidate over_floor = raised;
  over_floor.hand_height_mm = 900.0;
  EXPECT_TRUE(ConfirmsAfterAFrameBeside(over_floor));
  HandCandidate at_limit = raised;
  at_limit.hand_height_mm = 400.0;
  Driver dr8;
  EXPECT_EQ(dr8.Frame({Tech(1), at_limit}).events.at(0).reason, "one operator only");
  // Switched off, the patient-marked hand is ignored beside a technician's (the old rule).
  ConfirmationOptions off;
  off.raised_patient_ok_is_operator = false;
  Driver dr6(off);
  dr6.Frame({Tech(1), raised});
  for (int k = 0; k < 95; ++k) dr6.Frame({Tech(1), raised});
  EXPECT_EQ(dr6.m.state(), State::kWarning);
}

TEST(ConfirmationTest, PlaneFallbackTargetNeverConfirms) {
  Driver dr;
  HandCandidate fb = Tech();
  fb.target_from_depth = false;
  for (int k = 0; k < 300; ++k) {
    Decision d = dr.Frame({fb});
    EXPECT_FALSE(d.has_event("pending"));
    EXPECT_EQ(dr.m.state(), State::kIdle);
    if (k == 0) {
      EXPECT_EQ(d.events.at(0).reason, "plane fallback target");
    }
  }
  // A fallback frame in the middle of a dwell cancels it.
  Driver dr2;
  for (int k = 0; k < 30; ++k) dr2.Frame({Tech()});
  Decision d = dr2.Frame({fb});
  ASSERT_EQ(Kinds(d), (std::vector<std::string>{"cancelled"}));
  EXPECT_EQ(d.events[0].reason, "plane fallback target");
  // No target at all, or a non-finite one.
  HandCandidate none = Tech();
  none.target_scanner_mm.reset();
  EXPECT_EQ(Driver().Frame({none}).events.at(0).reason, "no target");
  HandCandidate inf = Tech(kTrack, Vec3d(0, std::numeric_limits<double>::infinity(), 0));
  EXPECT_EQ(Driver().Frame({inf}).events.at(0).reason, "target not finite");
}

TEST(ConfirmationTest, FlatHandAndInvalidDepthAreRefused) {
  HandCandidate flat = Tech();
  flat.hand_height_mm = 2.0;  // a photo / screen
  Decision d = Driver().Frame({flat});
  ASSERT_EQ(Kinds(d), (std::vector<std::string>{"refused"}));
  EXPECT_EQ(d.events[0].reason, "flat hand");
  HandCandidate edge = Tech();
  edge.hand_height_mm = 29.9;
  EXPECT_EQ(Driver().Frame({edge}).events.at(0).reason, "flat hand");
  edge.hand_height_mm = 30.0;
  EXPECT_EQ(Driver().Frame({edge}).events.at(0).kind, "pending");
  HandCandidate unknown = Tech();
  unknown.hand_height_mm.reset();
  EXPECT_EQ(Driver().Frame({unknown}).events.at(0).reason, "hand height unknown");
  HandCandidate holes = Tech();
  holes.depth_valid_fraction = 0.29;
  EXPECT_EQ(Driver().Frame({holes}).events.at(0).reason, "depth invalid");
}

// ---- re-arm ------------------------------------------------------------------------------------

TEST(ConfirmationTest, RearmsOnlyAfterTheHandHasLeft) {
  Driver dr;
  dr.HoldUntilConfirmed();
  dr.HoldUntilStart();
  dr.m.MotionStarted(dr.now());
  for (int k = 0; k < 60; ++k) dr.Frame({Tech()});
  EXPECT_EQ(Kinds(dr.m.MotionDone(dr.now())), (std::vector<std::string>{"done"}));
  EXPECT_EQ(dr.m.state(), State::kDone);
  // The hand stays up for 10 s: no new dwell.
  for (int k = 0; k < 300; ++k) {
    Decision d = dr.Frame({Tech()});
    EXPECT_TRUE(d.events.empty());
    EXPECT_EQ(dr.m.state(), State::kDone);
  }
  // A new track id for the same raised hand does not re-arm either.
  for (int k = 0; k < 60; ++k) EXPECT_TRUE(dr.Frame({Tech(kTrack + 5)}).events.empty());
  // Lowered: 0.99 s without an OK is not enough, 1.0 s is.
  const int64_t t_last_ok = dr.t_us;
  EXPECT_TRUE(dr.FrameAt(t_last_ok + 990'000, {}).events.empty());
  EXPECT_EQ(dr.m.state(), State::kDone);
  Decision re = dr.FrameAt(t_last_ok + 1'000'000, {});
  EXPECT_EQ(Kinds(re), (std::vector<std::string>{"rearmed"}));
  EXPECT_EQ(dr.m.state(), State::kIdle);
  EXPECT_TRUE(dr.m.armed());
  EXPECT_EQ(Kinds(dr.Frame({Tech()})), (std::vector<std::string>{"pending"}));
}

TEST(ConfirmationTest, UnhealthyFramesRestartTheRearmWait) {
  Driver dr;
  EXPECT_EQ(Kinds(dr.m.Reset(dr.now(), "console")), (std::vector<std::string>{"reset"}));
  EXPECT_FALSE(dr.m.armed());
  const int64_t t_reset = dr.t_us;
  dr.FrameAt(t_reset + 900'000, {});
  dr.frame += 1;
  dr.t_us += kFrameUs;
  dr.m.Observe(WorkflowObservation{dr.now(), dr.frame, false, {}});  // blind frame
  EXPECT_FALSE(dr.FrameAt(t_reset + 1'100'000, {}).has_event("rearmed"));
  // While unarmed, a raised hand is told to go down first (once).
  EXPECT_EQ(dr.Frame({Tech()}).events.at(0).reason, "lower the hand first");
  EXPECT_TRUE(dr.Frame({Tech()}).events.empty());
  const int64_t t_ok = dr.t_us;
  EXPECT_TRUE(dr.FrameAt(t_ok + 1'000'000, {}).has_event("rearmed"));
}

// ---- latched states, stops ---------------------------------------------------------------------

TEST(ConfirmationTest, FaultIsLatchedUntilResetAndResetNeverMoves) {
  Driver dr;
  dr.HoldUntilConfirmed();
  dr.HoldUntilStart();
  dr.m.MotionStarted(dr.now());
  Decision f = dr.m.MotionFault(dr.now(), "position feedback frozen");
  EXPECT_EQ(f.kind, Kind::kStop);
  EXPECT_EQ(f.reason, "position feedback frozen");
  EXPECT_EQ(Kinds(f), (std::vector<std::string>{"stop", "fault"}));
  EXPECT_EQ(dr.m.state(), State::kFault);
  for (int k = 0; k < 600; ++k) {  // 20 s of perfect OK frames, ticks, a done report
    Decision d = dr.Frame({Tech()});
    EXPECT_EQ(d.kind, Kind::kNone);
    EXPECT_EQ(dr.m.state(), State::kFault);
    EXPECT_EQ(dr.m.Tick(dr.now()).kind, Kind::kNone);
  }
  EXPECT_EQ(dr.m.MotionDone(dr.now()).kind, Kind::kNone);
  EXPECT_EQ(dr.m.OperatorStop(dr.now()).kind, Kind::kStop);
  EXPECT_EQ(dr.m.state(), State::kFault);  // a stop does not weaken the latch
  EXPECT_EQ(dr.m.MotionStarted(dr.now()).kind, Kind::kStop);
  EXPECT_EQ(dr.m.state(), State::kFault);
  Decision r = dr.m.Reset(dr.now(), "service engineer");
  EXPECT_EQ(r.kind, Kind::kNone);
  EXPECT_EQ(Kinds(r), (std::vector<std::string>{"reset"}));
  EXPECT_EQ(r.events[0].reason, "service engineer");
  EXPECT_EQ(r.events[0].evidence["from"], "fault");
  EXPECT_EQ(dr.m.state(), State::kIdle);
  EXPECT_FALSE(dr.m.request().has_value());
  // Reset never leads to moving: a motion report right after it is a fault.
  EXPECT_EQ(dr.m.MotionStarted(dr.now()).kind, Kind::kStop);
  EXPECT_EQ(dr.m.state(), State::kFault);
}

TEST(ConfirmationTest, ResetDuringMotionStopsAndGoesIdle) {
  Driver dr;
  dr.HoldUntilConfirmed();
  dr.HoldUntilStart();
  dr.m.MotionStarted(dr.now());
  Decision r = dr.m.Reset(dr.now(), "console reset");
  EXPECT_EQ(r.kind, Kind::kStop);
  EXPECT_EQ(Kinds(r), (std::vector<std::string>{"stop", "reset"}));
  EXPECT_EQ(dr.m.state(), State::kIdle);
  EXPECT_FALSE(dr.m.armed());
}

TEST(ConfirmationTest, OperatorStopDuringWarningAndMovingStopsLatched) {
  for (bool moving : {false, true}) {
    SCOPED_TRACE(moving ? "moving" : "warning");
    Driver dr;
    dr.HoldUntilConfirmed();
    if (moving) {
      dr.HoldUntilStart();
      dr.m.MotionStarted(dr.now());
    }
    Decision s = dr.m.OperatorStop(dr.now());
    EXPECT_EQ(s.kind, Kind::kStop);
    EXPECT_EQ(s.reason, "operator stop");
    EXPECT_EQ(Kinds(s), (std::vector<std::string>{"stop", "cancelled"}));
    EXPECT_EQ(dr.m.state(), State::kCancelled);
    for (int k = 0; k < 300; ++k) {
      Decision d = dr.Frame({Tech()});
      EXPECT_NE(d.kind, Kind::kStartMotion);
      EXPECT_EQ(dr.m.state(), State::kCancelled);
    }
    dr.m.Reset(dr.now(), "operator");
    EXPECT_EQ(dr.m.state(), State::kIdle);
  }
}

TEST(ConfirmationTest, OperatorStopInIdleLatchesToo) {
  Driver dr;
  EXPECT_EQ(dr.m.OperatorStop(dr.now()).kind, Kind::kStop);
  EXPECT_EQ(dr.m.state(), State::kCancelled);
  for (int k = 0; k < 200; ++k) dr.Frame({Tech()});
  EXPECT_EQ(dr.m.state(), State::kCancelled);
}

TEST(ConfirmationTest, HoldModeEnableLostStopsAfterMoreThanEnableMaxGap) {
  // 30 FPS: frames 33.3, 66.7, 100.0 ms after the last enable frame keep the enable (<= 120 ms),
  // the frame at 133.3 ms stops.
  for (bool moving : {false, true}) {
    SCOPED_TRACE(moving ? "moving" : "warning");
    Driver dr;
    dr.HoldUntilConfirmed();
    if (moving) {
      dr.HoldUntilStart();
      dr.m.MotionStarted(dr.now());
    }
    const State s = dr.m.state();
    for (int k = 0; k < 3; ++k) EXPECT_EQ(dr.Frame({}).kind, Kind::kNone) << k;
    EXPECT_EQ(dr.m.state(), s);
    Decision d = dr.Frame({});
    EXPECT_EQ(d.kind, Kind::kStop);
    EXPECT_EQ(d.reason, "enable lost");
    EXPECT_EQ(dr.m.state(), State::kCancelled);
  }
  // Exact boundary by capture time: 120.000 ms keeps it, 120.001 ms loses it.
  for (int64_t gap_us : {120000, 120001}) {
    Driver dr;
    dr.HoldUntilConfirmed();
    dr.HoldUntilStart();
    dr.m.MotionStarted(dr.now());
    const int64_t last = dr.t_us;
    const Decision d = dr.FrameAt(last + gap_us, {});
    EXPECT_EQ(d.kind, gap_us == 120000 ? Kind::kNone : Kind::kStop) << gap_us;
  }
  // Another hand's OK is not the enable.
  Driver dr;
  dr.HoldUntilConfirmed();
  dr.HoldUntilStart();
  dr.m.MotionStarted(dr.now());
  for (int k = 0; k < 3; ++k) dr.Frame({Tech(kTrack + 1)});
  const Decision lost = dr.Frame({Tech(kTrack + 1)});
  EXPECT_EQ(lost.reason, "enable lost");
  // The audit log says why: here the confirming track is not in the frame at all.
  bool found = false;
  for (const WorkflowEvent& e : lost.events)
    if (e.reason == "enable lost" && e.evidence.contains("why")) {
      found = true;
      EXPECT_EQ(e.evidence["why"], "confirming track not in the frame");
      EXPECT_TRUE(e.evidence["track_ok_score"].is_null());
    }
  EXPECT_TRUE(found);
}

TEST(ConfirmationTest, HoldModeEnableHasHysteresis) {
  // After confirmation the confirming track keeps the enable down to enable_ok_threshold (0.25)
  // — a score that would never start a dwell — and loses it below.
  Driver dr;
  dr.HoldUntilConfirmed();
  dr.HoldUntilStart();
  dr.m.MotionStarted(dr.now());
  HandCandidate weak = Tech();
  weak.ok = false;
  weak.ok_score = 0.25;
  for (int k = 0; k < 30; ++k) EXPECT_EQ(dr.Frame({weak}).kind, Kind::kNone) << k;
  EXPECT_EQ(dr.m.state(), State::kMoving);
  weak.ok_score = 0.24;
  for (int k = 0; k < 3; ++k) EXPECT_EQ(dr.Frame({weak}).kind, Kind::kNone) << k;
  const Decision lost = dr.Frame({weak});
  EXPECT_EQ(lost.reason, "enable lost");
  int explained = 0;
  for (const WorkflowEvent& e : lost.events)
    if (e.reason == "enable lost" && e.evidence.contains("why")) {
      ++explained;
      EXPECT_EQ(e.evidence["why"], "OK score under the enable threshold");
      EXPECT_DOUBLE_EQ(e.evidence["track_ok_score"].get<double>(), 0.24);
    }
  EXPECT_GE(explained, 1);
  // The patient's hand with the confirming track id (association flipped) does not hold it.
  Driver d2;
  d2.HoldUntilConfirmed();
  HandCandidate patient = Tech();
  patient.technician = false;
  for (int k = 0; k < 3; ++k) d2.Frame({patient});
  EXPECT_EQ(d2.Frame({patient}).reason, "enable lost");
}

TEST(ConfirmationTest, EnableOptionsAreValidated) {
  ConfirmationOptions o;
  o.enable_ok_threshold = 0.6;  // above ok_threshold 0.5
  EXPECT_FALSE(o.Validate().ok());
  o.enable_ok_threshold = 0.0;
  EXPECT_FALSE(o.Validate().ok());
  o.enable_ok_threshold = 0.5;
  EXPECT_TRUE(o.Validate().ok());
  o.enable_max_gap_s = 0.21;
  EXPECT_NE(o.Validate().message().find("enable_max_gap_s"), std::string::npos);
  o.enable_max_gap_s = 0.2;
  EXPECT_TRUE(o.Validate().ok());
}

TEST(ConfirmationTest, HoldModeNeedsNoDepthDuringMotion) {
  Driver dr;
  dr.HoldUntilConfirmed();
  dr.HoldUntilStart();
  dr.m.MotionStarted(dr.now());
  HandCandidate moving_hand = Tech(kTrack, Vec3d(0, 0, 400));  // the table moves under it
  moving_hand.target_from_depth = false;
  moving_hand.hand_height_mm = 5.0;
  for (int k = 0; k < 100; ++k) EXPECT_EQ(dr.Frame({moving_hand}).kind, Kind::kNone);
  EXPECT_EQ(dr.m.state(), State::kMoving);
}

TEST(ConfirmationTest, TriggerModeDoesNotNeedTheSign) {
  ConfirmationOptions o;
  o.enable = EnableMode::kTrigger;
  Driver dr(o);
  dr.HoldUntilConfirmed();
  const int64_t tc = dr.t_us;
  for (int k = 0; k < 10; ++k) EXPECT_EQ(dr.Frame({}).kind, Kind::kNone);
  EXPECT_EQ(dr.FrameAt(tc + 1'000'000, {}).kind, Kind::kStartMotion);
  dr.m.MotionStarted(dr.now());
  for (int k = 0; k < 150; ++k) EXPECT_EQ(dr.Frame({}).kind, Kind::kNone);
  EXPECT_EQ(dr.m.state(), State::kMoving);
  // The camera still matters (rule 15).
  Decision d = dr.Frame({}, 1, /*healthy=*/false);
  EXPECT_EQ(d.kind, Kind::kStop);
  EXPECT_EQ(d.reason, "camera unhealthy");
}

TEST(ConfirmationTest, StaleCameraStopsOnTick) {
  Driver dr;
  dr.HoldUntilConfirmed();
  dr.HoldUntilStart();
  dr.m.MotionStarted(dr.now());
  const int64_t t_frame = dr.t_us;
  EXPECT_EQ(dr.m.Tick(Timestamp{t_frame + 100'000}).kind, Kind::kNone);  // 100 ms: still fresh
  Decision d = dr.m.Tick(Timestamp{t_frame + 100'001});
  EXPECT_EQ(d.kind, Kind::kStop);
  EXPECT_EQ(d.reason, "camera stale");
  EXPECT_EQ(dr.m.state(), State::kCancelled);
  // A stale camera during a dwell cancels it.
  Driver dr2;
  dr2.Frame({Tech()});
  EXPECT_EQ(dr2.m.Tick(Timestamp{dr2.t_us + 150'000}).events.at(0).reason, "camera stale");
  EXPECT_EQ(dr2.m.state(), State::kIdle);
}

TEST(ConfirmationTest, NonMonotonicFramesCancelOrStop) {
  Driver dr;
  for (int k = 0; k < 10; ++k) dr.Frame({Tech()});
  Decision d =
      dr.m.Observe(WorkflowObservation{Timestamp{dr.t_us + kFrameUs}, dr.frame, true, {Tech()}});
  EXPECT_EQ(d.events.at(0).reason, "frame id not increasing");
  EXPECT_EQ(dr.m.state(), State::kIdle);
  Driver dr2;
  dr2.HoldUntilConfirmed();
  Decision s =
      dr2.m.Observe(WorkflowObservation{Timestamp{dr2.t_us - 1}, dr2.frame + 1, true, {Tech()}});
  EXPECT_EQ(s.kind, Kind::kStop);
  EXPECT_EQ(s.reason, "timestamp not increasing");
}

TEST(ConfirmationTest, ProtocolErrorsFault) {
  Driver dr;
  dr.HoldUntilConfirmed();
  Decision d = dr.m.MotionStarted(dr.now());  // before start_motion
  EXPECT_EQ(d.kind, Kind::kStop);
  EXPECT_EQ(d.reason, "motion started without a request");
  EXPECT_EQ(dr.m.state(), State::kFault);
  Driver dr2;
  EXPECT_EQ(dr2.m.MotionDone(dr2.now()).reason, "motion done without a motion");
  EXPECT_EQ(dr2.m.state(), State::kFault);
}

// ---- sinks -------------------------------------------------------------------------------------

struct RecordingSink : EventSink {
  std::vector<WorkflowEvent> events;
  void OnEvent(const WorkflowEvent& e) override { events.push_back(e); }
};

TEST(ConfirmationTest, SinksReceiveEveryEventInOrder) {
  RecordingSink a, b;
  Driver dr;
  dr.m.AddSink(&a);
  dr.m.AddSink(&b);
  std::vector<WorkflowEvent> returned;
  auto keep = [&](const Decision& d) {
    returned.insert(returned.end(), d.events.begin(), d.events.end());
  };
  for (int k = 0; k < 200; ++k) keep(dr.Frame({Tech()}));
  keep(dr.m.MotionStarted(dr.now()));
  keep(dr.m.MotionDone(dr.now()));
  ASSERT_EQ(a.events.size(), returned.size());
  ASSERT_EQ(b.events.size(), returned.size());
  std::vector<std::string> kinds;
  for (size_t i = 0; i < returned.size(); ++i) {
    EXPECT_EQ(a.events[i].kind, returned[i].kind);
    EXPECT_EQ(a.events[i].t, returned[i].t);
    kinds.push_back(returned[i].kind);
  }
  EXPECT_EQ(kinds, (std::vector<std::string>{"pending", "confirmed", "warning", "start_motion",
                                             "moving", "done"}));
}

// ---- options -----------------------------------------------------------------------------------

TEST(ConfirmationTest, OptionsAreValidated) {
  auto bad = [](auto mutate, const char* field) {
    ConfirmationOptions o;
    mutate(o);
    EXPECT_THAT(ConfirmationMachine::Create(o).status(),
                StatusIs(StatusCode::kInvalidArgument, HasSubstr(field)));
  };
  bad([](ConfirmationOptions& o) { o.hold_s = 0; }, "hold_s");
  bad([](ConfirmationOptions& o) { o.hold_s = std::nan(""); }, "hold_s");
  bad([](ConfirmationOptions& o) { o.max_gap_frames = -1; }, "max_gap_frames");
  bad([](ConfirmationOptions& o) { o.max_spread_mm = 0; }, "max_spread_mm");
  bad([](ConfirmationOptions& o) { o.min_sample_fraction = 1.1; }, "min_sample_fraction");
  bad([](ConfirmationOptions& o) { o.max_depth_gap_frames = 1; }, "max_depth_gap_frames");
  bad([](ConfirmationOptions& o) { o.max_depth_gap_frames = 31; }, "max_depth_gap_frames");
  bad([](ConfirmationOptions& o) { o.weak_second_ok_threshold = -0.1; }, "weak_second_ok_threshold");
  bad([](ConfirmationOptions& o) { o.weak_second_ok_threshold = 0.5; }, "weak_second_ok_threshold");
  bad([](ConfirmationOptions& o) { o.weak_second_ok_frames = 0; }, "weak_second_ok_frames");
  bad([](ConfirmationOptions& o) { o.weak_second_ok_fraction = 0; }, "weak_second_ok_fraction");
  bad([](ConfirmationOptions& o) { o.spread_quantile = 0; }, "spread_quantile");
  bad([](ConfirmationOptions& o) { o.spread_quantile = 1.01; }, "spread_quantile");
  bad([](ConfirmationOptions& o) { o.spread_quantile = NAN; }, "spread_quantile");
  bad([](ConfirmationOptions& o) { o.max_drift_mm = 0; }, "max_drift_mm");
  bad([](ConfirmationOptions& o) { o.max_drift_mm = INFINITY; }, "max_drift_mm");
  bad([](ConfirmationOptions& o) { o.drift_recent_samples = 0; }, "drift_recent_samples");
  bad([](ConfirmationOptions& o) { o.drift_recent_samples = 31; }, "drift_recent_samples");
  bad([](ConfirmationOptions& o) { o.min_ok_fraction = 1.01; }, "min_ok_fraction");
  bad([](ConfirmationOptions& o) { o.min_ok_fraction = std::nan(""); }, "min_ok_fraction");
  bad([](ConfirmationOptions& o) { o.ok_threshold = 1.5; }, "ok_threshold");
  bad([](ConfirmationOptions& o) { o.min_hand_height_mm = -1; }, "min_hand_height_mm");
  bad([](ConfirmationOptions& o) { o.min_depth_valid_fraction = 2; }, "min_depth_valid_fraction");
  bad([](ConfirmationOptions& o) { o.warning_s = 0.999; }, "rule 13");
  bad([](ConfirmationOptions& o) { o.rearm_clear_s = -1; }, "rearm_clear_s");
  bad([](ConfirmationOptions& o) { o.operator_clear_s = -0.1; }, "operator_clear_s");
  bad([](ConfirmationOptions& o) { o.raised_patient_max_height_mm = 20; }, "raised_patient_max_height_mm");
  bad([](ConfirmationOptions& o) { o.max_frame_age_s = 0; }, "max_frame_age_s");
  GPOS_EXPECT_OK(ConfirmationMachine::Create({}));
  EXPECT_EQ(ParseEnableMode("trigger").value(), EnableMode::kTrigger);
  EXPECT_THAT(ParseEnableMode("toggle").status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("'toggle'")));
  EXPECT_EQ(ConfirmationOptions{}.ToJson()["enable"], "hold");
}

// ---- the (state, event) -> state table ---------------------------------------------------------

enum class From { kIdle, kPending, kWarning, kWarningStarted, kMoving, kDone, kCancelled, kFault };

Driver Reach(From from) {
  Driver dr;
  if (from == From::kIdle) return dr;
  dr.Frame({Tech()});
  if (from == From::kPending) return dr;
  dr.HoldUntilConfirmed();
  if (from == From::kWarning) return dr;
  dr.HoldUntilStart();
  if (from == From::kWarningStarted) return dr;
  dr.m.MotionStarted(dr.now());
  for (int k = 0; k < 10; ++k) dr.Frame({Tech()});
  if (from == From::kMoving) return dr;
  if (from == From::kDone) {
    dr.m.MotionDone(dr.now());
  } else if (from == From::kCancelled) {
    dr.m.OperatorStop(dr.now());
  } else {
    dr.m.MotionFault(dr.now(), "overspeed");
  }
  return dr;
}

struct Row {
  From from;
  const char* event;
  State to;
  Kind decision;
};

Decision Apply(Driver& dr, const std::string& event) {
  if (event == "ok") return dr.Frame({Tech()});
  if (event == "gap4") return dr.Frame({}, 4);  // 4 frame ids (133 ms) without the OK: over both gaps
  if (event == "unhealthy") return dr.Frame({Tech()}, 1, false);
  if (event == "stale") return dr.m.Tick(Timestamp{dr.t_us + 100'001});
  if (event == "started") return dr.m.MotionStarted(dr.now());
  if (event == "done") return dr.m.MotionDone(dr.now());
  if (event == "fault") return dr.m.MotionFault(dr.now(), "table fault");
  if (event == "stop") return dr.m.OperatorStop(dr.now());
  if (event == "cancel") return dr.m.Cancel(dr.now(), "manual table input");
  if (event == "reset") return dr.m.Reset(dr.now(), "reset");
  ADD_FAILURE() << event;
  return {};
}

const char* FromName(From f) {
  const char* names[] = {"idle",   "pending", "warning",   "warning(started)",
                         "moving", "done",    "cancelled", "fault"};
  return names[static_cast<int>(f)];
}

TEST(ConfirmationTest, StateEventTable) {
  using S = State;
  const Kind N = Kind::kNone, X = Kind::kStop;
  const std::vector<Row> table = {
      // from idle (armed)
      {From::kIdle, "ok", S::kPending, N},
      {From::kIdle, "gap4", S::kIdle, N},
      {From::kIdle, "unhealthy", S::kIdle, N},
      {From::kIdle, "stale", S::kIdle, N},
      {From::kIdle, "started", S::kFault, X},
      {From::kIdle, "done", S::kFault, X},
      {From::kIdle, "fault", S::kFault, X},
      {From::kIdle, "stop", S::kCancelled, X},
      {From::kIdle, "cancel", S::kCancelled, X},
      {From::kIdle, "reset", S::kIdle, N},
      // from pending
      {From::kPending, "ok", S::kPending, N},
      {From::kPending, "gap4", S::kIdle, N},
      {From::kPending, "unhealthy", S::kIdle, N},
      {From::kPending, "stale", S::kIdle, N},
      {From::kPending, "started", S::kFault, X},
      {From::kPending, "done", S::kFault, X},
      {From::kPending, "fault", S::kFault, X},
      {From::kPending, "stop", S::kCancelled, X},
      {From::kPending, "cancel", S::kCancelled, X},
      {From::kPending, "reset", S::kIdle, N},
      // from warning, before start_motion
      {From::kWarning, "ok", S::kWarning, N},
      {From::kWarning, "gap4", S::kCancelled, X},
      {From::kWarning, "unhealthy", S::kCancelled, X},
      {From::kWarning, "stale", S::kCancelled, X},
      {From::kWarning, "started", S::kFault, X},
      {From::kWarning, "done", S::kFault, X},
      {From::kWarning, "fault", S::kFault, X},
      {From::kWarning, "stop", S::kCancelled, X},
      {From::kWarning, "cancel", S::kCancelled, X},
      {From::kWarning, "reset", S::kIdle, X},
      // from warning, start_motion sent
      {From::kWarningStarted, "ok", S::kWarning, N},
      {From::kWarningStarted, "gap4", S::kCancelled, X},
      {From::kWarningStarted, "unhealthy", S::kCancelled, X},
      {From::kWarningStarted, "stale", S::kCancelled, X},
      {From::kWarningStarted, "started", S::kMoving, N},
      {From::kWarningStarted, "done", S::kFault, X},
      {From::kWarningStarted, "fault", S::kFault, X},
      {From::kWarningStarted, "stop", S::kCancelled, X},
      {From::kWarningStarted, "cancel", S::kCancelled, X},
      {From::kWarningStarted, "reset", S::kIdle, X},
      // from moving
      {From::kMoving, "ok", S::kMoving, N},
      {From::kMoving, "gap4", S::kCancelled, X},
      {From::kMoving, "unhealthy", S::kCancelled, X},
      {From::kMoving, "stale", S::kCancelled, X},
      {From::kMoving, "started", S::kFault, X},
      {From::kMoving, "done", S::kDone, N},
      {From::kMoving, "fault", S::kFault, X},
      {From::kMoving, "stop", S::kCancelled, X},
      {From::kMoving, "cancel", S::kCancelled, X},
      {From::kMoving, "reset", S::kIdle, X},
      // from done (the hand still up)
      {From::kDone, "ok", S::kDone, N},
      {From::kDone, "gap4", S::kDone, N},
      {From::kDone, "unhealthy", S::kDone, N},
      {From::kDone, "stale", S::kDone, N},
      {From::kDone, "started", S::kFault, X},
      {From::kDone, "done", S::kFault, X},
      {From::kDone, "fault", S::kFault, X},
      {From::kDone, "stop", S::kCancelled, X},
      {From::kDone, "cancel", S::kCancelled, X},
      {From::kDone, "reset", S::kIdle, N},
      // from cancelled (latched)
      {From::kCancelled, "ok", S::kCancelled, N},
      {From::kCancelled, "gap4", S::kCancelled, N},
      {From::kCancelled, "unhealthy", S::kCancelled, N},
      {From::kCancelled, "stale", S::kCancelled, N},
      {From::kCancelled, "started", S::kFault, X},
      {From::kCancelled, "done", S::kCancelled, N},
      {From::kCancelled, "fault", S::kFault, X},
      {From::kCancelled, "stop", S::kCancelled, X},
      {From::kCancelled, "cancel", S::kCancelled, X},
      {From::kCancelled, "reset", S::kIdle, N},
      // from fault (latched)
      {From::kFault, "ok", S::kFault, N},
      {From::kFault, "gap4", S::kFault, N},
      {From::kFault, "unhealthy", S::kFault, N},
      {From::kFault, "stale", S::kFault, N},
      {From::kFault, "started", S::kFault, X},
      {From::kFault, "done", S::kFault, N},
      {From::kFault, "fault", S::kFault, X},
      {From::kFault, "stop", S::kFault, X},
      {From::kFault, "cancel", S::kFault, X},
      {From::kFault, "reset", S::kIdle, N},
  };
  EXPECT_EQ(table.size(), 8u * 10u);  // every (state, event) pair
  for (const Row& row : table) {
    SCOPED_TRACE(std::string(FromName(row.from)) + " + " + row.event);
    Driver dr = Reach(row.from);
    const State before = dr.m.state();
    const Decision d = Apply(dr, row.event);
    EXPECT_EQ(dr.m.state(), row.to) << "got " << dr.m.state_name();
    EXPECT_EQ(d.kind, row.decision) << "got " << DecisionKindName(d.kind);
    if (d.kind == Kind::kStop) {
      EXPECT_FALSE(d.reason.empty());
      EXPECT_TRUE(d.has_event("stop"));
    }
    // Every state change and every decision is an event (and so an audit record).
    if (dr.m.state() != before || d.kind != Kind::kNone) {
      EXPECT_FALSE(d.events.empty());
    }
    if (!d.events.empty()) {
      EXPECT_EQ(d.events.back().state, dr.m.state_name());
    }
  }
}

// ---- property: start_motion only when every precondition held over the whole dwell -------------

struct LogEntry {
  enum Type { kObs, kTick, kStarted, kDone, kFault, kStop, kReset } type;
  WorkflowObservation obs;  // kObs
  Timestamp t;              // the call's time
  Decision d;
};

// An independent reading of SAFETY.md rules 5-8, 13, 14, 17 over the log; returns "" when the
// start_motion at log[k_start] is justified, else what was violated.
std::string CheckStart(const std::vector<LogEntry>& log, size_t k_start,
                       const ConfirmationOptions& o) {
  const MotionRequest& r = *log[k_start].d.request;
  const int64_t hold_us = std::llround(o.hold_s * 1e6);
  const int64_t t_c = r.confirmed_at.us;
  const int64_t t_s = t_c - std::llround(r.dwell_s * 1e6);
  if (log[k_start].type != LogEntry::kObs) return "start_motion not on a frame";
  // Locate the dwell's first and last frames.
  int64_t i_c = -1, i_s = -1;
  for (int64_t i = static_cast<int64_t>(k_start); i >= 0; --i) {
    if (log[i].type != LogEntry::kObs) continue;
    if (i_c < 0 && log[i].obs.frame == r.frame && log[i].obs.t.us == t_c) i_c = i;
    if (i_c >= 0 && log[i].obs.t.us == t_s) {
      i_s = i;
      break;
    }
  }
  if (i_c < 0 || i_s < 0) return "dwell frames not found";
  if (t_c - t_s < hold_us) return "dwell shorter than hold_s";
  auto prev_obs = [&](int64_t i) -> const WorkflowObservation* {
    for (int64_t j = i - 1; j >= 0; --j)
      if (log[j].type == LogEntry::kObs) return &log[j].obs;
    return nullptr;
  };
  auto good_frame = [&](int64_t i) {
    const WorkflowObservation* p = prev_obs(i);
    const WorkflowObservation& ob = log[i].obs;
    return ob.camera_healthy && (!p || (ob.frame > p->frame && ob.t.us > p->t.us));
  };
  auto is_ok = [&](const HandCandidate& h) {
    return h.ok && std::isfinite(h.ok_score) && h.ok_score >= o.ok_threshold;
  };
  // OK on either crop (dual-crop scoring: second_ok_score): counts as a second hand, never an operator.
  auto either_ok = [&](const HandCandidate& h) {
    const double hi = std::isfinite(h.second_ok_score) ? std::max(h.ok_score, h.second_ok_score) : h.ok_score;
    return is_ok(h) || (std::isfinite(hi) && hi >= o.ok_threshold);
  };
  auto raised = [&](const HandCandidate& h) {
    return !h.technician && h.hand_height_mm && *h.hand_height_mm >= o.min_hand_height_mm &&
           *h.hand_height_mm <= o.raised_patient_max_height_mm;
  };
  auto eligible = [&](const HandCandidate& h) {
    return h.technician && is_ok(h) && h.target_scanner_mm && h.target_from_depth &&
           h.target_scanner_mm->allFinite() &&
           h.depth_valid_fraction >= o.min_depth_valid_fraction && h.hand_height_mm &&
           *h.hand_height_mm >= o.min_hand_height_mm;
  };
  auto last_good_frame_before = [&](int64_t i) -> std::optional<int64_t> {
    for (int64_t j = i - 1; j >= 0; --j)
      if (log[j].type == LogEntry::kObs && good_frame(j)) return log[j].obs.t.us;
    return std::nullopt;
  };
  // No second OK hand in the operator_clear_s before the dwell's first frame.
  for (int64_t j = i_s - 1; j >= 0; --j) {
    if (log[j].type != LogEntry::kObs) continue;
    if (t_s - log[j].obs.t.us >= std::llround(o.operator_clear_s * 1e6)) break;
    if (!good_frame(j)) continue;
    int n_ok = 0, n_second = 0, n_raised = 0;
    for (const HandCandidate& h : log[j].obs.hands) {
      n_ok += h.technician && is_ok(h);
      n_second += h.technician && !is_ok(h) && either_ok(h);
      n_raised += either_ok(h) && raised(h);
    }
    if ((n_ok >= 1 && n_ok + n_second >= 2) || (n_ok == 1 && n_raised > 0 && o.raised_patient_ok_is_operator))
      return "a second OK hand less than operator_clear_s before the dwell";
  }
  // The dwell: every entry from i_s to i_c.
  std::vector<Vec3d> targets;
  FrameId last_ok = -1, last_seen = -1;  // the last frame with a sample / with the track's OK
  int64_t seen = 0;                      // frames with the track's OK
  for (int64_t i = i_s; i <= i_c; ++i) {
    const LogEntry& e = log[i];
    if (e.type == LogEntry::kTick) {
      auto lg = last_good_frame_before(i + 1);
      if (!lg || e.t.us - *lg > std::llround(o.max_frame_age_s * 1e6)) return "stale during dwell";
      continue;
    }
    if (e.type != LogEntry::kObs) return "a caller action during the dwell";
    if (!good_frame(i)) return "bad frame during the dwell";
    int n_ok = 0, n_second = 0, n_raised_patient_ok = 0;
    const HandCandidate* mine = nullptr;
    for (const HandCandidate& h : e.obs.hands) {
      if (h.technician && is_ok(h)) ++n_ok;
      if (h.technician && !is_ok(h) && either_ok(h)) ++n_second;
      if (either_ok(h) && raised(h)) ++n_raised_patient_ok;
      if (h.track_id == r.track_id && !mine) mine = &h;
    }
    if (n_ok > 1) return "two OK hands during the dwell";
    if (n_ok == 1 && n_second > 0) return "a second hand OK on one crop beside the operator's during the dwell";
    if (n_ok == 1 && n_raised_patient_ok > 0 && o.raised_patient_ok_is_operator)
      return "a raised patient-marked OK hand beside the technician's during the dwell";
    if (n_ok == 1 && !(mine && mine->technician && is_ok(*mine)))
      return "another track's OK during the dwell";
    // No patient in view: a frame without the OK, whatever the track shows.
    if (o.require_patient_seen && !e.obs.patient_seen) {
      if (i == i_s || i == i_c) return "the dwell starts or ends without the patient in view";
      mine = nullptr;
    }
    // A dip (the track present, a technician, a finite score, but not OK) is a frame without the
    // OK, as an absent track is; anything else about the track must be eligible.
    const bool dip = mine && o.score_dips_are_gaps && mine->technician && std::isfinite(mine->ok_score) &&
                     !is_ok(*mine);
    // A depth dropout (OK, but no target / invalid depth / unknown height, in the machine's order
    // of reasons) is a frame without a sample too.
    auto dropout = [&](const HandCandidate& h) {
      if (!h.target_scanner_mm) return true;
      if (!h.target_from_depth || !h.target_scanner_mm->allFinite()) return false;
      if (!(h.depth_valid_fraction >= o.min_depth_valid_fraction)) return true;
      return !h.hand_height_mm.has_value() || !std::isfinite(*h.hand_height_mm);
    };
    // So is a flat reading (flat_frames_are_gaps), the only other reason left.
    auto flat_gap = [&](const HandCandidate& h) {
      return o.flat_frames_are_gaps && !dropout(h) && h.target_from_depth && h.target_scanner_mm->allFinite();
    };
    // The OK seen but no sample (max_depth_gap_frames in a row at most): a depth gap.
    const bool depth_gap = !dip && mine && mine->technician && is_ok(*mine) && !eligible(*mine) &&
                           ((o.depth_dropouts_are_gaps && dropout(*mine)) || flat_gap(*mine));
    if (depth_gap) {
      if (last_seen >= 0 && e.obs.frame - last_seen - 1 > o.max_gap_frames) return "gap in the dwell";
      if (last_ok >= 0 && e.obs.frame - last_ok > o.max_depth_gap_frames) return "depth gap in the dwell";
      last_seen = e.obs.frame;
      ++seen;
    }
    if (dip || depth_gap) mine = nullptr;
    if (mine && !eligible(*mine)) return "the track not eligible during the dwell";
    if (mine) {
      if (last_seen >= 0 && e.obs.frame - last_seen - 1 > o.max_gap_frames) return "gap in the dwell";
      if (last_ok >= 0 && e.obs.frame - last_ok - 1 > o.max_depth_gap_frames) return "depth gap in the dwell";
      last_ok = last_seen = e.obs.frame;
      ++seen;
      targets.push_back(*mine->target_scanner_mm);
      // MeasureDwell's own values are pinned by the MeasureDwell tests above.
      const DwellSpread m = MeasureDwell(targets, o.spread_quantile, o.drift_recent_samples);
      if (m.spread_mm > o.max_spread_mm) return "spread over the limit during the dwell";
      if (m.drift_mm > o.max_drift_mm) return "drift over the limit during the dwell";
    } else if (!depth_gap && last_seen >= 0 && e.obs.frame - last_seen > o.max_gap_frames) {
      return "gap in the dwell";
    } else if (last_ok >= 0 && e.obs.frame - last_ok > o.max_depth_gap_frames) {
      return "depth gap in the dwell";
    }
    if ((i == i_s || i == i_c) && !mine) return "the dwell does not start and end on the OK";
  }
  {
    FrameId first = -1, last = -1;
    for (int64_t i = i_s; i <= i_c; ++i)
      if (log[i].type == LogEntry::kObs) {
        if (first < 0) first = log[i].obs.frame;
        last = log[i].obs.frame;
      }
    if (static_cast<double>(seen) < o.min_ok_fraction * static_cast<double>(last - first + 1))
      return "too few OK frames in the dwell";
    if (static_cast<double>(targets.size()) < o.min_sample_fraction * static_cast<double>(last - first + 1))
      return "too few samples in the dwell";
  }
  const Vec3d centre = MeasureDwell(targets, o.spread_quantile, o.drift_recent_samples).centre;
  if ((centre - r.target_scanner_mm).norm() > 1e-9) return "request target is not the dwell median";
  // The warning: from i_c to the start, no action, no stale tick, frames good, enable held.
  int64_t last_enable_t = r.confirmed_at.us;
  for (size_t i = static_cast<size_t>(i_c) + 1; i <= k_start; ++i) {
    const LogEntry& e = log[i];
    if (e.type == LogEntry::kTick) {
      auto lg = last_good_frame_before(static_cast<int64_t>(i) + 1);
      if (!lg || e.t.us - *lg > std::llround(o.max_frame_age_s * 1e6)) return "stale in warning";
      continue;
    }
    if (e.type != LogEntry::kObs) return "a caller action during the warning";
    if (!good_frame(static_cast<int64_t>(i))) return "bad frame during the warning";
    if (o.enable == EnableMode::kHold) {
      bool seen = false;
      for (const HandCandidate& h : e.obs.hands)
        seen = seen || (h.track_id == r.track_id && h.technician && h.ok_score >= o.enable_ok_threshold);
      if (seen)
        last_enable_t = e.obs.t.us;
      else if (e.obs.t.us - last_enable_t > std::llround(o.enable_max_gap_s * 1e6))
        return "enable lost during the warning";
    }
  }
  if (log[k_start].obs.t.us - t_c < std::llround(o.warning_s * 1e6)) return "warning too short";
  // Armed: after the last done / reset, the technician OK signs were absent for rearm_clear_s.
  int64_t k_end = -1;
  for (int64_t i = i_s - 1; i >= 0; --i)
    if (log[i].type == LogEntry::kDone || log[i].type == LogEntry::kReset) {
      k_end = i;
      break;
    }
  // Every stop (operator, enable lost, stale, fault...) before the dwell was followed by a Reset.
  int64_t last_stop = -1, last_reset = -1;
  for (int64_t i = 0; i < i_s; ++i) {
    if (log[i].d.kind == Kind::kStop) last_stop = i;
    if (log[i].type == LogEntry::kReset) last_reset = i;
  }
  if (last_stop >= 0 && last_reset < last_stop) return "no reset since the last stop";
  if (k_end >= 0) {
    int64_t clear_since = log[k_end].t.us;
    bool armed = false;
    for (int64_t j = k_end + 1; j < i_s && !armed; ++j) {
      if (log[j].type != LogEntry::kObs) continue;
      bool any_ok = false;
      for (const HandCandidate& h : log[j].obs.hands) any_ok = any_ok || (h.technician && is_ok(h));
      if (!good_frame(j) || any_ok) {
        clear_since = log[j].obs.t.us;
        continue;
      }
      if (log[j].obs.t.us - clear_since >= std::llround(o.rearm_clear_s * 1e6)) armed = true;
    }
    if (!armed) return "not re-armed since the last motion";
  }
  return "";
}

TEST(ConfirmationTest, PropertyStartMotionOnlyWhenEveryPreconditionHeld) {
  std::mt19937 rng(7767517);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.8);
  constexpr int kEpisodes = 400;
  int starts = 0, motions_done = 0, refusals = 0, cancels = 0, episodes_with_start = 0;
  for (int episode = 0; episode < kEpisodes; ++episode) {
    ConfirmationOptions o;
    const double holds[] = {3.0, 1.0, 0.5};
    o.hold_s = holds[episode % 3];
    o.max_gap_frames = static_cast<int>(rng() % 4);
    o.enable = (rng() % 2) ? EnableMode::kHold : EnableMode::kTrigger;
    o.rearm_clear_s = (rng() % 2) ? 1.0 : 0.3;
    o.score_dips_are_gaps = rng() % 4 != 0;
    o.depth_dropouts_are_gaps = rng() % 4 != 0;
    o.flat_frames_are_gaps = rng() % 4 != 0;
    o.max_depth_gap_frames = o.max_gap_frames + static_cast<int>(rng() % 6);
    const double sample_fractions[] = {0.0, 0.6, 0.8};
    o.min_sample_fraction = sample_fractions[rng() % 3];
    const double fractions[] = {0.0, 0.8, 0.95};
    o.min_ok_fraction = fractions[rng() % 3];
    o.raised_patient_ok_is_operator = episode % 7 != 3;
    o.require_patient_seen = episode % 5 != 2;
    const double clears[] = {0.5, 0.0, 0.2};
    o.operator_clear_s = clears[episode % 3 == 1 ? 1 : (rng() % 2 ? 0 : 2)];
    const bool patient_only = episode % 10 == 9;
    const double q = episode % 2 == 0 ? 0.1 : 1.0;  // clean and noisy scenes: rates of faults x q
    ConfirmationMachine m = Make(o);
    std::vector<LogEntry> log;
    auto record = [&](LogEntry::Type type, Timestamp t, Decision d,
                      const WorkflowObservation* obs = nullptr) {
      LogEntry e{type, obs ? *obs : WorkflowObservation{}, t, std::move(d)};
      log.push_back(std::move(e));
      return log.back().d.kind;
    };
    FrameId frame = 0;
    int64_t t_us = 1'000'000;
    int64_t track = 1;
    bool up = false;
    Vec3d base(u(rng) * 200, 50, -400 + u(rng) * 400);
    double drift = 0;
    int drift_frames = 0, miss_frames = 0, hole_frames = 0, no_patient_frames = 0;
    for (int k = 0; k < 900; ++k) {
      // Frame id and time, with drops and rare non-monotonic glitches.
      frame += (u(rng) < 0.03) ? 2 + static_cast<int>(rng() % 3) : 1;
      t_us += kFrameUs + static_cast<int64_t>((u(rng) - 0.5) * 4000);
      WorkflowObservation obs;
      obs.frame = (u(rng) < 0.002) ? frame - 1 : frame;
      obs.t = Timestamp{(u(rng) < 0.002) ? t_us - 50'000 : t_us};
      obs.camera_healthy = u(rng) > 0.005 * q;
      // The detector loses the patient's body in bursts of 1-6 frames.
      if (no_patient_frames > 0) {
        --no_patient_frames;
      } else if (u(rng) < 0.01 * q) {
        no_patient_frames = 1 + static_cast<int>(rng() % 6);
      }
      obs.patient_seen = no_patient_frames == 0;
      // The technician's hand goes up and down; sometimes the tracker renumbers it.
      if (up ? u(rng) < 0.01 : u(rng) < 0.04) up = !up;
      if (u(rng) < 0.003) ++track;
      if (drift_frames > 0) {
        --drift_frames;
        base.z() += drift;
      } else if (u(rng) < 0.004) {
        drift = 0.4 + u(rng);
        drift_frames = 20 + static_cast<int>(rng() % 40);
      }
      // Detector misses come in bursts of 1-4 frames.
      if (miss_frames > 0) {
        --miss_frames;
      } else if (u(rng) < 0.01) {
        miss_frames = 1 + static_cast<int>(rng() % 4);
      }
      // Depth holes at the ring come in bursts of 1-9 frames (max_depth_gap_frames is 2-8 here).
      if (hole_frames > 0) {
        --hole_frames;
      } else if (u(rng) < 0.03 * q) {
        hole_frames = 1 + static_cast<int>(rng() % 9);
      }
      if (up && !patient_only && miss_frames == 0) {
        HandCandidate h = Tech(track, base + Vec3d(noise(rng), noise(rng), noise(rng)));
        h.ok = u(rng) > 0.02 * q;
        h.ok_score = h.ok ? (u(rng) < 0.1 * q ? 0.45 : 0.5 + 0.5 * u(rng)) : 0.5 * u(rng);
        h.target_from_depth = u(rng) > 0.01 * q;
        h.depth_valid_fraction = u(rng) > 0.01 * q ? 0.9 : 0.1;
        if (u(rng) < 0.01 * q) h.hand_height_mm = 3.0;
        if (u(rng) < 0.003 * q) h.hand_height_mm.reset();
        if (hole_frames > 0) {
          if (rng() % 2) h.target_scanner_mm.reset();
          else h.depth_valid_fraction = 0.1;
        }
        if (u(rng) < 0.002) h.target_scanner_mm = Vec3d(std::nan(""), 0, 0);
        if (u(rng) < 0.002) h.technician = false;  // association flips to the patient
        obs.hands.push_back(h);
      }
      if (u(rng) < 0.01 * q) obs.hands.push_back(Tech(100 + track, base + Vec3d(300, 0, 0)));
      if (u(rng) < 0.05) {
        HandCandidate other = Tech(200 + track, base + Vec3d(0, 0, 100));
        other.ok = false;
        other.ok_score = 0.1;
        if (u(rng) < 0.4) other.second_ok_score = 0.5 + 0.5 * u(rng);  // OK on one crop only
        obs.hands.push_back(other);
      }
      if (patient_only ? u(rng) < 0.8 : u(rng) < 0.1) {
        HandCandidate p = Tech(300, base);
        p.technician = false;
        // Mostly lying on the body; sometimes raised (a second technician's hand the association
        // gave the patient: a second operator while a technician shows the OK).
        const double heights[] = {8.0, 8.0, 8.0, 8.0, 8.0, 8.0, 8.0, 900.0, 60.0, 400.0};
        p.hand_height_mm = heights[rng() % 10];
        if (u(rng) < 0.2) {  // OK on one crop only
          p.ok = false;
          p.ok_score = 0.2;
          p.second_ok_score = 0.9;
        }
        obs.hands.push_back(p);
      }
      std::shuffle(obs.hands.begin(), obs.hands.end(), rng);
      const Kind kind = record(LogEntry::kObs, obs.t, m.Observe(obs), &obs);
      for (const auto& e : log.back().d.events) {
        refusals += e.kind == "refused";
        cancels += e.kind == "cancelled";
      }
      if (kind == Kind::kStartMotion) {
        ++starts;
        const std::string why = CheckStart(log, log.size() - 1, o);
        EXPECT_EQ(why, "") << "episode " << episode << " frame " << obs.frame;
        if (u(rng) < 0.9) record(LogEntry::kStarted, obs.t, m.MotionStarted(obs.t));
      }
      // The caller's side.
      const Timestamp now{t_us + 1000};
      if (u(rng) < 0.5) record(LogEntry::kTick, now, m.Tick(now));
      if (u(rng) < 0.003) {
        const Timestamp late{t_us + 150'000};
        record(LogEntry::kTick, late, m.Tick(late));
      }
      const State s = m.state();
      if (s == State::kMoving && u(rng) < 0.02) {
        record(LogEntry::kDone, now, m.MotionDone(now));
        ++motions_done;
      } else if ((s == State::kMoving || s == State::kWarning) && u(rng) < 0.002) {
        record(LogEntry::kStop, now, m.OperatorStop(now));
      } else if (s == State::kMoving && u(rng) < 0.002) {
        record(LogEntry::kFault, now, m.MotionFault(now, "overspeed"));
      } else if ((s == State::kCancelled || s == State::kFault) && u(rng) < 0.01) {
        record(LogEntry::kReset, now, m.Reset(now, "console"));
      } else if ((s == State::kIdle || s == State::kPending) && u(rng) < 0.0005) {
        record(LogEntry::kStop, now, m.OperatorStop(now));
      }
    }
    bool any = false;
    for (const LogEntry& e : log) any = any || e.d.kind == Kind::kStartMotion;
    episodes_with_start += any;
    if (patient_only) {
      EXPECT_FALSE(any) << "episode " << episode << ": a patient-only scene moved";
    }
  }
  // The random scenes exercised both sides.
  EXPECT_GE(starts, 100);
  EXPECT_GE(motions_done, 50);
  EXPECT_GE(refusals, 100);
  EXPECT_GE(cancels, 100);
  std::printf(
      "property: %d start_motion decisions (%d episodes of %d), %d motions done, %d "
      "refusals, %d cancellations checked\n",
      starts, episodes_with_start, kEpisodes, motions_done, refusals, cancels);
}

}  // namespace
}  // namespace gpos::workflow
