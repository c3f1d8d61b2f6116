// gpos/io/frame_fingerprint.h: a fast content fingerprint of a frame, for the camera health
// monitor's freeze check (SAFETY.md rule 11, gpos/workflow/camera_health.h): a camera driver that
// keeps delivering the same image with fresh ids and timestamps gives the same fingerprint, while a
// live sensor's noise makes every real frame differ.
//
// What it hashes: the image sizes and types, then a strided sample of the colour AND depth pixels,
// all bytes of each sampled pixel (3 colour, 2 depth): every 97th pixel of every row (1 % of the
// pixels, the start column shifting from row to row so the samples cover every column), plus 4 full
// rows (at 1/8, 3/8, 5/8 and 7/8 of the height). FNV-1a, 64-bit, over those bytes, then a
// splitmix64 finaliser. The frame id, timestamp and table state are NOT hashed (a frozen image with
// advancing ids must hash equal). Non-continuous Mats (ROIs) hash like their continuous copies.
// Cost: about 30 kB read at 640x480, some tens of microseconds (well under 1 ms).
//
// Guarantees: identical images always hash equal; images whose sensor noise differs (any two real
// frames) hash differently except with probability ~2^-64. Images that differ only in unsampled
// pixels hash EQUAL: this is a freeze detector, not an integrity check (use core/checksum.h).
//
//   uint64_t fp = io::FrameFingerprint(frame);
//   health.OnFrame({frame.id, frame.timestamp, depth_t, now, fp});
#pragma once

#include <cstdint>

#include "gpos/core/frame.h"

namespace gpos::io {

uint64_t FrameFingerprint(const Frame& f);

// The same for one image of any type (used for colour and depth; exposed for tests and tools).
// Mixes into `h` and returns the new state (start with kFingerprintSeed).
constexpr uint64_t kFingerprintSeed = 0xcbf29ce484222325ULL;  // FNV-1a offset basis
uint64_t FingerprintImage(const cv::Mat& m, uint64_t h);

}  // namespace gpos::io
