// gpos/sim/sensor_test.cc: the RGB and depth sensor models — exact noiseless output, noise
// statistics (gain, z^2), holes (dropout, edges, projector shadow, grazing), flying pixels,
// quantisation, range, determinism and output types.
#include "gpos/sim/sensor.h"

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "gpos/sim/render.h"
#include "gpos/sim/rng.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::sim {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

ColorSensorOptions Noiseless() {
  ColorSensorOptions o;
  o.shot_noise = 0;
  o.read_noise = 0;
  o.vignetting = 0;
  o.bayer = false;
  return o;
}

cv::Mat Flat(int w, int h, float b, float g, float r) {
  return cv::Mat(h, w, CV_32FC3, cv::Scalar(b, g, r));
}

cv::Mat RandomRadiance(int w, int h, uint64_t seed) {
  Rng rng(seed);
  cv::Mat m(h, w, CV_32FC3);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      for (int c = 0; c < 3; ++c) m.at<cv::Vec3f>(v, u)[c] = static_cast<float>(rng.Uniform(0, 1.3));
  return m;
}

// Mean and standard deviation of one channel over the image centre.
void CentreStats(const cv::Mat& img8, int channel, double* mean, double* stddev) {
  const cv::Rect roi(img8.cols / 4, img8.rows / 4, img8.cols / 2, img8.rows / 2);
  cv::Mat ch;
  cv::extractChannel(img8(roi), ch, channel);
  cv::Scalar m, s;
  cv::meanStdDev(ch, m, s);
  *mean = m[0];
  *stddev = s[0];
}

TEST(ColorSensorTest, OutputIsBgr8OfTheInputSize) {
  Rng rng(1);
  const cv::Mat out = SimulateColorSensor(Flat(64, 48, 0.2f, 0.3f, 0.4f), ColorSensorOptions(), rng);
  EXPECT_EQ(out.type(), CV_8UC3);
  EXPECT_EQ(out.size(), cv::Size(64, 48));
}

TEST(ColorSensorTest, RejectsBadInputAndOptions) {
  Rng rng(1);
  EXPECT_TRUE(SimulateColorSensor(cv::Mat(), ColorSensorOptions(), rng).empty());
  EXPECT_TRUE(SimulateColorSensor(cv::Mat(4, 4, CV_8UC3), ColorSensorOptions(), rng).empty());
  ColorSensorOptions bad;
  bad.gain = 0;
  EXPECT_THAT(bad.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("gain")));
  EXPECT_TRUE(SimulateColorSensor(Flat(4, 4, 0, 0, 0), bad, rng).empty());
  bad = ColorSensorOptions();
  bad.jpeg_quality = 101;
  EXPECT_THAT(bad.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("jpeg_quality")));
}

TEST(ColorSensorTest, NoiselessOutputIsExactlyGammaOfExposure) {
  const cv::Mat radiance = RandomRadiance(97, 61, 3);
  for (const bool srgb : {false, true}) {
    ColorSensorOptions o = Noiseless();
    o.exposure = 0.7;
    o.srgb_curve = srgb;
    Rng rng(5);
    const cv::Mat out = SimulateColorSensor(radiance, o, rng);
    int wrong = 0;
    for (int v = 0; v < radiance.rows; ++v)
      for (int u = 0; u < radiance.cols; ++u)
        for (int c = 0; c < 3; ++c) {
          const double x = std::clamp(0.7 * radiance.at<cv::Vec3f>(v, u)[c], 0.0, 1.0);
          const double y = srgb ? (x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1 / 2.4) - 0.055)
                                : std::pow(x, 1 / 2.2);
          if (out.at<cv::Vec3b>(v, u)[c] != static_cast<int>(std::lround(255 * y))) ++wrong;
        }
    EXPECT_EQ(wrong, 0) << (srgb ? "sRGB" : "gamma 2.2");
  }
}

TEST(ColorSensorTest, NoiseGrowsWithGainAtTheSameOutputLevel) {
  double prev_std = -1;
  for (const double gain : {1.0, 4.0, 16.0}) {
    ColorSensorOptions o;
    o.gain = gain;
    o.vignetting = 0;
    o.bayer = false;
    o.gamma = 1.0;  // linear output: std in code values is proportional to the signal's
    Rng rng(11);
    // A darker scene with more gain gives the same mean.
    const float level = static_cast<float>(0.25 / gain);
    const cv::Mat out = SimulateColorSensor(Flat(200, 150, level, level, level), o, rng);
    double mean, stddev;
    CentreStats(out, 1, &mean, &stddev);
    EXPECT_NEAR(mean, 0.25 * 255, 1.5) << gain;
    // sigma^2 = shot^2 * gain * 0.25 + (read * gain)^2, in code values * 255.
    const double expected = 255 * std::sqrt(1e-4 * gain * 0.25 + 4e-6 * gain * gain);
    EXPECT_NEAR(stddev, expected, 0.1 * expected + 0.3) << gain;
    EXPECT_GT(stddev, prev_std);
    prev_std = stddev;
  }
}

TEST(ColorSensorTest, SameSeedSameBytesOtherSeedOtherBytes) {
  const cv::Mat radiance = RandomRadiance(80, 60, 9);
  ColorSensorOptions o;
  o.gain = 3;
  o.blur_sigma_px = 0.8;
  o.motion_blur_px = 2.5;
  o.motion_blur_angle_deg = 30;
  o.jpeg_quality = 85;
  Rng a(42), b(42), c(43);
  const cv::Mat ia = SimulateColorSensor(radiance, o, a);
  const cv::Mat ib = SimulateColorSensor(radiance, o, b);
  const cv::Mat ic = SimulateColorSensor(radiance, o, c);
  EXPECT_EQ(cv::norm(ia, ib, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(ia, ic, cv::NORM_L1), 0.0);
}

TEST(ColorSensorTest, VignettingDarkensTheCorners) {
  ColorSensorOptions o = Noiseless();
  o.vignetting = 0.3;
  o.gamma = 1.0;
  Rng rng(1);
  const cv::Mat out = SimulateColorSensor(Flat(101, 81, 0.8f, 0.8f, 0.8f), o, rng);
  EXPECT_EQ(out.at<cv::Vec3b>(40, 50)[1], std::lround(0.8 * 255));
  EXPECT_NEAR(out.at<cv::Vec3b>(0, 0)[1], 0.8 * 0.7 * 255, 1.0);
}

TEST(ColorSensorTest, WhiteBalanceIsInRgbOrder) {
  ColorSensorOptions o = Noiseless();
  o.gamma = 1.0;
  o.white_balance = Eigen::Vector3d(2.0, 1.0, 0.5);  // R, G, B
  Rng rng(1);
  const cv::Mat out = SimulateColorSensor(Flat(8, 8, 0.4f, 0.4f, 0.4f), o, rng);
  const cv::Vec3b p = out.at<cv::Vec3b>(4, 4);  // B G R
  EXPECT_EQ(p[0], std::lround(0.2 * 255));
  EXPECT_EQ(p[1], std::lround(0.4 * 255));
  EXPECT_EQ(p[2], std::lround(0.8 * 255));
}

TEST(ColorSensorTest, BayerKeepsFlatColourAndFringesEdges) {
  ColorSensorOptions o = Noiseless();
  o.bayer = true;
  o.gamma = 1.0;
  Rng rng(1);
  const cv::Mat flat = SimulateColorSensor(Flat(32, 32, 0.1f, 0.5f, 0.8f), o, rng);
  const cv::Vec3b p = flat.at<cv::Vec3b>(16, 16);
  EXPECT_NEAR(p[0], 0.1 * 255, 1);
  EXPECT_NEAR(p[1], 0.5 * 255, 1);
  EXPECT_NEAR(p[2], 0.8 * 255, 1);
  // A grey step edge gets colour at the edge after demosaicing; without Bayer it stays grey.
  cv::Mat step = Flat(32, 32, 0.1f, 0.1f, 0.1f);
  step(cv::Rect(15, 0, 17, 32)).setTo(cv::Scalar(0.9, 0.9, 0.9));
  const cv::Mat fringed = SimulateColorSensor(step, o, rng);
  int max_chroma = 0;
  for (int v = 4; v < 28; ++v)
    for (int u = 12; u < 19; ++u) {
      const cv::Vec3b q = fringed.at<cv::Vec3b>(v, u);
      max_chroma = std::max(max_chroma, std::abs(q[2] - q[0]));
    }
  EXPECT_GT(max_chroma, 20);
  o.demosaic_edge_aware = true;
  const cv::Mat edge_aware = SimulateColorSensor(step, o, rng);
  ASSERT_EQ(edge_aware.type(), CV_8UC3);
  EXPECT_NEAR(edge_aware.at<cv::Vec3b>(16, 4)[1], 0.1 * 255, 1);
  o.bayer = false;
  const cv::Mat plain = SimulateColorSensor(step, o, rng);
  for (int u = 12; u < 19; ++u) {
    const cv::Vec3b q = plain.at<cv::Vec3b>(16, u);
    EXPECT_EQ(q[0], q[2]);
  }
}

TEST(ColorSensorTest, MotionBlurSpreadsAlongItsDirectionOnly) {
  ColorSensorOptions o = Noiseless();
  o.gamma = 1.0;
  o.motion_blur_px = 6;
  o.motion_blur_angle_deg = 0;  // along x
  cv::Mat img = Flat(40, 40, 0, 0, 0);
  img.at<cv::Vec3f>(20, 20) = cv::Vec3f(1, 1, 1);
  Rng rng(1);
  const cv::Mat out = SimulateColorSensor(img * 10.0, o, rng);
  EXPECT_GT(out.at<cv::Vec3b>(20, 23)[1], 0);  // spread along x
  EXPECT_EQ(out.at<cv::Vec3b>(23, 20)[1], 0);  // not along y
  ColorSensorOptions g = Noiseless();
  g.gamma = 1.0;
  g.blur_sigma_px = 1.5;
  const cv::Mat blurred = SimulateColorSensor(img * 10.0, g, rng);
  EXPECT_GT(blurred.at<cv::Vec3b>(22, 20)[1], 0);
  EXPECT_GT(blurred.at<cv::Vec3b>(20, 22)[1], 0);
}

TEST(ColorSensorTest, JpegRoundTripStaysClose) {
  ColorSensorOptions o = Noiseless();
  o.jpeg_quality = 90;
  Rng rng(1);
  cv::Mat radiance;
  cv::GaussianBlur(RandomRadiance(64, 64, 2), radiance, cv::Size(0, 0), 3);
  const cv::Mat with = SimulateColorSensor(radiance, o, rng);
  o.jpeg_quality = 0;
  const cv::Mat without = SimulateColorSensor(radiance, o, rng);
  ASSERT_EQ(with.type(), CV_8UC3);
  EXPECT_GT(cv::norm(with, without, cv::NORM_L1), 0.0);
  EXPECT_LT(cv::norm(with, without, cv::NORM_L1) / (64.0 * 64 * 3), 3.0);
}

// A hand-made render: constant depth, head-on surface, optional dropout.
RenderResult FlatDepth(int w, int h, float z_m, float dropout = 0) {
  RenderResult r;
  r.depth_m = cv::Mat(h, w, CV_32FC1, cv::Scalar(z_m));
  r.dropout = cv::Mat(h, w, CV_32FC1, cv::Scalar(dropout));
  r.view_cos = cv::Mat(h, w, CV_32FC1, cv::Scalar(1.0f));
  return r;
}

DepthSensorOptions NoiselessDepth() {
  DepthSensorOptions o;
  o.noise_sigma_at_1m_mm = 0;
  return o;
}

TEST(DepthSensorTest, OutputIsMillimetresQuantised) {
  Rng rng(1);
  const cv::Mat out = SimulateDepthSensor(FlatDepth(40, 30, 1.2346f), NoiselessDepth(), rng);
  ASSERT_EQ(out.type(), CV_16UC1);
  EXPECT_EQ(out.size(), cv::Size(40, 30));
  // Interior (the image border has no edge: neighbours outside the image are ignored).
  EXPECT_EQ(out.at<uint16_t>(15, 20), 1235);
  DepthSensorOptions o = NoiselessDepth();
  o.quantization_mm = 5;
  const cv::Mat q = SimulateDepthSensor(FlatDepth(40, 30, 1.2346f), o, rng);
  EXPECT_EQ(q.at<uint16_t>(15, 20), 1235);  // 1234.6 -> nearest multiple of 5
  const cv::Mat q2 = SimulateDepthSensor(FlatDepth(40, 30, 1.2371f), o, rng);
  EXPECT_EQ(q2.at<uint16_t>(15, 20), 1235);
  // Noise on: every value is still a multiple of the step.
  o.noise_sigma_at_1m_mm = 3;
  const cv::Mat noisy = SimulateDepthSensor(FlatDepth(40, 30, 1.5f), o, rng);
  for (int v = 0; v < 30; ++v)
    for (int u = 0; u < 40; ++u) EXPECT_EQ(noisy.at<uint16_t>(v, u) % 5, 0);
}

TEST(DepthSensorTest, NoiseSigmaGrowsWithDistanceSquared) {
  const auto sigma_at = [](float z) {
    Rng rng(7);
    DepthSensorOptions o;
    o.quantization_mm = 1;
    const cv::Mat out = SimulateDepthSensor(FlatDepth(200, 200, z), o, rng);
    cv::Mat f;
    out.convertTo(f, CV_64F);
    cv::Scalar m, s;
    cv::meanStdDev(f, m, s, out > 0);
    return s[0];
  };
  const double s1 = sigma_at(1.0f), s2 = sigma_at(2.0f);
  EXPECT_NEAR(s1, 1.5, 0.3);
  EXPECT_NEAR(s2 / s1, 4.0, 0.8);
}

TEST(DepthSensorTest, DropoutMaterialGivesThatFractionOfHoles) {
  Rng rng(3);
  const cv::Mat out = SimulateDepthSensor(FlatDepth(200, 200, 1.0f, 0.3f), NoiselessDepth(), rng);
  const double holes = 1.0 - cv::countNonZero(out) / 40000.0;
  EXPECT_NEAR(holes, 0.3, 0.02);
  DepthSensorOptions half = NoiselessDepth();
  half.dropout_scale = 0.5;
  const cv::Mat out2 = SimulateDepthSensor(FlatDepth(200, 200, 1.0f, 0.3f), half, rng);
  EXPECT_NEAR(1.0 - cv::countNonZero(out2) / 40000.0, 0.15, 0.02);
}

// Left half at 1 m, right half at 2 m (a foreground object's right edge at column 50).
RenderResult StepDepth() {
  RenderResult r = FlatDepth(100, 100, 2.0f);
  r.depth_m(cv::Rect(0, 0, 50, 100)).setTo(1.0f);
  return r;
}

TEST(DepthSensorTest, HolesConcentrateAtDepthEdges) {
  DepthSensorOptions o;
  o.baseline_shadow_px = 0;
  Rng rng(5);
  const cv::Mat out = SimulateDepthSensor(StepDepth(), o, rng);
  const auto hole_rate = [&](int c0, int c1) {
    const cv::Mat band = out(cv::Rect(c0, 1, c1 - c0, 98));
    return 1.0 - cv::countNonZero(band) / static_cast<double>(band.total());
  };
  EXPECT_GT(hole_rate(49, 51), 0.5);   // the two columns at the edge: ~edge_hole_prob
  EXPECT_LT(hole_rate(10, 40), 0.01);  // far from it: none
  EXPECT_LT(hole_rate(60, 90), 0.01);
}

TEST(DepthSensorTest, FlyingPixelsLieBetweenForegroundAndBackground) {
  DepthSensorOptions o = NoiselessDepth();
  o.baseline_shadow_px = 0;
  o.edge_hole_prob = 0;
  o.flying_pixel_prob = 1;
  Rng rng(5);
  const cv::Mat out = SimulateDepthSensor(StepDepth(), o, rng);
  int between = 0;
  for (int v = 1; v < 99; ++v)
    for (const int u : {49, 50}) {
      const int mm = out.at<uint16_t>(v, u);
      if (mm > 1000 && mm < 2000) ++between;
    }
  EXPECT_GT(between, 180);  // nearly all of the 196 edge pixels
  EXPECT_EQ(out.at<uint16_t>(50, 20), 1000);
  EXPECT_EQ(out.at<uint16_t>(50, 80), 2000);
}

TEST(DepthSensorTest, ProjectorShadowIsLeftOfForegroundEdges) {
  // Foreground on the right half (1 m), background on the left (2 m): the background just left
  // of the edge cannot see the projector (on the +x side) and reads nothing.
  RenderResult r = FlatDepth(100, 100, 1.0f);
  r.depth_m(cv::Rect(0, 0, 50, 100)).setTo(2.0f);
  DepthSensorOptions o = NoiselessDepth();
  o.edge_hole_prob = 0;
  o.flying_pixel_prob = 0;
  o.baseline_shadow_px = 4;
  Rng rng(1);
  const cv::Mat out = SimulateDepthSensor(r, o, rng);
  for (int u = 46; u < 50; ++u) EXPECT_EQ(out.at<uint16_t>(50, u), 0) << u;
  EXPECT_EQ(out.at<uint16_t>(50, 45), 2000);
  EXPECT_EQ(out.at<uint16_t>(50, 50), 1000);
  // The mirrored step (foreground on the left) has no shadow.
  const cv::Mat mirrored = SimulateDepthSensor(StepDepth(), o, rng);
  EXPECT_EQ(mirrored.at<uint16_t>(50, 52), 2000);
}

TEST(DepthSensorTest, GrazingSurfacesGiveHoles) {
  RenderResult r = FlatDepth(50, 50, 1.0f);
  r.view_cos(cv::Rect(0, 0, 25, 50)).setTo(0.1f);  // below grazing_cos = 0.15
  Rng rng(1);
  const cv::Mat out = SimulateDepthSensor(r, NoiselessDepth(), rng);
  EXPECT_EQ(out.at<uint16_t>(25, 10), 0);
  EXPECT_EQ(out.at<uint16_t>(25, 40), 1000);
}

TEST(DepthSensorTest, OutOfRangeIsZero) {
  Rng rng(1);
  EXPECT_EQ(SimulateDepthSensor(FlatDepth(20, 20, 0.2f), NoiselessDepth(), rng).at<uint16_t>(10, 10),
            0);
  EXPECT_EQ(SimulateDepthSensor(FlatDepth(20, 20, 6.5f), NoiselessDepth(), rng).at<uint16_t>(10, 10),
            0);
  EXPECT_EQ(SimulateDepthSensor(FlatDepth(20, 20, 5.5f), NoiselessDepth(), rng).at<uint16_t>(10, 10),
            5500);
  // No hit stays no reading.
  RenderResult r = FlatDepth(20, 20, 0.0f);
  EXPECT_EQ(cv::countNonZero(SimulateDepthSensor(r, NoiselessDepth(), rng)), 0);
}

TEST(DepthSensorTest, SameSeedSameBytesOtherSeedOtherBytes) {
  const RenderResult r = StepDepth();
  Rng a(9), b(9), c(10);
  const DepthSensorOptions o;
  const cv::Mat da = SimulateDepthSensor(r, o, a);
  const cv::Mat db = SimulateDepthSensor(r, o, b);
  const cv::Mat dc = SimulateDepthSensor(r, o, c);
  EXPECT_EQ(cv::norm(da, db, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(da, dc, cv::NORM_L1), 0.0);
}

TEST(DepthSensorTest, RejectsBadInputAndOptions) {
  Rng rng(1);
  EXPECT_TRUE(SimulateDepthSensor(RenderResult(), DepthSensorOptions(), rng).empty());
  DepthSensorOptions bad;
  bad.max_range_m = 0.1;
  EXPECT_THAT(bad.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("max_range_m")));
  EXPECT_TRUE(SimulateDepthSensor(FlatDepth(4, 4, 1.0f), bad, rng).empty());
}

TEST(SensorTest, EndToEndFromARender) {
  Scene s;
  Material wall;
  wall.albedo = Vec3f(0.6f, 0.6f, 0.6f);
  const int m = s.AddMaterial(wall);
  Material black = wall;
  black.albedo = Vec3f(0.02f, 0.02f, 0.02f);
  black.depth_dropout = 0.8f;
  const int b = s.AddMaterial(black);
  Isometry3d p = Isometry3d::Identity();
  p.translation() = Vec3d(0, 0, 2.05);
  s.AddBox(p, Vec3d(3, 3, 0.05), m, 1);
  p.translation() = Vec3d(0, 0, 1.5);
  s.AddBox(p, Vec3d(0.1, 0.1, 0.1), b, 2);
  Light l;
  l.position = Vec3d(0, -1, 0.5);
  l.intensity = 3;
  s.lights.push_back(l);
  RenderOptions ro;
  ro.camera = PinholeCamera::FromFov(160, 120, 60);
  const RenderResult r = Render(s, ro);
  Rng rng(2);
  const cv::Mat rgb = SimulateColorSensor(r.radiance, ColorSensorOptions(), rng);
  const cv::Mat depth = SimulateDepthSensor(r, DepthSensorOptions(), rng);
  ASSERT_EQ(rgb.type(), CV_8UC3);
  ASSERT_EQ(depth.type(), CV_16UC1);
  // The wall reads ~2000 mm; the black box has many holes.
  EXPECT_NEAR(depth.at<uint16_t>(10, 10), 2000, 25);  // sigma = 6 mm at 2 m
  const cv::Mat box = depth(cv::Rect(75, 55, 10, 10));
  EXPECT_GT(box.total() - cv::countNonZero(box), 50u);
}

}  // namespace
}  // namespace gpos::sim
