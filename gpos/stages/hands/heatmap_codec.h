// gpos/stages/hands/heatmap_codec.h: the 2D hand landmark heatmap layout, shared by training
// (Encode: target generation) and the runtime (Decode: keypoints from the network output). One
// object owns the crop size, the heatmap size and the sigma, as MMPose's codecs do
// (mmpose/codecs/msra_heatmap.py), so the two sides cannot drift apart. Torch-free: this is on the
// runtime path.
//
// Layout: the network sees an aligned S x S px crop (default 96) and outputs kNumHandKeypoints
// (21, core/hand.h order) heatmaps of H x H cells (default 48), row-major (channel, y, x):
//
//   heat[k * H * H + y * H + x]        k = 0 wrist ... 20 little tip;  stride = S / H px per cell
//
// Pixel convention (the same as data/samples.h): crop px with the origin at the top-left corner
// of the top-left pixel, so pixel i covers [i, i + 1) and its centre is at i + 0.5. Heatmap cell j
// covers crop px [j * stride, (j + 1) * stride) and stands for its centre:
//
//   x_px = (u + 0.5) * stride      u = x_px / stride - 0.5      (u: continuous cell index)
//
// The mapping is exact both ways: no half-pixel bias, for any stride (a point on a cell centre
// decodes to that centre; the crop's centre S/2 is the heatmap's centre (H - 1) / 2).
//
// Encode: an unnormalised Gaussian exp(-d^2 / (2 sigma^2)) over the whole map (peak 1 when the
// keypoint sits on a cell centre), d in cells. A keypoint with weight 0 or outside
// [0, S) x [0, S) gets an all-zero map and target weight 0; otherwise its target weight is its
// input weight (a dataset's fractional visibility is kept, as MMPose does).
//
// Decode, per channel: the argmax cell, its value as the confidence, then DARK sub-pixel
// refinement (Zhang et al., "Distribution-Aware Coordinate Representation", CVPR 2020;
// MMPose refine_keypoints_dark): Gaussian-smooth the map (sigma blur_sigma_cells), take the log,
// and step to the stationary point of its second-order Taylor expansion at the argmax,
// offset = -Hessian^-1 * gradient (central differences on the 3 x 3 neighbourhood). When the
// Hessian is not negative definite (a flat or saddle-shaped peak) it falls back to the classic
// quarter-cell offset towards the higher neighbour on each axis. Offsets are clamped to one cell.
// Near the map border the smoothing window leaves the map. Outside values then come from the
// peak itself: a quadratic fitted to the log of the samples within 3 cells of the argmax by
// weighted least squares (Gaussian window times h^2, Guo 2011), capped at the peak (replicated
// border samples if that fit is degenerate). The log of a Gaussian is exactly quadratic, so a
// clean Gaussian decodes exactly even with its peak in the first or last cell, where MMPose's
// zero padding pulls it inwards (median 0.5 px, up to 3 px at stride 2, within 6 px of the
// border). Away from the border this is plain DARK. Measured on a Gaussian of sigma 2.5 cells,
// peak 0.7, plus white noise of 2 % of the peak: median 0.07 px, p95 0.14 px, p99.9 0.27 px more
// than 6 px inside the crop; noise hurts more near the border (half the peak is missing): median
// 0.13 px, p95 0.66 px within 1-6 px of it. A map whose maximum is <= 0 decodes to its argmax
// cell centre with that confidence and no refinement.
//
//   GPOS_ASSIGN_OR_RETURN(HeatmapCodec codec, HeatmapCodec::Create(HeatmapCodecOptions{}));
//   GPOS_ASSIGN_OR_RETURN(HeatmapTargets t, codec.Encode(kp_px, weights));   // training
//   GPOS_ASSIGN_OR_RETURN(DecodedHand d, codec.Decode(out.data(), out.size()));  // runtime
//   GPOS_ASSIGN_OR_RETURN(HandKeypoints2d frame_px, MapPointsToFrame(d.points_px, A));
#pragma once

#include <array>
#include <cstddef>
#include <opencv2/core.hpp>
#include <vector>

#include "gpos/core/hand.h"
#include "gpos/core/status.h"

namespace gpos::hands {

// Per-keypoint weights: 0 = ignore, otherwise in (0, 1] (the same type as data::KeypointWeights).
using HandKeypointWeights = std::array<double, kNumHandKeypoints>;

struct HeatmapCodecOptions {
  int input_size_px = 96;    // S: the aligned crop is S x S px
  int heatmap_size = 48;     // H: heatmaps are H x H cells; S must be a multiple of H
  double sigma_cells = 1.5;  // target Gaussian sigma, heatmap cells
  double blur_sigma_cells =
      1.5;  // DARK smoothing sigma, cells (kernel radius ceil(3 sigma)); 0 = none
  // Checks sizes (positive, H >= 4, S % H == 0) and sigmas; messages name the field.
  Status Validate() const;
  int stride_px() const { return heatmap_size > 0 ? input_size_px / heatmap_size : 0; }
};

// Training targets for one hand.
struct HeatmapTargets {
  std::vector<float> heatmaps;  // kNumHandKeypoints x H x H, row-major (k, y, x), values in [0, 1]
  std::array<float, kNumHandKeypoints> target_weight{};  // 0 where the map is all zero
};

// Decoded keypoints of one hand.
struct DecodedHand {
  HandKeypoints2d points_px{};                        // crop px (convention above)
  std::array<float, kNumHandKeypoints> confidence{};  // the peak value of each raw map
};

class HeatmapCodec {
 public:
  // Validates the options.
  static StatusOr<HeatmapCodec> Create(const HeatmapCodecOptions& options);
  const HeatmapCodecOptions& options() const { return options_; }
  // Floats in one hand's heatmaps: kNumHandKeypoints * H * H.
  size_t heatmaps_size() const;

  // keypoints_px: crop px; weights: 0 = ignore, else in (0, 1]. Error (kInvalidArgument) for a
  // weight outside [0, 1] or a non-finite keypoint with weight > 0, naming the keypoint.
  StatusOr<HeatmapTargets> Encode(const HandKeypoints2d& keypoints_px,
                                  const HandKeypointWeights& weights) const;
  // heat: one hand's network output, num_floats must equal heatmaps_size().
  StatusOr<DecodedHand> Decode(const float* heat, size_t num_floats) const;
  // heat: num_hands hands back to back (N x 21 x H x H), num_floats must be N * heatmaps_size().
  StatusOr<std::vector<DecodedHand>> DecodeBatch(const float* heat, size_t num_floats,
                                                 int num_hands) const;

 private:
  explicit HeatmapCodec(const HeatmapCodecOptions& options);
  HeatmapCodecOptions options_;
  std::vector<double> blur_kernel_;  // 1D, normalised, 2 r + 1 taps; empty when no smoothing
};

// Decodes a single H x H map (the per-channel step of Decode), returning the refined position in
// continuous cell units u, v (cell j's centre at j) and the peak value. Exposed for tests.
struct MapPeak {
  double u = 0, v = 0;
  float value = 0;
};
MapPeak DecodeSingleMap(const float* map, int size, const std::vector<double>& blur_kernel);
// The normalised 1D Gaussian kernel DecodeSingleMap uses: radius ceil(3 sigma); empty for sigma 0.
std::vector<double> DarkBlurKernel(double sigma_cells);

// Maps crop px back to frame px: inverts crop_from_frame (the 2x3 alignment affine, frame px ->
// crop px, both in the top-left-corner convention) and applies it to every point. Error when the
// affine is singular or non-finite.
StatusOr<HandKeypoints2d> MapPointsToFrame(const HandKeypoints2d& points_crop_px,
                                           const cv::Matx23d& crop_from_frame);

}  // namespace gpos::hands
