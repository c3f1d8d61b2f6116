// gpos/sim/sensor.h: camera models that turn the renderer's ideal buffers (render.h) into what a
// real RGB-D camera delivers: noisy, vignetted, blurred, demosaiced, gamma-encoded 8-bit colour,
// and millimetre depth with holes, flying pixels, z^2 noise and quantisation.
//
// Colour pipeline (SimulateColorSensor), per pixel, in this order:
//   1. signal  = exposure * gain * radiance        (radiance: linear, CV_32FC3, B G R; 1.0 = white)
//   2. vignetting: signal *= 1 - vignetting * (r / r_corner)^2, r from the image centre
//   3. Gaussian blur (blur_sigma_px) then linear motion blur (motion_blur_px long, at
//      motion_blur_angle_deg, 0 = along +x, 90 = along +y, the image's y down)
//   4. noise: signal += N(0, sigma^2), sigma^2 = shot_noise^2 * gain * signal + (read_noise * gain)^2
//      (shot noise: Poisson-like in the photo-electrons, so at a fixed output level it grows with
//      the analog gain; read noise is amplified by the gain)
//   5. white balance: per-channel gains, in R, G, B order
//   6. Bayer (when `bayer`): the RGGB mosaic (R at pixel (0, 0)) is sampled at 16 bits and
//      demosaiced by cv::cvtColor (bilinear COLOR_BayerBG2BGR, or COLOR_BayerBG2BGR_EA when
//      demosaic_edge_aware), which leaves colour fringes at edges as cheap sensors do; noise (4)
//      is then drawn per photosite only
//   7. clip to [0, 1], gamma encode (x^(1/gamma), or the sRGB curve when srgb_curve), round to 8 bits
//   8. optional JPEG round trip (jpeg_quality 1..100)
// Output: CV_8UC3, B G R. With no noise, no vignetting, no blur, no Bayer, unit gains and no JPEG
// the output is exactly round(255 * clip(exposure * radiance)^(1/gamma)).
//
// Depth pipeline (SimulateDepthSensor), per pixel with a rendered depth z > 0 (metres):
//   - edge pixels (an 8-neighbour differs by more than edge_jump_m, or sees nothing): with
//     probability edge_hole_prob a hole, with flying_pixel_prob a flying pixel at a uniform mix of
//     the pixel's and that neighbour's depth; otherwise kept
//   - structured-light shadow: the projector sits on the +x side, so a pixel with a nearer surface
//     (by more than edge_jump_m) within baseline_shadow_px to its right is a hole
//   - grazing: a hole where |n . view| < grazing_cos (RenderResult::view_cos)
//   - dropout: a hole with probability dropout_scale * Material::depth_dropout (black, shiny)
//   - noise: z += N(0, sigma), sigma = noise_sigma_at_1m_mm * z^2 (z in metres, sigma in mm)
//   - quantisation to multiples of quantization_mm (whole millimetres at least), then out of
//     [min_range_m, max_range_m] -> 0
// Output: CV_16UC1 millimetres, 0 = no reading.
//
// Both take the caller's Rng and draw in row-major order, so the same seed gives the same bytes.
//
//   Rng rng(7);
//   RenderResult r = Render(scene, render_options);
//   cv::Mat bgr8 = SimulateColorSensor(r.radiance, ColorSensorOptions{}, rng);
//   cv::Mat depth_mm = SimulateDepthSensor(r, DepthSensorOptions{}, rng);
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "gpos/core/status.h"
#include "gpos/sim/render.h"
#include "gpos/sim/rng.h"

namespace gpos::sim {

struct ColorSensorOptions {
  double exposure = 1.0;     // relative exposure time x aperture (scales the signal)
  double gain = 1.0;         // analog gain: scales the signal, and noise grows with it (dark rooms)
  double shot_noise = 0.01;  // shot-noise std at signal 1.0 and gain 1 (fraction of full scale)
  double read_noise = 0.002; // read-noise std at gain 1 (fraction of full scale)
  Eigen::Vector3d white_balance{1, 1, 1};  // per-channel gains, R G B order
  double gamma = 2.2;        // encode with x^(1/gamma) ...
  bool srgb_curve = false;   // ... or with the sRGB transfer curve when set
  double vignetting = 0.15;  // relative fall-off in the image corners (0 = none)
  double blur_sigma_px = 0.0;         // Gaussian defocus, pixels (0 = none)
  double motion_blur_px = 0.0;        // length of the linear motion-blur kernel, pixels (0 = none)
  double motion_blur_angle_deg = 0.0; // its direction in the image, degrees
  bool bayer = true;         // RGGB mosaic + OpenCV demosaicing
  bool demosaic_edge_aware = false;  // OpenCV's edge-aware demosaicing (fewer zipper artefacts)
  int jpeg_quality = 0;      // 0 = none, else 1..100 JPEG encode/decode round trip

  Status Validate() const;
};

// Linear B G R radiance (CV_32FC3) -> 8-bit B G R image (CV_8UC3). Returns an empty Mat when the
// input is empty or not CV_32FC3, or the options are invalid (see Validate).
cv::Mat SimulateColorSensor(const cv::Mat& radiance_linear_bgr, const ColorSensorOptions& options,
                            Rng& rng);

struct DepthSensorOptions {
  double noise_sigma_at_1m_mm = 1.5;  // sigma = k * z^2: 1.5 mm at 1 m, 6 mm at 2 m
  double quantization_mm = 1.0;       // depth step (values below 1 mean whole millimetres)
  double min_range_m = 0.3, max_range_m = 6.0;  // readings outside -> 0
  double edge_jump_m = 0.04;          // depth discontinuity that makes holes / flying pixels
  double edge_hole_prob = 0.7;        // fraction of edge pixels that become holes
  double flying_pixel_prob = 0.2;     // fraction of edge pixels that become flying pixels
  double dropout_scale = 1.0;         // x Material::depth_dropout = hole probability
  double grazing_cos = 0.15;          // holes where |n . view| is below this
  int baseline_shadow_px = 3;         // structured-light shadow width beside foreground edges

  Status Validate() const;
};

// Rendered buffers -> CV_16UC1 depth in millimetres (0 = no reading). Needs render.depth_m
// (CV_32FC1); uses render.dropout and render.view_cos when present with the same size (else no
// dropout / grazing holes; view_cos is recomputed from render.normal and render.camera when only
// those are present). Returns an empty Mat when depth_m is missing or options are invalid.
cv::Mat SimulateDepthSensor(const RenderResult& render, const DepthSensorOptions& options, Rng& rng);

}  // namespace gpos::sim
