// gpos/train/detector_metrics.cc: see the header.
#include "gpos/train/detector_metrics.h"

#include <algorithm>
#include <utility>

#include "gpos/core/hand.h"
#include "gpos/eval/coco_map.h"
#include "gpos/eval/stats.h"

namespace gpos::train {

Json DetectorMetrics::ToJson() const {
  return Json{{"hand_map50", hand_map50},
              {"hand_map50_95", hand_map50_95},
              {"angle_mae_deg", angle_mae_deg},
              {"angle_p95_deg", angle_p95_deg},
              {"assoc_acc", assoc_acc},
              {"patient_filter_acc", patient_filter_acc},
              {"det_rate", det_rate},
              {"counts",
               {{"images", images}, {"gt_hands", gt_hands}, {"ignored_hands", ignored_hands},
                {"matched_hands", matched_hands}, {"detected_hands", detected_hands}}},
              {"extra", {{"body_map50", body_map50}, {"bed_map50", bed_map50},
                         {"matched_iou_median", matched_iou_median}, {"size_bias", size_bias},
                         {"patient_as_technician", patient_as_technician},
                         {"technician_as_patient", technician_as_patient}}}};
}

StatusOr<DetectorMetrics> EvaluateDetector(const std::vector<data::DetectionSample>& gt,
                                           const std::vector<std::vector<detector::Detection>>& dets,
                                           const DetectorMetricsOptions& options) {
  if (gt.size() != dets.size())
    return InvalidArgumentError("detector metrics: " + std::to_string(gt.size()) + " images but " +
                                std::to_string(dets.size()) + " detection lists");
  if (gt.empty()) return InvalidArgumentError("detector metrics: no images");
  DetectorMetrics m;
  m.images = static_cast<int>(gt.size());
  std::vector<eval::GtBox> gts;
  std::vector<eval::DetBox> dbs;
  eval::CocoEvalOptions coco;
  std::vector<double> angle_err, match_iou, size_err;
  int assoc_n = 0, assoc_ok = 0, patient_ok = 0, img_with_hand = 0, img_found = 0;
  for (size_t i = 0; i < gt.size(); ++i) {
    const int64_t id = static_cast<int64_t>(i) + 1;
    coco.image_ids.push_back(id);
    const auto& objs = gt[i].objects;
    std::vector<int> gt_hands;
    std::vector<int> ignored_hands;
    for (int k = 0; k < static_cast<int>(objs.size()); ++k) {
      const bool ignore = objs[k].category == data::kHand && objs[k].visible_fraction < data::kMinVisibleFraction;
      gts.push_back({id, objs[k].category, objs[k].box, objs[k].box.area(), ignore});
      if (objs[k].category == data::kHand) (ignore ? ignored_hands : gt_hands).push_back(k);
    }
    m.ignored_hands += static_cast<int>(ignored_hands.size());
    for (const detector::Detection& d : dets[i]) dbs.push_back({id, d.category, d.box, d.score});
    m.gt_hands += static_cast<int>(gt_hands.size());

    std::vector<int> hand_dets;
    for (int k = 0; k < static_cast<int>(dets[i].size()); ++k)
      if (dets[i][k].category == data::kHand && dets[i][k].score >= options.score_threshold)
        hand_dets.push_back(k);
    std::stable_sort(hand_dets.begin(), hand_dets.end(),
                     [&](int a, int b) { return dets[i][a].score > dets[i][b].score; });
    m.detected_hands += static_cast<int>(hand_dets.size());
    if (!gt_hands.empty()) {
      ++img_with_hand;
      if (!hand_dets.empty()) ++img_found;
    }
    std::vector<char> taken(objs.size(), 0);
    // The untaken GT hand (with a known angle, if asked) overlapping `box` most, by at least min_iou.
    auto best_untaken = [&](const Box2d& box, double min_iou, bool need_angle) -> std::pair<int, double> {
      int best = -1;
      double best_iou = min_iou;
      for (int g : gt_hands) {
        if (taken[g] || (need_angle && !objs[g].angle_deg)) continue;
        const double iou = IoU(box, objs[g].box);
        if (iou >= best_iou) {
          best_iou = iou;
          best = g;
        }
      }
      return {best, best_iou};
    };
    for (int k : hand_dets) {
      const detector::Detection& d = dets[i][k];
      const auto [best, best_iou] = best_untaken(d.box, options.match_iou, false);
      if (best < 0) {
        // A loose overlap with a hand no other detection took: the runtime crops it all the same.
        const int loose = best_untaken(d.box, options.crop_error_min_iou, true).first;
        if (loose >= 0)
          m.crop_errors.push_back(MeasureCropGeometryError(objs[loose].box, *objs[loose].angle_deg, d.box,
                                                           d.angle_deg, options.crop_scale));
        // A detection of a hidden (ignored) hand is neither a match nor counted against the model.
        for (int g : ignored_hands)
          if (IoU(d.box, objs[g].box) >= options.match_iou) {
            --m.detected_hands;
            break;
          }
        continue;
      }
      taken[best] = 1;
      ++m.matched_hands;
      match_iou.push_back(best_iou);
      {
        const Box2d& gb = objs[best].box;
        const double gs = std::max(1.0, std::max(gb.width(), gb.height()));
        size_err.push_back((d.box.width() + d.box.height() - gb.width() - gb.height()) / (2 * gs));
      }
      const data::DetObject& g = objs[best];
      if (g.angle_deg) {
        angle_err.push_back(AngleDiffDeg(d.angle_deg, *g.angle_deg));
        m.crop_errors.push_back(MeasureCropGeometryError(g.box, *g.angle_deg, d.box, d.angle_deg, options.crop_scale));
      }
      if (d.is_patient == g.is_patient) ++patient_ok;
      else if (g.is_patient) ++m.patient_as_technician;  // unsafe direction: a patient hand kept
      else ++m.technician_as_patient;                     // safe direction: a technician hand dropped
      if (g.body_index >= 0) {
        ++assoc_n;
        if (d.body_index >= 0) {
          const Box2d& db = dets[i][d.body_index].box;
          int best_body = -1;
          double bi = 0.5;
          for (int b = 0; b < static_cast<int>(objs.size()); ++b) {
            if (objs[b].category != data::kBody) continue;
            const double iou = IoU(db, objs[b].box);
            if (iou >= bi) {
              bi = iou;
              best_body = b;
            }
          }
          if (best_body == g.body_index) ++assoc_ok;
        }
      }
    }
  }
  auto ap = [&](int cat, double* ap50, double* ap5095) -> Status {
    bool any = std::any_of(gts.begin(), gts.end(), [&](const eval::GtBox& g) { return g.category_id == cat; });
    if (!any) return OkStatus();
    eval::CocoEvalOptions o = coco;
    o.only_category = cat;
    GPOS_ASSIGN_OR_RETURN(eval::CocoStats s, eval::EvaluateCocoBoxes(gts, dbs, o));
    if (ap50) *ap50 = s.map50();
    if (ap5095) *ap5095 = s.map50_95();
    return OkStatus();
  };
  GPOS_RETURN_IF_ERROR(ap(data::kHand, &m.hand_map50, &m.hand_map50_95));
  GPOS_RETURN_IF_ERROR(ap(data::kBody, &m.body_map50, nullptr));
  GPOS_RETURN_IF_ERROR(ap(data::kBed, &m.bed_map50, nullptr));
  if (!angle_err.empty()) {
    GPOS_ASSIGN_OR_RETURN(m.angle_mae_deg, eval::Mean(angle_err));
    GPOS_ASSIGN_OR_RETURN(m.angle_p95_deg, eval::Percentile(angle_err, 95.0));
  }
  if (!match_iou.empty()) {
    GPOS_ASSIGN_OR_RETURN(m.matched_iou_median, eval::Percentile(match_iou, 50.0));
    GPOS_ASSIGN_OR_RETURN(m.size_bias, eval::Mean(size_err));
  }
  if (assoc_n > 0) m.assoc_acc = static_cast<double>(assoc_ok) / assoc_n;
  if (m.matched_hands > 0) m.patient_filter_acc = static_cast<double>(patient_ok) / m.matched_hands;
  if (img_with_hand > 0) m.det_rate = static_cast<double>(img_found) / img_with_hand;
  return m;
}

}  // namespace gpos::train
