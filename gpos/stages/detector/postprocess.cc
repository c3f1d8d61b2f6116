// gpos/stages/detector/postprocess.cc: NMS, hand-to-body association, patient rule.
#include "gpos/stages/detector/postprocess.h"

#include <algorithm>
#include <numeric>

#include "gpos/core/hand.h"

namespace gpos::detector {

std::vector<int> Nms(const std::vector<Box2d>& boxes, const std::vector<float>& scores,
                     double iou_threshold) {
  const int n = static_cast<int>(boxes.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return scores[a] > scores[b]; });
  std::vector<double> area(n);
  for (int i = 0; i < n; ++i) area[i] = boxes[i].area();
  std::vector<char> suppressed(n, 0);
  std::vector<int> keep;
  for (int oi = 0; oi < n; ++oi) {
    const int i = order[oi];
    if (suppressed[i]) continue;
    keep.push_back(i);
    const Box2d& a = boxes[i];
    for (int oj = oi + 1; oj < n; ++oj) {
      const int j = order[oj];
      if (suppressed[j]) continue;
      const Box2d& b = boxes[j];
      const double iw = std::min(a.x1, b.x1) - std::max(a.x0, b.x0);
      if (iw <= 0) continue;
      const double ih = std::min(a.y1, b.y1) - std::max(a.y0, b.y0);
      if (ih <= 0) continue;
      const double inter = iw * ih;
      const double uni = area[i] + area[j] - inter;
      if (uni > 0 && inter / uni > iou_threshold) suppressed[j] = 1;
    }
  }
  return keep;
}

std::vector<Detection> NmsPerCategory(const std::vector<Detection>& dets, double iou_threshold) {
  std::vector<Detection> out;
  std::vector<int> cats;
  for (const Detection& d : dets)
    if (std::find(cats.begin(), cats.end(), d.category) == cats.end()) cats.push_back(d.category);
  for (int c : cats) {
    std::vector<int> idx;
    std::vector<Box2d> boxes;
    std::vector<float> scores;
    for (int i = 0; i < static_cast<int>(dets.size()); ++i)
      if (dets[i].category == c) {
        idx.push_back(i);
        boxes.push_back(dets[i].box);
        scores.push_back(dets[i].score);
      }
    for (int k : Nms(boxes, scores, iou_threshold)) out.push_back(dets[idx[k]]);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const Detection& a, const Detection& b) { return a.score > b.score; });
  return out;
}

namespace {
constexpr double kAttachMargin = 0.0;  // of the body box's larger side
}  // namespace

void AttachHandsAndMarkPatient(std::vector<Detection>* dets, double patient_threshold) {
  std::vector<int> body_idx;
  std::vector<Box2d> bodies;
  int bed = -1;
  for (int i = 0; i < static_cast<int>(dets->size()); ++i) {
    const Detection& d = (*dets)[i];
    if (d.category == 2) {
      body_idx.push_back(i);
      bodies.push_back(d.box);
    } else if (d.category == 3 && (bed < 0 || d.score > (*dets)[bed].score)) {
      bed = i;
    }
  }
  for (int b : body_idx)
    (*dets)[b].is_patient = bed >= 0 && IsPatientBody((*dets)[b].box, (*dets)[bed].box, patient_threshold);
  for (Detection& d : *dets) {
    if (d.category != 1) continue;
    int k = AssociateHand(d.box, d.assoc_px, bodies);
    const Vec2d target = d.box.center() + d.assoc_px;
    // The vector must land on (or near) the body it picks: a hand whose own body was not detected
    // (a technician outside the frame or missed by the detector) is not given to whichever body
    // is nearest — the patient, usually.
    if (k >= 0 && !bodies[k].Contains(target, kAttachMargin * std::max(bodies[k].width(), bodies[k].height())))
      k = -1;
    d.body_index = k < 0 ? -1 : body_idx[k];
    if (d.body_index >= 0)
      d.is_patient = (*dets)[d.body_index].is_patient;
    else  // owner not detected: the patient's when its body would lie on the bed (conservative)
      d.is_patient = bed >= 0 && (*dets)[bed].box.Contains(target);
  }
}

}  // namespace gpos::detector
