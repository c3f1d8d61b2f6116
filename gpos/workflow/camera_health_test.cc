// CameraHealthMonitor (SAFETY.md rule 11): options; start-up ("no frames yet", then "starting"
// until the rate window holds 20 frames); each per-frame check at its exact boundary (age 100 vs
// 101 ms, skew 20 vs 21 ms, freeze 2 vs 3 identical, jump 0.5 vs 0.501 s, rate exactly 20 FPS vs
// 19 FPS, repeated ids, time going back or standing still, arrivals going back); Check between
// frames (stale after 100 ms, else the last verdict); and what clears each fault.
#include "gpos/workflow/camera_health.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "gpos/testing/status_matchers.h"

namespace gpos::workflow {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;
using ::testing::StartsWith;

constexpr int64_t kMs = 1000;
constexpr int64_t kPeriod30 = 33333;  // 1/30 s in whole microseconds, as cameras report it
constexpr int64_t kPeriod20 = 50000;  // exactly 20 FPS

CameraHealthMonitor Make(const CameraHealthOptions& o = {}) {
  StatusOr<CameraHealthMonitor> m = CameraHealthMonitor::Create(o);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  return std::move(m).value();
}

Timestamp Us(int64_t us) { return Timestamp{us}; }

// A well-behaved frame k of a stream with the given period, distinct content, arriving `latency`
// after capture.
FrameArrival Good(int64_t k, int64_t period = kPeriod30, int64_t latency = 0) {
  FrameArrival a;
  a.frame = k;
  a.capture = Us(k * period);
  a.now = Us(k * period + latency);
  a.fingerprint = 1000 + static_cast<uint64_t>(k);
  return a;
}

TEST(CameraHealthOptionsTest, DefaultsAreValid) {
  GPOS_EXPECT_OK(CameraHealthOptions{}.Validate());
  EXPECT_EQ(Make().required_frames(), 20);
}

TEST(CameraHealthOptionsTest, BadValuesNameTheFieldAndValue) {
  struct Case {
    CameraHealthOptions o;
    std::string message;
  };
  std::vector<Case> cases;
  auto add = [&](auto edit, std::string msg) {
    CameraHealthOptions o;
    edit(o);
    cases.push_back({o, std::move(msg)});
  };
  add([](auto& o) { o.max_frame_age_s = 0; }, "max_frame_age_s must be in (0, 10], got 0");
  add([](auto& o) { o.max_frame_age_s = std::nan(""); }, "max_frame_age_s");
  add([](auto& o) { o.min_rate_fps = -1; }, "min_rate_fps must be in (0, 1000], got -1");
  add([](auto& o) { o.rate_window_s = 0; }, "rate_window_s must be in (0, 60], got 0");
  add([](auto& o) { o.rate_window_s = 0.01; }, "min_rate_fps * rate_window_s must be >= 1");
  add([](auto& o) { o.freeze_frames = 1; }, "freeze_frames must be in [2, 1000], got 1");
  add([](auto& o) { o.max_sync_skew_s = -0.001; },
      "max_sync_skew_s must be in [0, 10], got -0.001");
  add([](auto& o) { o.max_jump_s = 0; }, "max_jump_s must be in (0, 3600], got 0");
  for (const Case& c : cases) {
    EXPECT_THAT(c.o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr(c.message)));
    EXPECT_THAT(CameraHealthMonitor::Create(c.o).status(),
                StatusIs(StatusCode::kInvalidArgument, HasSubstr("CameraHealthOptions: ")));
  }
}

TEST(CameraHealthStartupTest, NoFramesYet) {
  CameraHealthMonitor m = Make();
  EXPECT_FALSE(m.Check(Us(0)).healthy);
  EXPECT_EQ(m.Check(Us(5'000'000)).reason, "no frames yet");
  EXPECT_EQ(m.last_verdict().reason, "no frames yet");
}

TEST(CameraHealthStartupTest, HealthyFromTheTwentiethFrameAt30Fps) {
  CameraHealthMonitor m = Make();
  for (int k = 0; k < 19; ++k) {
    CameraVerdict v = m.OnFrame(Good(k));
    EXPECT_FALSE(v.healthy) << k;
    EXPECT_EQ(v.reason,
              "starting: " + std::to_string(k + 1) + " of 20 frames in the 1 s rate window")
        << k;
  }
  CameraVerdict v = m.OnFrame(Good(19));  // t = 0.633 s
  EXPECT_TRUE(v.healthy) << v.reason;
  EXPECT_EQ(v.reason, "");
  for (int k = 20; k < 300; ++k) EXPECT_TRUE(m.OnFrame(Good(k)).healthy) << k;
}

TEST(CameraHealthStartupTest, ExactlyTwentyFpsIsHealthyNineteenIsNot) {
  CameraHealthMonitor m20 = Make();
  for (int k = 0; k < 19; ++k) EXPECT_FALSE(m20.OnFrame(Good(k, kPeriod20)).healthy);
  for (int k = 19; k < 200; ++k) {
    CameraVerdict v = m20.OnFrame(Good(k, kPeriod20));
    EXPECT_TRUE(v.healthy) << k << ": " << v.reason;
    EXPECT_EQ(m20.frames_in_window(), 20);
  }
  // 19 FPS never fills the window: "starting" for the first second, then the rate.
  CameraHealthMonitor m19 = Make();
  const int64_t p19 = 52632;
  for (int k = 0; k <= 18; ++k)
    EXPECT_THAT(m19.OnFrame(Good(k, p19)).reason, StartsWith("starting: ")) << k;
  for (int k = 19; k < 100; ++k)
    EXPECT_EQ(m19.OnFrame(Good(k, p19)).reason, "rate 19.0 FPS < 20 FPS") << k;
}

// The per-frame checks: 40 healthy frames at 30 FPS (10 ms latency), then one frame built by
// `edit` from the next good one.
struct BoundaryCase {
  std::string name;
  std::function<void(FrameArrival&, const FrameArrival& prev)> edit;
  bool healthy;
  std::string reason;  // exact
  CameraHealthOptions options = {};
};

TEST(CameraHealthBoundaryTest, EachCheckAtItsLimit) {
  CameraHealthOptions lax_age;  // isolate the jump check from the "ahead of now" check
  lax_age.max_frame_age_s = 2.0;
  const std::vector<BoundaryCase> cases = {
      {"good", [](FrameArrival&, const FrameArrival&) {}, true, ""},
      {"age 100 ms",
       [](FrameArrival& a, const FrameArrival&) { a.now = Us(a.capture.us + 100 * kMs); }, true,
       ""},
      {"age 100.001 ms",
       [](FrameArrival& a, const FrameArrival&) { a.now = Us(a.capture.us + 100 * kMs + 1); },
       false, "frame age 100.001 ms > 100 ms"},
      {"age 101 ms",
       [](FrameArrival& a, const FrameArrival&) { a.now = Us(a.capture.us + 101 * kMs); }, false,
       "frame age 101 ms > 100 ms"},
      {"ahead 100 ms",
       [](FrameArrival& a, const FrameArrival&) { a.capture = Us(a.now.us + 100 * kMs); }, true,
       ""},
      {"ahead 101 ms",
       [](FrameArrival& a, const FrameArrival&) { a.capture = Us(a.now.us + 101 * kMs); }, false,
       "capture time 101 ms ahead of now"},
      {"skew 20 ms",
       [](FrameArrival& a, const FrameArrival&) { a.depth_capture = Us(a.capture.us - 20 * kMs); },
       true, ""},
      {"skew -20 ms",
       [](FrameArrival& a, const FrameArrival&) { a.depth_capture = Us(a.capture.us + 20 * kMs); },
       true, ""},
      {"skew 21 ms",
       [](FrameArrival& a, const FrameArrival&) { a.depth_capture = Us(a.capture.us - 21 * kMs); },
       false, "colour/depth skew 21 ms > 20 ms"},
      {"skew -66.667 ms",
       [](FrameArrival& a, const FrameArrival&) { a.depth_capture = Us(a.capture.us + 66667); },
       false, "colour/depth skew 66.667 ms > 20 ms"},
      {"depth in sync", [](FrameArrival& a, const FrameArrival&) { a.depth_capture = a.capture; },
       true, ""},
      {"id repeats", [](FrameArrival& a, const FrameArrival& p) { a.frame = p.frame; }, false,
       "frame id not increasing"},
      {"id goes back", [](FrameArrival& a, const FrameArrival& p) { a.frame = p.frame - 5; }, false,
       "frame id not increasing"},
      {"id skips (dropped frames)",
       [](FrameArrival& a, const FrameArrival& p) { a.frame = p.frame + 7; }, true, ""},
      {"time stands still", [](FrameArrival& a, const FrameArrival& p) { a.capture = p.capture; },
       false, "timestamp not increasing"},
      {"time back 1 us",
       [](FrameArrival& a, const FrameArrival& p) { a.capture = Us(p.capture.us - 1); }, false,
       "timestamp went back 0.001 ms"},
      {"time back 500 ms",
       [](FrameArrival& a, const FrameArrival& p) { a.capture = Us(p.capture.us - 500 * kMs); },
       false, "timestamp went back 500 ms; frame age 543.333 ms > 100 ms"},
      {"jump 0.5 s more than the arrivals",
       [](FrameArrival& a, const FrameArrival& p) {
         a.capture = Us(p.capture.us + (a.now.us - p.now.us) + 500 * kMs);
       },
       true, "", lax_age},
      {"jump 0.501 s more than the arrivals",
       [](FrameArrival& a, const FrameArrival& p) {
         a.capture = Us(p.capture.us + (a.now.us - p.now.us) + 501 * kMs);
       },
       false, "timestamp jumped 0.534 s", lax_age},
      {"jump 1.2 s at default options",
       [](FrameArrival& a, const FrameArrival& p) { a.capture = Us(p.capture.us + 1200 * kMs); },
       false, "timestamp jumped 1.2 s; capture time 1156.667 ms ahead of now"},
      {"same fingerprint twice",
       [](FrameArrival& a, const FrameArrival& p) { a.fingerprint = p.fingerprint; }, true, ""},
      {"arrival goes back",
       [](FrameArrival& a, const FrameArrival& p) { a.now = Us(p.now.us - 1); }, false,
       "arrival time went back; rate 1.0 FPS < 20 FPS"},
  };
  for (const BoundaryCase& c : cases) {
    SCOPED_TRACE(c.name);
    CameraHealthMonitor m = Make(c.options);
    FrameArrival prev;
    for (int k = 0; k < 40; ++k) {
      prev = Good(k, kPeriod30, 10 * kMs);
      ASSERT_EQ(m.OnFrame(prev).healthy, k >= 19);
    }
    FrameArrival a = Good(40, kPeriod30, 10 * kMs);
    c.edit(a, prev);
    CameraVerdict v = m.OnFrame(a);
    EXPECT_EQ(v.healthy, c.healthy);
    EXPECT_EQ(v.reason, c.reason);
    EXPECT_EQ(v.healthy, v.reason.empty());
  }
}

TEST(CameraHealthFreezeTest, TwoIdenticalAreHealthyThreeAreFrozenAndADifferentFrameClears) {
  CameraHealthMonitor m = Make();
  int k = 0;
  for (; k < 30; ++k) ASSERT_EQ(m.OnFrame(Good(k)).healthy, k >= 19);
  auto frozen = [&](int kk) {
    FrameArrival a = Good(kk);
    a.fingerprint = 77;  // the driver keeps delivering the same image with fresh ids / times
    return a;
  };
  EXPECT_TRUE(m.OnFrame(frozen(k++)).healthy);  // first of a kind
  EXPECT_TRUE(m.OnFrame(frozen(k++)).healthy);  // 2 identical
  EXPECT_EQ(m.OnFrame(frozen(k++)).reason, "frozen: 3 identical frames");
  EXPECT_EQ(m.OnFrame(frozen(k++)).reason, "frozen: 4 identical frames");
  // Persists between frames.
  EXPECT_EQ(m.Check(Us((k - 1) * kPeriod30 + 20 * kMs)).reason, "frozen: 4 identical frames");
  // Cleared by the first different image.
  EXPECT_TRUE(m.OnFrame(Good(k++)).healthy);
  // freeze_frames = 2: already two in a row.
  CameraHealthOptions o;
  o.freeze_frames = 2;
  CameraHealthMonitor m2 = Make(o);
  for (k = 0; k < 30; ++k) ASSERT_EQ(m2.OnFrame(Good(k)).healthy, k >= 19);
  EXPECT_TRUE(m2.OnFrame(frozen(k++)).healthy);
  EXPECT_EQ(m2.OnFrame(frozen(k++)).reason, "frozen: 2 identical frames");
}

TEST(CameraHealthCheckTest, StaleAfterMaxFrameAgeBetweenFrames) {
  CameraHealthMonitor m = Make();
  for (int k = 0; k < 30; ++k) ASSERT_EQ(m.OnFrame(Good(k, kPeriod30, 10 * kMs)).healthy, k >= 19);
  const int64_t cap = 29 * kPeriod30;  // newest capture; it arrived at cap + 10 ms
  EXPECT_TRUE(m.Check(Us(cap + 10 * kMs)).healthy);
  EXPECT_TRUE(m.Check(Us(cap + 100 * kMs)).healthy);
  EXPECT_EQ(m.Check(Us(cap + 100 * kMs + 1)).reason, "stale: newest frame 100.001 ms old > 100 ms");
  EXPECT_EQ(m.Check(Us(cap + 230 * kMs)).reason, "stale: newest frame 230 ms old > 100 ms");
  // A clock that runs ahead: staleness counts from the arrival instead.
  CameraHealthMonitor ahead = Make();
  FrameArrival a = Good(0);
  a.capture = Us(5'000'000);
  ahead.OnFrame(a);
  EXPECT_EQ(ahead.Check(Us(100 * kMs)).reason, ahead.last_verdict().reason);
  EXPECT_EQ(ahead.Check(Us(101 * kMs)).reason, "stale: newest frame 101 ms old > 100 ms");
  // A Check earlier than the last arrival is not stale.
  EXPECT_TRUE(m.Check(Us(0)).healthy);
}

TEST(CameraHealthRecoveryTest, RateDropAndRefill) {
  // 20 FPS (healthy, exactly at the limit) to 2.0 s, 5 FPS to 4.0 s, 20 FPS again.
  std::vector<int64_t> times;
  for (int64_t t = 0; t < 2'000'000; t += 50 * kMs) times.push_back(t);
  for (int64_t t = 2'000'000; t < 4'000'000; t += 200 * kMs) times.push_back(t);
  for (int64_t t = 4'000'000; t < 6'000'000; t += 50 * kMs) times.push_back(t);
  CameraHealthMonitor m = Make();
  std::optional<int64_t> first_bad, first_good_after;
  for (size_t i = 0; i < times.size(); ++i) {
    FrameArrival a;
    a.frame = static_cast<FrameId>(i);
    a.capture = a.now = Us(times[i]);
    a.fingerprint = i;
    CameraVerdict v = m.OnFrame(a);
    if (times[i] >= 950 * kMs && times[i] <= 2'000'000) {
      EXPECT_TRUE(v.healthy) << times[i] << " " << v.reason;
    }
    if (times[i] == 2'200'000) {  // 1.25..1.95, 2.0, 2.2
      EXPECT_EQ(v.reason, "rate 17.0 FPS < 20 FPS");
    }
    if (times[i] >= 3'000'000 && times[i] < 4'000'000) {
      EXPECT_EQ(v.reason, "rate 5.0 FPS < 20 FPS") << times[i];
    }
    if (!v.healthy && times[i] > 2'000'000 && !first_bad) first_bad = times[i];
    if (v.healthy && times[i] >= 4'000'000 && !first_good_after) first_good_after = times[i];
    if (first_good_after) {
      EXPECT_TRUE(v.healthy) << times[i] << " " << v.reason;
    }
    // Between the 5 FPS frames the camera is silent for 200 ms: stale.
    if (times[i] >= 2'000'000 && times[i] < 3'800'000) {
      EXPECT_THAT(m.Check(Us(times[i] + 150 * kMs)).reason,
                  StartsWith("stale: newest frame 150 ms old"));
    }
  }
  EXPECT_EQ(first_bad, 2'200'000);  // the first 5 FPS frame after 2.0 s
  // Back at 20 FPS from 4.0 s: 4.0 .. 4.95 is the 20th frame with no 5 FPS frame left in the
  // window.
  EXPECT_EQ(first_good_after, 4'950'000);
}

TEST(CameraHealthRecoveryTest, DropoutIsStaleThenLowRateUntilTheWindowRefills) {
  CameraHealthMonitor m = Make();
  for (int k = 0; k <= 40; ++k)
    ASSERT_EQ(m.OnFrame(Good(k, kPeriod20)).healthy, k >= 19);  // to 2.0 s
  EXPECT_TRUE(m.Check(Us(2'100'000)).healthy);
  EXPECT_EQ(m.Check(Us(2'100'001)).reason, "stale: newest frame 100.001 ms old > 100 ms");
  EXPECT_EQ(m.Check(Us(3'999'000)).reason, "stale: newest frame 1999 ms old > 100 ms");
  // Frames resume at 4.0 s with the next ids: no jump (capture and arrival advanced alike).
  for (int k = 80; k < 120; ++k) {
    CameraVerdict v = m.OnFrame(Good(k, kPeriod20));
    if (k < 99)
      EXPECT_EQ(v.reason, "rate " + std::to_string(k - 79) + ".0 FPS < 20 FPS") << k;
    else
      EXPECT_TRUE(v.healthy) << k << " " << v.reason;  // 4.95 s: 20 frames in the window
  }
}

TEST(CameraHealthRecoveryTest, OrderClockAndSkewFaultsClearOnTheNextGoodFrame) {
  struct Case {
    std::string name;
    std::function<void(FrameArrival&)> edit;  // applied to frame 40 only
  };
  const std::vector<Case> cases = {
      {"id repeat", [](FrameArrival& a) { a.frame = 39; }},
      {"time back one frame",
       [](FrameArrival& a) { a.capture = Us(a.capture.us - 2 * kPeriod30); }},
      {"skew", [](FrameArrival& a) { a.depth_capture = Us(a.capture.us - 66 * kMs); }},
      {"late frame", [](FrameArrival& a) { a.now = Us(a.now.us + 150 * kMs); }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    CameraHealthMonitor m = Make();
    for (int k = 0; k < 40; ++k) ASSERT_EQ(m.OnFrame(Good(k)).healthy, k >= 19);
    FrameArrival bad = Good(40);
    c.edit(bad);
    EXPECT_FALSE(m.OnFrame(bad).healthy);
    FrameArrival next = Good(45);
    next.now = Us(std::max(next.now.us, bad.now.us));  // arrivals stay monotonic
    CameraVerdict v = m.OnFrame(next);
    EXPECT_TRUE(v.healthy) << v.reason;
  }
}

TEST(CameraHealthRecoveryTest, StepBackClockThatStaysOffsetKeepsFailingTheAge) {
  CameraHealthMonitor m = Make();
  for (int k = 0; k < 40; ++k) ASSERT_EQ(m.OnFrame(Good(k)).healthy, k >= 19);
  for (int k = 40; k < 50; ++k) {
    FrameArrival a = Good(k);
    a.capture = Us(a.capture.us - 500 * kMs);  // the camera's clock stepped back 0.5 s
    CameraVerdict v = m.OnFrame(a);
    if (k == 40)
      EXPECT_EQ(v.reason, "timestamp went back 466.667 ms; frame age 500 ms > 100 ms");
    else
      EXPECT_EQ(v.reason, "frame age 500 ms > 100 ms");
  }
}

TEST(CameraHealthRecoveryTest, DelayedStreamIsUnhealthyOnEveryFrame) {
  CameraHealthMonitor m = Make();
  for (int k = 0; k < 40; ++k) ASSERT_EQ(m.OnFrame(Good(k)).healthy, k >= 19);
  for (int k = 40; k < 60; ++k)
    EXPECT_EQ(m.OnFrame(Good(k, kPeriod30, 200 * kMs)).reason, "frame age 200 ms > 100 ms");
  // The delay ends: a backlog arrives at once, then fresh frames.
  int64_t now = 59 * kPeriod30 + 200 * kMs;
  for (int k = 60; k < 70; ++k) {
    FrameArrival a = Good(k);
    a.now = Us(std::max(now, a.capture.us));
    now = a.now.us;
    CameraVerdict v = m.OnFrame(a);
    if (a.now.us - a.capture.us <= 100 * kMs) {
      EXPECT_TRUE(v.healthy) << k << " " << v.reason;
    }
  }
  EXPECT_TRUE(m.last_verdict().healthy);
}

}  // namespace
}  // namespace gpos::workflow
