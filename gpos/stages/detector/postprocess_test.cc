// NMS against a slow reference on seeded random boxes; association and the patient rule on
// constructed scenes.
#include "gpos/stages/detector/postprocess.h"

#include <gtest/gtest.h>

#include <random>

namespace gpos::detector {
namespace {

// The obvious definition: while boxes remain, take the best (first on ties), drop its overlaps.
std::vector<int> NmsReference(const std::vector<Box2d>& boxes, const std::vector<float>& scores, double thr) {
  std::vector<int> alive(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) alive[i] = static_cast<int>(i);
  std::vector<int> keep;
  while (!alive.empty()) {
    size_t best = 0;
    for (size_t k = 1; k < alive.size(); ++k)
      if (scores[alive[k]] > scores[alive[best]]) best = k;
    const int b = alive[best];
    keep.push_back(b);
    std::vector<int> rest;
    for (int i : alive)
      if (i != b && !(IoU(boxes[i], boxes[b]) > thr)) rest.push_back(i);
    alive = rest;
  }
  return keep;
}

TEST(NmsTest, MatchesSlowReferenceOnRandomBoxes) {
  std::mt19937_64 rng(7767517);
  std::uniform_real_distribution<double> u(0, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const int n = static_cast<int>(u(rng) * 60);  // includes 0 and odd counts
    std::vector<Box2d> boxes;
    std::vector<float> scores;
    for (int i = 0; i < n; ++i) {
      const double x = 100 * u(rng), y = 100 * u(rng), w = 1 + 40 * u(rng), h = 1 + 40 * u(rng);
      boxes.push_back(Box2d{x, y, x + w, y + h});
      // Coarse scores so that ties happen.
      scores.push_back(static_cast<float>(std::floor(u(rng) * 10) / 10));
    }
    for (double thr : {0.3, 0.5, 0.7}) {
      EXPECT_EQ(Nms(boxes, scores, thr), NmsReference(boxes, scores, thr)) << "trial " << trial << " thr " << thr;
    }
  }
}

TEST(NmsTest, PerCategoryKeepsOverlappingObjectsOfDifferentClasses) {
  std::vector<Detection> d(3);
  d[0] = {1, 0.9f, Box2d{0, 0, 10, 10}};
  d[1] = {2, 0.8f, Box2d{0, 0, 10, 10}};
  d[2] = {1, 0.7f, Box2d{1, 0, 11, 10}};
  std::vector<Detection> k = NmsPerCategory(d, 0.5);
  ASSERT_EQ(k.size(), 2u);
  EXPECT_EQ(k[0].category, 1);
  EXPECT_EQ(k[1].category, 2);
}

TEST(AttachTest, HandGoesToTheBodyItsVectorPointsAt) {
  // Two bodies side by side; the hand sits between them but its vector points to the right one.
  std::vector<Detection> d;
  d.push_back({2, 0.9f, Box2d{0, 0, 100, 200}});    // centre (50, 100)
  d.push_back({2, 0.9f, Box2d{200, 0, 300, 200}});  // centre (250, 100)
  Detection hand{1, 0.8f, Box2d{140, 90, 160, 110}};  // centre (150, 100)
  hand.assoc_px = Vec2d(95, 3);
  d.push_back(hand);
  AttachHandsAndMarkPatient(&d);
  EXPECT_EQ(d[2].body_index, 1);
  d[2].assoc_px = Vec2d(-98, 0);
  AttachHandsAndMarkPatient(&d);
  EXPECT_EQ(d[2].body_index, 0);
  EXPECT_FALSE(d[2].is_patient);  // no bed detected: nobody is the patient
}

TEST(AttachTest, PatientRuleUsesTheBestBed) {
  std::vector<Detection> d;
  d.push_back({3, 0.4f, Box2d{500, 500, 600, 600}});  // a weak, wrong bed
  d.push_back({3, 0.9f, Box2d{100, 0, 300, 400}});    // the bed
  d.push_back({2, 0.9f, Box2d{120, 50, 280, 350}});   // lying on it: overlap 1.0
  d.push_back({2, 0.9f, Box2d{280, 50, 400, 350}});   // standing beside: overlap 20/120 < 0.65
  Detection h1{1, 0.9f, Box2d{190, 190, 210, 210}};
  h1.assoc_px = Vec2d(0, 0);
  Detection h2{1, 0.9f, Box2d{330, 190, 350, 210}};
  h2.assoc_px = Vec2d(0, 0);
  d.push_back(h1);
  d.push_back(h2);
  AttachHandsAndMarkPatient(&d);
  EXPECT_TRUE(d[2].is_patient);
  EXPECT_FALSE(d[3].is_patient);
  EXPECT_EQ(d[4].body_index, 2);
  EXPECT_TRUE(d[4].is_patient);
  EXPECT_EQ(d[5].body_index, 3);
  EXPECT_FALSE(d[5].is_patient);
}

TEST(AttachTest, ThresholdIsStrict) {
  // Body 100 wide, 65 of it on the bed: exactly 0.65 is not > 0.65.
  std::vector<Detection> d;
  d.push_back({3, 0.9f, Box2d{0, 0, 65, 100}});
  d.push_back({2, 0.9f, Box2d{0, 0, 100, 100}});
  AttachHandsAndMarkPatient(&d);
  EXPECT_FALSE(d[1].is_patient);
  d[0].box.x1 = 66;
  AttachHandsAndMarkPatient(&d);
  EXPECT_TRUE(d[1].is_patient);
}

TEST(AttachTest, HandWhoseBodyWasMissedIsNotGivenToThePatient) {
  // The technician's body was not detected: the hand's vector points beside the bed, far from the
  // patient's body. It stays unattached and is not the patient's.
  std::vector<Detection> d;
  d.push_back({3, 0.9f, Box2d{250, 200, 650, 340}});  // bed
  d.push_back({2, 0.9f, Box2d{270, 195, 630, 340}});  // the patient, on it
  Detection tech{1, 0.8f, Box2d{120, 235, 155, 300}};  // over the patient's legs, at the left
  tech.assoc_px = Vec2d(20, 90);                        // -> (157, 357): the technician's body
  d.push_back(tech);
  AttachHandsAndMarkPatient(&d);
  EXPECT_EQ(d[2].body_index, -1);
  EXPECT_FALSE(d[2].is_patient);
  // 2 px short of the patient's box: still unattached; inside it: attached, the patient's.
  d[2].assoc_px = Vec2d(130.5, 0);  // -> (268, 267.5)
  AttachHandsAndMarkPatient(&d);
  EXPECT_EQ(d[2].body_index, -1);
  d[2].assoc_px = Vec2d(133, 0);  // -> (270.5, 267.5)
  AttachHandsAndMarkPatient(&d);
  EXPECT_EQ(d[2].body_index, 1);
  EXPECT_TRUE(d[2].is_patient);
}

TEST(AttachTest, UnattachedHandPointingIntoTheBedIsThePatients) {
  // No body detected at all, but the hand's body would lie on the bed: the patient's.
  std::vector<Detection> d;
  d.push_back({3, 0.9f, Box2d{250, 200, 650, 340}});
  Detection h{1, 0.8f, Box2d{400, 150, 430, 180}};
  h.assoc_px = Vec2d(10, 100);  // -> (425, 265), inside the bed
  d.push_back(h);
  AttachHandsAndMarkPatient(&d);
  EXPECT_EQ(d[1].body_index, -1);
  EXPECT_TRUE(d[1].is_patient);
  d[1].assoc_px = Vec2d(10, 200);  // -> (425, 365), below the bed
  AttachHandsAndMarkPatient(&d);
  EXPECT_FALSE(d[1].is_patient);
}

TEST(AttachTest, HandWithoutBodiesIsUnattached) {
  std::vector<Detection> d;
  d.push_back({1, 0.9f, Box2d{0, 0, 10, 10}});
  AttachHandsAndMarkPatient(&d);
  EXPECT_EQ(d[0].body_index, -1);
  EXPECT_FALSE(d[0].is_patient);
}

}  // namespace
}  // namespace gpos::detector
