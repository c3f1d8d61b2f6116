// gpos/io/openni2_source.cc: OpenNi2Source, an OpenNI2 colour + depth camera.
#include "gpos/io/openni2_source.h"

#include <OpenNI.h>

#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "gpos/core/log.h"

namespace gpos::io {
namespace {

std::string ExtendedError() {
  std::string e = openni::OpenNI::getExtendedError();
  // OpenNI2's messages start with a tab and end with a newline.
  const size_t b = e.find_first_not_of(" \t\r\n");
  const size_t end = e.find_last_not_of(" \t\r\n");
  return b == std::string::npos ? "no details from OpenNI2" : e.substr(b, end - b + 1);
}

// openni::OpenNI::initialize() once per process (a function-local static: thread safe). Never shut
// down: sources may live until static teardown.
Status EnsureOpenNiInitialized() {
  static const Status status = [] {
    if (openni::OpenNI::initialize() != openni::STATUS_OK) {
      return UnavailableError("openni2: cannot initialise OpenNI2: " + ExtendedError());
    }
    return OkStatus();
  }();
  return status;
}

const char* PixelFormatName(openni::PixelFormat f) {
  switch (f) {
    case openni::PIXEL_FORMAT_DEPTH_1_MM: return "DEPTH_1_MM";
    case openni::PIXEL_FORMAT_DEPTH_100_UM: return "DEPTH_100_UM";
    case openni::PIXEL_FORMAT_SHIFT_9_2: return "SHIFT_9_2";
    case openni::PIXEL_FORMAT_SHIFT_9_3: return "SHIFT_9_3";
    case openni::PIXEL_FORMAT_RGB888: return "RGB888";
    case openni::PIXEL_FORMAT_YUV422: return "YUV422";
    case openni::PIXEL_FORMAT_GRAY8: return "GRAY8";
    case openni::PIXEL_FORMAT_GRAY16: return "GRAY16";
    case openni::PIXEL_FORMAT_JPEG: return "JPEG";
    case openni::PIXEL_FORMAT_YUYV: return "YUYV";
  }
  return "unknown";
}

// "640x480@30 RGB888"
std::string ModeName(const openni::VideoMode& m) {
  return std::to_string(m.getResolutionX()) + "x" + std::to_string(m.getResolutionY()) + "@" +
         std::to_string(m.getFps()) + " " + PixelFormatName(m.getPixelFormat());
}

// The mode of `format` closest to w x h @ fps: same size first, then the nearest rate; else the
// nearest size (by pixel count). nullopt when the sensor has no mode of that format; *all lists the
// modes it does have.
std::optional<openni::VideoMode> PickMode(const openni::SensorInfo& sensor, openni::PixelFormat format, int w, int h,
                                          int fps, std::string* all) {
  const openni::Array<openni::VideoMode>& modes = sensor.getSupportedVideoModes();
  std::optional<openni::VideoMode> best;
  double best_cost = 0;
  for (int i = 0; i < modes.getSize(); ++i) {
    const openni::VideoMode& m = modes[i];
    *all += (all->empty() ? "" : ", ") + ModeName(m);
    if (m.getPixelFormat() != format) continue;
    const double size_cost = std::abs(static_cast<double>(m.getResolutionX()) * m.getResolutionY() -
                                      static_cast<double>(w) * h) +
                             (m.getResolutionX() == w && m.getResolutionY() == h ? 0.0 : 1.0);
    const double cost = size_cost * 1000.0 + std::abs(m.getFps() - fps);
    if (!best || cost < best_cost) {
      best = m;
      best_cost = cost;
    }
  }
  return best;
}

}  // namespace

// The OpenNI2 objects; destroyed in reverse order (streams stop before the device closes).
struct OpenNi2Source::Device {
  openni::Device device;
  openni::VideoStream color, depth;
  std::string uri;
  bool synced = false;      // device-side depth/colour frame sync is on
  bool registered = false;  // depth registered to colour

  ~Device() {
    color.stop();
    depth.stop();
    color.destroy();
    depth.destroy();
    device.close();
  }
};

Status OpenNi2Options::Validate() const {
  if (width <= 0 || height <= 0 || fps <= 0) {
    return InvalidArgumentError("openni2: colour mode must be positive, got " + std::to_string(width) + "x" +
                                std::to_string(height) + "@" + std::to_string(fps));
  }
  if (frame_timeout_ms <= 0) {
    return InvalidArgumentError("openni2: frame_timeout_ms must be positive, got " + std::to_string(frame_timeout_ms));
  }
  return OkStatus();
}

StatusOr<std::unique_ptr<OpenNi2Source>> OpenNi2Source::Open(const std::string& uri, const OpenNi2Options& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  GPOS_RETURN_IF_ERROR(EnsureOpenNiInitialized());
  openni::Array<openni::DeviceInfo> listed;
  openni::OpenNI::enumerateDevices(&listed);
  std::string listed_uris;
  bool uri_listed = false;
  for (int i = 0; i < listed.getSize(); ++i) {
    listed_uris += std::string(i ? ", " : "") + listed[i].getUri();
    uri_listed = uri_listed || uri == listed[i].getUri();
  }
  if (uri.empty() && listed.getSize() == 0) {
    return NotFoundError("openni2: no RGB-D device found (OpenNI2 lists 0 devices; is the camera plugged in and the "
                         "udev rule installed?)");
  }

  auto src = std::unique_ptr<OpenNi2Source>(new OpenNi2Source());
  src->options_ = options;
  src->dev_ = std::make_unique<Device>();
  Device& d = *src->dev_;
  if (d.device.open(uri.empty() ? openni::ANY_DEVICE : uri.c_str()) != openni::STATUS_OK) {
    const std::string what = uri.empty() ? "the first device" : "device '" + uri + "'";
    const std::string devices = listed.getSize() == 0 ? "OpenNI2 lists 0 devices; is the camera plugged in and the "
                                                        "udev rule installed?"
                                                      : "OpenNI2 lists " + listed_uris;
    const std::string why = ExtendedError();
    const bool absent = listed.getSize() == 0 || (!uri.empty() && !uri_listed);
    return Status(absent ? StatusCode::kNotFound : StatusCode::kUnavailable,
                  "openni2: cannot open " + what + ": " + why + " (" + devices + ")");
  }
  const openni::DeviceInfo& info = d.device.getDeviceInfo();
  d.uri = info.getUri();
  const std::string name = "openni2:" + d.uri;

  // Colour first: its mode decides the frame size, depth follows it.
  struct Want {
    openni::SensorType sensor;
    openni::PixelFormat format;
    const char* what;
    openni::VideoStream* stream;
  };
  const Want wants[] = {{openni::SENSOR_COLOR, openni::PIXEL_FORMAT_RGB888, "colour", &d.color},
                        {openni::SENSOR_DEPTH, openni::PIXEL_FORMAT_DEPTH_1_MM, "depth", &d.depth}};
  int w = options.width, h = options.height;
  std::string modes_used;
  for (const Want& want : wants) {
    const openni::SensorInfo* sensor = d.device.getSensorInfo(want.sensor);
    if (sensor == nullptr) return FailedPreconditionError(name + ": the device has no " + want.what + " sensor");
    std::string all;
    const std::optional<openni::VideoMode> mode = PickMode(*sensor, want.format, w, h, options.fps, &all);
    if (!mode) {
      return FailedPreconditionError(name + ": the " + want.what + " sensor has no " +
                                     PixelFormatName(want.format) + " mode (it has " + all + ")");
    }
    if (want.stream->create(d.device, want.sensor) != openni::STATUS_OK) {
      return UnavailableError(name + ": cannot create the " + want.what + " stream: " + ExtendedError());
    }
    if (want.stream->setVideoMode(*mode) != openni::STATUS_OK) {
      return UnavailableError(name + ": cannot set the " + want.what + " mode " + ModeName(*mode) + ": " +
                              ExtendedError());
    }
    if (want.stream->isPropertySupported(openni::STREAM_PROPERTY_MIRRORING)) {
      want.stream->setMirroringEnabled(false);
    }
    if (want.sensor == openni::SENSOR_COLOR) {
      w = mode->getResolutionX();
      h = mode->getResolutionY();
    }
    modes_used += std::string(modes_used.empty() ? "" : " + ") + want.what + " " + ModeName(*mode);
  }

  if (d.device.isImageRegistrationModeSupported(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR)) {
    d.registered = d.device.setImageRegistrationMode(openni::IMAGE_REGISTRATION_DEPTH_TO_COLOR) == openni::STATUS_OK;
  }
  if (!d.registered) Log()->warn("{}: depth cannot be registered to colour; depth pixels will not line up", name);
  d.synced = d.device.setDepthColorSyncEnabled(true) == openni::STATUS_OK;
  if (!d.synced) Log()->warn("{}: no depth/colour frame sync; pairing the newest frames", name);

  for (const Want& want : wants) {
    if (want.stream->start() != openni::STATUS_OK) {
      return UnavailableError(name + ": cannot start the " + want.what + " stream: " + ExtendedError());
    }
  }

  // Intrinsics from the colour stream's fields of view (radians).
  const double hfov = d.color.getHorizontalFieldOfView();
  const double vfov = d.color.getVerticalFieldOfView();
  if (!(hfov > 0 && hfov < M_PI)) {
    return FailedPreconditionError(name + ": the colour stream reports no usable horizontal field of view (" +
                                   std::to_string(hfov) + " rad)");
  }
  PinholeCamera cam = PinholeCamera::FromFov(w, h, hfov * 180.0 / M_PI);
  if (vfov > 0 && vfov < M_PI) cam.fy = 0.5 * h / std::tan(0.5 * vfov);
  src->camera_ = cam;

  src->description_ = name + " (" + info.getVendor() + " " + info.getName() + ", " + modes_used +
                      (d.registered ? ", depth registered to colour" : ", depth not registered") + ")";
  return src;
}

OpenNi2Source::~OpenNi2Source() = default;

StatusOr<std::optional<Frame>> OpenNi2Source::Next() {
  Device& d = *dev_;
  const std::string name = "openni2:" + d.uri;
  using Clock = std::chrono::steady_clock;
  const Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(options_.frame_timeout_ms);
  openni::VideoStream* streams[] = {&d.color, &d.depth};
  openni::VideoFrameRef frames[2];  // colour, depth
  // Until both have arrived (with matching frame indices when the device syncs them); a frame that
  // has fallen behind is replaced by the next of its stream.
  while (true) {
    if (frames[0].isValid() && frames[1].isValid()) {
      const int ci = frames[0].getFrameIndex(), di = frames[1].getFrameIndex();
      if (!d.synced || ci == di) break;
      frames[ci < di ? 0 : 1].release();
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    int ready = -1;
    const openni::Status rc =
        left <= 0 ? openni::STATUS_TIME_OUT
                  : openni::OpenNI::waitForAnyStream(streams, 2, &ready, static_cast<int>(left));
    if (rc == openni::STATUS_TIME_OUT) {
      const bool c = frames[0].isValid(), z = frames[1].isValid();
      const std::string got = !c && !z ? "neither colour nor depth arrived"
                              : !c     ? "no colour frame arrived"
                              : !z     ? "no depth frame arrived"
                                       : "colour and depth frame indices never matched";
      return DeadlineExceededError(name + ": no colour + depth frame pair within " +
                                   std::to_string(options_.frame_timeout_ms) + " ms (" + got +
                                   "; camera unplugged, or USB bandwidth exhausted?)");
    }
    if (rc != openni::STATUS_OK || ready < 0 || ready > 1) {
      return UnavailableError(name + ": waiting for a frame failed: " + ExtendedError());
    }
    if (streams[ready]->readFrame(&frames[ready]) != openni::STATUS_OK) {
      return UnavailableError(name + ": cannot read a " + (ready == 0 ? "colour" : "depth") + " frame: " +
                              ExtendedError());
    }
  }

  const openni::VideoFrameRef& c = frames[0];
  const openni::VideoFrameRef& z = frames[1];
  const std::string which = "frame " + std::to_string(next_id_) + " of " + name;
  if (c.getVideoMode().getPixelFormat() != openni::PIXEL_FORMAT_RGB888 || c.getWidth() != camera_.width_px ||
      c.getHeight() != camera_.height_px || c.getData() == nullptr ||
      c.getDataSize() < c.getStrideInBytes() * c.getHeight()) {
    return DataLossError(which + ": colour is " + std::to_string(c.getWidth()) + "x" + std::to_string(c.getHeight()) +
                         " " + PixelFormatName(c.getVideoMode().getPixelFormat()) + ", expected " +
                         std::to_string(camera_.width_px) + "x" + std::to_string(camera_.height_px) + " RGB888");
  }
  if (z.getVideoMode().getPixelFormat() != openni::PIXEL_FORMAT_DEPTH_1_MM || z.getWidth() <= 0 ||
      z.getHeight() <= 0 || z.getData() == nullptr || z.getDataSize() < z.getStrideInBytes() * z.getHeight()) {
    return DataLossError(which + ": depth is " + std::to_string(z.getWidth()) + "x" + std::to_string(z.getHeight()) +
                         " " + PixelFormatName(z.getVideoMode().getPixelFormat()) + ", expected DEPTH_1_MM");
  }

  Frame f;
  f.id = next_id_;
  try {
    const cv::Mat rgb(c.getHeight(), c.getWidth(), CV_8UC3, const_cast<void*>(c.getData()), c.getStrideInBytes());
    cv::cvtColor(rgb, f.color, cv::COLOR_RGB2BGR);
    const cv::Mat mm(z.getHeight(), z.getWidth(), CV_16UC1, const_cast<void*>(z.getData()), z.getStrideInBytes());
    if (mm.size() == f.color.size()) {
      f.depth = mm.clone();
    } else {
      cv::resize(mm, f.depth, f.color.size(), 0, 0, cv::INTER_NEAREST);
    }
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kDataLoss).WithContext(which);
  }
  Timestamp t = SteadyClock().Now();
  if (last_t_ && t <= *last_t_) t.us = last_t_->us + 1;
  f.timestamp = t;
  last_t_ = t;
  ++next_id_;
  return std::optional<Frame>(std::move(f));
}

}  // namespace gpos::io
