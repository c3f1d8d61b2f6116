// gpos/pipeline/depth_reading.cc: disc sampling, layer split (2-means), MAD rejection.
#include "gpos/pipeline/depth_reading.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>

#include "gpos/core/frame.h"

namespace gpos::pipeline {
namespace {

// Fraction of readings in the middle half between the two groups' medians above which the
// readings are one wide layer rather than two layers bridged by flying pixels.
constexpr double kMaxBridgeFraction = 0.15;
constexpr int kMaxLayerRounds = 8;
constexpr double kMadToSigma = 1.4826;

std::string Fmt(const char* fmt, double a, double b = 0, double c = 0, double d = 0) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), fmt, a, b, c, d);
  return buf;
}

// Median of a sorted, non-empty range.
double SortedMedian(const double* v, size_t n) {
  return (n % 2 == 1) ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Exact 1D 2-means of sorted values: the split index k (near = [0, k), far = [k, n)) that
// minimises the summed squared deviations. Requires n >= 2.
size_t BestSplit(const std::vector<double>& v) {
  const size_t n = v.size();
  std::vector<double> s(n + 1, 0.0), s2(n + 1, 0.0);
  for (size_t i = 0; i < n; ++i) {
    s[i + 1] = s[i] + v[i];
    s2[i + 1] = s2[i] + v[i] * v[i];
  }
  size_t best_k = 1;
  double best = std::numeric_limits<double>::infinity();
  for (size_t k = 1; k < n; ++k) {
    const double nl = static_cast<double>(k), nr = static_cast<double>(n - k);
    const double sl = s[k], sr = s[n] - s[k];
    const double cost = (s2[k] - sl * sl / nl) + (s2[n] - s2[k] - sr * sr / nr);
    if (cost < best) {
      best = cost;
      best_k = k;
    }
  }
  return best_k;
}

void CollectDisc(const cv::Mat& depth, const Vec2d& c, double r, std::vector<double>* valid,
                 int* n_disc) {
  const double r2 = r * r;
  const int i0 = static_cast<int>(std::floor(c.x() - r - 0.5));
  const int i1 = static_cast<int>(std::ceil(c.x() + r - 0.5));
  const int j0 = static_cast<int>(std::floor(c.y() - r - 0.5));
  const int j1 = static_cast<int>(std::ceil(c.y() + r - 0.5));
  for (int j = j0; j <= j1; ++j) {
    const double dy = j + 0.5 - c.y();
    for (int i = i0; i <= i1; ++i) {
      const double dx = i + 0.5 - c.x();
      if (dx * dx + dy * dy > r2) continue;
      ++*n_disc;
      if (i < 0 || j < 0 || i >= depth.cols || j >= depth.rows) continue;
      const uint16_t d = depth.at<uint16_t>(j, i);
      if (d > 0) valid->push_back(static_cast<double>(d));
    }
  }
}

}  // namespace

Status DepthReadingOptions::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgumentError("DepthReadingOptions: " + m); };
  if (!(radius_px >= 1.0 && radius_px <= 32.0))
    return bad(Fmt("radius_px must be in [1, 32], got %g", radius_px));
  if (!(mad_k > 0 && std::isfinite(mad_k))) return bad(Fmt("mad_k must be > 0, got %g", mad_k));
  if (!(mad_floor_mm >= 0 && std::isfinite(mad_floor_mm)))
    return bad(Fmt("mad_floor_mm must be >= 0, got %g", mad_floor_mm));
  if (!(layer_gap_mm > 0 && std::isfinite(layer_gap_mm)))
    return bad(Fmt("layer_gap_mm must be > 0, got %g", layer_gap_mm));
  if (!(max_speckle_fraction >= 0 && max_speckle_fraction < min_far_layer_fraction &&
        min_far_layer_fraction <= 1.0))
    return bad(Fmt("need 0 <= max_speckle_fraction < min_far_layer_fraction <= 1, got %g and %g",
                   max_speckle_fraction, min_far_layer_fraction));
  if (!(min_valid_fraction >= 0 && min_valid_fraction <= 1))
    return bad(Fmt("min_valid_fraction must be in [0, 1], got %g", min_valid_fraction));
  if (min_pixels < 1) return bad(Fmt("min_pixels must be >= 1, got %g", min_pixels));
  if (!(max_spread_mm > 0)) return bad(Fmt("max_spread_mm must be > 0, got %g", max_spread_mm));
  if (!(min_depth_mm >= 0 && min_depth_mm < max_depth_mm && std::isfinite(max_depth_mm)))
    return bad(
        Fmt("need 0 <= min_depth_mm < max_depth_mm, got %g and %g", min_depth_mm, max_depth_mm));
  return OkStatus();
}

double RingDepthRadiusPx(double ring_radius_px) {
  if (!std::isfinite(ring_radius_px)) return 2.0;
  return std::clamp(0.35 * ring_radius_px, 2.0, 12.0);
}

DepthReading ReadDepthAt(const cv::Mat& depth, const Vec2d& px, const DepthReadingOptions& o) {
  DepthReading r;
  if (Status s = o.Validate(); !s.ok()) {
    r.reason = s.message();
    return r;
  }
  if (depth.empty()) {
    r.reason = "no depth image";
    return r;
  }
  if (depth.type() != CV_16UC1 || depth.dims != 2) {
    r.reason = "depth image must be CV_16UC1, got " + MatTypeName(depth.type());
    return r;
  }
  if (!px.allFinite()) {
    r.reason = "pixel is not finite";
    return r;
  }
  if (px.x() < 0 || px.y() < 0 || px.x() >= depth.cols || px.y() >= depth.rows) {
    r.reason = Fmt("outside the image (px %.1f, %.1f; image %gx%g)", px.x(), px.y(), depth.cols,
                   depth.rows);
    return r;
  }

  std::vector<double> s;
  CollectDisc(depth, px, o.radius_px, &s, &r.n_disc);
  if (o.exclude_nearer_than_mm) {
    const double lim = *o.exclude_nearer_than_mm;
    const size_t before = s.size();
    s.erase(std::remove_if(s.begin(), s.end(), [lim](double d) { return d < lim; }), s.end());
    r.n_excluded = static_cast<int>(before - s.size());
  }
  r.n_valid = static_cast<int>(s.size());
  const int n_considered = r.n_disc - r.n_excluded;
  r.valid_fraction = n_considered > 0 ? static_cast<double>(r.n_valid) / n_considered : 0.0;
  if (r.valid_fraction < o.min_valid_fraction || r.n_valid < o.min_pixels) {
    r.reason = o.exclude_nearer_than_mm
                   ? Fmt("too few valid pixels (%g of %g, %g more on the hand)", r.n_valid, n_considered, r.n_excluded)
                   : Fmt("too few valid pixels (%g of %g)", r.n_valid, r.n_disc);
    return r;
  }
  std::sort(s.begin(), s.end());

  // Layers: keep the far one (the surface through the ring), drop far speckle, refuse ambiguity.
  const double n_valid = static_cast<double>(r.n_valid);
  for (int round = 0; round < kMaxLayerRounds && s.size() >= 2; ++round) {
    const size_t n = s.size();
    const size_t k = BestSplit(s);
    const double med_near = SortedMedian(s.data(), k);
    const double med_far = SortedMedian(s.data() + k, n - k);
    const double sep = med_far - med_near;
    if (sep <= o.layer_gap_mm) break;
    const double lo = med_near + 0.25 * sep, hi = med_far - 0.25 * sep;
    const auto bridge =
        std::count_if(s.begin(), s.end(), [&](double v) { return v > lo && v < hi; });
    if (static_cast<double>(bridge) >= kMaxBridgeFraction * static_cast<double>(n)) break;
    const double n_near = static_cast<double>(k), n_far = static_cast<double>(n - k);
    if (n_far >= o.min_far_layer_fraction * n_valid && n_far >= o.min_pixels) {
      if (n_near > o.max_speckle_fraction * n_valid) r.far_layer_chosen = true;
      s.erase(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(k));
    } else if (n_far <= o.max_speckle_fraction * n_valid) {
      s.resize(k);
    } else {
      r.reason =
          Fmt("ambiguous layers: the far layer (%.0f mm) has %g of %g valid pixels, "
              "the near one (%.0f mm) the rest",
              med_far, n_far, n_valid, med_near);
      return r;
    }
  }

  // Median +- k robust sigmas.
  const double med = SortedMedian(s.data(), s.size());
  std::vector<double> dev(s.size());
  for (size_t i = 0; i < s.size(); ++i) dev[i] = std::abs(s[i] - med);
  std::sort(dev.begin(), dev.end());
  const double mad = SortedMedian(dev.data(), dev.size());
  const double window = o.mad_k * std::max(kMadToSigma * mad, o.mad_floor_mm);
  double sum = 0, sum2 = 0;
  int n_in = 0;
  for (double v : s) {
    if (std::abs(v - med) > window) continue;
    sum += v;
    ++n_in;
  }
  r.n_used = n_in;
  if (n_in > 0) {
    r.depth_mm = sum / n_in;
    for (double v : s)
      if (std::abs(v - med) <= window) sum2 += (v - r.depth_mm) * (v - r.depth_mm);
    r.spread_mm = std::sqrt(sum2 / n_in);
  }
  if (n_in < o.min_pixels) {
    r.reason =
        Fmt("too few inliers (%g of %g valid pixels, need %g)", n_in, r.n_valid, o.min_pixels);
    return r;
  }
  if (r.spread_mm > o.max_spread_mm) {
    r.reason = Fmt("spread %.1f mm > %g mm", r.spread_mm, o.max_spread_mm);
    return r;
  }
  if (r.depth_mm < o.min_depth_mm || r.depth_mm > o.max_depth_mm) {
    r.reason = Fmt("depth %.0f mm outside [%g, %g] mm", r.depth_mm, o.min_depth_mm, o.max_depth_mm);
    return r;
  }
  r.valid = true;
  return r;
}

std::optional<double> MedianDepthAt(const cv::Mat& depth, const std::vector<Vec2d>& pts_px,
                                    int radius_px, int min_valid_pixels) {
  if (depth.empty() || depth.type() != CV_16UC1 || depth.dims != 2 || radius_px < 0)
    return std::nullopt;
  std::vector<double> v;
  for (const Vec2d& p : pts_px) {
    if (!p.allFinite() || p.x() < 0 || p.y() < 0 || p.x() >= depth.cols || p.y() >= depth.rows)
      continue;
    int n_disc = 0;
    // + sqrt(1/2) so that radius 0 still takes the pixel that contains the point.
    CollectDisc(depth, p, radius_px + M_SQRT1_2 + 1e-9, &v, &n_disc);
  }
  if (v.empty() || static_cast<int>(v.size()) < min_valid_pixels) return std::nullopt;
  std::sort(v.begin(), v.end());
  return SortedMedian(v.data(), v.size());
}

}  // namespace gpos::pipeline
