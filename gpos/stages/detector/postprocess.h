// gpos/stages/detector/postprocess.h: what follows decoding — non-maximum suppression, attaching
// each hand to a body with its association vector, and the patient rule with the detected bed.
//
// All coordinates are in pixels of one image (x right, y down), boxes xyxy.
//
//   std::vector<int> keep = Nms(boxes, scores, 0.5);       // indices, best first
//   AttachHandsAndMarkPatient(&detections);                // sets body_index, is_patient
#pragma once

#include <vector>

#include "gpos/core/geometry.h"

namespace gpos::detector {

// One detected object in image pixels.
struct Detection {
  int category = 1;     // data::DetCategory: 1 hand, 2 body, 3 bed
  float score = 0;      // in [0, 1]
  Box2d box;            // image px
  double angle_deg = 0; // hands: core/hand.h convention, (-180, 180]
  Vec2d assoc_px = Vec2d::Zero();  // hands: body centre - hand centre, image px
  int body_index = -1;  // hands: index of the attached body in the same vector, -1 none
  bool is_patient = false;  // hands and bodies: on the bed by the patient rule
  // Hands: the score is under the detector's score_threshold, at or above its weak_hand_threshold
  // (HandDetectorOptions): kept only for the pipeline to continue an established track.
  bool weak = false;
};

// Greedy NMS: repeatedly keep the best remaining box and drop those with IoU > iou_threshold
// with it. Ties in score keep input order. Returns kept indices, best first.
std::vector<int> Nms(const std::vector<Box2d>& boxes, const std::vector<float>& scores,
                     double iou_threshold);

// NMS within each category; returns the kept detections, best first.
std::vector<Detection> NmsPerCategory(const std::vector<Detection>& dets, double iou_threshold);

// For every hand: body_index = the body whose centre is nearest to hand centre + vector
// (core AssociateHand), provided that point lies inside that body's box; else -1 (no bodies, or
// the hand's own body was not detected). On the held-out twin benchmarks (500 frames each, seeds
// 9201-9203) this raised the pipeline's TP rate from 0.599 / 0.424 / 0.581 to 0.646 / 0.470 /
// 0.585 at TN 0.954 / 0.979 / 0.947 (was 0.958 / 0.983 / 0.944): fewer technician hands given to
// the patient when the technician's body is missed. The bed is the
// best-scoring bed detection; a body is the patient when IsPatientBody(body, bed)
// (area(body ∩ bed) / area(body) > 0.65), and a hand is the patient's when its body is, or — with
// no body attached — when hand centre + vector lies inside the bed box (its body would be on the
// bed: conservative). Without a detected bed nobody is the patient.
void AttachHandsAndMarkPatient(std::vector<Detection>* dets,
                               double patient_threshold = 0.65);

}  // namespace gpos::detector
