// gpos/train/hand_augment.h: augmentations of aligned hand crops for the 2D landmark model
// (paper, "Augmented 2D Landmark Detection" and the landmark training paragraph). OpenCV/Eigen
// only, no torch. Each augmentation is switched on its own for the paper's ablation:
//
//   (b) rotation  after alignment: angle ~ U(-5, +5) deg about the crop centre (the paper's
//                 residual rotation), optional scale and shift jitter (0 by default). Image with
//                 replicated border, keypoints, box and mask move by the same 2x3 affine.
//   (c) gloves    with probability p: a glove colour (random HSV, or one of a few realistic ones)
//                 over the hand pixels, keeping their shading. The hand comes from the crop's mask,
//                 or, for real data without one, from SegmentHandGrabCut with the hand box as the
//                 prompt. The paper prompts SAM; GrabCut is our documented stand-in (no model to
//                 ship, deterministic, fine for one hand on a small crop).
//   (a) low-res / low-light, the paper's equation, with I in [0, 1] (we work in [0, 255]):
//                   I_lr = K_up^s( min(1, K_down^s(b * I)) + n )
//                 brightness b ~ U(0.75, 1.25); scale s uniform in {1, 2, 4, 8} (K_down INTER_AREA
//                 to round(size / s), K_up INTER_LINEAR back to the crop size; s = 1 is the
//                 identity); the clip to white happens at the low resolution, then Gaussian noise
//                 n (sigma ~ U(0, 8) grey levels, per pixel and channel) is added at the low
//                 resolution (so it is up-sampled with the image, as in the equation), and the
//                 result is rounded and saturated to 8 bits. Keypoints do not change.
//
// Order (AugmentHandCrop): geometry first (so the mask and the GrabCut prompt are in the final
// frame), then gloves (colour before the degradation, as a real glove would be filmed), then
// low-res / low-light (the camera).
//
// No horizontal flip, on purpose: mirroring a crop turns a left hand into a right one (the
// thumb changes side), so a flipped sample would carry the wrong handedness and teach the model
// that both look alike. The detector's augmentations may flip (boxes do not care); these do not.
//
// Conventions: crop px with the origin at the top-left pixel corner (pixel i has its centre at
// i + 0.5), x right, y down, as data/samples.h; angles clockwise positive in the image (the hand
// angle of core/hand.h increases by the rotation angle). Returned affines map crop px before
// the augmentation to crop px after it, in that convention, so they compose with
// HandSample::crop_affine: A_total = A_aug * A_crop.
// The functions never write into the caller's pixel buffers: results are new cv::Mats, so a crop
// whose image shares its buffer with a cached dataset image leaves the cache intact.
// Randomness comes only from the std::mt19937_64 passed in: the same seed gives the same bytes.
// Each augmentation draws from its own sub-stream seeded from that generator, so switching one
// off does not change the random draws of the others (clean ablations).
//
//   HandCrop crop{aligned_bgr, keypoints_px, weights, mask, box_px};
//   std::mt19937_64 rng(seed);
//   GPOS_ASSIGN_OR_RETURN(HandAugmentRecord r, AugmentHandCrop(crop, HandAugmentOptions{}, rng));
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/hand.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/data/samples.h"

namespace gpos::train {

// How a detector's crop differs from the crop of the true box and angle, in the form of the
// rotation augmentation: p_det = c + shift + scale * R(angle) (p_true - c), c the crop centre,
// shift in crop sides. Measured per detected hand by EvaluateDetector (detector_metrics.h,
// `gpos eval detector --crop-errors FILE`) and replayed by HandAugmentOptions::crop_errors, so the
// hand models train on crops placed as the runtime's detector places them (angle errors with
// their heavy tail, box offsets and sizes) instead of a uniform guess.
struct CropGeometryError {
  double angle_deg = 0;  // clockwise positive, as the rotation augmentation
  double scale = 1;      // > 1: the detector's crop shows the hand larger (its box is smaller)
  double shift_x = 0, shift_y = 0;  // crop sides
  double iou = 0;        // of the detection with the true box (information only)
};
// The JSON-lines form, one error per line: {"angle_deg": a, "scale": s, "shift": [x, y], "iou": i}.
Json CropGeometryErrorToJson(const CropGeometryError& e);
StatusOr<CropGeometryError> CropGeometryErrorFromJson(const Json& j);
// Reads a file written by WriteCropGeometryErrors; errors name the file and line. Empty files and
// values out of range (|angle| > 180, scale outside [0.2, 5], |shift| > 1) are refused.
StatusOr<std::vector<CropGeometryError>> LoadCropGeometryErrors(const std::string& path);
Status WriteCropGeometryErrors(const std::string& path, const std::vector<CropGeometryError>& errors);
// The error of a crop from (box, angle) against the crop of the true (box, angle), crop_scale as
// AlignedCropAffine. Independent of the crop's pixel size.
CropGeometryError MeasureCropGeometryError(const Box2d& true_box, double true_angle_deg, const Box2d& box,
                                           double angle_deg, double crop_scale);

// One aligned hand crop with its labels.
struct HandCrop {
  cv::Mat image;                   // CV_8UC3 BGR, the aligned crop (any size, square in practice)
  HandKeypoints2d keypoints_px{};  // crop px
  data::KeypointWeights keypoint_weight{};  // 0 = unlabelled
  cv::Mat mask;                 // CV_8UC1, image size, nonzero = hand; empty when unknown
  std::optional<Box2d> box_px;  // hand box, crop px: the GrabCut prompt; nullopt when unknown
};

struct HandAugmentOptions {
  // (a) Low resolution and low light.
  bool low_res_low_light = true;
  double low_res_low_light_prob = 1.0;  // share of crops degraded (the paper: every image)
  double brightness_min = 0.75;         // b ~ U(brightness_min, brightness_max)
  double brightness_max = 1.25;
  std::vector<int> scales = {1, 2, 4, 8};  // s, drawn uniformly from this set; each in [1, 64]
  double noise_sigma_max = 8.0;            // noise sigma ~ U(0, noise_sigma_max), grey levels

  // (b) Rotation after alignment (with optional scale and shift jitter).
  bool rotation = true;
  double rotation_min_deg = -5.0;  // angle ~ U(rotation_min_deg, rotation_max_deg), clockwise +
  double rotation_max_deg = 5.0;   // widen to cover the detector's angle errors
  double scale_jitter = 0.0;       // zoom ~ U(1 - scale_jitter, 1 + scale_jitter), in [0, 0.5]
  double shift_jitter_frac = 0.0;  // shift ~ U(-f, f) * crop size per axis, in [0, 0.5]
  // Measured detector crop errors (see CropGeometryError). When not empty, each rotated crop also
  // gets one of them, drawn uniformly: angle and shift add to the uniform draws above, scales
  // multiply. Empty: the uniform draws alone.
  std::vector<CropGeometryError> crop_errors;

  // (c) Gloves.
  bool gloves = true;
  double glove_prob = 0.3;               // share of crops gloved
  double glove_fixed_colour_prob = 0.5;  // one of RealisticGloveColours(), else a random colour
  double glove_saturation_min = 0.3;     // random colour: hue ~ U(0, 360), saturation and value
  double glove_saturation_max = 0.9;     // uniform in these ranges (HSV, 0..1)
  double glove_value_min = 0.3;
  double glove_value_max = 1.0;
  bool glove_grabcut_without_mask = true;  // segment with GrabCut when the crop has no mask
  // Without box_px the GrabCut prompt is the labelled keypoints' box, grown by this fraction of
  // its longer side on every side (fingers have a width; keypoints lie on their axes).
  double glove_keypoint_box_margin_frac = 0.15;

  // Checks every range; the message names the option, its value and the allowed range.
  Status Validate() const;
};

// Parameters of one low-res / low-light draw.
struct LowResLowLightParams {
  double brightness = 1.0;   // b
  int scale = 1;             // s
  double noise_sigma = 0.0;  // grey levels
};

// What AugmentHandCrop did (for logs, previews and tests).
struct HandAugmentRecord {
  bool rotated = false;
  double angle_deg = 0, scale = 1;
  Vec2d shift_px = Vec2d::Zero();
  cv::Matx23d affine = cv::Matx23d(1, 0, 0, 0, 1, 0);  // crop px before -> after (identity if none)
  bool gloved = false;
  cv::Vec3b glove_bgr{0, 0, 0};
  bool glove_mask_from_grabcut = false;
  std::string glove_skipped;  // why a drawn glove was not applied ("" when applied or not drawn)
  bool degraded = false;
  LowResLowLightParams low_res_low_light;
};

// Applies the options in the documented order. Errors (kInvalidArgument): invalid options, an
// image that is not a non-empty CV_8UC3, a mask that is not CV_8UC1 of the image size.
StatusOr<HandAugmentRecord> AugmentHandCrop(HandCrop& crop, const HandAugmentOptions& options,
                                            std::mt19937_64& rng);

// (a) The paper's equation with explicit parameters; rng draws only the noise (none when
// noise_sigma is 0). Brightness 1, scale 1 and noise 0 leave the image bit-identical.
Status ApplyLowResLowLight(cv::Mat& bgr, const LowResLowLightParams& params, std::mt19937_64& rng);

// (b) The affine that rotates by angle_deg (clockwise +) and zooms by scale about the centre of a
// crop of this size, then shifts by shift_px. Crop px convention above.
cv::Matx23d CropRotationAffine(cv::Size size, double angle_deg, double scale,
                               const Vec2d& shift_px);
// Warps the crop by A (crop px -> crop px): image bilinear with replicated border, mask nearest
// with 0 outside, keypoints exactly, box to the hull of its mapped corners. Weights unchanged
// (points pushed out of the crop are dropped by the heatmap codec, which zeroes their weight).
Status WarpHandCrop(HandCrop& crop, const cv::Matx23d& A);

// (c) Colours the mask pixels with glove_bgr, keeping shading: out = glove * L / mean(L), L the
// luminance of the original pixel, mean over the mask; pixels outside the mask are untouched.
Status ApplyGloveColour(cv::Mat& bgr, const cv::Mat& mask, const cv::Vec3b& glove_bgr);
// White, blue and purple nitrile, black, green (BGR).
const std::vector<cv::Vec3b>& RealisticGloveColours();
// A glove colour as options say (fixed or random HSV).
cv::Vec3b SampleGloveColour(const HandAugmentOptions& options, std::mt19937_64& rng);
// The hand inside box_px (crop px) by GrabCut initialised with that box (definite background
// outside it); 255 = hand, 0 elsewhere, CV_8UC1. The box is clipped to the image and kept one
// pixel inside its border so that GrabCut has background samples. Deterministic (OpenCV's
// thread RNG is seeded for the call and restored). Errors: not CV_8UC3, a box under 4 x 4 px
// after clipping, GrabCut failures.
StatusOr<cv::Mat> SegmentHandGrabCut(const cv::Mat& bgr, const Box2d& box_px, int iterations = 5);

}  // namespace gpos::train
