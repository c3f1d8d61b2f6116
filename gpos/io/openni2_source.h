// gpos/io/openni2_source.h: a live OpenNI2 RGB-D camera as a FrameSource, scheme "openni2"
// (Debian's libopenni2: PrimeSense Carmine, ASUS Xtion; other cameras with their vendor's OpenNI2
// driver in /usr/lib/x86_64-linux-gnu/OpenNI2/Drivers).
//
//   "openni2:"      the first device OpenNI2 lists
//   "openni2:URI"   the device with this URI, as OpenNI2 lists it (e.g. "1d27/0601@1/5")
//
// Mapping to gpos frames:
//   - colour: the RGB888 mode closest to OpenNi2Options (640x480 @ 30 fps), converted to BGR;
//   - depth: PIXEL_FORMAT_DEPTH_1_MM (CV_16UC1 mm, 0 = no reading), registered to the colour image
//     (IMAGE_REGISTRATION_DEPTH_TO_COLOR) when the device supports it, resized (nearest) to the colour
//     size when its mode differs; a device without registration says "depth not registered" in
//     description();
//   - colour and depth frames are paired by the device's frame sync (setDepthColorSyncEnabled), by
//     frame index when the sync is on, else the newest of each;
//   - intrinsics from the colour stream's fields of view: fx = w / 2 / tan(hfov / 2),
//     fy = h / 2 / tan(vfov / 2), principal point at the image centre, no distortion;
//   - T_scanner_from_camera() nullopt (from calibration); ids 0, 1, 2, ...; timestamps from the
//     steady clock when the pair is complete (comparable with SteadyClock::Now()), strictly increasing;
//   - mirroring off; the stream never ends: Next() waits up to frame_timeout_ms for a pair, then
//     returns kDeadlineExceeded.
// With no camera, Open is kNotFound: "openni2: no RGB-D device found (OpenNI2 lists 0 devices; is the
// camera plugged in and the udev rule installed?)". OpenNI2 is initialised once per process.
//
//   GPOS_ASSIGN_OR_RETURN(auto src, io::OpenFrameSource("openni2:"));
//   GPOS_ASSIGN_OR_RETURN(auto cam, io::OpenNi2Source::Open("1d27/0601@1/5", io::OpenNi2Options()));
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "gpos/io/frame_source.h"

namespace gpos::io {

struct OpenNi2Options {
  int width = 640, height = 480, fps = 30;  // wanted colour mode; the closest supported one is used
  int frame_timeout_ms = 2000;              // Next() waits this long for a colour + depth pair

  Status Validate() const;
};

class OpenNi2Source : public FrameSource {
 public:
  // uri empty: any device.
  static StatusOr<std::unique_ptr<OpenNi2Source>> Open(const std::string& uri, const OpenNi2Options& options);
  ~OpenNi2Source() override;

  // Never std::nullopt (a live stream). kDeadlineExceeded when no pair comes in time, kUnavailable
  // when OpenNI2 reports an error, kDataLoss for a frame of an unexpected format or size.
  StatusOr<std::optional<Frame>> Next() override;
  const PinholeCamera& camera() const override { return camera_; }
  std::optional<Isometry3d> T_scanner_from_camera() const override { return std::nullopt; }
  std::string description() const override { return description_; }
  bool has_depth() const override { return true; }

 private:
  struct Device;  // the OpenNI2 objects, kept out of this header
  OpenNi2Source() = default;

  std::unique_ptr<Device> dev_;
  OpenNi2Options options_;
  PinholeCamera camera_;
  std::string description_;
  FrameId next_id_ = 0;
  std::optional<Timestamp> last_t_;
};

}  // namespace gpos::io
