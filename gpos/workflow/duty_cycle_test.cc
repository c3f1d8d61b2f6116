// DutyCycle: idle runs 1 frame in 6 from the first frame; a technician seen on an idle-rate run
// wakes it at once; it stays active while technicians keep being seen and for wake_hold_s after
// the last one, then returns to 1 in 6; the saved fraction on an all-idle sequence is 5/6;
// options; time going backwards stays active.
#include "gpos/workflow/duty_cycle.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <vector>

#include "gpos/testing/status_matchers.h"

namespace gpos::workflow {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

// 1/30 s as a camera reports it, in whole microseconds (60 frames = 1.99998 s, below the 2 s hold).
constexpr double kDt = 33333e-6;

DutyCycle Make(const DutyCycleOptions& o = {}) {
  StatusOr<DutyCycle> d = DutyCycle::Create(o);
  GPOS_CHECK(d.ok());
  return std::move(d).value();
}

TEST(DutyCycleTest, IdleRunsOneFrameInSix) {
  DutyCycle duty = Make();
  std::vector<int> runs;
  for (int k = 0; k < 60; ++k) {
    if (duty.ShouldRun(k * kDt)) {
      runs.push_back(k);
      duty.Report(k * kDt, false);
    }
    EXPECT_STREQ(duty.state_name(), "idle");
  }
  EXPECT_EQ(runs, (std::vector<int>{0, 6, 12, 18, 24, 30, 36, 42, 48, 54}));
}

TEST(DutyCycleTest, AllIdleSequenceSavesFiveSixths) {
  DutyCycle duty = Make();
  for (int k = 0; k < 3000; ++k)
    if (duty.ShouldRun(k * kDt)) duty.Report(k * kDt, false);
  EXPECT_EQ(duty.frames_seen(), 3000);
  EXPECT_EQ(duty.detector_runs(), 500);
  EXPECT_NEAR(duty.fraction_saved(), 5.0 / 6.0, 1e-12);
}

TEST(DutyCycleTest, WakesAtOnceHoldsThenReturnsToIdle) {
  DutyCycle duty = Make();
  // A technician is in view from frame 10 to frame 100 (t = 3.33 s), then leaves.
  auto in_view = [](int k) { return k >= 10 && k <= 100; };
  std::vector<int> runs;
  int first_seen = -1, first_idle_after = -1;
  for (int k = 0; k < 250; ++k) {
    const double t = k * kDt;
    const bool run = duty.ShouldRun(t);
    if (k > 100 && first_idle_after < 0 && duty.state() == DutyCycle::State::kIdle)
      first_idle_after = k;
    if (!run) continue;
    runs.push_back(k);
    duty.Report(t, in_view(k));
    if (in_view(k) && first_seen < 0) first_seen = k;
  }
  // Idle until the run at frame 12 sees the technician (<= 6 frames of latency), then every frame.
  EXPECT_EQ(first_seen, 12);
  for (int k = 13; k <= 100; ++k)
    EXPECT_TRUE(std::find(runs.begin(), runs.end(), k) != runs.end()) << "frame " << k;
  // Active for wake_hold_s = 2 s (60 frames) after the last sighting at frame 100.
  EXPECT_EQ(first_idle_after, 161);  // frame 160: 1.99998 s after the last sighting; 161: 2.03 s
  for (int k = 101; k <= 160; ++k)
    EXPECT_TRUE(std::find(runs.begin(), runs.end(), k) != runs.end()) << "frame " << k;
  // Then 1 in 6 again, counted from the last active run (frame 160).
  std::vector<int> tail(std::find(runs.begin(), runs.end(), 160) + 1, runs.end());
  EXPECT_EQ(tail, (std::vector<int>{166, 172, 178, 184, 190, 196, 202, 208, 214, 220, 226, 232, 238,
                                    244}));
  EXPECT_STREQ(duty.state_name(), "idle");
  // Runs: frames 0, 6, 12 idle; 13..160 active; 14 idle runs afterwards.
  EXPECT_EQ(duty.detector_runs(), 3 + 148 + 14);
}

TEST(DutyCycleTest, AnyIdleRunThatSeesATechnicianWakes) {
  DutyCycle duty = Make();
  ASSERT_TRUE(duty.ShouldRun(0.0));
  duty.Report(0.0, true);
  EXPECT_STREQ(duty.state_name(), "active");
  EXPECT_TRUE(duty.ShouldRun(kDt));
  EXPECT_TRUE(duty.ShouldRun(2 * kDt));
}

TEST(DutyCycleTest, BackwardsTimeStaysActive) {
  DutyCycle duty = Make();
  ASSERT_TRUE(duty.ShouldRun(10.0));
  duty.Report(10.0, true);
  EXPECT_TRUE(duty.ShouldRun(5.0));
  EXPECT_EQ(duty.state(), DutyCycle::State::kActive);
  EXPECT_TRUE(duty.ShouldRun(12.0));   // 2.0 s after the report: still within the hold
  EXPECT_FALSE(duty.ShouldRun(12.1));  // beyond: idle, and the last run was one frame ago
  EXPECT_EQ(duty.state(), DutyCycle::State::kIdle);
}

TEST(DutyCycleTest, PeriodOneAlwaysRunsAndOptionsAreChecked) {
  DutyCycleOptions o;
  o.idle_period_frames = 1;
  DutyCycle duty = Make(o);
  for (int k = 0; k < 10; ++k) EXPECT_TRUE(duty.ShouldRun(k * kDt));
  EXPECT_EQ(duty.fraction_saved(), 0.0);
  EXPECT_EQ(Make().fraction_saved(), 0.0);  // no frames yet
  o.idle_period_frames = 0;
  EXPECT_THAT(DutyCycle::Create(o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("idle_period_frames")));
  o = DutyCycleOptions{};
  o.wake_hold_s = -1;
  EXPECT_THAT(DutyCycle::Create(o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("wake_hold_s")));
}

}  // namespace
}  // namespace gpos::workflow
