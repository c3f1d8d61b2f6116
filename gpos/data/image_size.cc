// gpos/data/image_size.cc: PNG / JPEG header parsing with a cv::imread fallback.
#include "gpos/data/image_size.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <fstream>
#include <optional>
#include <opencv2/imgcodecs.hpp>

namespace gpos::data {
namespace {

uint32_t Be32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}

// PNG: 8-byte signature, then the IHDR chunk (length, "IHDR", width, height big-endian).
std::optional<cv::Size> PngSize(std::ifstream& in) {
  std::array<unsigned char, 24> h{};
  in.seekg(0);
  if (!in.read(reinterpret_cast<char*>(h.data()), h.size())) return std::nullopt;
  static const unsigned char kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (!std::equal(kSig, kSig + 8, h.begin())) return std::nullopt;
  if (h[12] != 'I' || h[13] != 'H' || h[14] != 'D' || h[15] != 'R') return std::nullopt;
  uint32_t w = Be32(&h[16]), ht = Be32(&h[20]);
  if (w == 0 || ht == 0 || w > (1u << 30) || ht > (1u << 30)) return std::nullopt;
  return cv::Size(static_cast<int>(w), static_cast<int>(ht));
}

// JPEG: walk the marker segments up to the first start-of-frame (SOF0..SOF15 except DHT C4,
// JPG C8 and DAC CC), whose payload is precision(1) height(2) width(2).
std::optional<cv::Size> JpegSize(std::ifstream& in) {
  in.seekg(0);
  int b0 = in.get(), b1 = in.get();
  if (b0 != 0xFF || b1 != 0xD8) return std::nullopt;
  for (int guard = 0; guard < 4096 && in; ++guard) {
    int c = in.get();
    if (c != 0xFF) return std::nullopt;  // markers must follow each other
    int m;
    do {
      m = in.get();
    } while (m == 0xFF);  // fill bytes
    if (m == EOF) return std::nullopt;
    if (m == 0xD8 || m == 0x01 || (m >= 0xD0 && m <= 0xD7)) continue;  // no payload
    if (m == 0xD9 || m == 0xDA) return std::nullopt;  // end of image / start of scan before SOF
    int l0 = in.get(), l1 = in.get();
    if (l0 == EOF || l1 == EOF) return std::nullopt;
    int len = (l0 << 8) | l1;
    if (len < 2) return std::nullopt;
    bool sof = m >= 0xC0 && m <= 0xCF && m != 0xC4 && m != 0xC8 && m != 0xCC;
    if (sof) {
      unsigned char p[5];
      if (len < 7 || !in.read(reinterpret_cast<char*>(p), 5)) return std::nullopt;
      int h = (p[1] << 8) | p[2], w = (p[3] << 8) | p[4];
      if (w == 0 || h == 0) return std::nullopt;  // height in a DNL marker: let OpenCV decode
      return cv::Size(w, h);
    }
    in.seekg(len - 2, std::ios::cur);
  }
  return std::nullopt;
}

}  // namespace

StatusOr<cv::Size> ReadImageSize(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError(path + ": cannot open image");
  if (std::optional<cv::Size> s = PngSize(in)) return *s;
  in.clear();
  if (std::optional<cv::Size> s = JpegSize(in)) return *s;
  in.close();
  try {
    cv::Mat m = cv::imread(path, cv::IMREAD_UNCHANGED | cv::IMREAD_IGNORE_ORIENTATION);
    if (m.empty()) return InvalidArgumentError(path + ": not a readable image");
    return m.size();
  } catch (const std::exception&) {
    return StatusFromCurrentException(StatusCode::kInvalidArgument).WithContext(path);
  }
}

}  // namespace gpos::data
