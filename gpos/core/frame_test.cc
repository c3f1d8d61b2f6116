// Tests of gpos/core/frame.h: the crop alignment and the corner-convention warp.
#include "gpos/core/frame.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

namespace gpos {
namespace {

Vec2d Map(const cv::Matx23d& A, const Vec2d& p) {
  return {A(0, 0) * p.x() + A(0, 1) * p.y() + A(0, 2), A(1, 0) * p.x() + A(1, 1) * p.y() + A(1, 2)};
}

// Intensity-weighted centroid in the project's pixel convention (pixel i's centre at i + 0.5).
Vec2d Centroid(const cv::Mat& grey) {
  double sx = 0, sy = 0, sw = 0;
  for (int y = 0; y < grey.rows; ++y)
    for (int x = 0; x < grey.cols; ++x) {
      const double w = grey.at<float>(y, x);
      sx += w * (x + 0.5);
      sy += w * (y + 0.5);
      sw += w;
    }
  return {sx / sw, sy / sw};
}

TEST(FrameTest, AlignedCropMakesTheHandUpright) {
  Box2d box = Box2d::FromXywh(300, 200, 40, 40);
  for (double angle : {-150.0, -90.0, 0.0, 37.0, 120.0, 180.0}) {
    cv::Matx23d A = AlignedCropAffine(box, angle, 128, 1.4);
    Vec2d c = box.center();
    Vec2d tip = c + AngleToDirection(angle) * 15.0;  // a point along the hand direction
    Vec2d cc = Map(A, c), tt = Map(A, tip);
    EXPECT_NEAR(cc.x(), 64, 1e-9);
    EXPECT_NEAR(cc.y(), 64, 1e-9);
    EXPECT_NEAR(HandAngleDeg(cc, tt), 0.0, 1e-9) << angle;
  }
}

TEST(FrameTest, WarpAffineCornerPutsImageContentWhereTheAffineMapsIt) {
  // One bright pixel (centre at (20.5, 30.5)), magnified 3x and rotated: its image lands on A(p).
  cv::Mat src(64, 64, CV_32F, cv::Scalar(0));
  src.at<float>(30, 20) = 1.0f;
  for (double angle : {0.0, 33.0, -120.0}) {
    const cv::Matx23d A = AlignedCropAffine(Box2d::FromXywh(10, 20, 20, 20), angle, 96, 0.5);
    cv::Mat dst;
    WarpAffineCorner(src, dst, A, cv::Size(96, 96), cv::INTER_LINEAR);
    const Vec2d want = Map(A, Vec2d(20.5, 30.5));
    const Vec2d got = Centroid(dst);
    EXPECT_NEAR(got.x(), want.x(), 0.05) << angle;
    EXPECT_NEAR(got.y(), want.y(), 0.05) << angle;
    // Plain cv::warpAffine with the same matrix is off by A_lin * (0.5, 0.5) - (0.5, 0.5).
    cv::Mat plain;
    cv::warpAffine(src, plain, A, cv::Size(96, 96), cv::INTER_LINEAR);
    EXPECT_GT((Centroid(plain) - want).norm(), 0.5) << angle;
  }
}

}  // namespace
}  // namespace gpos
