// gpos/io/frame_fingerprint.cc: strided FNV-1a over colour and depth.
#include "gpos/io/frame_fingerprint.h"

namespace gpos::io {
namespace {

constexpr uint64_t kFnvPrime = 0x100000001b3ULL;
constexpr int kStride = 97;  // prime: sampled columns drift across rows

inline uint64_t MixBytes(uint64_t h, const uint8_t* p, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    h ^= p[i];
    h *= kFnvPrime;
  }
  return h;
}

inline uint64_t MixU64(uint64_t h, uint64_t v) {
  for (int i = 0; i < 8; ++i) {
    h ^= (v >> (8 * i)) & 0xff;
    h *= kFnvPrime;
  }
  return h;
}

inline uint64_t Finalise(uint64_t z) {  // splitmix64
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

}  // namespace

uint64_t FingerprintImage(const cv::Mat& m, uint64_t h) {
  h = MixU64(h, static_cast<uint64_t>(m.rows));
  h = MixU64(h, static_cast<uint64_t>(m.cols));
  h = MixU64(h, static_cast<uint64_t>(m.type()));
  if (m.empty()) return h;
  const size_t px = m.elemSize();
  const int rows = m.rows, cols = m.cols;
  for (int y = 0; y < rows; ++y) {
    const uint8_t* row = m.ptr<uint8_t>(y);
    for (int x = (y * 31) % kStride; x < cols; x += kStride) h = MixBytes(h, row + x * px, px);
  }
  for (int k = 1; k < 8; k += 2) {
    const int y = rows * k / 8;
    h = MixBytes(h, m.ptr<uint8_t>(y), static_cast<size_t>(cols) * px);
  }
  return h;
}

uint64_t FrameFingerprint(const Frame& f) {
  uint64_t h = kFingerprintSeed;
  h = FingerprintImage(f.color, h);
  h = MixU64(h, 0x5eed);  // separates colour from depth
  h = FingerprintImage(f.depth, h);
  return Finalise(h);
}

}  // namespace gpos::io
