// gpos/data/image_size.h: an image's width and height without decoding it.
//
// Readers whose labels are normalised to the image size (HaGRID) need every image's size. Decoding
// a FullHD JPEG to learn it costs ~10 ms; this reads only the header: PNG IHDR, or the JPEG SOFn
// marker. Other formats (and JPEGs without a usable SOF) fall back to cv::imread.
// The size is the STORED raster size, EXIF orientation ignored, as PIL's Image.open().size (which
// HaGRID's own loaders use) reports it.
//
//   GPOS_ASSIGN_OR_RETURN(cv::Size size, ReadImageSize("hagrid/ok/0a1b.jpg"));   // 1920 x 1080
//   ImageSizeFn fixed = [](const std::string&) -> StatusOr<cv::Size> { return cv::Size(640, 480); };
#pragma once

#include <functional>
#include <opencv2/core.hpp>
#include <string>

#include "gpos/core/status.h"

namespace gpos::data {

// Errors: kNotFound when the file cannot be opened; kInvalidArgument when it is not a readable image.
StatusOr<cv::Size> ReadImageSize(const std::string& path);

// Injectable size lookup (tests pass a table instead of writing images).
using ImageSizeFn = std::function<StatusOr<cv::Size>(const std::string& path)>;

}  // namespace gpos::data
