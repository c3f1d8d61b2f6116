// gpos/stages/detector/draw.h: detections drawn on a frame, the same way everywhere (the demo's
// detections.png, `gpos eval detector --draw-dir`).
//
//   cv::Mat img = frame.clone();
//   detector::DrawDetections(dets, 0.3f, &img);
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "gpos/stages/detector/postprocess.h"

namespace gpos::detector {

// Draws the detections with score >= min_score onto a BGR image: technician hands red, patient
// hands orange, bodies blue, the bed white; each hand with its angle arrow and a line to the body
// it is attached to.
void DrawDetections(const std::vector<Detection>& dets, float min_score, cv::Mat* image);

}  // namespace gpos::detector
