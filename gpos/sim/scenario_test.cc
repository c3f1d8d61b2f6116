// Tests of the scripted scenarios: the hands they show are the gestures they claim.
#include "gpos/sim/scenario.h"

#include <gtest/gtest.h>

#include "gpos/sim/gesture.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::sim {
namespace {

// The technician's animated hand in the middle of its hold (1.8 s + 2 s), from the truth.
const HandTruth* HeldHand(const SimFrame& f) {
  for (const HandTruth& h : f.truth.hands)
    if (h.role == Role::kTechnician && (h.gesture == Gesture::kOk || h.gesture == Gesture::kAlmostOk)) return &h;
  return nullptr;
}

// A regression: the almost_ok scenario once relabelled the scene's sampled OK hand as almost-OK
// without drawing the almost-OK pose, so it showed a closed ring (the gesture model rightly
// scored it OK and the table moved on a "negative").
TEST(ScenarioTest, AlmostOkScenarioShowsAnOpenRingThroughoutTheHold) {
  for (uint64_t seed : {100005ULL, 100033ULL, 100040ULL, 100047ULL, 100054ULL}) {
    GPOS_ASSERT_OK_AND_ASSIGN(ScenarioPlayer p, ScenarioPlayer::Create("almost_ok", seed, {}));
    EXPECT_FALSE(p.ok_hold_s().has_value()) << "seed " << seed;
    for (double t : {2.0, 3.8, 5.6}) {
      const int frame = static_cast<int>(t * p.fps());
      SimFrame f = p.Render(frame, p.initial_table());
      const HandTruth* h = HeldHand(f);
      ASSERT_NE(h, nullptr) << "seed " << seed << " t " << t;
      EXPECT_EQ(h->gesture, Gesture::kAlmostOk) << "seed " << seed << " t " << t;
      EXPECT_FALSE(h->is_ok);
      EXPECT_GE(h->tip_gap_mm, 8.0) << "seed " << seed << " t " << t;
      EXPECT_LE(h->tip_gap_mm, 25.0) << "seed " << seed << " t " << t;
      EXPECT_FALSE(f.truth.okay);
    }
  }
}

TEST(ScenarioTest, OkHoldScenarioShowsAClosedRingThroughoutTheHold) {
  for (uint64_t seed : {1ULL, 3ULL, 7ULL}) {
    GPOS_ASSERT_OK_AND_ASSIGN(ScenarioPlayer p, ScenarioPlayer::Create("ok_hold", seed, {}));
    ASSERT_TRUE(p.ok_hold_s().has_value());
    for (double t : {2.0, 3.8, 5.6}) {
      SimFrame f = p.Render(static_cast<int>(t * p.fps()), p.initial_table());
      const HandTruth* h = HeldHand(f);
      ASSERT_NE(h, nullptr) << "seed " << seed << " t " << t;
      EXPECT_EQ(h->gesture, Gesture::kOk) << "seed " << seed << " t " << t;
      EXPECT_LE(h->tip_gap_mm, 3.0) << "seed " << seed << " t " << t;
    }
  }
}

}  // namespace
}  // namespace gpos::sim
