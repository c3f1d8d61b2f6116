// FaultyFrameSource and the fault spec: the parser's good and bad forms (with their messages) and
// the canonical string; then each fault kind on a small synthetic 30 FPS source (distinct noisy
// colour, a depth ramp with the twin's z^2 noise): exactly which frames are delivered, their ids,
// timestamps, arrival() and last_depth_capture(), and the pixel effects (freeze: identical
// fingerprints; bias: x1.03 within rounding; holes: >= 20 % zeroed and the truth's ring centres
// covered; noise: the std x5); the forwarding of the other FrameSource methods.
#include "gpos/io/fault_source.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <map>
#include <vector>

#include "gpos/io/frame_fingerprint.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::io {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::AllOf;
using ::testing::HasSubstr;

// A tiny source: `n` frames at 30 FPS (timestamps as the twin makes them: FromSeconds(k / 30)),
// colour = per-frame noise, depth = a ramp 1000..2000 mm across x with N(0, 1.5 z^2) noise, a few
// zero pixels (no reading) in the top-left corner; optional truth.
class SyntheticSource : public FrameSource {
 public:
  explicit SyntheticSource(int n, int w = 160, int h = 120,
                           std::optional<Json> truth = std::nullopt)
      : n_(n), w_(w), h_(h), camera_(PinholeCamera::FromFov(w, h, 60)), truth_(std::move(truth)) {}
  StatusOr<std::optional<Frame>> Next() override {
    if (next_ >= n_) return std::optional<Frame>();
    Frame f = Make(next_++);
    ++reads_;
    return std::optional<Frame>(f);
  }
  const PinholeCamera& camera() const override { return camera_; }
  std::optional<Isometry3d> T_scanner_from_camera() const override {
    return Isometry3d::Identity();
  }
  std::string description() const override { return "synthetic"; }
  bool has_depth() const override { return true; }
  std::optional<int64_t> frame_count() const override { return n_; }
  bool has_truth() const override { return truth_.has_value(); }
  std::optional<Json> TruthForLastFrame() const override { return truth_; }

  // Frame k exactly as Next() makes it (deterministic).
  Frame Make(int k) const {
    Frame f;
    f.id = k;
    f.timestamp = Timestamp::FromSeconds(k / 30.0);
    cv::RNG rng(1000 + k);
    f.color.create(h_, w_, CV_8UC3);
    rng.fill(f.color, cv::RNG::UNIFORM, 0, 256);
    f.depth.create(h_, w_, CV_16UC1);
    for (int y = 0; y < h_; ++y)
      for (int x = 0; x < w_; ++x) {
        const double z = TrueDepthMm(x);
        const double s = kDepthNoiseSigmaAt1mMm * (z * 1e-3) * (z * 1e-3);
        f.depth.at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(z + rng.gaussian(s)));
      }
    f.depth(cv::Rect(0, 0, 4, 3)).setTo(0);
    return f;
  }
  double TrueDepthMm(int x) const { return 1000.0 + 1000.0 * x / (w_ - 1); }
  int reads() const { return reads_; }

 private:
  int n_, w_, h_, next_ = 0, reads_ = 0;
  PinholeCamera camera_;
  std::optional<Json> truth_;
};

struct Delivered {
  Frame frame;
  Timestamp arrival;
  std::optional<Timestamp> depth_t;
  bool faulted;
};

std::unique_ptr<FaultyFrameSource> Wrap(std::unique_ptr<FrameSource> inner,
                                        const std::string& spec) {
  StatusOr<FaultSpec> s = ParseFaultSpec(spec);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  auto src = FaultyFrameSource::Create(std::move(inner), *s);
  EXPECT_TRUE(src.ok()) << src.status().ToString();
  return std::move(src).value();
}

std::vector<Delivered> DrainAll(FaultyFrameSource& src) {
  std::vector<Delivered> out;
  while (true) {
    StatusOr<std::optional<Frame>> f = src.Next();
    EXPECT_TRUE(f.ok());
    if (!f.ok() || !*f) break;
    out.push_back({**f, src.arrival(), src.last_depth_capture(), src.last_faulted()});
  }
  return out;
}

std::vector<Delivered> RunFault(const std::string& spec, int n = 90, int w = 160, int h = 120,
                                std::optional<Json> truth = std::nullopt) {
  auto src = Wrap(std::make_unique<SyntheticSource>(n, w, h, std::move(truth)), spec);
  return DrainAll(*src);
}

std::vector<FrameId> Ids(const std::vector<Delivered>& d) {
  std::vector<FrameId> ids;
  for (const Delivered& x : d) ids.push_back(x.frame.id);
  return ids;
}

std::vector<FrameId> Range(FrameId a, FrameId b, FrameId step = 1) {  // [a, b)
  std::vector<FrameId> v;
  for (FrameId i = a; i < b; i += step) v.push_back(i);
  return v;
}

std::vector<FrameId> Concat(std::vector<FrameId> a, const std::vector<FrameId>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

Timestamp T(int k) { return Timestamp::FromSeconds(k / 30.0); }

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

// ---- The spec ----

TEST(FaultSpecTest, GoodFormsAndTheirCanonicalStrings) {
  struct Case {
    std::string in;
    CameraFault kind;
    double start, end, amount;
    std::string canonical;
  };
  const double open = kFaultOpenEnd;
  const std::vector<Case> cases = {
      {"none", CameraFault::kNone, 0, open, 0, "none"},
      {"dropout@2.5", CameraFault::kDropout, 2.5, open, 0, "dropout@2.5"},
      {"dropout@2.5-4.0", CameraFault::kDropout, 2.5, 4.0, 0, "dropout@2.5-4"},
      {"freeze@2.5", CameraFault::kFreeze, 2.5, open, 0, "freeze@2.5"},
      {"freeze@2.5s-4s", CameraFault::kFreeze, 2.5, 4.0, 0, "freeze@2.5-4"},
      {"delay@2.5:200ms", CameraFault::kDelay, 2.5, open, 0.2, "delay@2.5:200ms"},
      {"delay@2.5:1s", CameraFault::kDelay, 2.5, open, 1.0, "delay@2.5:1s"},
      {"delay@0-1.5:0.2s", CameraFault::kDelay, 0, 1.5, 0.2, "delay@0-1.5:200ms"},
      {"rate@2.5:5fps", CameraFault::kRateDrop, 2.5, open, 5, "rate@2.5:5fps"},
      {"loss@0:30%", CameraFault::kFrameLoss, 0, open, 0.3, "loss@0:30%"},
      {"timeback@3", CameraFault::kTimeBack, 3, open, 0.5, "timeback@3:500ms"},
      {"timeback@3:200ms", CameraFault::kTimeBack, 3, open, 0.2, "timeback@3:200ms"},
      {"timejump@3:2s", CameraFault::kTimeJump, 3, open, 2.0, "timejump@3:2s"},
      {"desync@2:66ms", CameraFault::kDesync, 2, open, 0.066, "desync@2:66ms"},
      {"holes@0", CameraFault::kDepthHoles, 0, open, 0.3, "holes@0:30%"},
      {"holes@1-2:50%", CameraFault::kDepthHoles, 1, 2, 0.5, "holes@1-2:50%"},
      {"noise@0:5x", CameraFault::kDepthNoise, 0, open, 5, "noise@0:5x"},
      {"bias@0:3%", CameraFault::kDepthBias, 0, open, 0.03, "bias@0:3%"},
      {"bias@0:-2%", CameraFault::kDepthBias, 0, open, -0.02, "bias@0:-2%"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.in);
    GPOS_ASSERT_OK_AND_ASSIGN(FaultSpec s, ParseFaultSpec(c.in));
    EXPECT_EQ(s.kind, c.kind);
    EXPECT_DOUBLE_EQ(s.start_s, c.start);
    EXPECT_DOUBLE_EQ(s.end_s, c.end);
    EXPECT_NEAR(s.amount, c.amount, 1e-12);
    EXPECT_EQ(s.seed, 1u);
    EXPECT_EQ(FaultSpecToString(s), c.canonical);
    GPOS_ASSERT_OK_AND_ASSIGN(FaultSpec again, ParseFaultSpec(FaultSpecToString(s)));
    EXPECT_EQ(FaultSpecToString(again), c.canonical);
    EXPECT_STREQ(CameraFaultName(s.kind), c.canonical.substr(0, c.canonical.find('@')).c_str());
  }
}

TEST(FaultSpecTest, BadFormsNameTheSpecAndListTheValidForms) {
  const std::map<std::string, std::string> cases = {
      {"", "expected KIND@START"},
      {"freeze", "expected KIND@START"},
      {"foo@1", "unknown fault \"foo\""},
      {"none@1", "unknown fault \"none\""},
      {"delay@2.5", "delay needs an amount: a duration such as 200ms or 1s"},
      {"delay@2.5:200", "bad amount \"200\": expected a duration such as 200ms or 1s"},
      {"delay@2.5:-5ms", "the duration must be in (0, 3600] s, got -0.005"},
      {"delay@x:200ms", "bad start time \"x\" (seconds)"},
      {"delay@1-y:200ms", "bad end time \"y\" (seconds)"},
      {"freeze@3-2", "the end must be after the start, got 2"},
      {"dropout@-1", "bad start time \"\" (seconds)"},
      {"freeze@2:1s", "freeze takes no amount"},
      {"rate@1:0fps", "the rate must be in (0, 1000] fps, got 0"},
      {"rate@1:5", "bad amount \"5\": expected a rate such as 5fps"},
      {"loss@0:130%", "the loss must be in (0, 100] %, as a fraction (0, 1], got 1.3"},
      {"loss@0:0.3", "bad amount \"0.3\": expected a percentage such as 30%"},
      {"noise@0:0.5x", "the noise factor must be in [1, 100], got 0.5"},
      {"noise@0", "noise needs an amount: a factor such as 5x"},
      {"bias@0:3", "bad amount \"3\": expected a percentage such as 30%"},
      {"bias@0:-60%", "the bias must be in (-50, 100] %"},
      {"timejump@nan:2s", "bad start time \"nan\" (seconds)"},
  };
  for (const auto& [in, problem] : cases) {
    SCOPED_TRACE(in);
    EXPECT_THAT(
        ParseFaultSpec(in).status(),
        StatusIs(StatusCode::kInvalidArgument,
                 AllOf(HasSubstr("fault spec \"" + in + "\": " + problem),
                       HasSubstr("; valid forms: none, dropout@T[-END], freeze@T[-END], "
                                 "delay@T[-END]:200ms|1s, rate@T[-END]:5fps, loss@T[-END]:30%, "
                                 "timeback@T[-END][:500ms], timejump@T[-END]:2s, "
                                 "desync@T[-END]:66ms, holes@T[-END][:30%], noise@T[-END]:5x, "
                                 "bias@T[-END]:3% (T, END: scenario seconds)"))));
  }
}

TEST(FaultyFrameSourceTest, CreateChecksTheInnerSourceAndTheSpec) {
  FaultSpec s;
  s.kind = CameraFault::kFrameLoss;
  s.amount = 2;
  EXPECT_THAT(FaultyFrameSource::Create(std::make_unique<SyntheticSource>(3), s).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("fault spec \"loss@0:200%\": the loss must be")));
  EXPECT_THAT(FaultyFrameSource::Create(nullptr, FaultSpec{}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("no inner source")));
}

// ---- The faults ----

TEST(FaultyFrameSourceTest, NoneIsAPassThroughAndForwardsEverything) {
  Json truth = {{"center_px", {10.0, 20.0}}};
  auto inner = std::make_unique<SyntheticSource>(5, 32, 24, truth);
  SyntheticSource* raw = inner.get();
  auto src = Wrap(std::move(inner), "none");
  EXPECT_EQ(src->inner(), raw);
  EXPECT_EQ(src->camera().width_px, 32);
  EXPECT_TRUE(src->T_scanner_from_camera().has_value());
  EXPECT_TRUE(src->has_depth());
  EXPECT_TRUE(src->has_truth());
  EXPECT_EQ(src->frame_count(), 5);
  EXPECT_EQ(src->description(), "synthetic with fault none");
  std::vector<Delivered> d = DrainAll(*src);
  ASSERT_EQ(Ids(d), Range(0, 5));
  for (const Delivered& x : d) {
    const Frame want = raw->Make(static_cast<int>(x.frame.id));
    EXPECT_EQ(x.frame.timestamp, want.timestamp);
    EXPECT_EQ(x.arrival, want.timestamp);
    EXPECT_EQ(x.depth_t, want.timestamp);
    EXPECT_FALSE(x.faulted);
    EXPECT_TRUE(SameBytes(x.frame.color, want.color));
    EXPECT_TRUE(SameBytes(x.frame.depth, want.depth));
  }
  EXPECT_EQ(src->TruthForLastFrame(), truth);
  // End of stream, then again.
  GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> end, src->Next());
  EXPECT_FALSE(end.has_value());
}

TEST(FaultyFrameSourceTest, BoundedDropoutSkipsTheWindowAndTheArrivalsJump) {
  auto src = Wrap(std::make_unique<SyntheticSource>(90), "dropout@1-2");
  EXPECT_EQ(src->frame_count(), std::nullopt);
  std::vector<Delivered> d = DrainAll(*src);
  EXPECT_EQ(Ids(d), Concat(Range(0, 30), Range(60, 90)));
  EXPECT_EQ(src->frames_dropped(), 30);
  for (const Delivered& x : d) EXPECT_EQ(x.arrival, x.frame.timestamp);
  EXPECT_EQ(d[29].arrival, T(29));
  EXPECT_EQ(d[30].arrival, T(60));  // 1.033 s of silence
}

TEST(FaultyFrameSourceTest, OpenDropoutEndsTheStreamAtOnce) {
  auto inner = std::make_unique<SyntheticSource>(90);
  SyntheticSource* raw = inner.get();
  auto src = Wrap(std::move(inner), "dropout@1");
  std::vector<Delivered> d = DrainAll(*src);
  EXPECT_EQ(Ids(d), Range(0, 30));
  EXPECT_EQ(raw->reads(), 31);  // frame 30 was read and dropped, nothing after
}

TEST(FaultyFrameSourceTest, FreezeRepeatsTheLastGoodImageWithAdvancingIdsAndTimes) {
  auto inner = std::make_unique<SyntheticSource>(90);
  SyntheticSource* raw = inner.get();
  auto src = Wrap(std::move(inner), "freeze@1-2");
  std::vector<Delivered> d = DrainAll(*src);
  ASSERT_EQ(Ids(d), Range(0, 90));
  const uint64_t good = FrameFingerprint(raw->Make(29));
  for (int k = 0; k < 90; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(d[k].frame.timestamp, T(k));
    EXPECT_EQ(d[k].arrival, T(k));
    EXPECT_EQ(d[k].faulted, k >= 30 && k < 60);
    const uint64_t fp = FrameFingerprint(d[k].frame);
    if (k >= 30 && k < 60) {
      EXPECT_EQ(fp, good);
      EXPECT_TRUE(SameBytes(d[k].frame.color, raw->Make(29).color));
      EXPECT_TRUE(SameBytes(d[k].frame.depth, raw->Make(29).depth));
    } else {
      EXPECT_EQ(fp, FrameFingerprint(raw->Make(k)));
      if (k != 29) {
        EXPECT_NE(fp, good);
      }
    }
  }
  // A freeze from the first frame repeats the first frame.
  std::vector<Delivered> e = RunFault("freeze@0", 5);
  for (const Delivered& x : e) EXPECT_EQ(FrameFingerprint(x.frame), FrameFingerprint(e[0].frame));
  // The delivered pixels are copies: drawing on one does not change the next.
  auto src2 = Wrap(std::make_unique<SyntheticSource>(5), "freeze@0");
  GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f0, src2->Next());
  f0->color.setTo(cv::Scalar(0, 0, 255));
  GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f1, src2->Next());
  EXPECT_EQ(FrameFingerprint(*f1), FrameFingerprint(e[0].frame));
}

TEST(FaultyFrameSourceTest, DelayShiftsTheArrivalsAndTheBacklogArrivesAtOnce) {
  std::vector<Delivered> d = RunFault("delay@1-2:200ms");
  ASSERT_EQ(Ids(d), Range(0, 90));
  for (int k = 0; k < 90; ++k) {
    SCOPED_TRACE(k);
    EXPECT_EQ(d[k].frame.timestamp, T(k));  // frames unchanged
    EXPECT_EQ(d[k].depth_t, T(k));
    Timestamp want = T(k);
    if (k >= 30 && k < 60) want.us += 200'000;
    if (k >= 60 && k <= 65) want = Timestamp{T(59).us + 200'000};  // queued behind frame 59
    EXPECT_EQ(d[k].arrival, want);
  }
  std::vector<Delivered> e = RunFault("delay@0:1s", 10);
  for (const Delivered& x : e) EXPECT_EQ(x.arrival.us, x.frame.timestamp.us + 1'000'000);
}

TEST(FaultyFrameSourceTest, RateDropDeliversOneFramePerSlot) {
  auto src = Wrap(std::make_unique<SyntheticSource>(90), "rate@1-2:5fps");
  std::vector<Delivered> d = DrainAll(*src);
  EXPECT_EQ(Ids(d), Concat(Concat(Range(0, 30), Range(30, 60, 6)), Range(60, 90)));
  EXPECT_EQ(src->frames_dropped(), 25);
  // From the first frame, 10 of 30 FPS: every third.
  std::vector<Delivered> ten = RunFault("rate@0:10fps", 30);
  EXPECT_EQ(Ids(ten), Range(0, 30, 3));
}

TEST(FaultyFrameSourceTest, FrameLossDropsTheFractionSeeded) {
  auto make = [](uint64_t seed) {
    FaultSpec s;
    s.kind = CameraFault::kFrameLoss;
    s.amount = 0.3;
    s.seed = seed;
    auto src = FaultyFrameSource::Create(std::make_unique<SyntheticSource>(3000, 8, 6), s);
    EXPECT_TRUE(src.ok());
    return Ids(DrainAll(**src));
  };
  const std::vector<FrameId> a = make(1), b = make(1), c = make(2);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
  EXPECT_NEAR(a.size() / 3000.0, 0.7, 0.03);
  for (size_t i = 1; i < a.size(); ++i) EXPECT_LT(a[i - 1], a[i]);
}

TEST(FaultyFrameSourceTest, TimeBackStepsTheTimestampsNotTheArrivals) {
  std::vector<Delivered> d = RunFault("timeback@1-2");
  ASSERT_EQ(Ids(d), Range(0, 90));
  for (int k = 0; k < 90; ++k) {
    SCOPED_TRACE(k);
    Timestamp want = T(k);
    if (k >= 30 && k < 60) want.us -= 500'000;
    EXPECT_EQ(d[k].frame.timestamp, want);
    EXPECT_EQ(d[k].depth_t, want);
    EXPECT_EQ(d[k].arrival, T(k));
  }
  EXPECT_LT(d[30].frame.timestamp, d[29].frame.timestamp);
}

TEST(FaultyFrameSourceTest, TimeJumpAddsTheAmountFromTheStart) {
  std::vector<Delivered> d = RunFault("timejump@1:2s");
  ASSERT_EQ(Ids(d), Range(0, 90));
  for (int k = 0; k < 90; ++k) {
    EXPECT_EQ(d[k].frame.timestamp.us, T(k).us + (k >= 30 ? 2'000'000 : 0)) << k;
    EXPECT_EQ(d[k].arrival, T(k)) << k;
  }
}

TEST(FaultyFrameSourceTest, DesyncTakesTheDepthFromTheFrameAmountEarlier) {
  auto inner = std::make_unique<SyntheticSource>(90);
  SyntheticSource* raw = inner.get();
  auto src = Wrap(std::move(inner), "desync@1:66ms");
  std::vector<Delivered> d = DrainAll(*src);
  ASSERT_EQ(Ids(d), Range(0, 90));
  for (int k = 0; k < 90; ++k) {
    SCOPED_TRACE(k);
    const int from = k >= 30 ? k - 2 : k;  // 66.7 ms earlier at 30 FPS
    EXPECT_EQ(d[k].frame.timestamp, T(k));
    EXPECT_EQ(d[k].depth_t, T(from));
    EXPECT_TRUE(SameBytes(d[k].frame.color, raw->Make(k).color));
    EXPECT_TRUE(SameBytes(d[k].frame.depth, raw->Make(from).depth));
  }
  // From the first frame: the oldest depth there is until the stream is 66 ms old.
  std::vector<Delivered> e = RunFault("desync@0:66ms", 5);
  std::vector<Timestamp> depth_t;
  for (const Delivered& x : e) depth_t.push_back(*x.depth_t);
  EXPECT_EQ(depth_t, (std::vector<Timestamp>{T(0), T(0), T(0), T(1), T(2)}));
}

double ZeroFraction(const cv::Mat& depth) {
  return 1.0 - static_cast<double>(cv::countNonZero(depth)) / static_cast<double>(depth.total());
}

TEST(FaultyFrameSourceTest, HolesZeroAThirdOfTheDepthInDiscsAndTheRing) {
  std::vector<Delivered> d = RunFault("holes@0", 4, 320, 240);
  std::vector<Delivered> again = RunFault("holes@0", 4, 320, 240);
  SyntheticSource ref(4, 320, 240);
  for (size_t i = 0; i < d.size(); ++i) {
    const double zeros = ZeroFraction(d[i].frame.depth);
    EXPECT_GE(zeros, 0.30) << i;
    EXPECT_LE(zeros, 0.40) << i;  // the target plus at most one disc
    EXPECT_TRUE(SameBytes(d[i].frame.color, ref.Make(static_cast<int>(i)).color));
    EXPECT_TRUE(SameBytes(d[i].frame.depth, again[i].frame.depth));  // seeded
    // Where it is not a hole, the depth is untouched.
    const cv::Mat orig = ref.Make(static_cast<int>(i)).depth;
    cv::Mat kept = d[i].frame.depth != 0;
    EXPECT_EQ(cv::norm(orig, d[i].frame.depth, cv::NORM_INF, kept), 0);
  }
  EXPECT_FALSE(SameBytes(d[0].frame.depth, d[1].frame.depth));  // holes move from frame to frame
  // The truth's ring centres are holes, whatever the random discs do.
  Json truth = {{"center_px", {100.5, 80.2}},
                {"hands", Json::array({Json{{"ring_center_px", {250.0, 60.0}}},
                                       Json{{"ring_center_px", nullptr}}})}};
  std::vector<Delivered> r = RunFault("holes@0:5%", 3, 320, 240, truth);
  for (const Delivered& x : r) {
    for (int dy = -20; dy <= 20; ++dy)
      for (int dx = -20; dx <= 20; ++dx) {
        if (dx * dx + dy * dy > 20 * 20) continue;
        EXPECT_EQ(x.frame.depth.at<uint16_t>(80 + dy, 100 + dx), 0);
        EXPECT_EQ(x.frame.depth.at<uint16_t>(60 + dy, 250 + dx), 0);
      }
  }
}

TEST(FaultyFrameSourceTest, NoiseMultipliesTheDepthNoiseStd) {
  const int w = 320, h = 240;
  SyntheticSource ref(3, w, h);
  std::vector<Delivered> d = RunFault("noise@0:5x", 3, w, h);
  for (int k = 0; k < 3; ++k) {
    const cv::Mat orig = ref.Make(k).depth;
    double s_in = 0, s_out = 0;
    int n = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (orig.at<uint16_t>(y, x) == 0) {
          EXPECT_EQ(d[k].frame.depth.at<uint16_t>(y, x), 0);
          continue;
        }
        const double z = ref.TrueDepthMm(x), sigma = kDepthNoiseSigmaAt1mMm * z * z * 1e-6;
        s_in += std::pow((orig.at<uint16_t>(y, x) - z) / sigma, 2);
        s_out += std::pow((d[k].frame.depth.at<uint16_t>(y, x) - z) / sigma, 2);
        ++n;
      }
    const double std_in = std::sqrt(s_in / n), std_out = std::sqrt(s_out / n);
    EXPECT_NEAR(std_in, 1.0, 0.05) << k;  // the synthetic sensor: sigma(z), plus mm rounding
    EXPECT_NEAR(std_out / std_in, 5.0, 0.15) << k;
  }
}

TEST(FaultyFrameSourceTest, BiasScalesTheDepthWithinRounding) {
  SyntheticSource ref(40);
  std::vector<Delivered> d = RunFault("bias@1:3%", 40);
  for (int k = 0; k < 40; ++k) {
    const cv::Mat orig = ref.Make(k).depth;
    double worst = 0;
    for (int y = 0; y < orig.rows; ++y)
      for (int x = 0; x < orig.cols; ++x) {
        const double in = orig.at<uint16_t>(y, x), out = d[k].frame.depth.at<uint16_t>(y, x);
        if (k < 30 || in == 0)
          EXPECT_EQ(out, in);
        else
          worst = std::max(worst, std::abs(out - in * 1.03));
      }
    EXPECT_LE(worst, 0.5) << k;
    EXPECT_EQ(d[k].faulted, k >= 30);
  }
  // -2 %.
  std::vector<Delivered> m = RunFault("bias@0:-2%", 1);
  EXPECT_EQ(m[0].frame.depth.at<uint16_t>(10, 159),
            static_cast<uint16_t>(std::lround(ref.Make(0).depth.at<uint16_t>(10, 159) * 0.98)));
}

TEST(FaultyFrameSourceTest, InnerReachesTheWrappedSourceThroughTwoFaults) {
  auto inner = std::make_unique<SyntheticSource>(60);
  SyntheticSource* raw = inner.get();
  auto first = Wrap(std::move(inner), "bias@0:3%");
  FaultyFrameSource* mid = first.get();
  auto outer = Wrap(std::move(first), "delay@1:200ms");
  EXPECT_EQ(outer->inner(), mid);
  EXPECT_EQ(static_cast<FaultyFrameSource*>(outer->inner())->inner(), raw);
  EXPECT_EQ(outer->description(), "synthetic with fault bias@0:3% with fault delay@1:200ms");
  EXPECT_EQ(outer->frame_count(), 60);
}

}  // namespace
}  // namespace gpos::io
