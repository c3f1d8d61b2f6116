// gpos/pipeline/depth_reading.h: a robust depth reading at the centre of the "O" (ARCHITECTURE.md
// step 7, SAFETY.md rule 8), and the median depth of the hand itself (rule 7: height above the
// surface; a photo or a hand lying flat has height ~0).
//
// The ring centre pixel looks THROUGH the thumb-index ring onto the coil / body surface below. The
// disc read around it may also catch finger pixels (10-60 mm nearer to the camera), holes (0),
// flying pixels at the finger's edge and speckle outliers. ReadDepthAt:
//   1. takes the valid (non-zero) pixels whose centres lie in a disc of radius_px around px
//      (pixel convention: origin at the top-left pixel corner, pixel (i, j) has its centre at
//      (i + 0.5, j + 0.5)); disc pixels outside the image count as invalid;
//   2. splits the readings into a near and a far group (exact 1D 2-means on the sorted values) and
//      calls them two layers when the groups' medians are more than layer_gap_mm apart and few
//      readings (< 15 %) lie in the middle half between the medians (so one wide, noisy layer is
//      not cut in two, while a few flying pixels bridging the layers do not hide them). For two
//      layers: the FAR layer (the surface seen through the ring) is kept when it holds at least
//      min_far_layer_fraction of the valid pixels; a far group of at most max_speckle_fraction is
//      speckle and is dropped (the near group is kept); anything in between is ambiguous and the
//      reading is invalid. This repeats on the kept group (at most 8 rounds);
//   3. rejects outliers in the kept group: |d - median| > mad_k * max(1.4826 * MAD, mad_floor_mm);
//   4. depth_mm = mean of the inliers, spread_mm = their standard deviation (robust, as the
//      outliers are gone), n_used = their count.
// Valid when valid_fraction >= min_valid_fraction, n_used >= min_pixels, spread_mm <=
// max_spread_mm and min_depth_mm <= depth_mm <= max_depth_mm.
//
// Inputs:  depth_mm: CV_16UC1, millimetres along the optical axis (z), 0 = no reading, registered
//          to the colour image; px: image pixels (x right, y down, corner convention).
// Outputs: DepthReading, millimetres along the optical axis; an invalid reading carries a reason.
// Failure modes are values, never exceptions: an empty or wrongly typed image, a non-finite or
// out-of-image px, too few valid pixels, ambiguous layers, a wide spread, an implausible depth all
// give valid = false with a reason ("too few valid pixels (3 of 49)", "spread 24.1 mm > 12 mm").
// Invalid options (DepthReadingOptions::Validate) also give valid = false, reason = the message.
//
//   DepthReadingOptions o;
//   o.radius_px = RingDepthRadiusPx(ring_radius_px);           // 0.35 x ring radius, in [2, 12]
//   DepthReading d = ReadDepthAt(frame.depth, ring_px, o);
//   if (!d.valid) return Refuse("depth: " + d.reason);
//   std::optional<double> hand_mm = MedianDepthAt(frame.depth, {kp[kIndexTip], kp[kMiddleMcp]}, 2);
//   double hand_height_mm = hand_mm ? d.depth_mm - *hand_mm : 0.0;  // camera z; ~0 for a photo
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"

namespace gpos::pipeline {

struct DepthReadingOptions {
  double radius_px = 4.0;      // disc radius around the ring centre, px; in [1, 32]
  double mad_k = 3.0;          // inlier window: mad_k robust sigmas around the median
  double mad_floor_mm = 3.0;   // lower bound of the robust sigma (quantised depth has MAD 0)
  double layer_gap_mm = 15.0;  // two groups further apart than this are separate layers
  double min_far_layer_fraction = 0.25;  // far layer kept when it holds >= this of valid px
  double max_speckle_fraction = 0.10;    // a separate far group this small is speckle
  double min_valid_fraction = 0.3;       // valid px / disc px
  int min_pixels = 5;                    // inliers needed
  double max_spread_mm = 12.0;           // std of the inliers
  double min_depth_mm = 300.0;           // plausible range of the result
  double max_depth_mm = 6000.0;
  // When set: readings nearer than this (mm) are the hand itself (its own depth + a margin, from
  // MedianDepthAt on the ring keypoints) and are left out before everything above, neither valid
  // nor holes (n_excluded); valid_fraction is then over the disc pixels that are not the hand.
  std::optional<double> exclude_nearer_than_mm;
  // Ranges and orderings; the message names the field and its value.
  Status Validate() const;
};

struct DepthReading {
  bool valid = false;
  double depth_mm = 0;            // along the optical axis; meaningful only when valid
  double spread_mm = 0;           // standard deviation of the inliers
  double valid_fraction = 0;      // valid px / disc px, in [0, 1]
  int n_used = 0;                 // inliers the depth was computed from
  int n_disc = 0;                 // pixels in the disc (inside the image or not)
  int n_valid = 0;                // non-zero pixels in the disc (the hand's excluded)
  int n_excluded = 0;             // readings left out as the hand (exclude_nearer_than_mm)
  bool far_layer_chosen = false;  // two layers were seen and the far (surface) one was kept
  std::string reason;             // "" when valid, else why not
};

// The disc radius for a ring of the given radius in px: clamp(0.35 * ring_radius_px, 2, 12).
double RingDepthRadiusPx(double ring_radius_px);

// The robust reading described above. Never throws.
DepthReading ReadDepthAt(const cv::Mat& depth_mm, const Vec2d& px, const DepthReadingOptions& o);

// Median of the valid depth pixels whose centres lie within radius_px + sqrt(1/2) of each point
// (radius 0: the pixel that contains the point; points outside the image are skipped), mm. nullopt
// for an empty or non-CV_16UC1 image, radius_px < 0, or fewer than min_valid_pixels valid pixels in
// all. Meant for the hand's own depth (fingertips, knuckles), so that the caller can measure the
// hand's height above the surface.
std::optional<double> MedianDepthAt(const cv::Mat& depth_mm, const std::vector<Vec2d>& pts_px,
                                    int radius_px, int min_valid_pixels = 3);

}  // namespace gpos::pipeline
