// gpos/sim/preview.cc: truth overlays and contact sheets.
#include "gpos/sim/preview.h"

#include <opencv2/imgproc.hpp>
#include <algorithm>
#include <atomic>
#include <thread>

namespace gpos::sim {
namespace {

cv::Point P(const Vec2d& v) { return cv::Point(static_cast<int>(std::lround(v.x())), static_cast<int>(std::lround(v.y()))); }
cv::Rect R(const Box2d& b) {
  return cv::Rect(P(Vec2d(b.x0, b.y0)), P(Vec2d(b.x1, b.y1)));
}
const cv::Scalar kPatient(60, 60, 235), kTech(80, 220, 80), kBed(0, 220, 255), kRing(255, 0, 255);

}  // namespace

void DrawTruth(cv::Mat& img, const FrameTruth& t) {
  cv::rectangle(img, R(t.bed_box), kBed, 1, cv::LINE_AA);
  for (const BodyTruth& b : t.bodies)
    cv::rectangle(img, R(b.box), b.role == Role::kPatient ? kPatient : kTech, 1, cv::LINE_AA);
  const auto& parents = HandKeypointParents();
  for (const HandTruth& h : t.hands) {
    cv::Scalar c = h.role == Role::kPatient ? kPatient : kTech;
    cv::rectangle(img, R(h.box), c, 2, cv::LINE_AA);
    Vec2d centre = h.box.center();
    // Association: hand centre -> hand centre + vector (= the body centre).
    cv::line(img, P(centre), P(centre + h.assoc_px), c, 1, cv::LINE_AA);
    // Angle arrow: the wrist -> middle-MCP direction.
    double len = std::max(12.0, 0.6 * std::max(h.box.width(), h.box.height()));
    cv::arrowedLine(img, P(centre), P(centre + AngleToDirection(h.angle_deg) * len), cv::Scalar(255, 255, 255), 1,
                    cv::LINE_AA, 0, 0.3);
    for (int k = 1; k < kNumHandKeypoints; ++k)
      cv::line(img, P(h.keypoints_px[k]), P(h.keypoints_px[parents[k]]), cv::Scalar(255, 200, 0), 1, cv::LINE_AA);
    for (int k = 0; k < kNumHandKeypoints; ++k)
      cv::circle(img, P(h.keypoints_px[k]), 1, h.keypoint_visible[k] ? cv::Scalar(0, 255, 255) : cv::Scalar(0, 0, 255),
                 -1, cv::LINE_AA);
    if (h.ring_center_px) {
      cv::drawMarker(img, P(*h.ring_center_px), kRing, cv::MARKER_CROSS, 10, 1, cv::LINE_AA);
    }
    cv::putText(img, GestureName(h.gesture), P(Vec2d(h.box.x0, h.box.y0 - 3)), cv::FONT_HERSHEY_PLAIN, 0.8, c, 1,
                cv::LINE_AA);
  }
}

cv::Mat ColorizeDepth(const cv::Mat& depth, double near_mm, double far_mm) {
  cv::Mat norm;
  depth.convertTo(norm, CV_8U, -255.0 / (far_mm - near_mm), 255.0 * far_mm / (far_mm - near_mm));
  cv::Mat colour;
  cv::applyColorMap(norm, colour, cv::COLORMAP_TURBO);
  colour.setTo(cv::Scalar(0, 0, 0), depth == 0);
  return colour;
}

cv::Mat PreviewTile(const SimFrame& f) {
  const cv::Mat& colour = f.frame.color;
  int W = colour.cols, H = colour.rows;
  int side = W / 2;
  cv::Mat tile(H, W + side, CV_8UC3, cv::Scalar(30, 30, 30));
  cv::Mat annotated = colour.clone();
  DrawTruth(annotated, f.truth);
  annotated.copyTo(tile(cv::Rect(0, 0, W, H)));
  cv::Mat depth_small;
  cv::resize(ColorizeDepth(f.frame.depth), depth_small, cv::Size(side, H / 2), 0, 0, cv::INTER_NEAREST);
  depth_small.copyTo(tile(cv::Rect(W, 0, side, H / 2)));
  // Zooms of the first two hands (raw pixels, 3x, nearest neighbour: what a network sees).
  int zoom = side / 2;
  // Technician hands first, OK-like ones before the others, then patient hands.
  std::vector<const HandTruth*> order;
  for (const HandTruth& h : f.truth.hands) order.push_back(&h);
  std::stable_sort(order.begin(), order.end(), [](const HandTruth* a, const HandTruth* b) {
    auto rank = [](const HandTruth* h) { return (h->role == Role::kTechnician ? 0 : 2) + (h->ring_center_px ? 0 : 1); };
    return rank(a) < rank(b);
  });
  for (size_t i = 0; i < std::min<size_t>(2, order.size()); ++i) {
    const HandTruth& h = *order[i];
    int src = zoom / 3;
    Vec2d c = h.box.center();
    cv::Rect r(static_cast<int>(c.x()) - src / 2, static_cast<int>(c.y()) - src / 2, src, src);
    r &= cv::Rect(0, 0, W, H);
    if (r.area() <= 0) continue;
    cv::Mat z;
    cv::resize(colour(r), z, cv::Size(zoom, zoom), 0, 0, cv::INTER_NEAREST);
    z.copyTo(tile(cv::Rect(W + static_cast<int>(i) * zoom, H / 2, zoom, zoom)));
    cv::putText(tile, std::string(RoleName(h.role)) + " " + GestureName(h.gesture),
                cv::Point(W + static_cast<int>(i) * zoom + 3, H / 2 + zoom - 5), cv::FONT_HERSHEY_PLAIN, 0.8,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
  char caption[256];
  std::snprintf(caption, sizeof(caption), "%s light, gloves %s, %s coil", f.truth.lighting.c_str(), f.truth.gloves.c_str(),
                f.truth.coil.c_str());
  int y0 = H / 2 + zoom + 18;
  cv::putText(tile, caption, cv::Point(W + 6, y0), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(230, 230, 230), 1, cv::LINE_AA);
  std::snprintf(caption, sizeof(caption), "camera %.2f m, %zu hands, label %s", f.truth.camera_height_m,
                f.truth.hands.size(), f.truth.okay ? "OKAY" : "non-okay");
  cv::putText(tile, caption, cv::Point(W + 6, y0 + 20), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(230, 230, 230), 1,
              cv::LINE_AA);
  if (f.truth.center_scanner_mm) {
    std::snprintf(caption, sizeof(caption), "ring (scanner) %.0f, %.0f, %.0f mm", f.truth.center_scanner_mm->x(),
                  f.truth.center_scanner_mm->y(), f.truth.center_scanner_mm->z());
    cv::putText(tile, caption, cv::Point(W + 6, y0 + 40), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 120, 255), 1,
                cv::LINE_AA);
  }
  return tile;
}

StatusOr<cv::Mat> RenderPreviewSheet(const PreviewOptions& o) {
  GPOS_RETURN_IF_ERROR(o.domain.Validate());
  if (o.count < 1 || o.count > 64) return InvalidArgumentError("--count must be in [1, 64]");
  if (o.columns < 1) return InvalidArgumentError("--columns must be >= 1");
  std::vector<SimFrame> frames(o.count);
  auto make = [&](int i) {
    Rng rng = Rng(o.seed).Fork(static_cast<uint64_t>(i));
    DomainOptions d = o.domain;
    SceneIntent in;
    switch (i % 6) {
      case 0: in.technician_ok = true; if (d.lighting == "random") d.lighting = "normal"; break;
      case 1: in.patient_ok = true; in.technicians = 1; if (d.lighting == "random") d.lighting = "dim"; break;
      case 2: in.technician_ok = true; in.technicians = 2; if (d.gloves == "random") d.gloves = "blue"; break;
      case 3: in.technician_ok = true; if (d.lighting == "random") d.lighting = "dark"; break;
      case 4: in.technicians = 2; in.technician_gesture = Gesture::kAlmostOk; break;
      default: in.technician_ok = rng.Bernoulli(0.5); if (d.gloves == "random") d.gloves = "black"; break;
    }
    SceneSpec s = SampleScene(d, in, rng);
    Rng sensor = rng.Fork(0xC0FFEE);
    frames[i] = RenderSimFrame(s, i, Timestamp::FromSeconds(i / 30.0), sensor, 1);
  };
  std::vector<std::thread> pool;
  std::atomic<int> next{0};
  auto worker = [&] { for (int i = next++; i < o.count; i = next++) make(i); };
  for (int t = 1; t < o.threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  std::vector<cv::Mat> tiles;
  for (const SimFrame& f : frames) tiles.push_back(PreviewTile(f));
  int cols = std::min(o.columns, o.count);
  int rows = (o.count + cols - 1) / cols;
  int tw = tiles[0].cols, th = tiles[0].rows;
  cv::Mat sheet(rows * th, cols * tw, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int i = 0; i < o.count; ++i) tiles[i].copyTo(sheet(cv::Rect((i % cols) * tw, (i / cols) * th, tw, th)));
  return sheet;
}

}  // namespace gpos::sim
