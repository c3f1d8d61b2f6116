// gpos/pipeline/draw.h: a pipeline result drawn on its frame, the same way everywhere (`gpos run
// --out`, `gpos eval benchmark --draw`, the demo): detections (detector/draw.h: technician hands
// red, patient hands orange with a "patient" mark, bodies blue, the bed white, angle arrows and
// association lines), for each technician hand its track id, landmarks (skeleton, green), OK score,
// ring centre (yellow; the depth disc) and target in scanner mm or the reason there is none, and a
// status line (frame, hands, best score, total ms).
//
//   cv::Mat img = frame.color.clone();
//   pipeline::DrawFrameResult(result, &img);
#pragma once

#include <opencv2/core.hpp>

#include "gpos/pipeline/pipeline.h"

namespace gpos::pipeline {

void DrawFrameResult(const FrameResult& r, cv::Mat* image, double ok_threshold = 0.5);

}  // namespace gpos::pipeline
