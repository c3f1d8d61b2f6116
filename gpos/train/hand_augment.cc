// gpos/train/hand_augment.cc: see the header.
#include "gpos/train/hand_augment.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "gpos/core/frame.h"

namespace gpos::train {
namespace {

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

Status OptionError(const std::string& msg) {
  return InvalidArgumentError("HandAugmentOptions." + msg);
}

// "name (value) must be in [lo, hi]" unless lo <= v <= hi (NaN fails).
Status CheckRange(const char* name, double v, double lo, double hi) {
  if (v >= lo && v <= hi) return OkStatus();
  return OptionError(std::string(name) + " (" + Num(v) + ") must be in [" + Num(lo) + ", " +
                     Num(hi) + "]");
}

Status CheckOrdered(const char* lo_name, double lo, const char* hi_name, double hi) {
  if (lo <= hi) return OkStatus();
  return OptionError(std::string(lo_name) + " (" + Num(lo) + ") must be <= " + hi_name + " (" +
                     Num(hi) + ")");
}

// Fixed seed of OpenCV's thread RNG during GrabCut (its GMM initialisation runs k-means on it).
constexpr uint64_t kGrabCutSeed = 0x9E3779B97F4A7C15ull;

// The labelled keypoints' box grown by margin_frac of its longer side, clipped to the image.
std::optional<Box2d> KeypointPromptBox(const HandCrop& crop, double margin_frac) {
  std::vector<Vec2d> pts;
  for (int k = 0; k < kNumHandKeypoints; ++k)
    if (crop.keypoint_weight[k] > 0) pts.push_back(crop.keypoints_px[k]);
  if (pts.size() < 2) return std::nullopt;
  Box2d b = BoundingBox(pts);
  const double m = margin_frac * std::max(b.width(), b.height());
  b = Box2d{std::max(0.0, b.x0 - m), std::max(0.0, b.y0 - m),
            std::min<double>(crop.image.cols, b.x1 + m),
            std::min<double>(crop.image.rows, b.y1 + m)};
  if (!(b.width() > 0) || !(b.height() > 0)) return std::nullopt;
  return b;
}

}  // namespace

Json CropGeometryErrorToJson(const CropGeometryError& e) {
  return Json{{"angle_deg", e.angle_deg}, {"scale", e.scale}, {"shift", {e.shift_x, e.shift_y}}, {"iou", e.iou}};
}

StatusOr<CropGeometryError> CropGeometryErrorFromJson(const Json& j) {
  if (!j.is_object() || !j.contains("angle_deg") || !j.contains("scale") || !j.contains("shift") ||
      !j["angle_deg"].is_number() || !j["scale"].is_number() || !j["shift"].is_array() || j["shift"].size() != 2 ||
      !j["shift"][0].is_number() || !j["shift"][1].is_number())
    return InvalidArgumentError("crop error: expected {\"angle_deg\": number, \"scale\": number, \"shift\": [x, y]}");
  CropGeometryError e;
  e.angle_deg = j["angle_deg"].get<double>();
  e.scale = j["scale"].get<double>();
  e.shift_x = j["shift"][0].get<double>();
  e.shift_y = j["shift"][1].get<double>();
  if (j.contains("iou") && j["iou"].is_number()) e.iou = j["iou"].get<double>();
  if (!(std::abs(e.angle_deg) <= 180)) return InvalidArgumentError("crop error: angle_deg " + Num(e.angle_deg) + " outside [-180, 180]");
  if (!(e.scale >= 0.2 && e.scale <= 5)) return InvalidArgumentError("crop error: scale " + Num(e.scale) + " outside [0.2, 5]");
  if (!(std::abs(e.shift_x) <= 1 && std::abs(e.shift_y) <= 1))
    return InvalidArgumentError("crop error: shift (" + Num(e.shift_x) + ", " + Num(e.shift_y) + ") outside [-1, 1] crop sides");
  return e;
}

StatusOr<std::vector<CropGeometryError>> LoadCropGeometryErrors(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open the crop-error file");
  std::vector<CropGeometryError> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    Json j = Json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (j.is_discarded()) return InvalidArgumentError(path + ":" + std::to_string(n) + ": not JSON");
    StatusOr<CropGeometryError> e = CropGeometryErrorFromJson(j);
    if (!e.ok()) return InvalidArgumentError(path + ":" + std::to_string(n) + ": " + e.status().message());
    out.push_back(*e);
  }
  if (out.empty()) return InvalidArgumentError(path + ": no crop errors (write it with `gpos eval detector --crop-errors`)");
  return out;
}

Status WriteCropGeometryErrors(const std::string& path, const std::vector<CropGeometryError>& errors) {
  std::string text;
  for (const CropGeometryError& e : errors) text += CropGeometryErrorToJson(e).dump() + "\n";
  return WriteTextFileAtomic(path, text);
}

CropGeometryError MeasureCropGeometryError(const Box2d& true_box, double true_angle_deg, const Box2d& box,
                                           double angle_deg, double crop_scale) {
  // M = A_det * A_true^-1 maps the true crop to the detector's (a similarity: both are).
  constexpr int kSide = 1000;
  const cv::Matx23d At = AlignedCropAffine(true_box, true_angle_deg, kSide, crop_scale);
  const cv::Matx23d Ad = AlignedCropAffine(box, angle_deg, kSide, crop_scale);
  const cv::Matx33d T(At(0, 0), At(0, 1), At(0, 2), At(1, 0), At(1, 1), At(1, 2), 0, 0, 1);
  const cv::Matx33d D(Ad(0, 0), Ad(0, 1), Ad(0, 2), Ad(1, 0), Ad(1, 1), Ad(1, 2), 0, 0, 1);
  const cv::Matx33d M = D * T.inv();
  CropGeometryError e;
  e.scale = std::sqrt(std::abs(M(0, 0) * M(1, 1) - M(0, 1) * M(1, 0)));
  e.angle_deg = std::atan2(M(1, 0), M(0, 0)) * 180.0 / M_PI;
  const double c = 0.5 * kSide;
  e.shift_x = (M(0, 0) * c + M(0, 1) * c + M(0, 2) - c) / kSide;
  e.shift_y = (M(1, 0) * c + M(1, 1) * c + M(1, 2) - c) / kSide;
  e.iou = IoU(true_box, box);
  return e;
}

Status HandAugmentOptions::Validate() const {
  GPOS_RETURN_IF_ERROR(CheckRange("low_res_low_light_prob", low_res_low_light_prob, 0, 1));
  GPOS_RETURN_IF_ERROR(CheckRange("brightness_min", brightness_min, 1e-3, 4));
  GPOS_RETURN_IF_ERROR(CheckRange("brightness_max", brightness_max, 1e-3, 4));
  GPOS_RETURN_IF_ERROR(
      CheckOrdered("brightness_min", brightness_min, "brightness_max", brightness_max));
  if (scales.empty()) return OptionError("scales must not be empty (use {1} for no down-sampling)");
  for (size_t i = 0; i < scales.size(); ++i)
    if (scales[i] < 1 || scales[i] > 64)
      return OptionError("scales[" + std::to_string(i) + "] (" + std::to_string(scales[i]) +
                         ") must be in [1, 64]");
  GPOS_RETURN_IF_ERROR(CheckRange("noise_sigma_max", noise_sigma_max, 0, 64));
  GPOS_RETURN_IF_ERROR(CheckRange("rotation_min_deg", rotation_min_deg, -180, 180));
  GPOS_RETURN_IF_ERROR(CheckRange("rotation_max_deg", rotation_max_deg, -180, 180));
  GPOS_RETURN_IF_ERROR(
      CheckOrdered("rotation_min_deg", rotation_min_deg, "rotation_max_deg", rotation_max_deg));
  GPOS_RETURN_IF_ERROR(CheckRange("scale_jitter", scale_jitter, 0, 0.5));
  GPOS_RETURN_IF_ERROR(CheckRange("shift_jitter_frac", shift_jitter_frac, 0, 0.5));
  GPOS_RETURN_IF_ERROR(CheckRange("glove_prob", glove_prob, 0, 1));
  GPOS_RETURN_IF_ERROR(CheckRange("glove_fixed_colour_prob", glove_fixed_colour_prob, 0, 1));
  GPOS_RETURN_IF_ERROR(CheckRange("glove_saturation_min", glove_saturation_min, 0, 1));
  GPOS_RETURN_IF_ERROR(CheckRange("glove_saturation_max", glove_saturation_max, 0, 1));
  GPOS_RETURN_IF_ERROR(CheckOrdered("glove_saturation_min", glove_saturation_min,
                                    "glove_saturation_max", glove_saturation_max));
  GPOS_RETURN_IF_ERROR(CheckRange("glove_value_min", glove_value_min, 0, 1));
  GPOS_RETURN_IF_ERROR(CheckRange("glove_value_max", glove_value_max, 0, 1));
  GPOS_RETURN_IF_ERROR(
      CheckOrdered("glove_value_min", glove_value_min, "glove_value_max", glove_value_max));
  GPOS_RETURN_IF_ERROR(
      CheckRange("glove_keypoint_box_margin_frac", glove_keypoint_box_margin_frac, 0, 1));
  return OkStatus();
}

Status ApplyLowResLowLight(cv::Mat& bgr, const LowResLowLightParams& p, std::mt19937_64& rng) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    return InvalidArgumentError("low-res/low-light: image must be a non-empty CV_8UC3");
  if (!(p.brightness >= 0) || !std::isfinite(p.brightness))
    return InvalidArgumentError("low-res/low-light: brightness must be >= 0, got " +
                                Num(p.brightness));
  if (p.scale < 1)
    return InvalidArgumentError("low-res/low-light: scale must be >= 1, got " +
                                std::to_string(p.scale));
  if (!(p.noise_sigma >= 0) || !std::isfinite(p.noise_sigma))
    return InvalidArgumentError("low-res/low-light: noise_sigma must be >= 0, got " +
                                Num(p.noise_sigma));
  // b * I, in float (exact for b = 1).
  cv::Mat f;
  bgr.convertTo(f, CV_32FC3, p.brightness);
  // K_down^s.
  cv::Mat low = f;
  if (p.scale > 1) {
    const cv::Size ls(std::max(1, static_cast<int>(std::lround(double(bgr.cols) / p.scale))),
                      std::max(1, static_cast<int>(std::lround(double(bgr.rows) / p.scale))));
    cv::resize(f, low, ls, 0, 0, cv::INTER_AREA);
  }
  // min(1, .): the clip to white (b * I >= 0, so there is nothing below 0 yet).
  cv::min(low, 255.0, low);
  // + n, at the low resolution.
  if (p.noise_sigma > 0) {
    cv::Mat n(low.size(), CV_32FC3);
    cv::RNG cv_rng(static_cast<uint64_t>(rng()));
    cv_rng.fill(n, cv::RNG::NORMAL, 0.0, p.noise_sigma);
    low += n;
  }
  // K_up^s, back to the crop size.
  cv::Mat up = low;
  if (p.scale > 1) cv::resize(low, up, bgr.size(), 0, 0, cv::INTER_LINEAR);
  cv::Mat out;
  up.convertTo(out, CV_8UC3);  // rounds and saturates to [0, 255]
  bgr = out;
  return OkStatus();
}

cv::Matx23d CropRotationAffine(cv::Size size, double angle_deg, double scale,
                               const Vec2d& shift_px) {
  // p' = c + shift + scale * R (p - c), R clockwise on screen (core/hand.h RotateClockwiseDeg).
  const double a = angle_deg * M_PI / 180.0;
  const double ca = scale * std::cos(a), sa = scale * std::sin(a);
  const double cx = 0.5 * size.width, cy = 0.5 * size.height;
  return cv::Matx23d(ca, -sa, cx + shift_px.x() - (ca * cx - sa * cy),  //
                     sa, ca, cy + shift_px.y() - (sa * cx + ca * cy));
}

Status WarpHandCrop(HandCrop& crop, const cv::Matx23d& A) {
  if (crop.image.empty() || crop.image.type() != CV_8UC3)
    return InvalidArgumentError("hand crop: image must be a non-empty CV_8UC3");
  if (!crop.mask.empty() && (crop.mask.type() != CV_8UC1 || crop.mask.size() != crop.image.size()))
    return InvalidArgumentError("hand crop: mask must be CV_8UC1 of the image size");
  // OpenCV indexes pixel centres (q = p - 0.5): q' = M q + (t + M (0.5, 0.5) - (0.5, 0.5)).
  cv::Matx23d A_cv = A;
  A_cv(0, 2) += 0.5 * (A(0, 0) + A(0, 1)) - 0.5;
  A_cv(1, 2) += 0.5 * (A(1, 0) + A(1, 1)) - 0.5;
  cv::Mat image;
  cv::warpAffine(crop.image, image, A_cv, crop.image.size(), cv::INTER_LINEAR,
                 cv::BORDER_REPLICATE);
  crop.image = image;
  if (!crop.mask.empty()) {
    cv::Mat mask;
    cv::warpAffine(crop.mask, mask, A_cv, crop.mask.size(), cv::INTER_NEAREST, cv::BORDER_CONSTANT,
                   cv::Scalar(0));
    crop.mask = mask;
  }
  for (Vec2d& p : crop.keypoints_px) p = data::TransformPoint(A, p);
  if (crop.box_px) crop.box_px = data::TransformBox(A, *crop.box_px);
  return OkStatus();
}

Status ApplyGloveColour(cv::Mat& bgr, const cv::Mat& mask, const cv::Vec3b& glove_bgr) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    return InvalidArgumentError("glove: image must be a non-empty CV_8UC3");
  if (mask.type() != CV_8UC1 || mask.size() != bgr.size())
    return InvalidArgumentError("glove: mask must be CV_8UC1 of the image size");
  // Luminance (Rec. 601, as cv::COLOR_BGR2GRAY) of the hand pixels and its mean.
  auto luma = [](const cv::Vec3b& p) { return 0.114 * p[0] + 0.587 * p[1] + 0.299 * p[2]; };
  double sum = 0;
  int count = 0;
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x)
      if (mask.at<uint8_t>(y, x)) {
        sum += luma(bgr.at<cv::Vec3b>(y, x));
        ++count;
      }
  if (count == 0) return OkStatus();
  const double ref = std::max(1.0, sum / count);
  cv::Mat out = bgr.clone();
  for (int y = 0; y < bgr.rows; ++y)
    for (int x = 0; x < bgr.cols; ++x) {
      if (!mask.at<uint8_t>(y, x)) continue;
      const double shade = luma(bgr.at<cv::Vec3b>(y, x)) / ref;
      cv::Vec3b& o = out.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) o[c] = cv::saturate_cast<uint8_t>(glove_bgr[c] * shade);
    }
  bgr = out;
  return OkStatus();
}

const std::vector<cv::Vec3b>& RealisticGloveColours() {
  static const std::vector<cv::Vec3b> kColours = {
      {228, 232, 235},  // white latex
      {205, 125, 40},   // blue nitrile
      {170, 70, 125},   // purple nitrile
      {38, 36, 35},     // black nitrile
      {95, 150, 70},    // green surgical
  };
  return kColours;
}

cv::Vec3b SampleGloveColour(const HandAugmentOptions& o, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const double pick = u(rng), h = 360.0 * u(rng);
  const double s =
      o.glove_saturation_min + (o.glove_saturation_max - o.glove_saturation_min) * u(rng);
  const double v = o.glove_value_min + (o.glove_value_max - o.glove_value_min) * u(rng);
  const auto& fixed = RealisticGloveColours();
  const size_t index = std::min(fixed.size() - 1, static_cast<size_t>(u(rng) * fixed.size()));
  if (pick < o.glove_fixed_colour_prob) return fixed[index];
  cv::Mat hsv(1, 1, CV_32FC3, cv::Scalar(h, s, v)), bgr;
  cv::cvtColor(hsv, bgr, cv::COLOR_HSV2BGR);  // float HSV: H in degrees, S and V in [0, 1]
  const cv::Vec3f c = bgr.at<cv::Vec3f>(0, 0);
  return cv::Vec3b(cv::saturate_cast<uint8_t>(255 * c[0]), cv::saturate_cast<uint8_t>(255 * c[1]),
                   cv::saturate_cast<uint8_t>(255 * c[2]));
}

StatusOr<cv::Mat> SegmentHandGrabCut(const cv::Mat& bgr, const Box2d& box_px, int iterations) {
  if (bgr.empty() || bgr.type() != CV_8UC3)
    return InvalidArgumentError("GrabCut: image must be a non-empty CV_8UC3");
  if (iterations < 1)
    return InvalidArgumentError("GrabCut: iterations must be >= 1, got " +
                                std::to_string(iterations));
  if (!std::isfinite(box_px.x0) || !std::isfinite(box_px.y0) || !std::isfinite(box_px.x1) ||
      !std::isfinite(box_px.y1))
    return InvalidArgumentError("GrabCut: box_px is not finite");
  // Keep a one-pixel ring of definite background.
  const int x0 = std::clamp(static_cast<int>(std::floor(box_px.x0)), 1, bgr.cols - 1);
  const int y0 = std::clamp(static_cast<int>(std::floor(box_px.y0)), 1, bgr.rows - 1);
  const int x1 = std::clamp(static_cast<int>(std::ceil(box_px.x1)), 1, bgr.cols - 1);
  const int y1 = std::clamp(static_cast<int>(std::ceil(box_px.y1)), 1, bgr.rows - 1);
  if (x1 - x0 < 4 || y1 - y0 < 4)
    return InvalidArgumentError("GrabCut: box_px clipped to the image is " +
                                std::to_string(x1 - x0) + "x" + std::to_string(y1 - y0) +
                                " px, need at least 4x4");
  cv::Mat gc(bgr.size(), CV_8UC1, cv::Scalar(cv::GC_BGD)), bgd_model, fgd_model;
  cv::RNG& thread_rng = cv::theRNG();
  const uint64_t saved = thread_rng.state;
  thread_rng.state = kGrabCutSeed;
  try {
    cv::grabCut(bgr, gc, cv::Rect(x0, y0, x1 - x0, y1 - y0), bgd_model, fgd_model, iterations,
                cv::GC_INIT_WITH_RECT);
  } catch (...) {
    thread_rng.state = saved;
    return StatusFromCurrentException(StatusCode::kInternal).WithContext("GrabCut");
  }
  thread_rng.state = saved;
  cv::Mat fg = (gc == cv::GC_FGD) | (gc == cv::GC_PR_FGD);  // 255 where true
  return fg;
}

StatusOr<HandAugmentRecord> AugmentHandCrop(HandCrop& crop, const HandAugmentOptions& o,
                                            std::mt19937_64& rng) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  if (crop.image.empty() || crop.image.type() != CV_8UC3)
    return InvalidArgumentError("hand crop: image must be a non-empty CV_8UC3");
  if (!crop.mask.empty() && (crop.mask.type() != CV_8UC1 || crop.mask.size() != crop.image.size()))
    return InvalidArgumentError("hand crop: mask must be CV_8UC1 of the image size");
  // One sub-stream per augmentation, always drawn, so toggling one leaves the others' draws alone.
  std::mt19937_64 geo_rng(rng()), glove_rng(rng()), lrll_rng(rng());
  std::uniform_real_distribution<double> u(0.0, 1.0);
  HandAugmentRecord r;

  if (o.rotation) {
    r.angle_deg = o.rotation_min_deg + (o.rotation_max_deg - o.rotation_min_deg) * u(geo_rng);
    r.scale = 1.0 + o.scale_jitter * (2 * u(geo_rng) - 1);
    const double sx = o.shift_jitter_frac * (2 * u(geo_rng) - 1),
                 sy = o.shift_jitter_frac * (2 * u(geo_rng) - 1);
    r.shift_px = Vec2d(sx * crop.image.cols, sy * crop.image.rows);
    if (!o.crop_errors.empty()) {  // drawn only here, so runs without errors keep their draws
      const CropGeometryError& e =
          o.crop_errors[std::uniform_int_distribution<size_t>(0, o.crop_errors.size() - 1)(geo_rng)];
      r.angle_deg += e.angle_deg;
      r.scale *= e.scale;
      r.shift_px += Vec2d(e.shift_x * crop.image.cols, e.shift_y * crop.image.rows);
    }
    r.affine = CropRotationAffine(crop.image.size(), r.angle_deg, r.scale, r.shift_px);
    GPOS_RETURN_IF_ERROR(WarpHandCrop(crop, r.affine));
    r.rotated = true;
  }

  if (o.gloves && u(glove_rng) < o.glove_prob) {
    r.glove_bgr = SampleGloveColour(o, glove_rng);
    cv::Mat mask = crop.mask;
    if (mask.empty()) {
      std::optional<Box2d> box = crop.box_px;
      if (!box) box = KeypointPromptBox(crop, o.glove_keypoint_box_margin_frac);
      if (!o.glove_grabcut_without_mask)
        r.glove_skipped = "no mask and GrabCut disabled";
      else if (!box)
        r.glove_skipped = "no mask, no box and fewer than 2 labelled keypoints";
      else {
        StatusOr<cv::Mat> seg = SegmentHandGrabCut(crop.image, *box);
        if (seg.ok()) {
          mask = *seg;
          r.glove_mask_from_grabcut = true;
        } else {
          r.glove_skipped = seg.status().ToString();
        }
      }
    }
    if (!mask.empty() && cv::countNonZero(mask) == 0) r.glove_skipped = "empty hand mask";
    if (r.glove_skipped.empty() && !mask.empty()) {
      GPOS_RETURN_IF_ERROR(ApplyGloveColour(crop.image, mask, r.glove_bgr));
      r.gloved = true;
    }
  }

  if (o.low_res_low_light && u(lrll_rng) < o.low_res_low_light_prob) {
    LowResLowLightParams& p = r.low_res_low_light;
    p.brightness = o.brightness_min + (o.brightness_max - o.brightness_min) * u(lrll_rng);
    p.scale = o.scales[std::uniform_int_distribution<size_t>(0, o.scales.size() - 1)(lrll_rng)];
    p.noise_sigma = o.noise_sigma_max * u(lrll_rng);
    GPOS_RETURN_IF_ERROR(ApplyLowResLowLight(crop.image, p, lrll_rng));
    r.degraded = true;
  }
  return r;
}

}  // namespace gpos::train
