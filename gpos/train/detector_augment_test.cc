// Detector augmentations: geometry follows the image exactly (boxes, the hand angle under a flip,
// the association vector), objects pushed out of the image are dropped, and the colour
// augmentations are reproducible from the RNG.
#include "gpos/train/detector_augment.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "gpos/core/hand.h"

namespace gpos::train {
namespace {

TrainSample OneHand(double angle) {
  TrainSample s;
  s.image = cv::Mat(240, 320, CV_8UC3, cv::Scalar(0, 0, 0));
  // A bright hand-sized patch and a "body" to its right.
  cv::rectangle(s.image, cv::Rect(100, 80, 20, 30), cv::Scalar(255, 255, 255), cv::FILLED);
  detector::CodecObject hand{0, Box2d{100, 80, 120, 110}, angle, Vec2d(50, -5)};  // to the body centre
  detector::CodecObject body{1, Box2d{130, 50, 190, 130}, std::nullopt, std::nullopt};
  s.objects = {hand, body};
  return s;
}

TEST(DetectorAugmentTest, FlipMirrorsBoxesAngleAndVector) {
  TrainSample in = OneHand(30.0);
  TrainSample out = TransformGeometry(in, 1.0, 0.0, 0.0, /*flip=*/true, 0.4);
  ASSERT_EQ(out.objects.size(), 2u);
  const auto& h = out.objects[0];
  EXPECT_NEAR(h.box.x0, 200, 1e-9);
  EXPECT_NEAR(h.box.x1, 220, 1e-9);
  EXPECT_NEAR(*h.angle_deg, -30.0, 1e-9);
  EXPECT_NEAR(h.assoc_px->x(), -50, 1e-9);
  EXPECT_NEAR(h.assoc_px->y(), -5, 1e-9);
  // The vector still points from the hand centre to the (flipped) body centre.
  const Vec2d body_c = out.objects[1].box.center();
  EXPECT_NEAR((h.box.center() + *h.assoc_px - body_c).norm(), 0.0, 1e-9);
  // The bright patch moved with the box.
  EXPECT_GT(out.image.at<cv::Vec3b>(95, 210)[0], 200);
  EXPECT_LT(out.image.at<cv::Vec3b>(95, 110)[0], 50);
}

TEST(DetectorAugmentTest, ScaleMovesBoxesAndScalesVectorsAngleUnchanged) {
  TrainSample in = OneHand(-120.0);
  TrainSample out = TransformGeometry(in, 1.5, -20.0, 5.0, false, 0.4);
  ASSERT_EQ(out.objects.size(), 2u);
  const auto& h = out.objects[0];
  EXPECT_NEAR(h.box.x0, 130, 1e-9);
  EXPECT_NEAR(h.box.y1, 170, 1e-9);
  EXPECT_NEAR(*h.angle_deg, -120.0, 1e-9);
  EXPECT_NEAR(h.assoc_px->x(), 75, 1e-9);
  EXPECT_NEAR(h.assoc_px->y(), -7.5, 1e-9);
}

TEST(DetectorAugmentTest, ObjectsMostlyOutsideAreDropped) {
  TrainSample in = OneHand(0.0);
  // Shift the hand so that only 5 of its 20 px columns stay in the image.
  TrainSample out = TransformGeometry(in, 1.0, -115.0, 0.0, false, 0.4);
  for (const auto& o : out.objects) EXPECT_NE(o.class_index, 0);
}

TEST(DetectorAugmentTest, SameRngSameImage) {
  TrainSample in = OneHand(10.0);
  AugmentOptions o;
  o.noise_prob = 1.0;
  o.low_light_prob = 1.0;
  std::mt19937_64 r1(42), r2(42), r3(43);
  TrainSample a = Augment(in, o, r1), b = Augment(in, o, r2), c = Augment(in, o, r3);
  EXPECT_EQ(cv::norm(a.image, b.image, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a.image, c.image, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.image.type(), CV_8UC3);
  EXPECT_EQ(a.image.size(), in.image.size());
}

}  // namespace
}  // namespace gpos::train
