// gpos/io/image_io.h: the few file primitives every io reader and writer shares: PNG read/write
// that return Status instead of throwing or returning an empty cv::Mat, and line-oriented text
// reading for .jsonl / .txt index files.
//
//   GPOS_ASSIGN_OR_RETURN(cv::Mat depth, io::ReadPng("/rec/depth/000003.png"));
//   GPOS_RETURN_IF_ERROR(io::WritePng("/rec.partial/color/000000.png", frame.color));
//
// Every error message starts with the full path of the file.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "gpos/core/status.h"

namespace gpos::io {

// Loads a PNG exactly as stored (cv::IMREAD_UNCHANGED: 8/16 bit, 1/3/4 channels).
// NotFound when the file is missing; DataLoss "<path>: cannot decode PNG (truncated or corrupt)"
// when it exists but does not decode.
StatusOr<cv::Mat> ReadPng(const std::string& path);

// Writes a lossless PNG (8-bit or 16-bit, 1 or 3 channels). compression_level 0..9 trades speed
// for size; 1 keeps up with 30 Hz VGA recording on one core.
Status WritePng(const std::string& path, const cv::Mat& image, int compression_level = 1);

// One line of a text file, with its 1-based line number (after dropping '\r').
struct TextLine {
  int number = 0;
  std::string text;
};
// Reads every line of a text file. A final line without '\n' counts; the empty string after the
// last '\n' does not. NotFound when the file cannot be opened.
StatusOr<std::vector<TextLine>> ReadTextLines(const std::string& path);

}  // namespace gpos::io
