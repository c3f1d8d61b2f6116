// FrameFingerprint: identical images (copies, ROIs) hash equal whatever the id and timestamp; a
// different sensor-noise draw, one changed byte in a sampled row of colour or of depth, another
// size or no depth hash differently; it runs well under 1 ms at 640x480.
#include "gpos/io/frame_fingerprint.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <set>

namespace gpos::io {
namespace {

Frame Noisy(const cv::Mat& base_color, const cv::Mat& base_depth, uint64_t seed) {
  cv::RNG rng(seed);
  Frame f;
  cv::Mat n(base_color.size(), CV_16SC3);
  rng.fill(n, cv::RNG::NORMAL, 0, 2.0);  // a sensor's noise, a couple of grey levels
  cv::Mat c16;
  base_color.convertTo(c16, CV_16SC3);
  cv::Mat(c16 + n).convertTo(f.color, CV_8UC3);
  cv::Mat dn(base_depth.size(), CV_16SC1);
  rng.fill(dn, cv::RNG::NORMAL, 0, 3.0);
  cv::Mat d32;
  base_depth.convertTo(d32, CV_32SC1);
  cv::Mat dn32;
  dn.convertTo(dn32, CV_32SC1);
  cv::Mat(d32 + dn32).convertTo(f.depth, CV_16UC1);
  return f;
}

struct Base {
  cv::Mat color, depth;
  Base(int w = 640, int h = 480) {
    color.create(h, w, CV_8UC3);
    depth.create(h, w, CV_16UC1);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        color.at<cv::Vec3b>(y, x) =
            cv::Vec3b(static_cast<uchar>(x / 3), static_cast<uchar>(y / 2), 128);
        depth.at<uint16_t>(y, x) = static_cast<uint16_t>(1500 + x + y);
      }
  }
};

TEST(FrameFingerprintTest, IdenticalImagesHashEqualWhateverTheIdAndTime) {
  Base b;
  Frame f = Noisy(b.color, b.depth, 1);
  f.id = 3;
  f.timestamp = Timestamp{100};
  Frame g;
  g.color = f.color.clone();
  g.depth = f.depth.clone();
  g.id = 99;
  g.timestamp = Timestamp{5'000'000};
  EXPECT_EQ(FrameFingerprint(f), FrameFingerprint(g));
  EXPECT_EQ(FrameFingerprint(f), FrameFingerprint(f));
}

TEST(FrameFingerprintTest, NonContinuousRoiHashesLikeItsCopy) {
  Base b;
  Frame f = Noisy(b.color, b.depth, 2);
  const cv::Rect roi(13, 7, 320, 240);
  Frame view, copy;
  view.color = f.color(roi);
  view.depth = f.depth(roi);
  ASSERT_FALSE(view.color.isContinuous());
  copy.color = view.color.clone();
  copy.depth = view.depth.clone();
  EXPECT_EQ(FrameFingerprint(view), FrameFingerprint(copy));
}

TEST(FrameFingerprintTest, EveryNoiseDrawHashesDifferently) {
  Base b;
  std::set<uint64_t> seen;
  for (uint64_t s = 0; s < 20; ++s) seen.insert(FrameFingerprint(Noisy(b.color, b.depth, s)));
  EXPECT_EQ(seen.size(), 20u);
}

TEST(FrameFingerprintTest, OneByteInASampledRowOfColourOrDepthChangesIt) {
  Base b;
  Frame f = Noisy(b.color, b.depth, 3);
  const uint64_t h = FrameFingerprint(f);
  Frame c{f.id, f.timestamp, f.color.clone(), f.depth.clone(), {}};
  c.color.at<cv::Vec3b>(480 / 8, 321)[1] ^= 1;  // a full row is hashed at 1/8 of the height
  EXPECT_NE(FrameFingerprint(c), h);
  Frame d{f.id, f.timestamp, f.color.clone(), f.depth.clone(), {}};
  d.depth.at<uint16_t>(480 * 7 / 8, 5) += 1;
  EXPECT_NE(FrameFingerprint(d), h);
  Frame e{f.id, f.timestamp, f.color.clone(), f.depth.clone(), {}};
  e.depth.at<uint16_t>(0, 0) += 256;  // the high byte of a strided sample (row 0, column 0)
  EXPECT_NE(FrameFingerprint(e), h);
}

TEST(FrameFingerprintTest, SizeTypeAndMissingDepthCount) {
  Base b;
  Frame f = Noisy(b.color, b.depth, 4);
  Frame no_depth{0, {}, f.color.clone(), cv::Mat(), {}};
  EXPECT_NE(FrameFingerprint(no_depth), FrameFingerprint(f));
  Frame zeros_a{0, {}, cv::Mat::zeros(48, 64, CV_8UC3), cv::Mat(), {}};
  Frame zeros_b{0, {}, cv::Mat::zeros(64, 48, CV_8UC3), cv::Mat(), {}};
  EXPECT_NE(FrameFingerprint(zeros_a), FrameFingerprint(zeros_b));
  Frame empty;
  EXPECT_EQ(FrameFingerprint(empty), FrameFingerprint(Frame{}));
  EXPECT_NE(FrameFingerprint(empty), FrameFingerprint(zeros_a));
}

TEST(FrameFingerprintTest, WellUnderOneMillisecondAt640x480) {
  Base b;
  Frame f = Noisy(b.color, b.depth, 5);
  uint64_t acc = 0;
  const int n = 200;
  const auto t0 = std::chrono::steady_clock::now();
  for (int i = 0; i < n; ++i) acc += FrameFingerprint(f);
  const double us =
      std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / n;
  std::printf("FrameFingerprint 640x480: %.1f us per frame (%llx)\n", us,
              static_cast<unsigned long long>(acc));
  EXPECT_LT(us, 1000.0);
}

}  // namespace
}  // namespace gpos::io
