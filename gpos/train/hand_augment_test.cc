// Hand crop augmentations, each proven on a constructed image: the brightness ratio, the
// down/up-sampling low-pass, the noise level and the paper's equation order (clip, then noise, at
// the low resolution), rotation moving a dot, its mask and its keypoint together, glove colouring
// inside the mask only with the shading order kept, GrabCut recovering a skin blob, options off
// being the identity, determinism and option validation.
#include "gpos/train/hand_augment.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include <opencv2/imgproc.hpp>

#include "gpos/core/frame.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::train {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr int kSize = 96;

HandAugmentOptions AllOff() {
  HandAugmentOptions o;
  o.low_res_low_light = false;
  o.rotation = false;
  o.gloves = false;
  return o;
}

bool Identical(const cv::Mat& a, const cv::Mat& b) {
  if (a.size() != b.size() || a.type() != b.type()) return false;
  if (a.empty()) return true;
  cv::Mat d;
  cv::compare(a.reshape(1), b.reshape(1), d, cv::CMP_NE);
  return cv::countNonZero(d) == 0;
}

double Variance(const cv::Mat& m) {
  cv::Scalar mean, sd;
  cv::meanStdDev(m.reshape(1), mean, sd);
  return sd[0] * sd[0];
}

// Intensity-weighted centroid of a single-channel image, crop px (pixel centres at i + 0.5).
Vec2d Centroid(const cv::Mat& gray) {
  const cv::Moments m = cv::moments(gray, false);
  return Vec2d(m.m10 / m.m00 + 0.5, m.m01 / m.m00 + 0.5);
}

// A skin-coloured ellipse (with shading and mild noise) on a blue-green background, its mask and
// a labelled hand whose keypoints span it (as fingertips and wrist span a real hand).
HandCrop SyntheticHand(uint64_t seed = 1, int noise_amp = 6) {
  HandCrop c;
  c.image = cv::Mat(kSize, kSize, CV_8UC3, cv::Scalar(140, 110, 40));
  c.mask = cv::Mat::zeros(kSize, kSize, CV_8UC1);
  cv::ellipse(c.mask, cv::Point(48, 50), cv::Size(20, 28), 10, 0, 360, cv::Scalar(255), cv::FILLED);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x)
      if (c.mask.at<uint8_t>(y, x)) {
        const double shade = 0.75 + 0.5 * y / kSize;  // lit from below: a shading gradient
        c.image.at<cv::Vec3b>(y, x) = cv::Vec3b(cv::saturate_cast<uint8_t>(110 * shade),
                                                cv::saturate_cast<uint8_t>(145 * shade),
                                                cv::saturate_cast<uint8_t>(200 * shade));
      }
  cv::Mat noise(c.image.size(), CV_8UC3);
  cv::RNG r(seed);
  r.fill(noise, cv::RNG::UNIFORM, 0, noise_amp);
  c.image += noise;
  for (int k = 0; k < kNumHandKeypoints; ++k) {
    c.keypoints_px[k] = Vec2d(32 + k % 5 * 8, 26 + k / 5 * 12);
    c.keypoint_weight[k] = 1.0;
  }
  c.box_px = Box2d{22, 16, 74, 84};
  return c;
}

// ---------------------------------------------------------------- (a) low-res / low-light

TEST(HandAugmentTest, BrightnessRatioOnFlatGreyMatchesB) {
  for (double b : {0.75, 0.9, 1.1, 1.25}) {
    cv::Mat img(64, 64, CV_8UC3, cv::Scalar::all(100));
    std::mt19937_64 rng(1);
    GPOS_ASSERT_OK(ApplyLowResLowLight(img, {b, 1, 0.0}, rng));
    EXPECT_NEAR(cv::mean(img)[0] / 100.0, b, 0.006) << b;
  }
  // The same through AugmentHandCrop: the drawn b is what the image shows.
  HandAugmentOptions o = AllOff();
  o.low_res_low_light = true;
  o.scales = {1};
  o.noise_sigma_max = 0;
  for (uint64_t seed = 0; seed < 5; ++seed) {
    HandCrop c;
    c.image = cv::Mat(64, 64, CV_8UC3, cv::Scalar::all(100));
    std::mt19937_64 rng(seed);
    GPOS_ASSERT_OK_AND_ASSIGN(HandAugmentRecord r, AugmentHandCrop(c, o, rng));
    ASSERT_TRUE(r.degraded);
    EXPECT_GE(r.low_res_low_light.brightness, 0.75);
    EXPECT_LE(r.low_res_low_light.brightness, 1.25);
    EXPECT_NEAR(cv::mean(c.image)[0] / 100.0, r.low_res_low_light.brightness, 0.006);
  }
}

TEST(HandAugmentTest, DownUpSamplingAtScale8RemovesACheckerboardAndScale1IsIdentity) {
  cv::Mat board(kSize, kSize, CV_8UC3);
  for (int y = 0; y < kSize; ++y)
    for (int x = 0; x < kSize; ++x)
      board.at<cv::Vec3b>(y, x) = cv::Vec3b::all((x + y) % 2 ? 200 : 50);
  std::mt19937_64 rng(1);
  cv::Mat s8 = board.clone();
  GPOS_ASSERT_OK(ApplyLowResLowLight(s8, {1.0, 8, 0.0}, rng));
  EXPECT_EQ(s8.size(), board.size());
  EXPECT_NEAR(Variance(board), 75.0 * 75.0, 1.0);
  EXPECT_LT(Variance(s8), 0.01 * Variance(board));
  EXPECT_NEAR(cv::mean(s8)[0], 125.0, 1.0);
  cv::Mat s1 = board.clone();
  GPOS_ASSERT_OK(ApplyLowResLowLight(s1, {1.0, 1, 0.0}, rng));
  EXPECT_TRUE(Identical(s1, board));
}

TEST(HandAugmentTest, NoiseSigmaOnAFlatImageIsTheRequestedOne) {
  for (double sigma : {3.0, 8.0}) {
    cv::Mat img(128, 128, CV_8UC3, cv::Scalar::all(128));
    std::mt19937_64 rng(3);
    GPOS_ASSERT_OK(ApplyLowResLowLight(img, {1.0, 1, sigma}, rng));
    cv::Scalar mean, sd;
    cv::meanStdDev(img.reshape(1), mean, sd);
    EXPECT_NEAR(sd[0], sigma, 0.15) << sigma;
    EXPECT_NEAR(mean[0], 128.0, 0.2);
  }
}

TEST(HandAugmentTest, FollowsThePaperOrderClipThenNoiseAtLowResolution) {
  // I_lr = K_up(min(1, K_down(b I)) + n): 240 * 1.25 = 300 is clipped to 255 before the noise,
  // so the saturated result 255 + min(n, 0) averages 255 - sigma / sqrt(2 pi).
  // (Noise before the clip would leave every pixel at 255.)
  cv::Mat img(128, 128, CV_8UC3, cv::Scalar::all(240));
  std::mt19937_64 rng(5);
  GPOS_ASSERT_OK(ApplyLowResLowLight(img, {1.25, 1, 8.0}, rng));
  EXPECT_NEAR(cv::mean(img)[0], 255.0 - 8.0 / std::sqrt(2 * M_PI), 0.3);
  // The noise is added at the low resolution and up-sampled with the image: neighbouring pixels
  // are strongly correlated at s = 8 (independent per-pixel noise would give ~0).
  cv::Mat flat(128, 128, CV_8UC3, cv::Scalar::all(128));
  GPOS_ASSERT_OK(ApplyLowResLowLight(flat, {1.0, 8, 8.0}, rng));
  cv::Mat f;
  flat.reshape(1).convertTo(f, CV_64F);
  f -= cv::mean(f)[0];
  const cv::Mat a = f(cv::Rect(0, 0, f.cols - 3, f.rows)),
                b = f(cv::Rect(3, 0, f.cols - 3, f.rows));
  const double corr = a.dot(b) / std::sqrt(a.dot(a) * b.dot(b));
  EXPECT_GT(corr, 0.8);
  EXPECT_GT(Variance(flat), 1.0);
}

// ---------------------------------------------------------------- (b) rotation

TEST(HandAugmentTest, RotationMovesADotItsMaskAndItsKeypointTogether) {
  struct Case {
    double angle, scale;
    Vec2d shift;
  };
  for (const Case& cs : {Case{5.0, 1.0, {0, 0}}, Case{-5.0, 1.0, {0, 0}}, Case{30.0, 1.0, {0, 0}},
                         Case{-20.0, 1.15, {4.0, -3.0}}}) {
    HandCrop c;
    c.image = cv::Mat::zeros(kSize, kSize, CV_8UC3);
    c.mask = cv::Mat::zeros(kSize, kSize, CV_8UC1);
    // A dot of radius 3 px centred on the centre of pixel (20, 70), i.e. at (20.5, 70.5) crop px.
    cv::circle(c.image, cv::Point(20, 70), 3, cv::Scalar::all(255), cv::FILLED);
    cv::circle(c.mask, cv::Point(20, 70), 3, cv::Scalar(255), cv::FILLED);
    c.keypoints_px[kWrist] = Vec2d(20.5, 70.5);
    c.keypoints_px[kMiddleMcp] = Vec2d(20.5, 40.5);  // hand points up: angle 0
    c.keypoint_weight.fill(1.0);
    const cv::Matx23d A = CropRotationAffine(c.image.size(), cs.angle, cs.scale, cs.shift);
    GPOS_ASSERT_OK(WarpHandCrop(c, A));
    cv::Mat gray;
    cv::cvtColor(c.image, gray, cv::COLOR_BGR2GRAY);
    EXPECT_LT((Centroid(gray) - c.keypoints_px[kWrist]).norm(), 1.0) << cs.angle;
    RecordProperty("dot_error_px_" + std::to_string(static_cast<int>(cs.angle)),
                   std::to_string((Centroid(gray) - c.keypoints_px[kWrist]).norm()));
    EXPECT_LT((Centroid(c.mask) - c.keypoints_px[kWrist]).norm(), 1.0) << cs.angle;
    // The hand angle (core/hand.h) grows by the rotation angle (clockwise positive).
    EXPECT_NEAR(HandAngleDeg(c.keypoints_px), cs.angle, 1e-9);
  }
}

TEST(HandAugmentTest, AugmentRotationStaysInRangeAndReturnsTheAffineApplied) {
  HandAugmentOptions o = AllOff();
  o.rotation = true;
  for (uint64_t seed = 0; seed < 10; ++seed) {
    HandCrop c = SyntheticHand();
    const HandKeypoints2d before = c.keypoints_px;
    std::mt19937_64 rng(seed);
    GPOS_ASSERT_OK_AND_ASSIGN(HandAugmentRecord r, AugmentHandCrop(c, o, rng));
    EXPECT_TRUE(r.rotated);
    EXPECT_GE(r.angle_deg, -5.0);
    EXPECT_LE(r.angle_deg, 5.0);
    EXPECT_EQ(r.scale, 1.0);  // paper default: no scale / shift jitter
    EXPECT_EQ(r.shift_px, Vec2d::Zero());
    for (int k = 0; k < kNumHandKeypoints; ++k)
      EXPECT_NEAR((data::TransformPoint(r.affine, before[k]) - c.keypoints_px[k]).norm(), 0.0,
                  1e-9);
    // The crop centre is the fixed point.
    EXPECT_NEAR((data::TransformPoint(r.affine, Vec2d(48, 48)) - Vec2d(48, 48)).norm(), 0.0, 1e-9);
  }
}

// ---------------------------------------------------------------- (c) gloves

TEST(HandAugmentTest, GloveColouringChangesOnlyMaskPixelsAndKeepsTheShadingOrder) {
  const HandCrop c = SyntheticHand();
  for (const cv::Vec3b& glove :
       {RealisticGloveColours()[1], RealisticGloveColours()[3], cv::Vec3b(30, 200, 90)}) {
    cv::Mat img = c.image.clone();
    GPOS_ASSERT_OK(ApplyGloveColour(img, c.mask, glove));
    std::vector<std::pair<double, cv::Vec3b>> inside;  // (original luminance, new colour)
    cv::Scalar sum = 0;
    for (int y = 0; y < kSize; ++y)
      for (int x = 0; x < kSize; ++x) {
        const cv::Vec3b o = c.image.at<cv::Vec3b>(y, x), n = img.at<cv::Vec3b>(y, x);
        if (!c.mask.at<uint8_t>(y, x)) {
          ASSERT_EQ(o, n) << "outside the mask at " << x << "," << y;
          continue;
        }
        inside.push_back({0.114 * o[0] + 0.587 * o[1] + 0.299 * o[2], n});
        for (int ch = 0; ch < 3; ++ch) sum[ch] += n[ch];
      }
    ASSERT_GT(inside.size(), 1000u);
    // Mean hand colour is the glove colour.
    for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(sum[ch] / inside.size(), glove[ch], 3.0) << ch;
    // Shading order: brighter original pixel -> no darker glove pixel, in every channel.
    std::sort(inside.begin(), inside.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    for (size_t i = 1; i < inside.size(); ++i)
      for (int ch = 0; ch < 3; ++ch)
        ASSERT_LE(inside[i - 1].second[ch], inside[i].second[ch])
            << "pixel " << i << " channel " << ch;
    // The shading survives: the gloved hand is not flat (the original spans about +-25 % of its
    // mean luminance).
    const int ch =
        glove[0] >= glove[1] && glove[0] >= glove[2] ? 0 : (glove[1] >= glove[2] ? 1 : 2);
    EXPECT_GT(inside.back().second[ch] - inside.front().second[ch], 0.25 * glove[ch]);
  }
}

TEST(HandAugmentTest, GrabCutRecoversASkinBlob) {
  // Strong pixel noise (0..40 grey levels per channel) and a darker band across the background.
  HandCrop c = SyntheticHand(2, 40);
  cv::Mat band = c.image(cv::Rect(0, 60, kSize, 20));
  band -= cv::Scalar(50, 40, 20);
  GPOS_ASSERT_OK_AND_ASSIGN(cv::Mat seg, SegmentHandGrabCut(c.image, *c.box_px));
  ASSERT_EQ(seg.type(), CV_8UC1);
  ASSERT_EQ(seg.size(), c.image.size());
  const double inter = cv::countNonZero(seg & c.mask), uni = cv::countNonZero(seg | c.mask);
  EXPECT_GT(inter / uni, 0.8);
  RecordProperty("grabcut_iou", std::to_string(inter / uni));
  // Deterministic.
  GPOS_ASSERT_OK_AND_ASSIGN(cv::Mat again, SegmentHandGrabCut(c.image, *c.box_px));
  EXPECT_TRUE(Identical(seg, again));
  EXPECT_THAT(SegmentHandGrabCut(c.image, Box2d{10, 10, 12, 40}).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("need at least 4x4")));
}

TEST(HandAugmentTest, GlovesWithoutAMaskUseGrabCut) {
  HandAugmentOptions o = AllOff();
  o.gloves = true;
  o.glove_prob = 1.0;
  for (bool with_box : {true, false}) {
    HandCrop c = SyntheticHand();
    const cv::Mat truth = c.mask.clone(), original = c.image.clone();
    c.mask = cv::Mat();
    if (!with_box) c.box_px.reset();  // the prompt is then the keypoint box (with margin)
    std::mt19937_64 rng(9);
    GPOS_ASSERT_OK_AND_ASSIGN(HandAugmentRecord r, AugmentHandCrop(c, o, rng));
    ASSERT_TRUE(r.gloved) << r.glove_skipped;
    EXPECT_TRUE(r.glove_mask_from_grabcut);
    EXPECT_TRUE(c.mask.empty());  // the estimate is not stored as a label
    cv::Mat changed;
    cv::compare(c.image.reshape(1), original.reshape(1), changed, cv::CMP_NE);
    changed = changed.reshape(3);
    cv::Mat any;
    cv::transform(changed, any, cv::Matx13f(1, 1, 1));
    const double inter = cv::countNonZero(any & truth), uni = cv::countNonZero(any | truth);
    EXPECT_GT(inter / uni, with_box ? 0.8 : 0.6) << with_box;
    RecordProperty(with_box ? "gloved_iou_box" : "gloved_iou_keypoint_box",
                   std::to_string(inter / uni));
  }
}

// ---------------------------------------------------------------- the whole

TEST(HandAugmentTest, EachOptionOffLeavesTheCropBitIdentical) {
  const HandCrop base = SyntheticHand();
  for (int which = 0; which < 3; ++which) {
    HandAugmentOptions on = AllOff();
    on.glove_prob = 1.0;
    if (which == 0) on.low_res_low_light = true;
    if (which == 1) on.rotation = true;
    if (which == 2) on.gloves = true;
    HandAugmentOptions off = on;
    off.low_res_low_light = off.rotation = off.gloves = false;
    for (const HandAugmentOptions* o : {&on, &off}) {
      HandCrop c = base;
      c.image = base.image.clone();
      std::mt19937_64 rng(1234);
      GPOS_ASSERT_OK_AND_ASSIGN(HandAugmentRecord r, AugmentHandCrop(c, *o, rng));
      const bool same = Identical(c.image, base.image) && Identical(c.mask, base.mask) &&
                        c.keypoints_px == base.keypoints_px;
      EXPECT_EQ(same, o == &off) << "option " << which;
      if (o == &off) {
        EXPECT_FALSE(r.rotated || r.gloved || r.degraded);
      }
    }
  }
}

TEST(HandAugmentTest, SameSeedSameBytesAndOptionsDoNotShareRandomDraws) {
  HandAugmentOptions o;
  o.glove_prob = 1.0;
  o.scale_jitter = 0.1;
  o.shift_jitter_frac = 0.05;
  auto run = [&](const HandAugmentOptions& opt, uint64_t seed, bool drop_mask) {
    HandCrop c = SyntheticHand();
    if (drop_mask) c.mask = cv::Mat();  // exercises GrabCut
    std::mt19937_64 rng(seed);
    HandAugmentRecord r = AugmentHandCrop(c, opt, rng).value();
    return std::make_pair(c, r);
  };
  for (bool drop_mask : {false, true}) {
    auto [a, ra] = run(o, 77, drop_mask);
    auto [b, rb] = run(o, 77, drop_mask);
    EXPECT_TRUE(Identical(a.image, b.image));
    EXPECT_TRUE(Identical(a.mask, b.mask));
    EXPECT_EQ(a.keypoints_px, b.keypoints_px);
    auto [d, rd] = run(o, 78, drop_mask);
    EXPECT_FALSE(Identical(a.image, d.image));
  }
  // Rotation off: the low-res / low-light and glove draws are unchanged.
  HandAugmentOptions no_rot = o;
  no_rot.rotation = false;
  auto [a, ra] = run(o, 77, false);
  auto [n, rn] = run(no_rot, 77, false);
  EXPECT_EQ(ra.low_res_low_light.brightness, rn.low_res_low_light.brightness);
  EXPECT_EQ(ra.low_res_low_light.scale, rn.low_res_low_light.scale);
  EXPECT_EQ(ra.low_res_low_light.noise_sigma, rn.low_res_low_light.noise_sigma);
  EXPECT_EQ(ra.glove_bgr, rn.glove_bgr);
}

TEST(HandAugmentTest, NeverWritesIntoTheCallersBuffers) {
  const HandCrop base = SyntheticHand();
  const cv::Mat pristine = base.image.clone(), pristine_mask = base.mask.clone();
  HandCrop c = base;  // shares the pixel buffers with base
  HandAugmentOptions o;
  o.glove_prob = 1.0;
  std::mt19937_64 rng(3);
  GPOS_ASSERT_OK(AugmentHandCrop(c, o, rng).status());
  EXPECT_TRUE(Identical(base.image, pristine));
  EXPECT_TRUE(Identical(base.mask, pristine_mask));
  EXPECT_FALSE(Identical(c.image, pristine));
}

// The measured error, replayed on the true crop, gives the detector's crop: for frame points p,
// A_det(p) = c + shift + scale * R(angle) (A_true(p) - c), exactly the rotation augmentation's affine.
TEST(CropGeometryErrorTest, ReplayedOnTheTrueCropGivesTheDetectorsCrop) {
  const Box2d truth{300, 200, 340, 246};
  const double truth_angle = -30;
  const Box2d det{305, 196, 349, 244};
  const double det_angle = -12;
  const CropGeometryError e = MeasureCropGeometryError(truth, truth_angle, det, det_angle, 1.4);
  EXPECT_NEAR(e.iou, IoU(truth, det), 1e-12);
  const cv::Matx23d At = AlignedCropAffine(truth, truth_angle, kSize, 1.4);
  const cv::Matx23d Ad = AlignedCropAffine(det, det_angle, kSize, 1.4);
  const cv::Matx23d M = CropRotationAffine(cv::Size(kSize, kSize), e.angle_deg, e.scale,
                                           Vec2d(e.shift_x * kSize, e.shift_y * kSize));
  auto apply = [](const cv::Matx23d& A, const Vec2d& p) {
    return Vec2d(A(0, 0) * p.x() + A(0, 1) * p.y() + A(0, 2), A(1, 0) * p.x() + A(1, 1) * p.y() + A(1, 2));
  };
  for (const Vec2d& p : {Vec2d(300, 200), Vec2d(349, 246), Vec2d(320, 223), Vec2d(0, 479)}) {
    const Vec2d want = apply(Ad, p), got = apply(M, apply(At, p));
    EXPECT_NEAR(got.x(), want.x(), 1e-6) << p.transpose();
    EXPECT_NEAR(got.y(), want.y(), 1e-6) << p.transpose();
  }
  // The angle is the difference of the two hand angles (the crop rotates by it), the scale the
  // ratio of the box sizes (max side 46 -> 48: the detector's crop shows the hand smaller).
  EXPECT_NEAR(std::abs(e.angle_deg), 18, 1e-9);
  EXPECT_NEAR(e.scale, 46.0 / 48.0, 1e-9);
}

TEST(CropGeometryErrorTest, AugmentationAppliesADrawnErrorOnTopAndLeavesOtherDrawsAlone) {
  HandAugmentOptions o = AllOff();
  o.rotation = true;
  o.rotation_min_deg = o.rotation_max_deg = 0;
  o.crop_errors = {{12.0, 1.25, 0.05, -0.1, 0.6}};
  HandCrop c = SyntheticHand();
  std::mt19937_64 rng(5);
  auto r = AugmentHandCrop(c, o, rng);
  ASSERT_TRUE(r.ok());
  EXPECT_DOUBLE_EQ(r->angle_deg, 12.0);
  EXPECT_DOUBLE_EQ(r->scale, 1.25);
  EXPECT_NEAR(r->shift_px.x(), 0.05 * kSize, 1e-12);
  EXPECT_NEAR(r->shift_px.y(), -0.1 * kSize, 1e-12);
  // Gloves and low light draw from their own streams: the same with and without the errors.
  HandAugmentOptions g = o;
  g.gloves = true;
  g.glove_prob = 1;
  g.low_res_low_light = true;
  HandAugmentOptions g0 = g;
  g0.crop_errors.clear();
  HandCrop c1 = SyntheticHand(), c2 = SyntheticHand();
  std::mt19937_64 r1(9), r2(9);
  auto a1 = AugmentHandCrop(c1, g, r1), a2 = AugmentHandCrop(c2, g0, r2);
  ASSERT_TRUE(a1.ok() && a2.ok());
  EXPECT_EQ(a1->glove_bgr, a2->glove_bgr);
  EXPECT_EQ(a1->low_res_low_light.scale, a2->low_res_low_light.scale);
  EXPECT_DOUBLE_EQ(a1->low_res_low_light.brightness, a2->low_res_low_light.brightness);
}

TEST(CropGeometryErrorTest, FileRoundTripAndBadLinesNameTheFileAndLine) {
  const std::string path = ::testing::TempDir() + "/crop_errors.jsonl";
  std::vector<CropGeometryError> v = {{-40.5, 0.8, 0.01, 0.02, 0.55}, {3, 1.1, -0.2, 0, 0.9}};
  ASSERT_TRUE(WriteCropGeometryErrors(path, v).ok());
  auto back = LoadCropGeometryErrors(path);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  ASSERT_EQ(back->size(), 2u);
  EXPECT_DOUBLE_EQ((*back)[0].angle_deg, -40.5);
  EXPECT_DOUBLE_EQ((*back)[1].shift_x, -0.2);
  EXPECT_DOUBLE_EQ((*back)[0].iou, 0.55);
  {
    std::ofstream f(path);
    f << CropGeometryErrorToJson(v[0]).dump() << "\n{\"angle_deg\": 1, \"scale\": 9, \"shift\": [0, 0]}\n";
  }
  EXPECT_THAT(LoadCropGeometryErrors(path).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(path + ":2: crop error: scale 9")));
  { std::ofstream f(path); f << "not json\n"; }
  EXPECT_THAT(LoadCropGeometryErrors(path).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr(":1: not JSON")));
  { std::ofstream f(path); }
  EXPECT_THAT(LoadCropGeometryErrors(path).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("no crop errors")));
  EXPECT_THAT(LoadCropGeometryErrors(path + ".missing").status(), StatusIs(StatusCode::kNotFound, HasSubstr(".missing")));
}

TEST(HandAugmentTest, DefaultsAreThePapersSettings) {
  const HandAugmentOptions o;
  GPOS_EXPECT_OK(o.Validate());
  EXPECT_TRUE(o.low_res_low_light && o.rotation && o.gloves);
  EXPECT_EQ(o.brightness_min, 0.75);
  EXPECT_EQ(o.brightness_max, 1.25);
  EXPECT_EQ(o.scales, (std::vector<int>{1, 2, 4, 8}));
  EXPECT_EQ(o.rotation_min_deg, -5.0);
  EXPECT_EQ(o.rotation_max_deg, 5.0);
  EXPECT_EQ(o.scale_jitter, 0.0);
  EXPECT_EQ(o.shift_jitter_frac, 0.0);
  EXPECT_EQ(RealisticGloveColours().size(), 5u);
}

TEST(HandAugmentTest, ValidateRejectsBadRangesNamingTheOption) {
  struct Case {
    void (*edit)(HandAugmentOptions&);
    const char* message;
  };
  const Case cases[] = {
      {[](HandAugmentOptions& o) { o.brightness_min = 1.5; },
       "HandAugmentOptions.brightness_min (1.5) must be <= brightness_max (1.25)"},
      {[](HandAugmentOptions& o) { o.brightness_max = -1; }, "brightness_max (-1) must be in"},
      {[](HandAugmentOptions& o) { o.scales = {}; }, "scales must not be empty"},
      {[](HandAugmentOptions& o) {
         o.scales = {1, 0};
       },
       "scales[1] (0) must be in [1, 64]"},
      {[](HandAugmentOptions& o) { o.noise_sigma_max = -2; },
       "noise_sigma_max (-2) must be in [0, 64]"},
      {[](HandAugmentOptions& o) { o.low_res_low_light_prob = 2; }, "low_res_low_light_prob (2)"},
      {[](HandAugmentOptions& o) { o.rotation_min_deg = 10; },
       "rotation_min_deg (10) must be <= rotation_max_deg (5)"},
      {[](HandAugmentOptions& o) { o.rotation_max_deg = 200; },
       "rotation_max_deg (200) must be in [-180, 180]"},
      {[](HandAugmentOptions& o) { o.scale_jitter = 0.8; },
       "scale_jitter (0.8) must be in [0, 0.5]"},
      {[](HandAugmentOptions& o) { o.shift_jitter_frac = -0.1; }, "shift_jitter_frac (-0.1)"},
      {[](HandAugmentOptions& o) { o.glove_prob = std::nan(""); }, "glove_prob (nan)"},
      {[](HandAugmentOptions& o) { o.glove_fixed_colour_prob = 1.1; },
       "glove_fixed_colour_prob (1.1)"},
      {[](HandAugmentOptions& o) { o.glove_saturation_min = 0.95; },
       "glove_saturation_min (0.95) must be <= glove_saturation_max"},
      {[](HandAugmentOptions& o) { o.glove_value_max = 1.5; }, "glove_value_max (1.5)"},
      {[](HandAugmentOptions& o) { o.glove_keypoint_box_margin_frac = -1; },
       "glove_keypoint_box_margin_frac"},
  };
  for (const Case& c : cases) {
    HandAugmentOptions o;
    c.edit(o);
    EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr(c.message)));
    // AugmentHandCrop refuses them too, before touching the crop.
    HandCrop crop = SyntheticHand();
    std::mt19937_64 rng(1);
    EXPECT_THAT(AugmentHandCrop(crop, o, rng).status(),
                StatusIs(StatusCode::kInvalidArgument, HasSubstr(c.message)));
  }
  HandCrop bad;
  bad.image = cv::Mat(8, 8, CV_8UC1);
  std::mt19937_64 rng(1);
  EXPECT_THAT(AugmentHandCrop(bad, HandAugmentOptions{}, rng).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("CV_8UC3")));
  bad.image = cv::Mat(8, 8, CV_8UC3);
  bad.mask = cv::Mat(4, 4, CV_8UC1);
  EXPECT_THAT(
      AugmentHandCrop(bad, HandAugmentOptions{}, rng).status(),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("mask must be CV_8UC1 of the image size")));
}

}  // namespace
}  // namespace gpos::train
