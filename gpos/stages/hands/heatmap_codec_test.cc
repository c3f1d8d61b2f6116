// Heatmap codec: encode -> decode round trips (sub-pixel, several sigmas, up to the crop border),
// robustness to a blurred noisy map, weight-0 / outside points, the higher of two peaks, the
// pixel convention, the crop -> frame mapping, and argument errors.
#include "gpos/stages/hands/heatmap_codec.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <random>

#include "gpos/testing/status_matchers.h"

namespace gpos::hands {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kRoundTripTolPx = 0.05;
constexpr double kNoisyTolPx = 0.3;

HandKeypointWeights AllOnes() {
  HandKeypointWeights w;
  w.fill(1.0);
  return w;
}

// 21 positions: the first ones pinned near the borders and corners, the rest uniform in the crop.
HandKeypoints2d SamplePoints(std::mt19937_64& rng, double s_px, double margin_px) {
  std::uniform_real_distribution<double> u(margin_px, s_px - margin_px);
  HandKeypoints2d kp;
  for (int k = 0; k < kNumHandKeypoints; ++k) kp[k] = Vec2d(u(rng), u(rng));
  if (margin_px < 0.5) {
    const double lo = 0.05, hi = s_px - 0.05;
    kp[0] = Vec2d(lo, lo);
    kp[1] = Vec2d(hi, hi);
    kp[2] = Vec2d(lo, hi);
    kp[3] = Vec2d(hi, 0.7 * s_px);
    kp[4] = Vec2d(0.99, 1.5);
    kp[5] = Vec2d(s_px - 1.3, 2.2);
  }
  return kp;
}

TEST(HeatmapCodecTest, RoundTripIsSubPixelExactForSeveralSigmasUpToTheBorder) {
  std::mt19937_64 rng(7767517);
  for (double sigma : {1.0, 1.5, 2.0, 3.0}) {
    for (double blur : {0.0, 1.5}) {
      HeatmapCodecOptions o;
      o.sigma_cells = sigma;
      o.blur_sigma_cells = blur;
      GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(o));
      for (int trial = 0; trial < 20; ++trial) {
        const HandKeypoints2d kp = SamplePoints(rng, o.input_size_px, 0.0);
        GPOS_ASSERT_OK_AND_ASSIGN(HeatmapTargets t, codec.Encode(kp, AllOnes()));
        GPOS_ASSERT_OK_AND_ASSIGN(DecodedHand d,
                                  codec.Decode(t.heatmaps.data(), t.heatmaps.size()));
        for (int k = 0; k < kNumHandKeypoints; ++k) {
          EXPECT_FLOAT_EQ(t.target_weight[k], 1.f);
          EXPECT_LT((d.points_px[k] - kp[k]).norm(), kRoundTripTolPx)
              << "sigma " << sigma << " blur " << blur << " k " << k << " at " << kp[k].transpose()
              << " decoded " << d.points_px[k].transpose();
          EXPECT_GT(d.confidence[k], 0.5f);
          EXPECT_LE(d.confidence[k], 1.f);
        }
      }
    }
  }
}

TEST(HeatmapCodecTest, RoundTripAtOtherStrides) {
  std::mt19937_64 rng(11);
  for (auto [s, h] :
       {std::pair{96, 96}, std::pair{96, 24}, std::pair{256, 64}, std::pair{90, 30}}) {
    HeatmapCodecOptions o;
    o.input_size_px = s;
    o.heatmap_size = h;
    GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(o));
    const HandKeypoints2d kp = SamplePoints(rng, s, 0.0);
    GPOS_ASSERT_OK_AND_ASSIGN(HeatmapTargets t, codec.Encode(kp, AllOnes()));
    GPOS_ASSERT_OK_AND_ASSIGN(DecodedHand d, codec.Decode(t.heatmaps.data(), t.heatmaps.size()));
    for (int k = 0; k < kNumHandKeypoints; ++k)
      EXPECT_LT((d.points_px[k] - kp[k]).norm(), kRoundTripTolPx * codec.options().stride_px())
          << s << "/" << h << " k " << k;
  }
}

TEST(HeatmapCodecTest, CellCentresAreExactAndTheCropCentreIsTheMapCentre) {
  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(HeatmapCodecOptions{}));
  const int n = 48;
  HandKeypoints2d kp{};
  HandKeypointWeights w{};
  kp[0] = Vec2d(2 * (10 + 0.5), 2 * (30 + 0.5));  // on the centre of cell (10, 30)
  kp[1] = Vec2d(48.0, 48.0);                      // crop centre: between cells 23 and 24
  w[0] = w[1] = 1.0;
  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapTargets t, codec.Encode(kp, w));
  EXPECT_FLOAT_EQ(t.heatmaps[30 * n + 10], 1.f);
  const float* m1 = t.heatmaps.data() + n * n;
  EXPECT_FLOAT_EQ(m1[23 * n + 23], m1[24 * n + 24]);
  EXPECT_FLOAT_EQ(m1[23 * n + 24], m1[24 * n + 23]);
  const MapPeak p = DecodeSingleMap(m1, n, DarkBlurKernel(1.5));
  EXPECT_NEAR(p.u, 23.5, 1e-6);
  EXPECT_NEAR(p.v, 23.5, 1e-6);
}

// A network-like output: wider than the target (sigma 2.5 instead of 1.5 cells, i.e. the target
// blurred by a 2-cell Gaussian, computed exactly so that the map border adds no bias of its own),
// a lower peak (0.7) and additive white Gaussian noise.
std::vector<float> NoisyWideMaps(const HandKeypoints2d& kp, double noise_sigma,
                                 cv::RNG& noise_rng) {
  HeatmapCodecOptions wide;
  wide.sigma_cells = 2.5;
  HeatmapCodec codec = HeatmapCodec::Create(wide).value();
  std::vector<float> heat = codec.Encode(kp, AllOnes()).value().heatmaps;
  cv::Mat m(1, static_cast<int>(heat.size()), CV_32F, heat.data());
  cv::Mat noise(m.size(), CV_32F);
  noise_rng.fill(noise, cv::RNG::NORMAL, 0.0, noise_sigma);
  m = m * 0.7 + noise;  // writes into heat
  return heat;
}

TEST(HeatmapCodecTest, BlurredNoisyMapStillDecodesWithinTolerance) {
  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(HeatmapCodecOptions{}));
  std::mt19937_64 rng(42);
  cv::RNG noise_rng(7767517);
  double worst = 0;
  for (int trial = 0; trial < 40; ++trial) {
    const HandKeypoints2d kp = SamplePoints(rng, 96, 6.0);
    // Noise 1 % of the peak: the worst of 40000 such points is ~0.13 px (2 %: p99.9 0.27 px).
    const std::vector<float> heat = NoisyWideMaps(kp, 0.01, noise_rng);
    GPOS_ASSERT_OK_AND_ASSIGN(DecodedHand d, codec.Decode(heat.data(), heat.size()));
    for (int k = 0; k < kNumHandKeypoints; ++k) {
      const double e = (d.points_px[k] - kp[k]).norm();
      worst = std::max(worst, e);
      EXPECT_LT(e, kNoisyTolPx) << "trial " << trial << " k " << k << " at " << kp[k].transpose();
      EXPECT_NEAR(d.confidence[k], 0.7f, 0.1f);
    }
  }
  RecordProperty("worst_error_px", std::to_string(worst));
}

TEST(HeatmapCodecTest, BlurredNoisyMapNearTheBorderHasASmallMedianError) {
  // Within 1..6 px of the border half the peak is missing, so single errors are larger; the
  // median stays small (MMPose's zero padding is off by ~0.5 px there even without noise).
  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(HeatmapCodecOptions{}));
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> near(1.0, 6.0), across(1.0, 95.0);
  cv::RNG noise_rng(11);
  std::vector<double> errors;
  for (int trial = 0; trial < 40; ++trial) {
    HandKeypoints2d kp;
    for (int k = 0; k < kNumHandKeypoints; ++k) {
      const double d = near(rng), a = across(rng);
      switch (k % 4) {
        case 0:
          kp[k] = Vec2d(d, a);
          break;
        case 1:
          kp[k] = Vec2d(96 - d, a);
          break;
        case 2:
          kp[k] = Vec2d(a, d);
          break;
        default:
          kp[k] = Vec2d(a, 96 - d);
          break;
      }
    }
    const std::vector<float> heat = NoisyWideMaps(kp, 0.02, noise_rng);
    GPOS_ASSERT_OK_AND_ASSIGN(DecodedHand dec, codec.Decode(heat.data(), heat.size()));
    for (int k = 0; k < kNumHandKeypoints; ++k) errors.push_back((dec.points_px[k] - kp[k]).norm());
  }
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 0.3);
  EXPECT_LT(errors[errors.size() * 9 / 10], 1.0);
}

TEST(HeatmapCodecTest, WeightZeroAndOutsidePointsGiveEmptyMapsAndZeroWeight) {
  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(HeatmapCodecOptions{}));
  const int n = 48;
  HandKeypoints2d kp;
  for (int k = 0; k < kNumHandKeypoints; ++k) kp[k] = Vec2d(40 + k, 50);
  HandKeypointWeights w = AllOnes();
  w[kThumbTip] = 0.0;
  w[kIndexTip] = 0.4;                // fractional visibility is kept
  kp[kRingTip] = Vec2d(-0.01, 50);   // outside on the left
  kp[kLittleTip] = Vec2d(30, 96.0);  // y == S is outside
  kp[kWrist] = Vec2d(std::nan(""), 0);
  w[kWrist] = 0.0;  // unlabelled, so the NaN does not matter
  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapTargets t, codec.Encode(kp, w));
  for (int k : {int(kWrist), int(kThumbTip), int(kRingTip), int(kLittleTip)}) {
    EXPECT_FLOAT_EQ(t.target_weight[k], 0.f) << k;
    const float* m = t.heatmaps.data() + k * n * n;
    EXPECT_TRUE(std::all_of(m, m + n * n, [](float v) { return v == 0.f; })) << k;
  }
  EXPECT_FLOAT_EQ(t.target_weight[kIndexTip], 0.4f);
  EXPECT_FLOAT_EQ(t.target_weight[kMiddleTip], 1.f);
  // An all-zero map decodes with zero confidence (no refinement on nothing).
  GPOS_ASSERT_OK_AND_ASSIGN(DecodedHand d, codec.Decode(t.heatmaps.data(), t.heatmaps.size()));
  EXPECT_FLOAT_EQ(d.confidence[kThumbTip], 0.f);
  EXPECT_TRUE(std::isfinite(d.points_px[kThumbTip].x()));
  EXPECT_NEAR((d.points_px[kMiddleTip] - kp[kMiddleTip]).norm(), 0.0, kRoundTripTolPx);
}

TEST(HeatmapCodecTest, TwoPeaksDecodeToTheHigherOne) {
  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(HeatmapCodecOptions{}));
  const int n = 48;
  for (bool higher_first : {true, false}) {
    HandKeypoints2d a{}, b{};
    HandKeypointWeights w{};
    a[0] = Vec2d(20.3, 30.8);
    b[0] = Vec2d(70.6, 61.1);
    w[0] = 1.0;
    GPOS_ASSERT_OK_AND_ASSIGN(HeatmapTargets ta, codec.Encode(a, w));
    GPOS_ASSERT_OK_AND_ASSIGN(HeatmapTargets tb, codec.Encode(b, w));
    const float ga = higher_first ? 0.9f : 0.6f, gb = higher_first ? 0.6f : 0.9f;
    std::vector<float> heat(codec.heatmaps_size(), 0.f);
    for (int i = 0; i < n * n; ++i) heat[i] = ga * ta.heatmaps[i] + gb * tb.heatmaps[i];
    GPOS_ASSERT_OK_AND_ASSIGN(DecodedHand d, codec.Decode(heat.data(), heat.size()));
    const Vec2d want = higher_first ? a[0] : b[0];
    EXPECT_LT((d.points_px[0] - want).norm(), kRoundTripTolPx) << d.points_px[0].transpose();
    EXPECT_NEAR(d.confidence[0], 0.9f, 0.1f);  // the peak cell sits 0.35 cells off the point
  }
}

TEST(HeatmapCodecTest, BatchDecodeMatchesSingleDecode) {
  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(HeatmapCodecOptions{}));
  std::mt19937_64 rng(5);
  std::vector<float> batch;
  std::vector<HandKeypoints2d> kps;
  for (int h = 0; h < 3; ++h) {
    kps.push_back(SamplePoints(rng, 96, 1.0));
    GPOS_ASSERT_OK_AND_ASSIGN(HeatmapTargets t, codec.Encode(kps.back(), AllOnes()));
    batch.insert(batch.end(), t.heatmaps.begin(), t.heatmaps.end());
  }
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<DecodedHand> d,
                            codec.DecodeBatch(batch.data(), batch.size(), 3));
  ASSERT_EQ(d.size(), 3u);
  for (int h = 0; h < 3; ++h) {
    GPOS_ASSERT_OK_AND_ASSIGN(
        DecodedHand one,
        codec.Decode(batch.data() + h * codec.heatmaps_size(), codec.heatmaps_size()));
    for (int k = 0; k < kNumHandKeypoints; ++k) {
      EXPECT_EQ(one.points_px[k], d[h].points_px[k]);
      EXPECT_LT((d[h].points_px[k] - kps[h][k]).norm(), kRoundTripTolPx);
    }
  }
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<DecodedHand> none, codec.DecodeBatch(nullptr, 0, 0));
  EXPECT_TRUE(none.empty());
}

TEST(HeatmapCodecTest, MapPointsToFrameInvertsTheAlignmentAffine) {
  // frame -> crop: rotate by 30 deg, scale 0.4, shift (a typical alignment of a 240 px hand box).
  const double a = 30.0 * M_PI / 180.0, s = 0.4;
  const cv::Matx23d crop_from_frame(s * std::cos(a), -s * std::sin(a), -50.0,  //
                                    s * std::sin(a), s * std::cos(a), 12.5);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 640);
  HandKeypoints2d frame, crop;
  for (int k = 0; k < kNumHandKeypoints; ++k) {
    frame[k] = Vec2d(u(rng), u(rng));
    const cv::Vec3d p(frame[k].x(), frame[k].y(), 1.0);
    const cv::Vec2d q = crop_from_frame * p;
    crop[k] = Vec2d(q[0], q[1]);
  }
  GPOS_ASSERT_OK_AND_ASSIGN(HandKeypoints2d back, MapPointsToFrame(crop, crop_from_frame));
  for (int k = 0; k < kNumHandKeypoints; ++k) EXPECT_NEAR((back[k] - frame[k]).norm(), 0.0, 1e-9);

  EXPECT_THAT(MapPointsToFrame(crop, cv::Matx23d(1, 2, 0, 2, 4, 0)).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("crop_from_frame is singular")));
  EXPECT_THAT(MapPointsToFrame(crop, cv::Matx23d(1, 0, std::nan(""), 0, 1, 0)).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("non-finite")));
}

TEST(HeatmapCodecTest, BadArgumentsNameTheArgument) {
  HeatmapCodecOptions o;
  o.heatmap_size = 50;
  EXPECT_THAT(HeatmapCodec::Create(o).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("input_size_px (96) must be a multiple of heatmap_size (50)")));
  o = HeatmapCodecOptions{};
  o.heatmap_size = 0;
  EXPECT_THAT(
      HeatmapCodec::Create(o).status(),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("heatmap_size must be >= 4, got 0")));
  o = HeatmapCodecOptions{};
  o.input_size_px = -96;
  EXPECT_THAT(HeatmapCodec::Create(o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("input_size_px must be > 0")));
  o = HeatmapCodecOptions{};
  o.sigma_cells = 0;
  EXPECT_THAT(HeatmapCodec::Create(o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("sigma_cells must be > 0")));
  o = HeatmapCodecOptions{};
  o.blur_sigma_cells = -1;
  EXPECT_THAT(HeatmapCodec::Create(o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("blur_sigma_cells")));

  GPOS_ASSERT_OK_AND_ASSIGN(HeatmapCodec codec, HeatmapCodec::Create(HeatmapCodecOptions{}));
  std::vector<float> heat(100, 0.f);
  EXPECT_THAT(
      codec.Decode(heat.data(), heat.size()).status(),
      StatusIs(StatusCode::kInvalidArgument,
               HasSubstr("heat has 100 floats, expected num_hands x 21 x 48 x 48 = 48384")));
  EXPECT_THAT(codec.DecodeBatch(heat.data(), heat.size(), 2).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("= 96768")));
  EXPECT_THAT(codec.DecodeBatch(heat.data(), heat.size(), -1).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("num_hands must be >= 0")));
  EXPECT_THAT(codec.Decode(nullptr, codec.heatmaps_size()).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("heat is null")));

  HandKeypoints2d kp{};
  HandKeypointWeights w{};
  w[kIndexTip] = 1.5;
  EXPECT_THAT(codec.Encode(kp, w).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("weights[8] (index_tip) must be in [0, 1], got 1.5")));
  w[kIndexTip] = 1.0;
  kp[kIndexTip] = Vec2d(std::nan(""), 3);
  EXPECT_THAT(codec.Encode(kp, w).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("keypoints_px[8] (index_tip) is not finite")));
}

}  // namespace
}  // namespace gpos::hands
