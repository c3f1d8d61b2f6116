// gpos/io/video_source.cc: VideoSource, V4L2 cameras and video files through cv::VideoCapture.
#include "gpos/io/video_source.h"

#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <opencv2/videoio/registry.hpp>
#include <sstream>

#include "gpos/core/log.h"

namespace gpos::io {
namespace fs = std::filesystem;
namespace {

// "60", "62.5"
std::string FormatNumber(double x) {
  std::ostringstream os;
  os << x;
  return os.str();
}

// Query options -> VideoOptions: sizes and rates must be whole, non-negative numbers.
StatusOr<VideoOptions> OptionsFromQuery(const SourceQuery& q) {
  VideoOptions o;
  GPOS_ASSIGN_OR_RETURN(const double width, q.Number("width", 0));
  GPOS_ASSIGN_OR_RETURN(const double height, q.Number("height", 0));
  GPOS_ASSIGN_OR_RETURN(o.fps, q.Number("fps", 0));
  GPOS_ASSIGN_OR_RETURN(o.hfov_deg, q.Number("hfov", o.hfov_deg));
  auto check_pixels = [&q](const char* key, double v) {
    if (v == std::floor(v) && v >= 0 && v <= 1e5) return OkStatus();
    return InvalidArgumentError(std::string("option ") + key + "=" + q.options.at(key) +
                                " must be a whole number of pixels");
  };
  GPOS_RETURN_IF_ERROR(check_pixels("width", width));
  GPOS_RETURN_IF_ERROR(check_pixels("height", height));
  o.width = static_cast<int>(width);
  o.height = static_cast<int>(height);
  return o;
}

}  // namespace

Status VideoOptions::Validate() const {
  if (width < 0 || height < 0 || width > 16384 || height > 16384) {
    return InvalidArgumentError("width and height must be in [0, 16384] pixels (0 = the driver's choice), got " +
                                std::to_string(width) + "x" + std::to_string(height));
  }
  if (!(fps >= 0 && fps <= 1000)) {
    return InvalidArgumentError("fps must be in [0, 1000] (0 = the driver's choice), got " + FormatNumber(fps));
  }
  if (!(hfov_deg > 0 && hfov_deg < 180)) {
    return InvalidArgumentError("hfov must be in (0, 180) degrees, got " + FormatNumber(hfov_deg));
  }
  return OkStatus();
}

StatusOr<std::unique_ptr<VideoSource>> VideoSource::OpenV4l2Spec(const std::string& rest) {
  auto q = ParseSourceQuery(rest, {"width", "height", "fps", "hfov"});
  if (!q.ok()) return q.status().WithContext("v4l2");
  auto options = OptionsFromQuery(*q);
  if (!options.ok()) return options.status().WithContext("v4l2:" + rest);
  return OpenCamera(q->target, *options);
}

StatusOr<std::unique_ptr<VideoSource>> VideoSource::OpenVideoSpec(const std::string& rest) {
  auto q = ParseSourceQuery(rest, {"hfov"});
  if (!q.ok()) return q.status().WithContext("video");
  auto options = OptionsFromQuery(*q);
  if (!options.ok()) return options.status().WithContext("video:" + rest);
  return OpenFile(q->target, *options);
}

StatusOr<std::unique_ptr<VideoSource>> VideoSource::OpenCamera(const std::string& device,
                                                               const VideoOptions& options) {
  {
    Status s = options.Validate();
    if (!s.ok()) return s.WithContext("v4l2:" + device);
  }
  if (device.empty()) return InvalidArgumentError("v4l2: needs a device, /dev/videoN or N (e.g. v4l2:/dev/video0)");
  const bool is_index = std::all_of(device.begin(), device.end(), [](char c) { return std::isdigit(static_cast<unsigned char>(c)); });
  const std::string path = is_index ? "/dev/video" + device : device;
  const std::string spec = "v4l2:" + path;
  std::error_code ec;
  if (!fs::exists(path, ec)) {
    return NotFoundError(spec + ": no such device (is the camera plugged in? `v4l2-ctl --list-devices` lists them)");
  }
  if (!fs::is_character_file(path, ec)) return InvalidArgumentError(spec + ": not a device file (expected /dev/videoN)");
  if (::access(path.c_str(), R_OK | W_OK) != 0) {
    return Status(StatusCode::kPermissionDenied,
                  spec + ": permission denied (add the user to the 'video' group, then log in again)");
  }
  if (!cv::videoio_registry::hasBackend(cv::CAP_V4L2)) {
    return UnimplementedError(spec + ": this OpenCV build has no V4L2 capture backend");
  }

  auto src = std::unique_ptr<VideoSource>(new VideoSource());
  src->spec_ = spec;
  src->cap_ = std::make_unique<cv::VideoCapture>();
  try {
    if (!src->cap_->open(path, cv::CAP_V4L2)) {
      return UnavailableError(spec + ": cannot open (not a video capture device, or in use by another program?)");
    }
    if (options.width > 0) src->cap_->set(cv::CAP_PROP_FRAME_WIDTH, options.width);
    if (options.height > 0) src->cap_->set(cv::CAP_PROP_FRAME_HEIGHT, options.height);
    if (options.fps > 0) src->cap_->set(cv::CAP_PROP_FPS, options.fps);
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kUnavailable).WithContext(spec);
  }
  GPOS_RETURN_IF_ERROR(src->Start(options));
  if ((options.width > 0 && options.width != src->camera_.width_px) ||
      (options.height > 0 && options.height != src->camera_.height_px)) {
    Log()->warn("{}: asked for {}x{}, the camera delivers {}x{}", spec, options.width, options.height,
                src->camera_.width_px, src->camera_.height_px);
  }
  return src;
}

StatusOr<std::unique_ptr<VideoSource>> VideoSource::OpenFile(const std::string& path, const VideoOptions& options) {
  const std::string spec = "video:" + path;
  {
    Status s = options.Validate();
    if (!s.ok()) return s.WithContext(spec);
  }
  if (options.width != 0 || options.height != 0 || options.fps != 0) {
    return InvalidArgumentError(spec + ": width, height and fps apply to cameras only");
  }
  if (path.empty()) return InvalidArgumentError("video: needs a file (e.g. video:/data/trial.avi)");
  std::error_code ec;
  if (!fs::exists(path, ec)) return NotFoundError(spec + ": file not found");
  if (fs::is_directory(path, ec)) return InvalidArgumentError(spec + ": is a folder, not a video file");

  auto src = std::unique_ptr<VideoSource>(new VideoSource());
  src->spec_ = spec;
  src->is_file_ = true;
  src->cap_ = std::make_unique<cv::VideoCapture>();
  try {
    // FFmpeg reads nearly every format; the other backends CAP_ANY would try next only add noise.
    const int api = cv::videoio_registry::hasBackend(cv::CAP_FFMPEG) ? cv::CAP_FFMPEG : cv::CAP_ANY;
    if (!src->cap_->open(path, api)) {
      return DataLossError(spec + ": cannot be read as a video (not a video file, or a codec OpenCV cannot decode)");
    }
    const double n = src->cap_->get(cv::CAP_PROP_FRAME_COUNT);
    if (std::isfinite(n) && n >= 1) src->frame_count_ = std::llround(n);
    const double fps = src->cap_->get(cv::CAP_PROP_FPS);
    if (std::isfinite(fps) && fps > 0 && fps <= 1000) src->period_s_ = 1.0 / fps;
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kDataLoss).WithContext(spec);
  }
  GPOS_RETURN_IF_ERROR(src->Start(options));
  return src;
}

VideoSource::~VideoSource() = default;

Status VideoSource::Start(const VideoOptions& options) {
  hfov_deg_ = options.hfov_deg;
  cv::Mat color;
  Timestamp t;
  GPOS_ASSIGN_OR_RETURN(const bool got, Grab(&color, &t));
  if (!got) return DataLossError(spec_ + ": has no frames (empty, or not a video OpenCV can decode)");
  camera_ = PinholeCamera::FromFov(color.cols, color.rows, hfov_deg_);
  if (is_file_) {
    Frame f;
    f.id = next_id_++;
    f.timestamp = t;
    f.color = std::move(color);
    pending_ = std::move(f);
  }
  // A camera's first frame only proves that it streams; Next() delivers fresh ones.
  return OkStatus();
}

StatusOr<bool> VideoSource::Grab(cv::Mat* color, Timestamp* t) {
  const FrameId index = next_id_;
  const std::string which = spec_ + ": frame " + std::to_string(index);
  try {
    if (!cap_->grab()) {
      if (!is_file_) {
        return UnavailableError(which + ": no frame from the camera (unplugged, in use by another program, or an "
                                "unsupported mode?)");
      }
      if (frame_count_ && index < *frame_count_) {
        return DataLossError(which + " cannot be read, the file says it has " + std::to_string(*frame_count_) +
                             " frames (truncated or corrupt?)");
      }
      return false;
    }
    const Timestamp grabbed_at = SteadyClock().Now();
    cv::Mat raw;
    if (!cap_->retrieve(raw) || raw.empty()) return DataLossError(which + " failed to decode");
    if (raw.depth() != CV_8U) {
      return DataLossError(which + ": expected 8-bit colour, got " + MatTypeName(raw.type()));
    }
    switch (raw.channels()) {
      case 1: cv::cvtColor(raw, *color, cv::COLOR_GRAY2BGR); break;
      case 3: *color = raw.clone(); break;  // the capture reuses its buffer
      case 4: cv::cvtColor(raw, *color, cv::COLOR_BGRA2BGR); break;
      default: return DataLossError(which + ": expected 8-bit colour, got " + MatTypeName(raw.type()));
    }
    if (index > 0 && (color->cols != camera_.width_px || color->rows != camera_.height_px)) {
      return DataLossError(which + " is " + std::to_string(color->cols) + "x" + std::to_string(color->rows) +
                           " but frame 0 was " + std::to_string(camera_.width_px) + "x" +
                           std::to_string(camera_.height_px));
    }
    if (is_file_) {
      // The frame's position in the file; where it does not advance, one frame period on.
      const double ms = cap_->get(cv::CAP_PROP_POS_MSEC);
      *t = Timestamp::FromMillis(std::isfinite(ms) && ms >= 0 ? ms : 0.0);
      if (last_t_ && *t <= *last_t_) *t = Timestamp{last_t_->us + Timestamp::FromSeconds(period_s_).us};
    } else {
      *t = grabbed_at;
      if (last_t_ && *t <= *last_t_) *t = Timestamp{last_t_->us + 1};
    }
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kDataLoss).WithContext(which);
  }
  last_t_ = *t;
  return true;
}

StatusOr<std::optional<Frame>> VideoSource::Next() {
  if (pending_) {
    std::optional<Frame> f = std::move(pending_);
    pending_.reset();
    return f;
  }
  if (ended_) return std::optional<Frame>();
  Frame f;
  GPOS_ASSIGN_OR_RETURN(const bool got, Grab(&f.color, &f.timestamp));
  if (!got) {
    ended_ = true;
    return std::optional<Frame>();
  }
  f.id = next_id_++;
  return std::optional<Frame>(std::move(f));
}

std::string VideoSource::description() const {
  std::string s = spec_ + " (";
  if (frame_count_) s += std::to_string(*frame_count_) + " frames, ";
  return s + std::to_string(camera_.width_px) + "x" + std::to_string(camera_.height_px) +
         ", no depth, intrinsics assumed (hfov " + FormatNumber(hfov_deg_) + "°))";
}

}  // namespace gpos::io
