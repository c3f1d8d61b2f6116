// gpos/data/samples.cc: helpers around the common sample structs.
#include "gpos/data/samples.h"

#include <algorithm>

namespace gpos::data {

const char* DetCategoryName(int category) {
  switch (category) {
    case kHand: return "hand";
    case kBody: return "body";
    case kBed: return "bed";
    default: return "unknown";
  }
}

double WeightFromVisibility(double v) { return v > 0 ? std::min(1.0, v) : 0.0; }

Vec2d TransformPoint(const cv::Matx23d& A, const Vec2d& p) {
  return {A(0, 0) * p.x() + A(0, 1) * p.y() + A(0, 2), A(1, 0) * p.x() + A(1, 1) * p.y() + A(1, 2)};
}

Box2d TransformBox(const cv::Matx23d& A, const Box2d& box) {
  std::vector<Vec2d> corners = {TransformPoint(A, {box.x0, box.y0}), TransformPoint(A, {box.x1, box.y0}),
                                TransformPoint(A, {box.x0, box.y1}), TransformPoint(A, {box.x1, box.y1})};
  return BoundingBox(corners);
}

std::optional<double> AngleFromKeypoints(const HandKeypoints2d& kp, const KeypointWeights& w) {
  if (!(w[kWrist] > 0) || !(w[kMiddleMcp] > 0)) return std::nullopt;
  if (kp[kWrist] == kp[kMiddleMcp]) return std::nullopt;  // no direction
  return HandAngleDeg(kp[kWrist], kp[kMiddleMcp]);
}

}  // namespace gpos::data
