// The pipeline's hand-path rules that need no model: one hand, one result (DuplicateHands) and
// track continuation with weak hands (KeepContinuingWeakHands).
#include <gtest/gtest.h>

#include "gpos/pipeline/pipeline.h"

namespace gpos::pipeline {
namespace {

// 21 keypoints spread over a box.
HandKeypoints2d HandIn(const Box2d& b) {
  HandKeypoints2d kp{};
  for (int k = 0; k < kNumHandKeypoints; ++k)
    kp[k] = Vec2d(b.x0 + (b.x1 - b.x0) * (k % 5) / 4.0, b.y0 + (b.y1 - b.y0) * (k / 5) / 4.0);
  return kp;
}

TEST(DuplicateHandsTest, TheSecondViewOfAHandIsTheDuplicateAndOtherHandsStay) {
  const Box2d hand{100, 100, 140, 150};
  const Box2d shifted{102, 104, 142, 152};    // the same fingers from a second crop: IoU ~0.8
  const Box2d neighbour{150, 100, 190, 150};  // a hand beside it: IoU 0
  const Box2d touching{125, 100, 165, 150};   // overlapping by 15 of 40 px: IoU ~0.23
  const std::vector<bool> d = DuplicateHands({HandIn(hand), HandIn(neighbour), HandIn(shifted), HandIn(touching)}, 0.5);
  EXPECT_EQ(d, (std::vector<bool>{false, false, true, false}));
  // The better hand (first) is kept, whichever way round; off below the threshold.
  EXPECT_EQ(DuplicateHands({HandIn(shifted), HandIn(hand)}, 0.5), (std::vector<bool>{false, true}));
  EXPECT_EQ(DuplicateHands({HandIn(hand), HandIn(shifted)}, 0.9), (std::vector<bool>{false, false}));
  EXPECT_TRUE(DuplicateHands({}, 0.5).empty());
  // A duplicate of a duplicate is compared with the kept hands only: three views of one hand, one kept.
  const Box2d third{104, 108, 144, 154};
  EXPECT_EQ(DuplicateHands({HandIn(hand), HandIn(shifted), HandIn(third)}, 0.5),
            (std::vector<bool>{false, true, true}));
}

detector::Detection Hand(const Box2d& b, float score, bool weak, bool patient = false, int body = -1) {
  detector::Detection d;
  d.category = 1;
  d.box = b;
  d.score = score;
  d.weak = weak;
  d.is_patient = patient;
  d.body_index = body;
  return d;
}

Track EstablishedTrack(int64_t id, const Box2d& b, int hits = 30, int misses = 0, bool patient = false) {
  Track t;
  t.id = id;
  t.box = b;
  t.hits = hits;
  t.consecutive_misses = misses;
  t.is_patient = patient;
  return t;
}

TEST(KeepContinuingWeakHandsTest, AWeakHandIsKeptOnlyWhereItContinuesAnEstablishedTechnicianTrack) {
  PipelineOptions o;
  o.continue_threshold = 0.15f;
  const Box2d held{200, 200, 230, 250};
  detector::Detection body;
  body.category = 2;
  body.box = Box2d{150, 150, 400, 480};
  body.score = 0.9f;
  std::vector<detector::Detection> dets = {
      Hand(Box2d{10, 10, 40, 60}, 0.8f, false, false, 2),  // a strong hand elsewhere
      Hand(Box2d{500, 10, 530, 60}, 0.7f, false, true),    // a patient's hand
      body,
      Hand(Box2d{202, 203, 232, 252}, 0.25f, false, false, 2),  // weak: continues track 7
      Hand(Box2d{203, 204, 233, 253}, 0.2f, false, false, 2),   // weaker, same place: not a second one
      Hand(Box2d{300, 300, 330, 350}, 0.28f, false, false, 2),  // weak, no track there
      Hand(Box2d{500, 12, 530, 62}, 0.27f, false, true),        // weak patient hand on the patient's track
  };
  for (auto* d : {&dets[3], &dets[4], &dets[5], &dets[6]}) d->weak = true;
  const std::vector<Track> tracks = {EstablishedTrack(7, held), EstablishedTrack(8, Box2d{500, 10, 530, 60}, 30, 0, true)};
  std::vector<detector::Detection> kept = dets;
  KeepContinuingWeakHands(tracks, o, &kept);
  ASSERT_EQ(kept.size(), 4u);
  EXPECT_FALSE(kept[0].weak);
  EXPECT_EQ(kept[2].category, 2);
  EXPECT_TRUE(kept[3].weak);
  EXPECT_FLOAT_EQ(kept[3].score, 0.25f);
  // body_index follows the body to its new place (it did not move here: nothing before it went).
  EXPECT_EQ(kept[0].body_index, 2);
  EXPECT_EQ(kept[3].body_index, 2);

  // A track that is young, coasted too long, or already has a strong hand: no weak one.
  for (const Track& t : {EstablishedTrack(7, held, o.tracker.established_hits - 1),
                         EstablishedTrack(7, held, 30, o.continue_max_missed + 1)}) {
    std::vector<detector::Detection> k = dets;
    KeepContinuingWeakHands({t}, o, &k);
    for (const detector::Detection& d : k) EXPECT_FALSE(d.weak);
  }
  std::vector<detector::Detection> served = dets;
  for (detector::Detection& d : served)
    if (d.body_index == 2) d.body_index = 3;  // the body is now at 3
  served.insert(served.begin(), Hand(Box2d{201, 201, 231, 251}, 0.5f, false, false, 3));
  KeepContinuingWeakHands(tracks, o, &served);
  ASSERT_EQ(served.size(), 4u);
  for (const detector::Detection& d : served) EXPECT_FALSE(d.weak);
  EXPECT_EQ(served[3].category, 2);
  EXPECT_EQ(served[0].body_index, 3);  // erased weak hands after the body: its index is unchanged
  EXPECT_EQ(served[1].body_index, 3);

  // Weak hands before the body: the body's index moves down and the hands follow it.
  std::vector<detector::Detection> before = {Hand(Box2d{300, 300, 330, 350}, 0.28f, true, false, 2),
                                             Hand(Box2d{202, 203, 232, 252}, 0.8f, false, false, 2), body};
  KeepContinuingWeakHands(tracks, o, &before);
  ASSERT_EQ(before.size(), 2u);
  EXPECT_EQ(before[0].body_index, 1);
  EXPECT_EQ(before[1].category, 2);
}

TEST(KeepContinuingWeakHandsTest, TheContinuationOptionsAreChecked) {
  PipelineOptions o;
  o.continue_threshold = 0.35f;  // above the detector threshold
  EXPECT_FALSE(o.Validate().ok());
  o.continue_threshold = 0.15f;
  EXPECT_TRUE(o.Validate().ok());
  o.continue_min_iou = 0;
  EXPECT_FALSE(o.Validate().ok());
  o.continue_min_iou = 0.3;
  o.dedup_min_iou = 1.0;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace gpos::pipeline
