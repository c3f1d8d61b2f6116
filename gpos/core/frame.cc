// gpos/core/frame.cc: frame validation.
#include "gpos/core/frame.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <sstream>

namespace gpos {

std::string MatTypeName(int type) {
  static const char* kDepth[] = {"8U", "8S", "16U", "16S", "32S", "32F", "64F", "16F"};
  int depth = CV_MAT_DEPTH(type);
  int cn = CV_MAT_CN(type);
  std::ostringstream os;
  os << "CV_" << kDepth[depth & 7] << "C" << cn;
  return os.str();
}

Status ValidateFrame(const Frame& f, const std::string& what) {
  std::ostringstream os;
  if (f.color.empty()) return InvalidArgumentError(what + ": colour image is empty");
  if (f.color.type() != CV_8UC3) {
    os << what << ": colour image must be CV_8UC3, got " << MatTypeName(f.color.type());
    return InvalidArgumentError(os.str());
  }
  if (f.has_depth()) {
    if (f.depth.type() != CV_16UC1) {
      os << what << ": depth image must be CV_16UC1 (millimetres), got " << MatTypeName(f.depth.type());
      return InvalidArgumentError(os.str());
    }
    if (f.depth.size() != f.color.size()) {
      os << what << ": depth is " << f.depth.cols << "x" << f.depth.rows << " but colour is "
         << f.color.cols << "x" << f.color.rows;
      return InvalidArgumentError(os.str());
    }
  }
  return OkStatus();
}

cv::Matx23d AlignedCropAffine(const Box2d& box, double angle_deg, int crop, double scale) {
  const double side = std::max(1.0, scale * std::max(box.width(), box.height()));
  const double s = crop / side;
  const double a = -angle_deg * M_PI / 180.0;  // rotate by -angle (clockwise-positive image convention)
  const double ca = std::cos(a), sa = std::sin(a);
  const Vec2d c = box.center();
  // p' = s * R(a) (p - c) + crop/2 with R the image-clockwise rotation [ca -sa; sa ca].
  return cv::Matx23d(s * ca, -s * sa, crop / 2.0 - s * (ca * c.x() - sa * c.y()),
                     s * sa, s * ca, crop / 2.0 - s * (sa * c.x() + ca * c.y()));
}

void WarpAffineCorner(const cv::Mat& src, cv::Mat& dst, const cv::Matx23d& A, cv::Size size, int interpolation,
                      int border_mode, const cv::Scalar& border_value) {
  cv::Matx23d C = A;
  for (int r = 0; r < 2; ++r) C(r, 2) = A(r, 2) + 0.5 * (A(r, 0) + A(r, 1)) - 0.5;
  cv::warpAffine(src, dst, C, size, interpolation, border_mode, border_value);
}

}  // namespace gpos
