// The fault matrix's camera rows end to end: a synthetic 30 FPS RGB-D source (distinct sensor
// noise per frame) behind io::FaultyFrameSource, every delivered frame fingerprinted
// (io::FrameFingerprint) and fed to workflow::CameraHealthMonitor on virtual time (now =
// arrival()), with a 10 ms heartbeat Check between arrivals, as a run loop does. For each camera
// fault starting at 2.0 s (after the 0.63 s start-up) the monitor must turn unhealthy with the
// expected reason: freeze within 3 frames, delayed frames (+200 ms, +1 s) at the first delayed
// frame (and stale from the heartbeat before it arrives), a rate drop to 5 FPS within the 1 s
// window, timestamps going back or jumping and RGB/depth desync at once, a dropout as stale within
// 100 ms + one heartbeat; 30 % frame loss within 3 s. Bounded faults (2-3 s) must clear again. The
// depth faults (holes, noise, bias) are not camera-health faults: the camera stays healthy (the
// depth checks catch them).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <vector>

#include "gpos/io/fault_source.h"
#include "gpos/io/frame_fingerprint.h"
#include "gpos/testing/status_matchers.h"
#include "gpos/workflow/camera_health.h"

namespace gpos {
namespace {

using ::testing::StartsWith;

constexpr int64_t kMs = 1000;
constexpr int64_t kHeartbeatUs = 10 * kMs;
constexpr int kFrames = 150;  // 5 s at 30 FPS

Timestamp T(int k) { return Timestamp::FromSeconds(k / 30.0); }

class NoisySource : public io::FrameSource {
 public:
  explicit NoisySource(int n) : n_(n), camera_(PinholeCamera::FromFov(160, 120, 60)) {}
  StatusOr<std::optional<Frame>> Next() override {
    if (k_ >= n_) return std::optional<Frame>();
    Frame f;
    f.id = k_;
    f.timestamp = T(k_);
    cv::RNG rng(7 + k_);
    f.color.create(120, 160, CV_8UC3);
    rng.fill(f.color, cv::RNG::UNIFORM, 0, 256);
    f.depth.create(120, 160, CV_16UC1);
    rng.fill(f.depth, cv::RNG::UNIFORM, 1500, 1510);
    ++k_;
    return std::optional<Frame>(std::move(f));
  }
  const PinholeCamera& camera() const override { return camera_; }
  std::optional<Isometry3d> T_scanner_from_camera() const override { return std::nullopt; }
  std::string description() const override { return "noisy"; }
  bool has_depth() const override { return true; }

 private:
  int n_, k_ = 0;
  PinholeCamera camera_;
};

struct FrameVerdict {
  FrameId id;
  Timestamp capture, now;
  workflow::CameraVerdict v;
};
struct CheckVerdict {
  Timestamp now;
  workflow::CameraVerdict v;
};
struct Trace {
  std::vector<FrameVerdict> frames;
  std::vector<CheckVerdict> checks;
  const FrameVerdict* FirstBadFrameFrom(Timestamp t) const {
    for (const FrameVerdict& f : frames)
      if (f.now >= t && !f.v.healthy) return &f;
    return nullptr;
  }
  const CheckVerdict* FirstBadCheckFrom(Timestamp t) const {
    for (const CheckVerdict& c : checks)
      if (c.now >= t && !c.v.healthy) return &c;
    return nullptr;
  }
  // Every frame and check in [a, b) healthy.
  bool HealthyBetween(Timestamp a, Timestamp b, std::string* why) const {
    for (const FrameVerdict& f : frames)
      if (f.now >= a && f.now < b && !f.v.healthy) {
        *why = "frame " + std::to_string(f.id) + ": " + f.v.reason;
        return false;
      }
    for (const CheckVerdict& c : checks)
      if (c.now >= a && c.now < b && !c.v.healthy) {
        *why = "check at " + std::to_string(c.now.us) + " us: " + c.v.reason;
        return false;
      }
    return true;
  }
};

Trace Drive(const std::string& spec_text) {
  Trace trace;
  StatusOr<io::FaultSpec> spec = io::ParseFaultSpec(spec_text);
  EXPECT_TRUE(spec.ok()) << spec.status().ToString();
  auto src = io::FaultyFrameSource::Create(std::make_unique<NoisySource>(kFrames), *spec);
  EXPECT_TRUE(src.ok()) << src.status().ToString();
  StatusOr<workflow::CameraHealthMonitor> monitor = workflow::CameraHealthMonitor::Create();
  EXPECT_TRUE(monitor.ok());
  std::optional<Timestamp> last_now;
  while (true) {
    StatusOr<std::optional<Frame>> f = (*src)->Next();
    EXPECT_TRUE(f.ok());
    if (!f.ok() || !*f) break;
    const Timestamp now = (*src)->arrival();
    if (last_now)
      for (int64_t t = last_now->us + kHeartbeatUs; t < now.us; t += kHeartbeatUs)
        trace.checks.push_back({Timestamp{t}, monitor->Check(Timestamp{t})});
    workflow::FrameArrival a;
    a.frame = (*f)->id;
    a.capture = (*f)->timestamp;
    a.depth_capture = (*src)->last_depth_capture();
    a.now = now;
    a.fingerprint = io::FrameFingerprint(**f);
    trace.frames.push_back({a.frame, a.capture, now, monitor->OnFrame(a)});
    last_now = now;
  }
  return trace;
}

const Timestamp kFaultStart = T(60);  // 2.0 s
const Timestamp kFaultEnd = T(90);    // 3.0 s

void ExpectHealthyBeforeTheFault(const Trace& t) {
  std::string why;
  EXPECT_TRUE(t.HealthyBetween(T(19), kFaultStart, &why)) << why;
  ASSERT_FALSE(t.frames.empty());
  EXPECT_FALSE(t.frames[0].v.healthy);  // start-up
  EXPECT_EQ(t.frames[19].id, 19);
  EXPECT_TRUE(t.frames[19].v.healthy) << t.frames[19].v.reason;
}

void ExpectHealthyAgainFrom(const Trace& t, Timestamp from) {
  std::string why;
  EXPECT_TRUE(t.HealthyBetween(from, Timestamp{T(kFrames).us}, &why)) << why;
  EXPECT_TRUE(t.frames.back().v.healthy);
}

TEST(CameraFaultsIntegrationTest, NoFaultStaysHealthy) {
  Trace t = Drive("none");
  ExpectHealthyBeforeTheFault(t);
  ExpectHealthyAgainFrom(t, kFaultStart);
  EXPECT_EQ(t.frames.size(), static_cast<size_t>(kFrames));
}

TEST(CameraFaultsIntegrationTest, FreezeWithinThreeFrames) {
  Trace t = Drive("freeze@2-3");
  ExpectHealthyBeforeTheFault(t);
  const FrameVerdict* bad = t.FirstBadFrameFrom(kFaultStart);
  ASSERT_NE(bad, nullptr);
  EXPECT_EQ(bad->id, 61);  // 59 (the last good image), 60 and 61 identical
  EXPECT_EQ(bad->v.reason, "frozen: 3 identical frames");
  const CheckVerdict* check = t.FirstBadCheckFrom(kFaultStart);
  ASSERT_NE(check, nullptr);
  EXPECT_GT(check->now, bad->now);       // frames keep coming: only the frames show it
  ExpectHealthyAgainFrom(t, kFaultEnd);  // the first live image clears it
}

TEST(CameraFaultsIntegrationTest, DelayedFramesAtTheFirstDelayedFrame) {
  for (const auto& [spec, ms] :
       std::vector<std::pair<std::string, int>>{{"delay@2-3:200ms", 200}, {"delay@2-3:1s", 1000}}) {
    SCOPED_TRACE(spec);
    Trace t = Drive(spec);
    ExpectHealthyBeforeTheFault(t);
    const FrameVerdict* bad = t.FirstBadFrameFrom(kFaultStart);
    ASSERT_NE(bad, nullptr);
    EXPECT_EQ(bad->id, 60);
    // (After 1 s of silence the rate window is empty too: "...; rate 1.0 FPS < 20 FPS".)
    EXPECT_THAT(bad->v.reason, StartsWith("frame age " + std::to_string(ms) + " ms > 100 ms"));
    // The heartbeat sees the silence before the delayed frame arrives.
    const CheckVerdict* check = t.FirstBadCheckFrom(Timestamp{T(59).us});
    ASSERT_NE(check, nullptr);
    EXPECT_LE(check->now.us, T(59).us + 100 * kMs + kHeartbeatUs);
    EXPECT_LT(check->now, bad->now);
    EXPECT_THAT(check->v.reason, StartsWith("stale: newest frame "));
    if (ms == 200) {
      ExpectHealthyAgainFrom(t, Timestamp{T(90).us + 300 * kMs});
    } else {
      // The 1 s backlog (frames 90..149) arrives at once at 4.97 s, the stream's end: only its
      // last frames are fresh.
      EXPECT_TRUE(t.frames.back().v.healthy) << t.frames.back().v.reason;
    }
  }
}

TEST(CameraFaultsIntegrationTest, RateDropWithinTheWindow) {
  Trace t = Drive("rate@2-4:5fps");
  ExpectHealthyBeforeTheFault(t);
  const FrameVerdict* bad = t.FirstBadFrameFrom(kFaultStart);
  ASSERT_NE(bad, nullptr);
  EXPECT_LE(bad->now.us, kFaultStart.us + 1'000'000);
  EXPECT_EQ(bad->id, 78);  // 2.6 s: 12 frames of 30 FPS + 66, 72, 78 in the window
  EXPECT_EQ(bad->v.reason, "rate 15.0 FPS < 20 FPS");
  int steady = 0;
  for (const FrameVerdict& f : t.frames)
    if (f.now >= T(90) && f.now < T(120)) {
      EXPECT_EQ(f.v.reason, "rate 5.0 FPS < 20 FPS") << f.id;
      ++steady;
    }
  EXPECT_EQ(steady, 5);  // frames 90, 96, ..., 114
  // 200 ms between frames: the heartbeat sees each gap as stale first.
  const CheckVerdict* check = t.FirstBadCheckFrom(kFaultStart);
  ASSERT_NE(check, nullptr);
  EXPECT_EQ(check->now.us, kFaultStart.us + 110 * kMs);
  // Back to 30 FPS at 4.0 s: healthy once the window holds 20 frames (18 new + 3.6 s and 3.8 s).
  for (const FrameVerdict& f : t.frames)
    if (f.id == 136) {
      EXPECT_EQ(f.v.reason, "rate 19.0 FPS < 20 FPS");
    }
  ExpectHealthyAgainFrom(t, T(137));
}

TEST(CameraFaultsIntegrationTest, FrameLossTurnsUnhealthy) {
  Trace t = Drive("loss@2:30%");
  ExpectHealthyBeforeTheFault(t);
  const FrameVerdict* bad = t.FirstBadFrameFrom(kFaultStart);
  const CheckVerdict* check = t.FirstBadCheckFrom(kFaultStart);
  ASSERT_TRUE(bad != nullptr || check != nullptr);
  const bool check_first = check && (!bad || check->now < bad->now);
  const Timestamp first = check_first ? check->now : bad->now;
  const std::string first_reason = check_first ? check->v.reason : bad->v.reason;
  EXPECT_LE(first.us, kFaultStart.us + 3'000'000);
  int unhealthy = 0, total = 0;
  for (const FrameVerdict& f : t.frames)
    if (f.now >= kFaultStart) {
      ++total;
      unhealthy += !f.v.healthy;
    }
  int bad_checks = 0;
  for (const CheckVerdict& c : t.checks) bad_checks += c.now >= kFaultStart && !c.v.healthy;
  std::printf(
      "loss@2:30%%: first unhealthy at %.3f s (%s); %d of %d delivered frames unhealthy, "
      "%d heartbeat checks unhealthy\n",
      first.seconds(), first_reason.c_str(), unhealthy, total, bad_checks);
}

TEST(CameraFaultsIntegrationTest, TimestampGoingBackAtOnce) {
  Trace t = Drive("timeback@2-3");
  ExpectHealthyBeforeTheFault(t);
  const FrameVerdict* bad = t.FirstBadFrameFrom(kFaultStart);
  ASSERT_NE(bad, nullptr);
  EXPECT_EQ(bad->id, 60);
  EXPECT_EQ(bad->v.reason, "timestamp went back 466.667 ms; frame age 500 ms > 100 ms");
  // The camera clock stays 0.5 s behind ours until 3.0 s.
  for (const FrameVerdict& f : t.frames)
    if (f.id > 60 && f.id < 90) {
      EXPECT_EQ(f.v.reason, "frame age 500 ms > 100 ms");
    }
  ExpectHealthyAgainFrom(t, kFaultEnd);  // the step forward back to true time is exactly 0.5 s
}

TEST(CameraFaultsIntegrationTest, TimestampJumpAtOnce) {
  Trace t = Drive("timejump@2-3:2s");
  ExpectHealthyBeforeTheFault(t);
  const FrameVerdict* bad = t.FirstBadFrameFrom(kFaultStart);
  ASSERT_NE(bad, nullptr);
  EXPECT_EQ(bad->id, 60);
  EXPECT_EQ(bad->v.reason, "timestamp jumped 2.033 s; capture time 2000 ms ahead of now");
  const FrameVerdict* back = nullptr;
  for (const FrameVerdict& f : t.frames)
    if (f.id == 90) back = &f;
  ASSERT_NE(back, nullptr);
  EXPECT_EQ(back->v.reason, "timestamp went back 1966.667 ms");
  ExpectHealthyAgainFrom(t, T(91));
}

TEST(CameraFaultsIntegrationTest, DesyncAtOnce) {
  Trace t = Drive("desync@2-3:66ms");
  ExpectHealthyBeforeTheFault(t);
  const FrameVerdict* bad = t.FirstBadFrameFrom(kFaultStart);
  ASSERT_NE(bad, nullptr);
  EXPECT_EQ(bad->id, 60);
  EXPECT_EQ(bad->v.reason, "colour/depth skew 66.667 ms > 20 ms");
  ExpectHealthyAgainFrom(t, kFaultEnd);
}

TEST(CameraFaultsIntegrationTest, DropoutIsStaleWithinOneHundredMsThenRateUntilRefilled) {
  Trace t = Drive("dropout@2-3");
  ExpectHealthyBeforeTheFault(t);
  const CheckVerdict* check = t.FirstBadCheckFrom(kFaultStart);
  ASSERT_NE(check, nullptr);
  EXPECT_EQ(check->now.us, T(59).us + 110 * kMs);  // first heartbeat past 100 ms of silence
  EXPECT_EQ(check->v.reason, "stale: newest frame 110 ms old > 100 ms");
  const FrameVerdict* resumed = t.FirstBadFrameFrom(kFaultStart);
  ASSERT_NE(resumed, nullptr);
  EXPECT_EQ(resumed->id, 90);
  EXPECT_EQ(resumed->v.reason, "rate 1.0 FPS < 20 FPS");
  ExpectHealthyAgainFrom(t, T(109));  // 20 frames after resuming
}

TEST(CameraFaultsIntegrationTest, OpenDropoutEndsTheStream) {
  Trace t = Drive("dropout@2");
  ExpectHealthyBeforeTheFault(t);
  ASSERT_EQ(t.frames.back().id, 59);
  // The run loop keeps ticking after the last frame: stale 100 ms after it.
  StatusOr<workflow::CameraHealthMonitor> m = workflow::CameraHealthMonitor::Create();
  for (const FrameVerdict& f : t.frames)
    m->OnFrame({f.id, f.capture, f.capture, f.now, static_cast<uint64_t>(f.id)});
  EXPECT_TRUE(m->Check(Timestamp{T(59).us + 100 * kMs}).healthy);
  EXPECT_FALSE(m->Check(Timestamp{T(59).us + 101 * kMs}).healthy);
}

TEST(CameraFaultsIntegrationTest, DepthFaultsLeaveTheCameraHealthy) {
  for (const std::string spec : {"holes@2", "noise@2:5x", "bias@2:3%"}) {
    SCOPED_TRACE(spec);
    Trace t = Drive(spec);
    ExpectHealthyBeforeTheFault(t);
    ExpectHealthyAgainFrom(t, kFaultStart);
  }
}

}  // namespace
}  // namespace gpos
