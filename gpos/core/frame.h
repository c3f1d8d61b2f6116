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

}  // namespace gpos
