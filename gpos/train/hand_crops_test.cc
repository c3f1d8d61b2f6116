// Tests of gpos/train/hand_crops.h: alignment of samples into crops and the aligned 3D targets.
#include "gpos/train/hand_crops.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/core/frame.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::train {
namespace {

// A 640 x 480 frame with a bright dot at the middle MCP and a hand seen by a pinhole camera; the
// hand lies in a plane at constant depth, so its image offsets are parallel to its 3D offsets.
data::HandSample MakeFrameSample(const std::string& dir, double angle_deg) {
  PinholeCamera cam;
  cam.width_px = 640;
  cam.height_px = 480;
  cam.fx = cam.fy = 500;
  cam.cx = 320;
  cam.cy = 240;
  data::HandSample s;
  s.sample_id = "synthetic";
  s.camera = cam;
  HandKeypoints3d X;
  const Vec3d wrist(0.05, 0.02, 1.5);
  const Vec2d up = AngleToDirection(angle_deg);  // wrist -> middle MCP direction in the image
  for (int k = 0; k < kNumHandKeypoints; ++k) {
    const double t = 0.004 * k;  // a fan of points along and across the hand direction
    const Vec2d d = up * (0.01 + t) + Vec2d(-up.y(), up.x()) * (k % 3 - 1) * 0.01;
    X[k] = wrist + Vec3d(d.x(), d.y(), 0);
  }
  X[0] = wrist;
  X[9] = wrist + Vec3d(up.x(), up.y(), 0) * 0.08;
  s.keypoints_cam_m = X;
  for (int k = 0; k < kNumHandKeypoints; ++k) {
    s.keypoints_px[k] = *cam.Project(X[k]);
    s.keypoint_weight[k] = 1;
  }
  std::vector<Vec2d> pts(s.keypoints_px.begin(), s.keypoints_px.end());
  s.box = BoundingBox(pts);
  s.angle_deg = HandAngleDeg(s.keypoints_px);
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(20, 20, 20));
  // A dot centred exactly on the middle MCP (sub-pixel drawing, pixel centres at i + 0.5).
  const Vec2d m = s.keypoints_px[9];
  cv::circle(img, cv::Point(static_cast<int>(std::lround((m.x() - 0.5) * 16)), static_cast<int>(std::lround((m.y() - 0.5) * 16))),
             2 * 16, cv::Scalar(255, 255, 255), -1, cv::LINE_AA, 4);
  s.image_path = dir + "/frame.png";
  cv::imwrite(s.image_path, img);
  s.is_ok = true;
  return s;
}

TEST(HandCropsTest, AlignsAFrameSampleUprightWithKeypointsWhereTheImageShowsThem) {
  testing::TempDir tmp;
  data::HandSample s = MakeFrameSample(tmp.str(), 60.0);
  GPOS_ASSERT_OK_AND_ASSIGN(HandTrainItem it, PrepareHandItem(s, 96));
  ASSERT_EQ(it.image.cols, 96);
  ASSERT_EQ(it.image.rows, 96);
  // Upright: the middle MCP is straight above the wrist.
  const Vec2d d = it.keypoints[9] - it.keypoints[0];
  EXPECT_NEAR(HandAngleDeg(it.keypoints), 0.0, 1e-6);
  EXPECT_LT(d.y(), 0);
  // The dot drawn at the middle MCP is at the mapped keypoint.
  cv::Mat grey;
  cv::cvtColor(it.image, grey, cv::COLOR_BGR2GRAY);
  double sx = 0, sy = 0, sw = 0;
  for (int y = 0; y < grey.rows; ++y)
    for (int x = 0; x < grey.cols; ++x) {
      const double w = std::max(0, grey.at<uint8_t>(y, x) - 20);
      sx += w * (x + 0.5);
      sy += w * (y + 0.5);
      sw += w;
    }
  ASSERT_GT(sw, 0);
  EXPECT_NEAR(sx / sw, it.keypoints[9].x(), 0.25);
  EXPECT_NEAR(sy / sw, it.keypoints[9].y(), 0.25);
  EXPECT_EQ(it.ok, 1);
}

TEST(HandCropsTest, AlignedThreeDTargetsPointTheWayTheCropShowsThem) {
  testing::TempDir tmp;
  for (double angle : {-150.0, -30.0, 0.0, 75.0, 180.0}) {
    data::HandSample s = MakeFrameSample(tmp.str(), angle);
    GPOS_ASSERT_OK_AND_ASSIGN(HandTrainItem it, PrepareHandItem(s, 96));
    ASSERT_TRUE(it.rel_mm.has_value());
    EXPECT_NEAR((*it.rel_mm)[0].norm(), 0.0, 1e-9);
    // Every offset at the wrist's depth projects parallel to its 2D crop offset.
    for (int k = 1; k < kNumHandKeypoints; ++k) {
      const Vec2d d2 = (it.keypoints[k] - it.keypoints[0]).normalized();
      const Vec2d d3 = (*it.rel_mm)[k].head<2>().normalized();
      EXPECT_NEAR(d2.dot(d3), 1.0, 1e-6) << "angle " << angle << " keypoint " << k;
    }
    // AlignedToCamera undoes the alignment.
    const Vec3d back = AlignedToCamera(it.frame_to_crop, (*it.rel_mm)[9]);
    EXPECT_NEAR((back - ((*s.keypoints_cam_m)[9] - (*s.keypoints_cam_m)[0]) * 1000.0).norm(), 0.0, 1e-9);
  }
}

TEST(HandCropsTest, AFurtherRotationMovesKeypointsAndThreeDTargetsTogether) {
  testing::TempDir tmp;
  data::HandSample s = MakeFrameSample(tmp.str(), 20.0);
  GPOS_ASSERT_OK_AND_ASSIGN(HandTrainItem it, PrepareHandItem(s, 96));
  const double z_before = (*it.cam_t)(2);
  cv::Mat R = cv::getRotationMatrix2D(cv::Point2f(48, 48), 25.0, 1.25);
  cv::Matx23d B(R.at<double>(0, 0), R.at<double>(0, 1), R.at<double>(0, 2), R.at<double>(1, 0),
                R.at<double>(1, 1), R.at<double>(1, 2));
  ApplyCropAffine(B, it);
  for (int k = 1; k < kNumHandKeypoints; ++k) {
    const Vec2d d2 = (it.keypoints[k] - it.keypoints[0]).normalized();
    const Vec2d d3 = (*it.rel_mm)[k].head<2>().normalized();
    EXPECT_NEAR(d2.dot(d3), 1.0, 1e-6) << "keypoint " << k;
  }
  // The crop now shows the hand 1.25x larger: the depth per crop-focal px shrinks by that factor.
  EXPECT_NEAR((*it.cam_t)(2), z_before - std::log(1.25), 1e-9);
  EXPECT_NEAR((*it.cam_t)(0), it.keypoints[0].x() / 96 - 0.5, 1e-12);
}

TEST(HandCropsTest, ATwinCropIsResizedAndItsAffineComposed) {
  testing::TempDir tmp;
  data::HandSample frame = MakeFrameSample(tmp.str(), -40.0);
  const cv::Matx23d A = AlignedCropAffine(frame.box, *frame.angle_deg, 128, kHandCropScale);
  cv::Mat img = cv::imread(frame.image_path), crop;
  cv::warpAffine(img, crop, A, cv::Size(128, 128));
  data::HandSample s = frame;
  s.image_path = tmp.str() + "/crop.png";
  cv::imwrite(s.image_path, crop);
  s.crop_affine = A;
  for (int k = 0; k < kNumHandKeypoints; ++k) {
    const Vec2d& p = frame.keypoints_px[k];
    s.keypoints_px[k] = Vec2d(A(0, 0) * p.x() + A(0, 1) * p.y() + A(0, 2), A(1, 0) * p.x() + A(1, 1) * p.y() + A(1, 2));
  }
  GPOS_ASSERT_OK_AND_ASSIGN(HandTrainItem via_crop, PrepareHandItem(s, 96));
  GPOS_ASSERT_OK_AND_ASSIGN(HandTrainItem direct, PrepareHandItem(frame, 96));
  for (int k = 0; k < kNumHandKeypoints; ++k)
    EXPECT_NEAR((via_crop.keypoints[k] - direct.keypoints[k]).norm(), 0.0, 1e-9);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(via_crop.frame_to_crop(r, c), direct.frame_to_crop(r, c), 1e-9);
}

TEST(HandCropsTest, AMissingImageIsAClearError) {
  data::HandSample s;
  s.sample_id = "hand 7";
  s.image_path = "/nonexistent/x.png";
  s.box = Box2d{0, 0, 10, 10};
  auto r = PrepareHandItem(s, 96);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("hand 7"), std::string::npos);
  EXPECT_NE(r.status().message().find("/nonexistent/x.png"), std::string::npos);
}

}  // namespace
}  // namespace gpos::train
