// Depth at the ring: a clean surface, holes, speckle outliers, finger layer vs surface (the far
// layer is chosen, also when the finger covers most of the disc and flying pixels bridge the
// layers), one wide noisy layer not cut in two, ambiguous layers, all holes, out-of-image pixels,
// a wide spread, implausible depth, bad images and options; the hand's own median depth.
#include "gpos/pipeline/depth_reading.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

namespace gpos::pipeline {
namespace {

using ::testing::HasSubstr;

constexpr int kW = 64, kH = 48;
const Vec2d kCentre(32.0, 24.0);  // a pixel corner: the disc is symmetric

// A flat surface at surface_mm plus Gaussian noise (sigma_mm), rounded to whole mm.
cv::Mat Surface(double surface_mm, double sigma_mm, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_mm);
  cv::Mat d(kH, kW, CV_16UC1);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      d.at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(surface_mm + noise(rng)));
  return d;
}

// Pixels whose centres lie within r of c, as the reader's disc.
std::vector<cv::Point> Disc(const Vec2d& c, double r) {
  std::vector<cv::Point> pts;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      if (std::hypot(x + 0.5 - c.x(), y + 0.5 - c.y()) <= r) pts.emplace_back(x, y);
  return pts;
}

DepthReadingOptions Radius(double r) {
  DepthReadingOptions o;
  o.radius_px = r;
  return o;
}

TEST(DepthReadingTest, CleanSurfaceReadsItsDepth) {
  const cv::Mat d = Surface(1000.0, 2.0, 1);
  const DepthReading r = ReadDepthAt(d, kCentre, Radius(4));
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.reason, "");
  EXPECT_NEAR(r.depth_mm, 1000.0, 1.0);
  EXPECT_GT(r.spread_mm, 1.0);
  EXPECT_LT(r.spread_mm, 3.0);
  EXPECT_EQ(r.n_disc, static_cast<int>(Disc(kCentre, 4).size()));
  EXPECT_EQ(r.n_disc, 52);  // a radius-4 disc centred on a pixel corner
  EXPECT_DOUBLE_EQ(r.valid_fraction, 1.0);
  EXPECT_FALSE(r.far_layer_chosen);
}

TEST(DepthReadingTest, HolesLowerTheValidFractionButNotTheDepth) {
  cv::Mat d = Surface(1200.0, 2.0, 2);
  const std::vector<cv::Point> disc = Disc(kCentre, 5);
  for (size_t i = 0; i < disc.size(); i += 2) d.at<uint16_t>(disc[i]) = 0;  // every other pixel
  const DepthReading r = ReadDepthAt(d, kCentre, Radius(5));
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_NEAR(r.depth_mm, 1200.0, 1.5);
  EXPECT_EQ(r.n_valid, static_cast<int>(disc.size() / 2));
  EXPECT_NEAR(r.valid_fraction, 0.5, 0.02);

  // 75 % holes: below min_valid_fraction 0.3.
  for (size_t i = 0; i < disc.size(); ++i)
    if (i % 4 != 0) d.at<uint16_t>(disc[i]) = 0;
  const DepthReading bad = ReadDepthAt(d, kCentre, Radius(5));
  EXPECT_FALSE(bad.valid);
  EXPECT_LT(bad.valid_fraction, 0.3);
  EXPECT_THAT(bad.reason, HasSubstr("too few valid pixels"));
}

TEST(DepthReadingTest, SpeckleOutliersAreRejected) {
  cv::Mat d = Surface(1500.0, 2.0, 3);
  const std::vector<cv::Point> disc = Disc(kCentre, 6);
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> any(300.0, 5000.0);
  int n_speckle = 0;
  for (size_t i = 0; i < disc.size(); i += 10, ++n_speckle)  // 10 % speckle anywhere in range
    d.at<uint16_t>(disc[i]) = static_cast<uint16_t>(any(rng));
  // ... plus two that are far off on either side.
  d.at<uint16_t>(disc[5]) = 400;
  d.at<uint16_t>(disc[15]) = 4800;
  const DepthReading r = ReadDepthAt(d, kCentre, Radius(6));
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_NEAR(r.depth_mm, 1500.0, 1.0);
  EXPECT_LT(r.spread_mm, 3.0);
  EXPECT_LE(r.n_used, r.n_valid - n_speckle);
  EXPECT_GE(r.n_used, r.n_valid - n_speckle - 4);  // almost all genuine pixels kept
}

// The finger covers the left part of the disc, 40 mm nearer; a few flying pixels lie between.
cv::Mat FingerOverSurface(double finger_fraction, int n_flying, std::vector<cv::Point>* disc) {
  cv::Mat d = Surface(1000.0, 2.0, 5);
  *disc = Disc(kCentre, 6);
  std::sort(disc->begin(), disc->end(), [](const cv::Point& a, const cv::Point& b) {
    return a.x != b.x ? a.x < b.x : a.y < b.y;
  });
  const size_t n_finger = static_cast<size_t>(std::lround(finger_fraction * disc->size()));
  for (size_t i = 0; i < n_finger; ++i)
    d.at<uint16_t>((*disc)[i]) = static_cast<uint16_t>(960 + (i % 5) - 2);
  for (int k = 0; k < n_flying; ++k)  // at the finger's edge, spread over the gap
    d.at<uint16_t>((*disc)[n_finger + k]) = static_cast<uint16_t>(965 + 30 * (k + 0.5) / n_flying);
  return d;
}

TEST(DepthReadingTest, FarLayerIsChosenOverTheFinger) {
  for (double finger : {0.3, 0.5, 0.7}) {
    for (int flying : {0, 3}) {
      SCOPED_TRACE(::testing::Message() << "finger fraction " << finger << ", flying " << flying);
      std::vector<cv::Point> disc;
      const cv::Mat d = FingerOverSurface(finger, flying, &disc);
      const DepthReading r = ReadDepthAt(d, kCentre, Radius(6));
      ASSERT_TRUE(r.valid) << r.reason;
      EXPECT_TRUE(r.far_layer_chosen);
      EXPECT_NEAR(r.depth_mm, 1000.0, 1.5);
      EXPECT_LT(r.spread_mm, 3.0);
      EXPECT_NEAR(r.n_used, (1.0 - finger) * disc.size() - flying, 3.0);
    }
  }
}

TEST(DepthReadingTest, FarLayerWithTooLittleSupportIsFlagged) {
  std::vector<cv::Point> disc;
  const cv::Mat d = FingerOverSurface(0.82, 0, &disc);  // surface: 18 % (between 10 % and 25 %)
  const DepthReading r = ReadDepthAt(d, kCentre, Radius(6));
  EXPECT_FALSE(r.valid);
  EXPECT_THAT(r.reason, HasSubstr("ambiguous layers"));
}

TEST(DepthReadingTest, OneWideNoisyLayerIsNotCutInTwo) {
  // The 2-means halves of a Gaussian have medians 1.35 sigma apart: 12 mm for sigma 9 (below the
  // 15 mm layer gap), 19 mm for sigma 14 (above it: only the bridge test keeps it whole).
  for (double sigma : {9.0, 14.0}) {
    SCOPED_TRACE(sigma);
    const cv::Mat d = Surface(1000.0, sigma, 6);
    DepthReadingOptions o = Radius(10);
    o.max_spread_mm = 20.0;
    const DepthReading r = ReadDepthAt(d, kCentre, o);
    ASSERT_TRUE(r.valid) << r.reason;
    EXPECT_FALSE(r.far_layer_chosen);
    EXPECT_NEAR(r.depth_mm, 1000.0, 2.5);  // a far half alone would read ~1000 + 0.8 sigma
    EXPECT_NEAR(r.spread_mm, sigma, 0.25 * sigma);
  }
}

TEST(DepthReadingTest, SensorNoiseAtTwoMetresIsValid) {
  const cv::Mat d = Surface(2000.0, 6.0, 7);  // the twin's sensor: 1.5 mm x z^2
  const DepthReading r = ReadDepthAt(d, kCentre, Radius(4));
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_NEAR(r.depth_mm, 2000.0, 3.0);
}

TEST(DepthReadingTest, AllHolesIsInvalidWithReason) {
  const cv::Mat d(kH, kW, CV_16UC1, cv::Scalar(0));
  const DepthReading r = ReadDepthAt(d, kCentre, Radius(4));
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.reason, "too few valid pixels (0 of 52)");
  EXPECT_EQ(r.n_valid, 0);
  EXPECT_EQ(r.valid_fraction, 0.0);
}

TEST(DepthReadingTest, OutsideTheImage) {
  const cv::Mat d = Surface(1000.0, 2.0, 8);
  for (const Vec2d& px : {Vec2d(-0.5, 10), Vec2d(10, -1), Vec2d(kW, 10), Vec2d(10, kH + 3.0)}) {
    const DepthReading r = ReadDepthAt(d, px, Radius(4));
    EXPECT_FALSE(r.valid);
    EXPECT_THAT(r.reason, HasSubstr("outside the image"));
  }
  const DepthReading nan = ReadDepthAt(d, Vec2d(NAN, 3), Radius(4));
  EXPECT_FALSE(nan.valid);
  EXPECT_THAT(nan.reason, HasSubstr("not finite"));
  // In the corner pixel: 3/4 of the disc lies outside and counts as invalid (0.25 < 0.3).
  const DepthReading corner = ReadDepthAt(d, Vec2d(0.01, 0.01), Radius(4));
  EXPECT_FALSE(corner.valid);
  EXPECT_LT(corner.valid_fraction, 0.3);
  // Half a disc inside is enough.
  const DepthReading edge = ReadDepthAt(d, Vec2d(0.01, 24), Radius(4));
  ASSERT_TRUE(edge.valid) << edge.reason;
  EXPECT_NEAR(edge.valid_fraction, 0.5, 0.1);
}

TEST(DepthReadingTest, WideSpreadIsInvalid) {
  const cv::Mat d = Surface(1000.0, 25.0, 9);  // the fault matrix's "5x noise" and then some
  const DepthReading r = ReadDepthAt(d, kCentre, Radius(8));
  EXPECT_FALSE(r.valid);
  EXPECT_GT(r.spread_mm, 12.0);
  EXPECT_THAT(r.reason, HasSubstr("spread"));
  EXPECT_THAT(r.reason, HasSubstr("> 12 mm"));
}

TEST(DepthReadingTest, ImplausibleDepthIsInvalid) {
  const DepthReading near = ReadDepthAt(Surface(200.0, 1.0, 10), kCentre, Radius(4));
  EXPECT_FALSE(near.valid);
  EXPECT_THAT(near.reason, HasSubstr("outside [300, 6000] mm"));
  const DepthReading far = ReadDepthAt(Surface(6500.0, 1.0, 10), kCentre, Radius(4));
  EXPECT_FALSE(far.valid);
}

TEST(DepthReadingTest, BadImagesAndOptionsAreValuesNotExceptions) {
  const DepthReading empty = ReadDepthAt(cv::Mat(), kCentre, Radius(4));
  EXPECT_FALSE(empty.valid);
  EXPECT_EQ(empty.reason, "no depth image");
  const DepthReading f32 =
      ReadDepthAt(cv::Mat(kH, kW, CV_32FC1, cv::Scalar(1.0)), kCentre, Radius(4));
  EXPECT_FALSE(f32.valid);
  EXPECT_THAT(f32.reason, HasSubstr("must be CV_16UC1, got CV_32FC1"));
  const DepthReading bad_radius = ReadDepthAt(Surface(1000, 1, 1), kCentre, Radius(0.5));
  EXPECT_FALSE(bad_radius.valid);
  EXPECT_THAT(bad_radius.reason, HasSubstr("radius_px"));
  DepthReadingOptions o;
  o.max_speckle_fraction = 0.3;  // >= min_far_layer_fraction
  EXPECT_FALSE(o.Validate().ok());
  EXPECT_TRUE(DepthReadingOptions{}.Validate().ok());
}

TEST(DepthReadingTest, RingDepthRadius) {
  EXPECT_DOUBLE_EQ(RingDepthRadiusPx(2.0), 2.0);
  EXPECT_DOUBLE_EQ(RingDepthRadiusPx(20.0), 7.0);
  EXPECT_DOUBLE_EQ(RingDepthRadiusPx(100.0), 12.0);
}

TEST(DepthReadingTest, MedianDepthOfTheHand) {
  cv::Mat d = Surface(1000.0, 2.0, 11);
  const std::vector<Vec2d> tips = {Vec2d(10.5, 10.5), Vec2d(20.5, 12.5), Vec2d(30.2, 8.7)};
  for (const Vec2d& p : tips)
    cv::circle(d, cv::Point(static_cast<int>(p.x()), static_cast<int>(p.y())), 3, cv::Scalar(930),
               cv::FILLED);
  const std::optional<double> hand = MedianDepthAt(d, tips, 2);
  ASSERT_TRUE(hand.has_value());
  EXPECT_DOUBLE_EQ(*hand, 930.0);
  const DepthReading surface = ReadDepthAt(d, kCentre, Radius(4));
  ASSERT_TRUE(surface.valid);
  EXPECT_NEAR(surface.depth_mm - *hand, 70.0, 1.0);  // the hand's height above the surface

  // A photo of a hand lies on the surface: height ~ 0 (SAFETY.md rule 8).
  const cv::Mat flat = Surface(1000.0, 2.0, 12);
  EXPECT_NEAR(ReadDepthAt(flat, kCentre, Radius(4)).depth_mm - *MedianDepthAt(flat, tips, 2), 0.0,
              2.0);

  // Radius 0: the pixel containing the point.
  cv::Mat one(kH, kW, CV_16UC1, cv::Scalar(0));
  one.at<uint16_t>(5, 7) = 777;
  EXPECT_EQ(MedianDepthAt(one, {Vec2d(7.9, 5.1)}, 0, 1), 777.0);
  EXPECT_FALSE(MedianDepthAt(one, {Vec2d(7.9, 5.1)}, 0, 2).has_value());  // too few
  EXPECT_FALSE(MedianDepthAt(one, {Vec2d(-3, 5)}, 2).has_value());        // outside
  EXPECT_FALSE(MedianDepthAt(cv::Mat(), tips, 2).has_value());
  EXPECT_FALSE(MedianDepthAt(cv::Mat(kH, kW, CV_16UC1, cv::Scalar(0)), tips, 2).has_value());
}

}  // namespace
}  // namespace gpos::pipeline
