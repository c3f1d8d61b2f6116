// The detector metrics on hand-made cases: perfect detections score perfectly, each kind of error
// moves exactly its own metric, and hidden hands are ignore regions.
#include "gpos/train/detector_metrics.h"

#include <gtest/gtest.h>

namespace gpos::train {
namespace {

data::DetObject Obj(int category, const Box2d& box) {
  data::DetObject o;
  o.category = category;
  o.box = box;
  return o;
}

// One image: a bed, a patient body on it, a technician body beside it, the technician's hand.
data::DetectionSample Scene() {
  data::DetectionSample s;
  s.width = 640;
  s.height = 480;
  data::DetObject bed = Obj(data::kBed, Box2d{100, 100, 500, 300});
  data::DetObject patient = Obj(data::kBody, Box2d{150, 120, 450, 280});
  patient.is_patient = true;
  data::DetObject tech = Obj(data::kBody, Box2d{200, 320, 400, 470});
  data::DetObject hand = Obj(data::kHand, Box2d{280, 260, 320, 300});
  hand.angle_deg = 10;
  hand.body_index = 2;
  hand.assoc_px = tech.box.center() - hand.box.center();
  s.objects = {bed, patient, tech, hand};
  return s;
}

std::vector<detector::Detection> Perfect(const data::DetectionSample& s) {
  std::vector<detector::Detection> d;
  for (const auto& o : s.objects) {
    detector::Detection x;
    x.category = o.category;
    x.score = 0.9f;
    x.box = o.box;
    x.angle_deg = o.angle_deg.value_or(0);
    x.assoc_px = o.assoc_px;
    d.push_back(x);
  }
  detector::AttachHandsAndMarkPatient(&d);
  return d;
}

TEST(DetectorMetricsTest, PerfectDetectionsScorePerfectly) {
  auto s = Scene();
  auto m = EvaluateDetector({s}, {Perfect(s)});
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m->hand_map50, 1.0);
  EXPECT_DOUBLE_EQ(m->hand_map50_95, 1.0);
  EXPECT_DOUBLE_EQ(m->angle_mae_deg, 0.0);
  EXPECT_DOUBLE_EQ(m->assoc_acc, 1.0);
  EXPECT_DOUBLE_EQ(m->patient_filter_acc, 1.0);
  EXPECT_DOUBLE_EQ(m->det_rate, 1.0);
}

TEST(DetectorMetricsTest, EachErrorMovesItsOwnMetric) {
  auto s = Scene();
  auto d = Perfect(s);
  d[3].angle_deg = 40;                                  // 30 deg off
  d[3].assoc_px = s.objects[1].box.center() - d[3].box.center();  // points at the patient
  detector::AttachHandsAndMarkPatient(&d);
  auto m = EvaluateDetector({s}, {d});
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m->hand_map50, 1.0);
  EXPECT_NEAR(m->angle_mae_deg, 30.0, 1e-9);
  EXPECT_DOUBLE_EQ(m->assoc_acc, 0.0);
  EXPECT_DOUBLE_EQ(m->patient_filter_acc, 0.0);  // now attached to the patient's body
  EXPECT_EQ(m->technician_as_patient, 1);
  EXPECT_EQ(m->patient_as_technician, 0);
  EXPECT_DOUBLE_EQ(m->det_rate, 1.0);
  // No hand found: det_rate 0, AP 0.
  d.pop_back();
  m = EvaluateDetector({s}, {d});
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m->det_rate, 0.0);
  EXPECT_DOUBLE_EQ(m->hand_map50, 0.0);
  EXPECT_EQ(m->angle_mae_deg, -1);
}

TEST(DetectorMetricsTest, HiddenHandsAreIgnoreRegions) {
  auto s = Scene();
  auto d = Perfect(s);
  data::DetObject hidden = Obj(data::kHand, Box2d{160, 150, 200, 190});
  hidden.visible_fraction = 0.1;
  s.objects.push_back(hidden);
  auto m = EvaluateDetector({s}, {d});  // the hidden hand is not found: no penalty
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m->hand_map50, 1.0);
  EXPECT_EQ(m->gt_hands, 1);
  EXPECT_EQ(m->ignored_hands, 1);
  // Found anyway: not a false positive either.
  detector::Detection x = d[3];
  x.box = hidden.box;
  x.score = 0.95f;
  d.push_back(x);
  m = EvaluateDetector({s}, {d});
  ASSERT_TRUE(m.ok());
  EXPECT_DOUBLE_EQ(m->hand_map50, 1.0);
  EXPECT_EQ(m->detected_hands, 1);
}

TEST(DetectorMetricsTest, RecordsEachDetectedHandsCropErrorLooseOverlapsIncluded) {
  auto s = Scene();
  auto d = Perfect(s);
  auto m = EvaluateDetector({s}, {d});
  ASSERT_TRUE(m.ok());
  ASSERT_EQ(m->crop_errors.size(), 1u);  // the one hand, exact: no error
  EXPECT_NEAR(m->crop_errors[0].angle_deg, 0, 1e-9);
  EXPECT_NEAR(m->crop_errors[0].scale, 1, 1e-9);
  EXPECT_NEAR(m->crop_errors[0].iou, 1, 1e-9);
  // 25 deg off and shifted by 16 px on a 40 px hand: IoU 0.43, not a match, but the runtime would
  // crop it, so its error is recorded.
  d[3].angle_deg = 35;
  d[3].box = Box2d{296, 260, 336, 300};
  m = EvaluateDetector({s}, {d});
  ASSERT_TRUE(m.ok());
  EXPECT_EQ(m->matched_hands, 0);
  ASSERT_EQ(m->crop_errors.size(), 1u);
  EXPECT_NEAR(std::abs(m->crop_errors[0].angle_deg), 25, 1e-6);
  EXPECT_NEAR(m->crop_errors[0].iou, IoU(d[3].box, s.objects[3].box), 1e-12);
  // Beyond crop_error_min_iou: nothing.
  d[3].box = Box2d{310, 260, 350, 300};
  m = EvaluateDetector({s}, {d});
  ASSERT_TRUE(m.ok());
  EXPECT_TRUE(m->crop_errors.empty());
}

TEST(DetectorMetricsTest, MismatchedInputsAreRefused) {
  EXPECT_FALSE(EvaluateDetector({Scene()}, {}).ok());
  EXPECT_FALSE(EvaluateDetector({}, {}).ok());
}

}  // namespace
}  // namespace gpos::train
