// gpos/stages/detector/draw.cc: see the header.
#include "gpos/stages/detector/draw.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>

#include "gpos/core/hand.h"

namespace gpos::detector {

void DrawDetections(const std::vector<Detection>& dets, float min_score, cv::Mat* image) {
  auto pt = [](const Vec2d& p) { return cv::Point(static_cast<int>(p.x()), static_cast<int>(p.y())); };
  const cv::Scalar body_colour(255, 120, 0);
  for (const Detection& d : dets) {
    if (d.score < min_score) continue;
    const cv::Scalar c = d.category == 1   ? (d.is_patient ? cv::Scalar(0, 140, 255) : cv::Scalar(0, 0, 255))
                         : d.category == 2 ? body_colour
                                           : cv::Scalar(255, 255, 255);
    cv::rectangle(*image, pt(Vec2d(d.box.x0, d.box.y0)), pt(Vec2d(d.box.x1, d.box.y1)), c, 1);
    if (d.category != 1) continue;
    const Vec2d ctr = d.box.center();
    const Vec2d dir = AngleToDirection(d.angle_deg) * 0.6 * std::max(d.box.width(), d.box.height());
    cv::arrowedLine(*image, pt(ctr), pt(ctr + dir), c, 1);
    if (d.body_index >= 0) cv::line(*image, pt(ctr), pt(dets[d.body_index].box.center()), body_colour, 1);
  }
}

}  // namespace gpos::detector
