// gpos/train/detector_augment.cc: see the header.
#include "gpos/train/detector_augment.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/core/hand.h"

namespace gpos::train {

TrainSample PrepareTrainSampleFromImage(const cv::Mat& bgr, const data::DetectionSample& s, int width,
                                        int height) {
  TrainSample t;
  if (bgr.cols == width && bgr.rows == height) t.image = bgr.clone();
  else cv::resize(bgr, t.image, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  const double sx = static_cast<double>(width) / bgr.cols, sy = static_cast<double>(height) / bgr.rows;
  for (const data::DetObject& o : s.objects) {
    if (o.category < data::kHand || o.category > data::kBed) continue;
    if (o.category == data::kHand && o.visible_fraction < data::kMinVisibleFraction) continue;
    detector::CodecObject c;
    c.class_index = o.category - 1;
    c.box = Box2d{o.box.x0 * sx, o.box.y0 * sy, o.box.x1 * sx, o.box.y1 * sy};
    if (o.category == data::kHand) {
      c.angle_deg = o.angle_deg;
      if (o.body_index >= 0) c.assoc_px = Vec2d(o.assoc_px.x() * sx, o.assoc_px.y() * sy);
    }
    t.objects.push_back(c);
  }
  return t;
}

StatusOr<TrainSample> PrepareTrainSample(const data::DetectionSample& s, int width, int height) {
  cv::Mat img = cv::imread(s.image_path, cv::IMREAD_COLOR);
  if (img.empty()) return NotFoundError("training image " + s.image_path + ": cannot read");
  return PrepareTrainSampleFromImage(img, s, width, height);
}

TrainSample TransformGeometry(const TrainSample& in, double s, double tx, double ty, bool flip,
                              double min_visible_frac) {
  const int W = in.image.cols, H = in.image.rows;
  // x' = s x + tx, then flip x'' = W - x'.
  cv::Matx23d A(s, 0, tx, 0, s, ty);
  if (flip) A = cv::Matx23d(-s, 0, W - tx, 0, s, ty);
  TrainSample out;
  cv::warpAffine(in.image, out.image, A, in.image.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT,
                 cv::Scalar(0, 0, 0));
  for (const detector::CodecObject& o : in.objects) {
    detector::CodecObject c = o;
    double x0 = s * o.box.x0 + tx, x1 = s * o.box.x1 + tx;
    if (flip) {
      const double a = W - x1, b = W - x0;
      x0 = a;
      x1 = b;
    }
    const Box2d full{x0, s * o.box.y0 + ty, x1, s * o.box.y1 + ty};
    const Box2d clipped{std::clamp(full.x0, 0.0, double(W)), std::clamp(full.y0, 0.0, double(H)),
                        std::clamp(full.x1, 0.0, double(W)), std::clamp(full.y1, 0.0, double(H))};
    if (full.area() <= 0 || clipped.area() < min_visible_frac * full.area() || clipped.width() < 2 ||
        clipped.height() < 2)
      continue;
    c.box = clipped;
    if (o.assoc_px) {
      // The vector points from the (visible) hand centre to the body centre in the new image.
      const Vec2d body_c = full.center() + Vec2d((flip ? -1 : 1) * s * o.assoc_px->x(), s * o.assoc_px->y());
      c.assoc_px = body_c - clipped.center();
    }
    if (o.angle_deg && flip) c.angle_deg = WrapAngleDeg(-*o.angle_deg);
    out.objects.push_back(c);
  }
  return out;
}

TrainSample Augment(const TrainSample& in, const AugmentOptions& o, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const int W = in.image.cols, H = in.image.rows;
  const double s = o.scale_min + (o.scale_max - o.scale_min) * u(rng);
  // Zoom about a random point, plus a random shift.
  const double px = W * u(rng), py = H * u(rng);
  const double tx = px * (1 - s) + (u(rng) * 2 - 1) * o.translate_frac * W;
  const double ty = py * (1 - s) + (u(rng) * 2 - 1) * o.translate_frac * H;
  const bool flip = u(rng) < o.flip_prob;
  TrainSample out = TransformGeometry(in, s, tx, ty, flip, o.min_visible_frac);

  cv::Mat f;
  out.image.convertTo(f, CV_32FC3);
  if (u(rng) < o.color_prob) {
    const double contrast = 0.7 + 0.6 * u(rng), brightness = (u(rng) * 2 - 1) * 30;
    cv::Scalar gain(0.85 + 0.3 * u(rng), 0.85 + 0.3 * u(rng), 0.85 + 0.3 * u(rng));
    const cv::Scalar mean = cv::mean(f);
    f = (f - mean) * contrast + mean + cv::Scalar::all(brightness);
    cv::multiply(f, gain, f);
  }
  if (u(rng) < o.low_light_prob) {
    const double gamma = 1.3 + 1.2 * u(rng), g = 0.3 + 0.5 * u(rng);
    cv::max(f, 0.0, f);
    cv::pow(f * (1.0 / 255.0), gamma, f);
    f *= 255.0 * g;
  }
  if (u(rng) < o.noise_prob) {
    cv::Mat n(f.size(), CV_32FC3);
    const double sigma = 2 + 8 * u(rng);
    cv::RNG cvrng(static_cast<uint64_t>(rng()));
    cvrng.fill(n, cv::RNG::NORMAL, 0.0, sigma);
    f += n;
  }
  if (u(rng) < o.blur_prob) {
    const double sigma = 0.5 + 0.7 * u(rng);
    cv::GaussianBlur(f, f, cv::Size(0, 0), sigma);
  }
  f.convertTo(out.image, CV_8UC3);  // saturates to [0, 255]
  return out;
}

}  // namespace gpos::train
