// gpos/pipeline/draw.cc: see the header.
#include "gpos/pipeline/draw.h"

#include <cmath>
#include <cstdio>
#include <string>
#include <opencv2/imgproc.hpp>

#include "gpos/core/hand.h"
#include "gpos/stages/detector/draw.h"

namespace gpos::pipeline {

namespace {
cv::Point2d P(const Vec2d& p) { return {p.x(), p.y()}; }
void Text(cv::Mat* img, const std::string& s, cv::Point at, const cv::Scalar& colour,
          double scale = 0.42) {
  cv::putText(*img, s, at + cv::Point(1, 1), cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0),
              2, cv::LINE_AA);
  cv::putText(*img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}
void Skeleton(cv::Mat* img, const HandKeypoints2d& kp, const cv::Scalar& colour) {
  const auto& parents = HandKeypointParents();
  for (int k = 1; k < kNumHandKeypoints; ++k)
    cv::line(*img, P(kp[parents[k]]), P(kp[k]), colour, 1, cv::LINE_AA);
}
// "OK 0.97", or with dual crops both scores, the detector crop's | the refined crop's: "OK 0.05|0.50".
std::string OkText(const HandResult& h) {
  char t[48];
  if (std::isfinite(h.ok_score_refined_crop))
    std::snprintf(t, sizeof(t), "OK %.2f|%.2f", h.ok_score_detector_crop, h.ok_score_refined_crop);
  else
    std::snprintf(t, sizeof(t), "OK %.2f", h.est.ok_prob);
  return t;
}
}  // namespace

void DrawFrameResult(const FrameResult& r, cv::Mat* img, double ok_threshold) {
  detector::DrawDetections(r.detections, 0.0f, img);
  for (size_t i = 0; i < r.hands.size(); ++i) {
    const HandResult& h = r.hands[i];
    const cv::Point top(static_cast<int>(h.det.box.x0), static_cast<int>(h.det.box.y0) - 4);
    if (!h.technician) {
      // Estimated only in frames with a technician's OK (PipelineOptions::max_patient_hands); one
      // showing the OK is drawn red: the workflow counts it raised as a second operator.
      std::string label = h.track_id > 0 ? "patient #" + std::to_string(h.track_id) : "patient";
      const bool ok = h.estimated && h.est.ok_prob >= ok_threshold;
      if (h.estimated) {
        label += " " + OkText(h);
        Skeleton(img, h.est.keypoints_frame_px, ok ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 140, 255));
      }
      Text(img, label, top, ok ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 140, 255));
      continue;
    }
    const std::string id = h.track_id > 0 ? "#" + std::to_string(h.track_id) + " " : "";
    const std::string label = h.estimated ? id + OkText(h) : id;
    // Yellow when only one crop of two shows the OK (a second hand to the workflow, never an
    // operator); with one crop scored ok_score_either() is the OK score itself.
    const bool ok = h.estimated && h.est.ok_prob >= ok_threshold;
    const bool one_crop_ok = h.estimated && !ok && h.ok_score_either() >= ok_threshold;
    Text(img, label, top,
         ok ? cv::Scalar(0, 255, 0) : one_crop_ok ? cv::Scalar(0, 220, 255) : cv::Scalar(220, 220, 220));
    if (!h.estimated) continue;
    Skeleton(img, h.est.keypoints_frame_px, cv::Scalar(0, 230, 0));
    cv::circle(*img, P(h.ring_px_smoothed), 3, cv::Scalar(0, 230, 255), -1, cv::LINE_AA);
    if (h.depth.n_used > 0)
      cv::circle(*img, P(h.ring_px),
                 static_cast<int>(std::lround(RingDepthRadiusPx(h.ring_radius_px))),
                 h.depth.valid ? cv::Scalar(0, 230, 255) : cv::Scalar(0, 0, 255), 1, cv::LINE_AA);
    if (!ok) continue;
    const cv::Point below(static_cast<int>(h.det.box.x0), static_cast<int>(h.det.box.y1) + 14);
    char t[96];
    if (h.target_scanner_mm_smoothed) {
      const Vec3d& m = *h.target_scanner_mm_smoothed;
      std::snprintf(t, sizeof(t), "%s%.0f, %.0f, %.0f mm",
                    h.target_source == "depth" ? "" : "FALLBACK ", m.x(), m.y(), m.z());
      Text(img, t, below,
           h.target_source == "depth" ? cv::Scalar(0, 230, 255) : cv::Scalar(0, 0, 255));
    } else {
      Text(img, "no target: " + h.no_target_reason, below, cv::Scalar(0, 0, 255), 0.38);
    }
  }
  char status[160];
  if (r.detector_ran)
    std::snprintf(status, sizeof(status),
                  "frame %lld  technician %d  patient %d  best OK %.2f  %.1f ms",
                  static_cast<long long>(r.frame_id), r.n_technician, r.n_patient, r.max_ok_score,
                  r.stage_ms.count("total") ? r.stage_ms.at("total") : 0.0);
  else
    std::snprintf(status, sizeof(status), "frame %lld  idle (detector skipped by the duty cycle)",
                  static_cast<long long>(r.frame_id));
  Text(img, status, cv::Point(8, 18), cv::Scalar(255, 255, 255), 0.5);
}

}  // namespace gpos::pipeline
