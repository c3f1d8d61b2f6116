// gpos/stages/detector/detector_codec.cc: dense target encoding and peak decoding (layout in the
// header).
#include "gpos/stages/detector/detector_codec.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace gpos::detector {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
}  // namespace

Status DetectorCodecOptions::Validate() const {
  if (stride <= 0 || (stride & (stride - 1)) != 0)
    return InvalidArgumentError("detector codec: stride must be a power of two, got " +
                                std::to_string(stride));
  if (input_width_px <= 0 || input_height_px <= 0 || input_width_px % 16 != 0 ||
      input_height_px % 16 != 0)
    return InvalidArgumentError("detector codec: input size must be positive multiples of 16, got " +
                                std::to_string(input_width_px) + "x" +
                                std::to_string(input_height_px));
  if (!(assoc_scale_px > 0)) return InvalidArgumentError("detector codec: assoc_scale_px must be > 0");
  if (!(sigma_alpha > 0) || !(min_sigma_cells > 0))
    return InvalidArgumentError("detector codec: sigma_alpha and min_sigma_cells must be > 0");
  if (reg_radius_cells < 0 || reg_radius_cells > 3)
    return InvalidArgumentError("detector codec: reg_radius_cells must be in [0, 3], got " +
                                std::to_string(reg_radius_cells));
  return OkStatus();
}

DetectorCodec::DetectorCodec(DetectorCodecOptions options) : options_(options) {}

DetectorTargets DetectorCodec::Encode(const std::vector<CodecObject>& objects) const {
  const int gw = options_.grid_width(), gh = options_.grid_height();
  const int hw = gw * gh;
  const double s = options_.stride;
  DetectorTargets t;
  t.grid_w = gw;
  t.grid_h = gh;
  t.heat.assign(static_cast<size_t>(kNumDetectorClasses) * hw, 0.f);
  t.reg.assign(static_cast<size_t>(kNumRegChannels) * hw, 0.f);
  t.box_mask.assign(static_cast<size_t>(kNumDetectorClasses) * hw, 0.f);
  t.angle_mask.assign(hw, 0.f);
  t.assoc_mask.assign(hw, 0.f);
  // Area of the object owning each cell, per class (box channels) and for the hand-only channels.
  std::vector<double> owner_area(static_cast<size_t>(kNumDetectorClasses) * hw, -1.0);

  for (const CodecObject& o : objects) {
    if (o.class_index < 0 || o.class_index >= kNumDetectorClasses) continue;
    const double w = o.box.width(), h = o.box.height();
    if (!(w > 0.5) || !(h > 0.5)) continue;
    const Vec2d c = o.box.center() / s;  // cells
    const int ci = static_cast<int>(std::floor(c.x())), cj = static_cast<int>(std::floor(c.y()));
    if (ci < 0 || cj < 0 || ci >= gw || cj >= gh) continue;
    ++t.num_objects;
    // Heat: elliptical Gaussian centred on the centre cell (CenterNet puts the peak on the cell).
    const double sx = std::max(options_.min_sigma_cells, options_.sigma_alpha * w / s / 6.0);
    const double sy = std::max(options_.min_sigma_cells, options_.sigma_alpha * h / s / 6.0);
    const int rx = static_cast<int>(std::ceil(3 * sx)), ry = static_cast<int>(std::ceil(3 * sy));
    float* heat = t.heat.data() + static_cast<size_t>(o.class_index) * hw;
    for (int j = std::max(0, cj - ry); j <= std::min(gh - 1, cj + ry); ++j)
      for (int i = std::max(0, ci - rx); i <= std::min(gw - 1, ci + rx); ++i) {
        const double dx = i - ci, dy = j - cj;
        const float g = static_cast<float>(std::exp(-(dx * dx) / (2 * sx * sx) - (dy * dy) / (2 * sy * sy)));
        float& v = heat[j * gw + i];
        v = std::max(v, g);
      }
    // Regression cells.
    const double area = w * h;
    const int r = options_.reg_radius_cells;
    const double sin_a = o.angle_deg ? std::sin(*o.angle_deg * kDegToRad) : 0.0;
    const double cos_a = o.angle_deg ? std::cos(*o.angle_deg * kDegToRad) : 0.0;
    for (int j = std::max(0, cj - r); j <= std::min(gh - 1, cj + r); ++j)
      for (int i = std::max(0, ci - r); i <= std::min(gw - 1, ci + r); ++i) {
        const int k = j * gw + i;
        const size_t ck = static_cast<size_t>(o.class_index) * hw + k;
        if (owner_area[ck] >= 0 && owner_area[ck] <= area) continue;  // smaller object keeps it
        owner_area[ck] = area;
        auto reg = [&](int ch) -> float& { return t.reg[static_cast<size_t>(ch) * hw + k]; };
        const int b = kRegBox + 4 * o.class_index;
        reg(b + 0) = static_cast<float>(c.x() - (i + 0.5));
        reg(b + 1) = static_cast<float>(c.y() - (j + 0.5));
        reg(b + 2) = static_cast<float>(std::log(w / s));
        reg(b + 3) = static_cast<float>(std::log(h / s));
        t.box_mask[ck] = 1.f;
        if (o.class_index != 0) continue;  // angle and vector: hands only
        reg(kRegAngle) = static_cast<float>(sin_a);
        reg(kRegAngle + 1) = static_cast<float>(cos_a);
        t.angle_mask[k] = o.angle_deg ? 1.f : 0.f;
        const Vec2d a = o.assoc_px.value_or(Vec2d::Zero()) / options_.assoc_scale_px;
        reg(kRegAssoc) = static_cast<float>(a.x());
        reg(kRegAssoc + 1) = static_cast<float>(a.y());
        t.assoc_mask[k] = o.assoc_px ? 1.f : 0.f;
      }
  }
  return t;
}

std::vector<RawDetection> DetectorCodec::Decode(const float* out, float score_threshold, int top_k,
                                                bool apply_sigmoid) const {
  const int gw = options_.grid_width(), gh = options_.grid_height();
  const int hw = gw * gh;
  const double s = options_.stride;
  std::vector<RawDetection> dets;
  // The heat channels as probabilities.
  std::vector<float> prob(static_cast<size_t>(kNumDetectorClasses) * hw);
  for (size_t k = 0; k < prob.size(); ++k)
    prob[k] = apply_sigmoid ? 1.f / (1.f + std::exp(-out[k])) : out[k];
  for (int c = 0; c < kNumDetectorClasses; ++c) {
    const float* p = prob.data() + static_cast<size_t>(c) * hw;
    for (int j = 0; j < gh; ++j)
      for (int i = 0; i < gw; ++i) {
        const float v = p[j * gw + i];
        if (v < score_threshold) continue;
        bool peak = true;
        for (int dj = -1; dj <= 1 && peak; ++dj)
          for (int di = -1; di <= 1; ++di) {
            const int jj = j + dj, ii = i + di;
            if ((di == 0 && dj == 0) || jj < 0 || ii < 0 || jj >= gh || ii >= gw) continue;
            const float u = p[jj * gw + ii];
            // Strictly greater neighbours win; ties go to the first cell in raster order.
            if (u > v || (u == v && (dj < 0 || (dj == 0 && di < 0)))) {
              peak = false;
              break;
            }
          }
        if (!peak) continue;
        const int k = j * gw + i;
        auto reg = [&](int ch) { return static_cast<double>(out[static_cast<size_t>(3 + ch) * hw + k]); };
        RawDetection d;
        d.class_index = c;
        d.score = v;
        const int b = kRegBox + 4 * c;
        const double cx = (i + 0.5 + reg(b)) * s, cy = (j + 0.5 + reg(b + 1)) * s;
        const double w = std::exp(std::clamp(reg(b + 2), -8.0, 8.0)) * s;
        const double h = std::exp(std::clamp(reg(b + 3), -8.0, 8.0)) * s;
        d.box = Box2d{cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2};
        if (c == 0) {
          d.angle_deg = std::atan2(reg(kRegAngle), reg(kRegAngle + 1)) / kDegToRad;
          if (d.angle_deg <= -180.0) d.angle_deg += 360.0;
          d.assoc_px = Vec2d(reg(kRegAssoc), reg(kRegAssoc + 1)) * options_.assoc_scale_px;
        }
        dets.push_back(d);
      }
  }
  std::stable_sort(dets.begin(), dets.end(),
                   [](const RawDetection& a, const RawDetection& b) { return a.score > b.score; });
  if (top_k >= 0 && static_cast<int>(dets.size()) > top_k) dets.resize(top_k);
  return dets;
}

}  // namespace gpos::detector
