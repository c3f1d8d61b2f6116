// gpos/stages/hands/heatmap_codec.cc: see the header.
#include "gpos/stages/hands/heatmap_codec.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

namespace gpos::hands {
namespace {

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Floor of the log map relative to its peak: keeps log() finite on zero / negative network
// outputs; far below anything that matters in the 3 x 3 neighbourhood of a peak.
constexpr double kLogFloorRel = -30.0;  // log(~1e-13)
// The border fit: samples within this many cells of the argmax, Gaussian window of this sigma.
constexpr int kFitRadiusCells = 3;
constexpr double kFitWindowSigmaCells = 1.5;

// log h(x, y) ~ q0 + q1 dx + q2 dy + q3 dx^2 + q4 dx dy + q5 dy^2 about the argmax (mx, my),
// fitted by weighted least squares over the valid samples near it: weights = window * h^2, so
// that samples lost in noise (whose log is meaningless) count little (Guo, "A simple algorithm
// for fitting a Gaussian function", 2011). Returns false when the fit is degenerate or its
// Hessian is not negative definite.
bool FitLogQuadratic(const float* map, int n, int mx, int my, Eigen::Matrix<double, 6, 1>& q) {
  Eigen::Matrix<double, 6, 6> A = Eigen::Matrix<double, 6, 6>::Zero();
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  const double inv2w2 = 0.5 / (kFitWindowSigmaCells * kFitWindowSigmaCells);
  for (int y = std::max(0, my - kFitRadiusCells); y <= std::min(n - 1, my + kFitRadiusCells); ++y)
    for (int x = std::max(0, mx - kFitRadiusCells); x <= std::min(n - 1, mx + kFitRadiusCells);
         ++x) {
      const double h = map[y * n + x];
      if (!(h > 0)) continue;
      const double dx = x - mx, dy = y - my;
      const double w = std::exp(-(dx * dx + dy * dy) * inv2w2) * h * h;
      Eigen::Matrix<double, 6, 1> f;
      f << 1, dx, dy, dx * dx, dx * dy, dy * dy;
      A += w * f * f.transpose();
      b += w * std::log(h) * f;
    }
  Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(A);
  if (ldlt.info() != Eigen::Success || !(ldlt.rcond() > 1e-12)) return false;
  q = ldlt.solve(b);
  const double hxx = 2 * q[3], hyy = 2 * q[5], hxy = q[4];
  return q.allFinite() && hxx < 0 && hxx * hyy - hxy * hxy > 0;
}

}  // namespace

Status HeatmapCodecOptions::Validate() const {
  if (input_size_px <= 0)
    return InvalidArgumentError("heatmap codec: input_size_px must be > 0, got " +
                                std::to_string(input_size_px));
  if (heatmap_size < 4)
    return InvalidArgumentError("heatmap codec: heatmap_size must be >= 4, got " +
                                std::to_string(heatmap_size));
  if (input_size_px % heatmap_size != 0)
    return InvalidArgumentError("heatmap codec: input_size_px (" + std::to_string(input_size_px) +
                                ") must be a multiple of heatmap_size (" +
                                std::to_string(heatmap_size) + ")");
  if (!(sigma_cells > 0) || !std::isfinite(sigma_cells))
    return InvalidArgumentError("heatmap codec: sigma_cells must be > 0, got " + Num(sigma_cells));
  if (!(blur_sigma_cells >= 0) || !(blur_sigma_cells <= heatmap_size))
    return InvalidArgumentError(
        "heatmap codec: blur_sigma_cells must be in [0, heatmap_size], got " +
        Num(blur_sigma_cells));
  return OkStatus();
}

std::vector<double> DarkBlurKernel(double sigma_cells) {
  if (!(sigma_cells > 0)) return {};
  const int r = static_cast<int>(std::ceil(3.0 * sigma_cells));
  std::vector<double> k(2 * r + 1);
  double sum = 0;
  for (int i = -r; i <= r; ++i)
    sum += k[i + r] = std::exp(-0.5 * i * i / (sigma_cells * sigma_cells));
  for (double& v : k) v /= sum;
  return k;
}

MapPeak DecodeSingleMap(const float* map, int n, const std::vector<double>& kernel) {
  int best = 0;
  for (int i = 1; i < n * n; ++i)
    if (map[i] > map[best]) best = i;
  const int mx = best % n, my = best / n;
  MapPeak out{static_cast<double>(mx), static_cast<double>(my), map[best]};
  if (!(map[best] > 0)) return out;

  const double log_peak = std::log(static_cast<double>(map[best]));
  const double log_floor = log_peak + kLogFloorRel;
  const int r = static_cast<int>(kernel.size() / 2);  // 0: no smoothing
  // Values outside the map, needed when the smoothing window or the 3 x 3 neighbourhood leaves
  // it: the log-quadratic fitted to the peak, capped at the peak; replicated border samples when
  // that fit is degenerate.
  const int half = r + 1;
  const bool leaves_map = mx - half < 0 || my - half < 0 || mx + half >= n || my + half >= n;
  Eigen::Matrix<double, 6, 1> q;
  const bool have_fit = leaves_map && FitLogQuadratic(map, n, mx, my, q);
  // log h at any integer position, relative to the peak.
  auto rel_log = [&](int x, int y) {
    double v;
    if (x >= 0 && y >= 0 && x < n && y < n) {
      const double h = map[y * n + x];
      v = h > 0 ? std::log(h) : log_floor;
    } else if (have_fit) {
      const double dx = x - mx, dy = y - my;
      v = std::min(log_peak,
                   q[0] + q[1] * dx + q[2] * dy + q[3] * dx * dx + q[4] * dx * dy + q[5] * dy * dy);
    } else {
      const double h = map[std::clamp(y, 0, n - 1) * n + std::clamp(x, 0, n - 1)];
      v = h > 0 ? std::log(h) : log_floor;
    }
    return std::max(v, log_floor) - log_peak;
  };

  // Smoothed log on the 3 x 3 neighbourhood, l[dy + 1][dx + 1]: a separable blur of the window
  // of (2 half + 1)^2 values around the peak, evaluated only where it is needed.
  double l[3][3];
  if (r == 0) {
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) l[dy + 1][dx + 1] = rel_log(mx + dx, my + dy);
  } else {
    const int w = 2 * half + 1;
    std::vector<double> win(w * w), rows(3 * w);
    for (int j = 0; j < w; ++j)
      for (int i = 0; i < w; ++i) win[j * w + i] = std::exp(rel_log(mx - half + i, my - half + j));
    for (int j = 0; j < w; ++j)
      for (int c = 0; c < 3; ++c) {  // window columns half - 1 .. half + 1
        double sum = 0;
        for (int a = -r; a <= r; ++a) sum += kernel[a + r] * win[j * w + half - 1 + c + a];
        rows[c * w + j] = sum;
      }
    for (int rr = 0; rr < 3; ++rr)
      for (int c = 0; c < 3; ++c) {
        double sum = 0;
        for (int a = -r; a <= r; ++a) sum += kernel[a + r] * rows[c * w + half - 1 + rr + a];
        l[rr][c] = std::log(std::max(sum, 1e-300));
      }
  }

  // Second-order Taylor expansion of the log at the argmax: offset = -H^-1 g.
  const double gx = 0.5 * (l[1][2] - l[1][0]);
  const double gy = 0.5 * (l[2][1] - l[0][1]);
  const double hxx = l[1][2] - 2.0 * l[1][1] + l[1][0];
  const double hyy = l[2][1] - 2.0 * l[1][1] + l[0][1];
  const double hxy = 0.25 * (l[2][2] - l[2][0] - l[0][2] + l[0][0]);
  const double det = hxx * hyy - hxy * hxy;
  double du = 0, dv = 0;
  if (hxx < 0 && det > 0) {
    du = -(hyy * gx - hxy * gy) / det;
    dv = -(hxx * gy - hxy * gx) / det;
  } else {
    // Quarter-cell step towards the higher raw neighbour (SimpleBaseline / HRNet).
    if (mx > 0 && mx < n - 1) {
      const float d = map[my * n + mx + 1] - map[my * n + mx - 1];
      du = d > 0 ? 0.25 : (d < 0 ? -0.25 : 0.0);
    }
    if (my > 0 && my < n - 1) {
      const float d = map[(my + 1) * n + mx] - map[(my - 1) * n + mx];
      dv = d > 0 ? 0.25 : (d < 0 ? -0.25 : 0.0);
    }
  }
  out.u = mx + std::clamp(du, -1.0, 1.0);
  out.v = my + std::clamp(dv, -1.0, 1.0);
  return out;
}

HeatmapCodec::HeatmapCodec(const HeatmapCodecOptions& options)
    : options_(options), blur_kernel_(DarkBlurKernel(options.blur_sigma_cells)) {}

StatusOr<HeatmapCodec> HeatmapCodec::Create(const HeatmapCodecOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  return HeatmapCodec(options);
}

size_t HeatmapCodec::heatmaps_size() const {
  return static_cast<size_t>(kNumHandKeypoints) * options_.heatmap_size * options_.heatmap_size;
}

StatusOr<HeatmapTargets> HeatmapCodec::Encode(const HandKeypoints2d& keypoints_px,
                                              const HandKeypointWeights& weights) const {
  const int n = options_.heatmap_size;
  const double stride = options_.stride_px(), s_px = options_.input_size_px;
  const double inv2s2 = 0.5 / (options_.sigma_cells * options_.sigma_cells);
  HeatmapTargets t;
  t.heatmaps.assign(heatmaps_size(), 0.f);
  std::vector<double> gx(n), gy(n);
  for (int k = 0; k < kNumHandKeypoints; ++k) {
    const double w = weights[k];
    const double x = keypoints_px[k].x(), y = keypoints_px[k].y();
    if (!(w >= 0 && w <= 1))
      return InvalidArgumentError("heatmap encode: weights[" + std::to_string(k) + "] (" +
                                  HandKeypointNames()[k] + ") must be in [0, 1], got " + Num(w));
    if (w == 0) continue;
    if (!std::isfinite(x) || !std::isfinite(y))
      return InvalidArgumentError("heatmap encode: keypoints_px[" + std::to_string(k) + "] (" +
                                  HandKeypointNames()[k] + ") is not finite but has weight " +
                                  Num(w));
    if (x < 0 || x >= s_px || y < 0 || y >= s_px) continue;
    const double u = x / stride - 0.5, v = y / stride - 0.5;
    for (int i = 0; i < n; ++i) {
      gx[i] = std::exp(-(i - u) * (i - u) * inv2s2);
      gy[i] = std::exp(-(i - v) * (i - v) * inv2s2);
    }
    float* m = t.heatmaps.data() + static_cast<size_t>(k) * n * n;
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) m[j * n + i] = static_cast<float>(gy[j] * gx[i]);
    t.target_weight[k] = static_cast<float>(w);
  }
  return t;
}

StatusOr<DecodedHand> HeatmapCodec::Decode(const float* heat, size_t num_floats) const {
  GPOS_ASSIGN_OR_RETURN(std::vector<DecodedHand> d, DecodeBatch(heat, num_floats, 1));
  return d[0];
}

StatusOr<std::vector<DecodedHand>> HeatmapCodec::DecodeBatch(const float* heat, size_t num_floats,
                                                             int num_hands) const {
  const int n = options_.heatmap_size;
  if (num_hands < 0)
    return InvalidArgumentError("heatmap decode: num_hands must be >= 0, got " +
                                std::to_string(num_hands));
  const size_t expected = heatmaps_size() * static_cast<size_t>(num_hands);
  if (num_floats != expected)
    return InvalidArgumentError("heatmap decode: heat has " + std::to_string(num_floats) +
                                " floats, expected num_hands x 21 x " + std::to_string(n) + " x " +
                                std::to_string(n) + " = " + std::to_string(expected));
  if (heat == nullptr && expected > 0) return InvalidArgumentError("heatmap decode: heat is null");
  const double stride = options_.stride_px();
  std::vector<DecodedHand> out(num_hands);
  for (int h = 0; h < num_hands; ++h)
    for (int k = 0; k < kNumHandKeypoints; ++k) {
      const float* m = heat + (static_cast<size_t>(h) * kNumHandKeypoints + k) * n * n;
      const MapPeak p = DecodeSingleMap(m, n, blur_kernel_);
      out[h].points_px[k] = Vec2d((p.u + 0.5) * stride, (p.v + 0.5) * stride);
      out[h].confidence[k] = p.value;
    }
  return out;
}

StatusOr<HandKeypoints2d> MapPointsToFrame(const HandKeypoints2d& points_crop_px,
                                           const cv::Matx23d& crop_from_frame) {
  const cv::Matx23d& A = crop_from_frame;
  const double det = A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0);
  for (int i = 0; i < 6; ++i)
    if (!std::isfinite(A.val[i]))
      return InvalidArgumentError("MapPointsToFrame: crop_from_frame has a non-finite entry");
  if (!(std::abs(det) > 1e-12))
    return InvalidArgumentError("MapPointsToFrame: crop_from_frame is singular (det " + Num(det) +
                                ")");
  HandKeypoints2d out;
  for (int k = 0; k < kNumHandKeypoints; ++k) {
    const double qx = points_crop_px[k].x() - A(0, 2), qy = points_crop_px[k].y() - A(1, 2);
    out[k] = Vec2d((A(1, 1) * qx - A(0, 1) * qy) / det, (-A(1, 0) * qx + A(0, 0) * qy) / det);
  }
  return out;
}

}  // namespace gpos::hands
