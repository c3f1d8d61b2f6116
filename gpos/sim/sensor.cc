// gpos/sim/sensor.cc: RGB and depth sensor models over the renderer's buffers (see sensor.h).
//
// The 8-bit gamma encoding avoids a pow() per value: code c is the number of thresholds
// decode((c - 0.5) / 255) the linear value reaches, looked up from a 4096-bin table of starting
// codes and finished by a short scan, which equals round(255 * encode(x)) exactly.
#include "gpos/sim/sensor.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace gpos::sim {
namespace {

class GammaQuantizer {
 public:
  GammaQuantizer(double gamma, bool srgb) : gamma_(gamma), srgb_(srgb) {
    thr_[0] = -std::numeric_limits<double>::infinity();
    for (int c = 1; c <= 255; ++c) thr_[c] = Decode((c - 0.5) / 255.0);
    thr_[256] = std::numeric_limits<double>::infinity();
    int c = 0;
    for (int b = 0; b <= kBins; ++b) {
      const double x = static_cast<double>(b) / kBins;
      while (c < 255 && x >= thr_[c + 1]) ++c;
      start_[b] = static_cast<uint8_t>(c);
    }
  }

  // round(255 * encode(clip(x, 0, 1))).
  uint8_t operator()(double x) const {
    if (!(x > 0)) return 0;
    if (x >= 1) return 255;
    int c = start_[static_cast<int>(x * kBins)];
    while (c < 255 && x >= thr_[c + 1]) ++c;
    return static_cast<uint8_t>(c);
  }

 private:
  static constexpr int kBins = 4096;
  double Decode(double y) const {
    if (srgb_) return y <= 0.04045 ? y / 12.92 : std::pow((y + 0.055) / 1.055, 2.4);
    return std::pow(y, gamma_);
  }
  double gamma_;
  bool srgb_;
  std::array<double, 257> thr_;
  std::array<uint8_t, kBins + 1> start_;
};

// Normalised line kernel of the given length and direction, bilinearly splatted.
cv::Mat MotionKernel(double length_px, double angle_deg) {
  const int half = static_cast<int>(std::ceil(0.5 * length_px)) + 1;
  const int size = 2 * half + 1;
  cv::Mat k(size, size, CV_32FC1, cv::Scalar(0));
  const double a = angle_deg * M_PI / 180.0;
  const double dx = std::cos(a), dy = std::sin(a);
  const int samples = std::max(2, static_cast<int>(std::ceil(4 * length_px)) + 1);
  for (int i = 0; i < samples; ++i) {
    const double s = length_px * (static_cast<double>(i) / (samples - 1) - 0.5);
    const double x = half + s * dx, y = half + s * dy;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    const auto add = [&](int yy, int xx, double w) {
      if (xx >= 0 && yy >= 0 && xx < size && yy < size) k.at<float>(yy, xx) += static_cast<float>(w);
    };
    add(y0, x0, (1 - fx) * (1 - fy));
    add(y0, x0 + 1, fx * (1 - fy));
    add(y0 + 1, x0, (1 - fx) * fy);
    add(y0 + 1, x0 + 1, fx * fy);
  }
  k /= cv::sum(k)[0];
  return k;
}

// RGGB mosaic (R at (0, 0)) as a B G R channel index.
inline int BayerChannel(int v, int u) {
  if ((v & 1) == 0) return (u & 1) == 0 ? 2 : 1;
  return (u & 1) == 0 ? 1 : 0;
}

}  // namespace

Status ColorSensorOptions::Validate() const {
  std::ostringstream os;
  const auto bad = [&](const char* field, double v, const char* expected) {
    os << "ColorSensorOptions." << field << " must be " << expected << ", got " << v;
    return InvalidArgumentError(os.str());
  };
  if (!(exposure >= 0) || !std::isfinite(exposure)) return bad("exposure", exposure, ">= 0");
  if (!(gain > 0) || !std::isfinite(gain)) return bad("gain", gain, "> 0");
  if (!(shot_noise >= 0)) return bad("shot_noise", shot_noise, ">= 0");
  if (!(read_noise >= 0)) return bad("read_noise", read_noise, ">= 0");
  if (!(white_balance.minCoeff() >= 0) || !white_balance.allFinite())
    return bad("white_balance", white_balance.minCoeff(), "finite and >= 0");
  if (!srgb_curve && !(gamma > 0)) return bad("gamma", gamma, "> 0");
  if (!(vignetting >= 0 && vignetting <= 1)) return bad("vignetting", vignetting, "in [0, 1]");
  if (!(blur_sigma_px >= 0 && blur_sigma_px <= 50))
    return bad("blur_sigma_px", blur_sigma_px, "in [0, 50]");
  if (!(motion_blur_px >= 0 && motion_blur_px <= 100))
    return bad("motion_blur_px", motion_blur_px, "in [0, 100]");
  if (!std::isfinite(motion_blur_angle_deg))
    return bad("motion_blur_angle_deg", motion_blur_angle_deg, "finite");
  if (jpeg_quality < 0 || jpeg_quality > 100) return bad("jpeg_quality", jpeg_quality, "in 0..100");
  return OkStatus();
}

cv::Mat SimulateColorSensor(const cv::Mat& radiance_linear_bgr, const ColorSensorOptions& opt,
                            Rng& rng) {
  if (radiance_linear_bgr.empty() || radiance_linear_bgr.type() != CV_32FC3) return cv::Mat();
  if (!opt.Validate().ok()) return cv::Mat();
  try {
    const int h = radiance_linear_bgr.rows, w = radiance_linear_bgr.cols;
    // 1. Exposure and gain.
    cv::Mat sig;
    radiance_linear_bgr.convertTo(sig, CV_32FC3, opt.exposure * opt.gain);
    // 2. Vignetting.
    if (opt.vignetting > 0) {
      const double cx = 0.5 * (w - 1), cy = 0.5 * (h - 1);
      const double inv_r2 = 1.0 / std::max(1e-12, cx * cx + cy * cy);
      for (int v = 0; v < h; ++v) {
        auto* row = sig.ptr<cv::Vec3f>(v);
        const double dy2 = (v - cy) * (v - cy);
        for (int u = 0; u < w; ++u) {
          const double r2 = ((u - cx) * (u - cx) + dy2) * inv_r2;
          row[u] *= static_cast<float>(1.0 - opt.vignetting * r2);
        }
      }
    }
    // 3. Defocus and motion blur.
    if (opt.blur_sigma_px > 0)
      cv::GaussianBlur(sig, sig, cv::Size(0, 0), opt.blur_sigma_px, opt.blur_sigma_px,
                       cv::BORDER_REFLECT101);
    if (opt.motion_blur_px > 0)
      cv::filter2D(sig, sig, -1, MotionKernel(opt.motion_blur_px, opt.motion_blur_angle_deg),
                   cv::Point(-1, -1), 0, cv::BORDER_REFLECT101);
    // 4-5. Noise and white balance (B G R order here).
    const double shot2 = opt.shot_noise * opt.shot_noise * opt.gain;
    const double read2 = (opt.read_noise * opt.gain) * (opt.read_noise * opt.gain);
    const bool noisy = shot2 > 0 || read2 > 0;
    const double wb[3] = {opt.white_balance.z(), opt.white_balance.y(), opt.white_balance.x()};
    const auto sample = [&](double s, int ch) {
      if (noisy) s += std::sqrt(shot2 * std::max(0.0, s) + read2) * rng.Normal();
      return s * wb[ch];
    };
    const GammaQuantizer quant(opt.gamma, opt.srgb_curve);
    cv::Mat out(h, w, CV_8UC3);
    if (opt.bayer) {
      // 6. One photosite per pixel, 16-bit linear, then OpenCV's demosaicing.
      cv::Mat mosaic(h, w, CV_16UC1);
      for (int v = 0; v < h; ++v) {
        const auto* in = sig.ptr<cv::Vec3f>(v);
        auto* m = mosaic.ptr<uint16_t>(v);
        for (int u = 0; u < w; ++u) {
          const int ch = BayerChannel(v, u);
          const double s = std::clamp(sample(in[u][ch], ch), 0.0, 1.0);
          m[u] = static_cast<uint16_t>(std::lround(s * 65535.0));
        }
      }
      cv::Mat demosaiced;
      cv::cvtColor(mosaic, demosaiced,
                   opt.demosaic_edge_aware ? cv::COLOR_BayerBG2BGR_EA : cv::COLOR_BayerBG2BGR);
      std::vector<uint8_t> lut(65536);
      for (int k = 0; k < 65536; ++k) lut[k] = quant(k / 65535.0);
      for (int v = 0; v < h; ++v) {
        const auto* in = demosaiced.ptr<cv::Vec3w>(v);
        auto* o = out.ptr<cv::Vec3b>(v);
        for (int u = 0; u < w; ++u)
          o[u] = cv::Vec3b(lut[in[u][0]], lut[in[u][1]], lut[in[u][2]]);
      }
    } else {
      for (int v = 0; v < h; ++v) {
        const auto* in = sig.ptr<cv::Vec3f>(v);
        auto* o = out.ptr<cv::Vec3b>(v);
        for (int u = 0; u < w; ++u)
          for (int ch = 0; ch < 3; ++ch) o[u][ch] = quant(sample(in[u][ch], ch));
      }
    }
    // 8. JPEG.
    if (opt.jpeg_quality > 0) {
      std::vector<uint8_t> buf;
      if (!cv::imencode(".jpg", out, buf, {cv::IMWRITE_JPEG_QUALITY, opt.jpeg_quality}))
        return cv::Mat();
      out = cv::imdecode(buf, cv::IMREAD_COLOR);
    }
    return out;
  } catch (const std::exception&) {
    return cv::Mat();
  }
}

Status DepthSensorOptions::Validate() const {
  std::ostringstream os;
  const auto bad = [&](const char* field, double v, const char* expected) {
    os << "DepthSensorOptions." << field << " must be " << expected << ", got " << v;
    return InvalidArgumentError(os.str());
  };
  if (!(noise_sigma_at_1m_mm >= 0)) return bad("noise_sigma_at_1m_mm", noise_sigma_at_1m_mm, ">= 0");
  if (!(quantization_mm >= 0) || !std::isfinite(quantization_mm))
    return bad("quantization_mm", quantization_mm, "finite and >= 0");
  if (!(min_range_m >= 0)) return bad("min_range_m", min_range_m, ">= 0");
  if (!(max_range_m > min_range_m) || max_range_m > 65.535)
    return bad("max_range_m", max_range_m, "> min_range_m and <= 65.535");
  if (!(edge_jump_m > 0)) return bad("edge_jump_m", edge_jump_m, "> 0");
  if (!(edge_hole_prob >= 0 && edge_hole_prob <= 1))
    return bad("edge_hole_prob", edge_hole_prob, "in [0, 1]");
  if (!(flying_pixel_prob >= 0 && flying_pixel_prob <= 1))
    return bad("flying_pixel_prob", flying_pixel_prob, "in [0, 1]");
  if (!(dropout_scale >= 0)) return bad("dropout_scale", dropout_scale, ">= 0");
  if (!(grazing_cos >= 0 && grazing_cos < 1)) return bad("grazing_cos", grazing_cos, "in [0, 1)");
  if (baseline_shadow_px < 0 || baseline_shadow_px > 64)
    return bad("baseline_shadow_px", baseline_shadow_px, "in 0..64");
  return OkStatus();
}

cv::Mat SimulateDepthSensor(const RenderResult& render, const DepthSensorOptions& opt, Rng& rng) {
  const cv::Mat& z = render.depth_m;
  if (z.empty() || z.type() != CV_32FC1 || !opt.Validate().ok()) return cv::Mat();
  const int h = z.rows, w = z.cols;
  const bool has_dropout = render.dropout.type() == CV_32FC1 && render.dropout.size() == z.size();
  cv::Mat cosv;
  if (render.view_cos.type() == CV_32FC1 && render.view_cos.size() == z.size()) {
    cosv = render.view_cos;
  } else if (render.normal.type() == CV_32FC3 && render.normal.size() == z.size() &&
             render.camera.Validate().ok()) {
    cosv = cv::Mat(h, w, CV_32FC1);
    for (int v = 0; v < h; ++v)
      for (int u = 0; u < w; ++u) {
        const cv::Vec3f n = render.normal.at<cv::Vec3f>(v, u);
        const Vec3d ray = render.camera.Ray(Vec2d(u, v));
        cosv.at<float>(v, u) = static_cast<float>(std::abs(ray.x() * n[0] + ray.y() * n[1] +
                                                           ray.z() * n[2]));
      }
  }
  const bool has_cos = !cosv.empty() && opt.grazing_cos > 0;
  const double k_m = opt.noise_sigma_at_1m_mm * 1e-3;  // sigma_m = k_m * z_m^2
  const double q_mm = std::max(1.0, opt.quantization_mm);
  const double jump = opt.edge_jump_m;
  const double p_hole = opt.edge_hole_prob;
  const double p_fly = std::min(opt.flying_pixel_prob, 1.0 - p_hole);
  cv::Mat out(h, w, CV_16UC1, cv::Scalar(0));
  for (int v = 0; v < h; ++v) {
    const float* row = z.ptr<float>(v);
    uint16_t* o = out.ptr<uint16_t>(v);
    for (int u = 0; u < w; ++u) {
      const double z0 = row[u];
      if (!(z0 > 0)) continue;
      // Structured-light shadow: a nearer surface just to the right hides the projector.
      bool shadowed = false;
      for (int j = 1; j <= opt.baseline_shadow_px && u + j < w; ++j) {
        const double zn = row[u + j];
        if (zn > 0 && zn < z0 - jump) {
          shadowed = true;
          break;
        }
      }
      if (shadowed) continue;
      if (has_cos && cosv.at<float>(v, u) < opt.grazing_cos) continue;
      // Depth edges.
      bool edge = false;
      double far_z = 0, far_jump = 0;
      for (int dv = -1; dv <= 1; ++dv) {
        const int vv = v + dv;
        if (vv < 0 || vv >= h) continue;
        const float* nrow = z.ptr<float>(vv);
        for (int du = -1; du <= 1; ++du) {
          const int uu = u + du;
          if ((du == 0 && dv == 0) || uu < 0 || uu >= w) continue;
          const double zn = nrow[uu];
          if (!(zn > 0)) {
            edge = true;
            continue;
          }
          const double d = std::abs(zn - z0);
          if (d > jump) {
            edge = true;
            if (d > far_jump) {
              far_jump = d;
              far_z = zn;
            }
          }
        }
      }
      double zm = z0;
      if (edge) {
        const double r = rng.Uniform();
        if (r < p_hole) continue;
        if (r < p_hole + p_fly && far_z > 0) zm = z0 + rng.Uniform() * (far_z - z0);
      }
      if (has_dropout) {
        const double p = opt.dropout_scale * render.dropout.at<float>(v, u);
        if (p > 0 && rng.Uniform() < p) continue;
      }
      if (k_m > 0) zm += k_m * zm * zm * rng.Normal();
      const double mm = std::round(zm * 1000.0 / q_mm) * q_mm;
      if (mm < opt.min_range_m * 1000.0 || mm > opt.max_range_m * 1000.0) continue;
      o[u] = static_cast<uint16_t>(std::clamp(mm, 0.0, 65535.0));
    }
  }
  return out;
}

}  // namespace gpos::sim
