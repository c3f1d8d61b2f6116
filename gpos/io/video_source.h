// gpos/io/video_source.h: RGB-only frame sources through OpenCV's VideoCapture: a live V4L2 camera
// ("v4l2:") or a video file ("video:"), for trials without a depth camera and for tests.
//
//   "v4l2:/dev/video0", "v4l2:0"          a V4L2 device, by path or index (opened with cv::CAP_V4L2)
//   "v4l2:0?width=640&height=480&fps=30"  asks for a capture mode; the driver may pick the nearest,
//                                         camera() has the size actually delivered
//   "video:/data/trial.avi"               any video file OpenCV can read (MJPG .avi, .mp4, ...)
//   "...?hfov=70"                         (both schemes) the assumed horizontal field of view, degrees
//
// No depth: has_depth() is false and every Frame.depth is empty. The intrinsics are assumed, not
// calibrated: PinholeCamera::FromFov(w, h, hfov) with hfov 60° unless ?hfov= says otherwise, and
// description() says so ("v4l2:/dev/video0 (640x480, no depth, intrinsics assumed (hfov 60°))").
// T_scanner_from_camera() is nullopt. Ids are 0, 1, 2, ...; timestamps strictly increase:
//   - files: the frame's position in the file (CAP_PROP_POS_MSEC); where that does not advance, the
//     previous timestamp plus one frame period (1 / CAP_PROP_FPS, 30 fps when the file has none);
//   - cameras: the steady clock when the frame was grabbed (comparable with SteadyClock::Now()).
// Grey or BGRA frames are converted to BGR; every frame must have the first frame's size.
//
//   GPOS_ASSIGN_OR_RETURN(auto src, io::OpenFrameSource("video:/data/trial.avi?hfov=70"));
//   io::VideoOptions hd;
//   hd.width = 1280;
//   hd.height = 720;
//   GPOS_ASSIGN_OR_RETURN(auto cam, io::VideoSource::OpenCamera("/dev/video0", hd));
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "gpos/io/frame_source.h"

namespace cv {
class VideoCapture;
}

namespace gpos::io {

struct VideoOptions {
  int width = 0, height = 0;  // requested capture size (cameras only); 0 = the driver's choice
  double fps = 0;             // requested frame rate (cameras only); 0 = the driver's choice
  double hfov_deg = 60.0;     // assumed horizontal field of view, degrees, in (0, 180)

  Status Validate() const;
};

class VideoSource : public FrameSource {
 public:
  // A V4L2 camera, "/dev/videoN" or "N". Reads the first frame, so a camera that opens but does not
  // stream fails here. Errors: no such device (kNotFound), no permission, busy or not a capture device.
  static StatusOr<std::unique_ptr<VideoSource>> OpenCamera(const std::string& device, const VideoOptions& options);
  // A video file; width, height and fps must be 0. Errors: file not found (kNotFound), not a video
  // OpenCV can read or no decodable first frame (kDataLoss).
  static StatusOr<std::unique_ptr<VideoSource>> OpenFile(const std::string& path, const VideoOptions& options);
  // The spec after "v4l2:" (options width, height, fps, hfov) and "video:" (option hfov).
  static StatusOr<std::unique_ptr<VideoSource>> OpenV4l2Spec(const std::string& rest);
  static StatusOr<std::unique_ptr<VideoSource>> OpenVideoSpec(const std::string& rest);

  ~VideoSource() override;

  // A frame that does not decode, or has another size than the first, is kDataLoss naming its index;
  // a file that ends before its frame count is kDataLoss too. A camera that stops is kUnavailable.
  StatusOr<std::optional<Frame>> Next() override;
  const PinholeCamera& camera() const override { return camera_; }
  std::optional<Isometry3d> T_scanner_from_camera() const override { return std::nullopt; }
  std::string description() const override;
  bool has_depth() const override { return false; }
  // Files only, from the container (CAP_PROP_FRAME_COUNT), when it says.
  std::optional<int64_t> frame_count() const override { return frame_count_; }

 private:
  VideoSource() = default;
  // Grabs and decodes one frame into *color, with its timestamp; false at the end of a file.
  StatusOr<bool> Grab(cv::Mat* color, Timestamp* t);
  Status Start(const VideoOptions& options);  // after cap_ is open: reads frame 0, sets camera_

  std::unique_ptr<cv::VideoCapture> cap_;
  bool is_file_ = false;
  std::string spec_;  // "v4l2:/dev/video0" or "video:/data/trial.avi", for messages
  double hfov_deg_ = 60.0;
  PinholeCamera camera_;
  std::optional<int64_t> frame_count_;
  double period_s_ = 1.0 / 30;  // files: the timestamp step where the file's position does not advance
  std::optional<Frame> pending_;  // frame 0, read by Open
  FrameId next_id_ = 0;
  std::optional<Timestamp> last_t_;
  bool ended_ = false;
};

}  // namespace gpos::io
