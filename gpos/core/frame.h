// gpos/core/frame.h: one RGB-D frame as every component sees it.
//
//   color: CV_8UC3, BGR (OpenCV order), width x height of the camera.
//   depth: CV_16UC1, millimetres along the optical axis (z), 0 = no reading; empty when the
//          source has no depth (an RGB-only camera), see has_depth().
//   timestamp: monotonic capture time; id: increasing per source.
#pragma once

#include <opencv2/core.hpp>
#include <optional>

#include "gpos/core/hand.h"
#include "gpos/core/time.h"

namespace gpos {

struct Frame {
  FrameId id = 0;
  Timestamp timestamp;
  cv::Mat color;  // CV_8UC3 BGR
  cv::Mat depth;  // CV_16UC1 mm, 0 = none; may be empty
  std::optional<TableState> table;  // as reported by the table at capture time, when known

  bool has_depth() const { return !depth.empty(); }
};

// Checks the image types and sizes of a frame: colour CV_8UC3, depth CV_16UC1 of the same size.
// `what` names the frame in the message ("frame 12 of /data/rec").
Status ValidateFrame(const Frame& f, const std::string& what);

// "CV_16UC1", "CV_8UC3", ...
std::string MatTypeName(int type);

// The hand crop aligned upright (ARCHITECTURE.md, stage 3): the 2x3 affine that maps frame pixels to
// crop pixels. The crop is crop_size_px square, centred on the box centre, its side covering
// crop_scale * max(box w, h) frame pixels, and rotated by -angle_deg (core/hand.h convention) so the
// wrist -> middle MCP direction points up. Used by the twin's crops, training and the runtime alike:
//   p_crop = s * R(-angle) * (p - c) + crop/2,  s = crop / (crop_scale * max(w, h)).
cv::Matx23d AlignedCropAffine(const Box2d& box, double angle_deg, int crop_size_px, double crop_scale);

// cv::warpAffine for an affine A written in the project's pixel convention (origin at the top-left
// pixel CORNER, pixel i spans [i, i+1)). OpenCV puts pixel i's centre at coordinate i, so A is
// shifted by A_lin * (0.5, 0.5) - (0.5, 0.5) first; without that the image content would sit up to
// half a source pixel away from keypoints mapped by A.
void WarpAffineCorner(const cv::Mat& src, cv::Mat& dst, const cv::Matx23d& A, cv::Size size, int interpolation,
                      int border_mode = cv::BORDER_CONSTANT, const cv::Scalar& border_value = cv::Scalar());

}  // namespace gpos
