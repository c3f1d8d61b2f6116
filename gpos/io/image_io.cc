// gpos/io/image_io.cc: PNG and text-line primitives with Status errors.
#include "gpos/io/image_io.h"

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "gpos/core/frame.h"

namespace gpos::io {

StatusOr<cv::Mat> ReadPng(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return NotFoundError(path + ": file not found");
  cv::Mat image;
  try {
    image = cv::imread(path, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    return DataLossError(path + ": cannot decode PNG (truncated or corrupt): " + e.what());
  }
  if (image.empty()) return DataLossError(path + ": cannot decode PNG (truncated or corrupt)");
  return image;
}

Status WritePng(const std::string& path, const cv::Mat& image, int compression_level) {
  const int depth = image.depth();
  const int channels = image.channels();
  if (image.empty()) return InvalidArgumentError(path + ": refusing to write an empty image");
  if ((depth != CV_8U && depth != CV_16U) || (channels != 1 && channels != 3)) {
    return InvalidArgumentError(path + ": PNG needs an 8/16-bit, 1/3-channel image, got " +
                                MatTypeName(image.type()));
  }
  bool ok = false;
  try {
    ok = cv::imwrite(path, image, {cv::IMWRITE_PNG_COMPRESSION, compression_level});
  } catch (const cv::Exception& e) {
    return UnavailableError(path + ": cannot write PNG: " + e.what());
  }
  if (!ok) return UnavailableError(path + ": cannot write PNG (disk full or no permission?)");
  return OkStatus();
}

StatusOr<std::vector<TextLine>> ReadTextLines(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError(path + ": cannot open file");
  std::vector<TextLine> lines;
  std::string text;
  int number = 0;
  while (std::getline(in, text)) {
    ++number;
    if (!text.empty() && text.back() == '\r') text.pop_back();
    lines.push_back({number, std::move(text)});
  }
  if (in.bad()) return DataLossError(path + ": read error");
  return lines;
}

}  // namespace gpos::io
