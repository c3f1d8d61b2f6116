// gpos/pipeline/bore_zone.cc
#include "gpos/pipeline/bore_zone.h"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "gpos/pipeline/target_geometry.h"

namespace gpos::pipeline {

bool BoreZone::Contains(const Vec3d& p) const {
  if (!p.allFinite()) return false;
  return p.z() >= face_z_mm - front_mm && p.z() <= face_z_mm + inside_mm &&
         std::hypot(p.x(), p.y()) <= radius_mm + margin_mm;
}

bool BoreZone::InLoadEnvelope(const Vec3d& p, double top) const {
  const double above = p.y() - top;
  return std::fabs(p.x()) <= table_half_width_mm && above >= -load_below_mm && above <= load_height_mm;
}

Status BoreZone::Validate() const {
  if (!std::isfinite(face_z_mm)) return InvalidArgumentError("bore zone: face_z_mm must be finite");
  for (double v : {radius_mm, margin_mm, front_mm, inside_mm, table_half_width_mm, load_height_mm, load_below_mm})
    if (!(v >= 0) || !std::isfinite(v))
      return InvalidArgumentError("bore zone: radius, margin, front and inside must be finite and >= 0");
  if (radius_mm + margin_mm <= 0 || front_mm + inside_mm <= 0)
    return InvalidArgumentError("bore zone: the zone is empty (radius + margin and front + inside must be > 0)");
  return OkStatus();
}

std::string BoreZoneCheck::Describe() const {
  if (intrusions.empty()) return "";
  const BoreZoneIntrusion& i = intrusions[0];
  char b[200];
  std::snprintf(b, sizeof(b), "technician hand (track %lld) in the bore-entry zone at (%.0f, %.0f, %.0f) mm, %.0f mm %s the bore face",
                static_cast<long long>(i.track_id), i.point_scanner_mm.x(), i.point_scanner_mm.y(), i.point_scanner_mm.z(),
                std::fabs(i.front_mm), i.front_mm >= 0 ? "in front of" : "inside");
  std::string s = b;
  if (intrusions.size() > 1) s += " + " + std::to_string(intrusions.size() - 1) + " more";
  return s;
}

BoreZoneCheck CheckBoreZone(const FrameResult& r, const cv::Mat& depth, const PinholeCamera& camera,
                            const std::optional<Isometry3d>& T, const BoreZone& zone,
                            std::optional<double> table_top_y_mm, const BoreZoneOptions& o) {
  BoreZoneCheck c;
  if (!T) {
    c.reason = "no calibration";
    return c;
  }
  if (depth.empty() || depth.type() != CV_16UC1) {
    c.reason = "no depth";
    return c;
  }
  if (Status s = zone.Validate(); !s.ok()) {
    c.reason = s.message();
    return c;
  }
  c.checked = true;
  std::vector<uint16_t> buf;
  for (size_t k = 0; k < r.hands.size(); ++k) {
    const HandResult& h = r.hands[k];
    if (!h.technician || h.det.category != 1) continue;
    const Box2d& b = h.det.box;
    const int x0 = std::max(0, static_cast<int>(std::floor(b.x0))), y0 = std::max(0, static_cast<int>(std::floor(b.y0)));
    const int x1 = std::min(depth.cols, static_cast<int>(std::ceil(b.x1))), y1 = std::min(depth.rows, static_cast<int>(std::ceil(b.y1)));
    buf.clear();
    for (int y = y0; y < y1; ++y) {
      const uint16_t* row = depth.ptr<uint16_t>(y);
      for (int x = x0; x < x1; ++x)
        if (row[x]) buf.push_back(row[x]);
    }
    if (static_cast<int>(buf.size()) < o.min_valid_pixels) {
      ++c.hands_unlocated;
      continue;
    }
    const size_t q = std::min(buf.size() - 1, static_cast<size_t>(o.near_percentile / 100.0 * buf.size()));
    std::nth_element(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(q), buf.end());
    const std::optional<Vec3d> p = PixelDepthToScanner_mm(camera, *T, b.center(), buf[q]);
    if (!p) {
      ++c.hands_unlocated;
      continue;
    }
    if (table_top_y_mm && zone.InLoadEnvelope(*p, *table_top_y_mm)) {
      ++c.hands_on_table;
      continue;
    }
    ++c.hands_checked;
    if (zone.Contains(*p)) c.intrusions.push_back({static_cast<int>(k), h.track_id, *p, zone.FrontDistance(*p)});
  }
  return c;
}

}  // namespace gpos::pipeline
