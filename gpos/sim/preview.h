// gpos/sim/preview.h: contact sheets of twin frames with the ground truth drawn on.
//
// Each tile: the colour frame with the truth (bed box yellow; patient red, technicians green;
// hand boxes in their owner's colour; angle arrow white; association line to the body centre;
// 21 landmarks with the skeleton; OK ring centre as a magenta cross), the depth beside it
// (colour-mapped, holes black), 3x zooms of the first two hands, and a caption.
#pragma once

#include <opencv2/core.hpp>
#include <string>

#include "gpos/sim/twin.h"

namespace gpos::sim {

// Draws the truth onto a BGR image of the frame's size.
void DrawTruth(cv::Mat& bgr, const FrameTruth& truth);
// Colour map of a CV_16UC1 depth image (mm) between near and far; 0 -> black.
cv::Mat ColorizeDepth(const cv::Mat& depth_mm, double near_mm = 800, double far_mm = 3500);
// One tile (960 x 480 for a 640 x 480 frame).
cv::Mat PreviewTile(const SimFrame& f);

struct PreviewOptions {
  uint64_t seed = 1;
  int count = 6;
  int columns = 2;
  DomainOptions domain;
  int threads = 2;
};
// Renders `count` frames with a spread of intents (technician OK, patient OK, two technicians,
// hard negatives; mixed light and gloves unless the domain pins them) into one sheet.
StatusOr<cv::Mat> RenderPreviewSheet(const PreviewOptions& o);

}  // namespace gpos::sim
