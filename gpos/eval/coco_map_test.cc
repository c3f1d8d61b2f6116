#include "gpos/eval/coco_map.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "gpos/testing/status_matchers.h"

namespace gpos::eval {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kGoldenTol = 1e-6;

GtBox Gt(int64_t image, int cat, double x, double y, double w, double h, bool crowd = false) {
  return {image, cat, Box2d::FromXywh(x, y, w, h), w * h, crowd};
}
DetBox Det(int64_t image, int cat, double x, double y, double w, double h, double score) {
  return {image, cat, Box2d::FromXywh(x, y, w, h), score};
}

void ExpectStats(const CocoStats& s, const std::array<double, 12>& expected, double tol) {
  for (int i = 0; i < 12; ++i) EXPECT_NEAR(s.stats[i], expected[i], tol) << "stats[" << i << "]";
}

// DATASETS.md §5.1 golden, recomputed with pycocotools.
TEST(CocoMapTest, GoldenPycocotoolsCase) {
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10), Gt(1, 1, 20, 20, 10, 10)};
  const std::vector<DetBox> dets = {Det(1, 1, 50, 50, 10, 10, 0.95),   // false positive
                                    Det(1, 1, 0, 0, 10, 10, 0.90),     // IoU 1 with A
                                    Det(1, 1, 21, 21, 10, 10, 0.80)};  // IoU 81/119 with B
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, dets));
  ExpectStats(s, {0.418152, 0.666667, 0.252475, 0.418152, -1, -1, 0.0, 0.7, 0.7, 0.7, -1, -1},
              kGoldenTol);
  EXPECT_NEAR(s.map75(), 25.5 / 101.0, 1e-12);
  EXPECT_NEAR(s.map50(), 2.0 / 3.0, 1e-12);
  ASSERT_EQ(s.per_category.size(), 1u);
  EXPECT_EQ(s.per_category[0].category_id, 1);
  EXPECT_EQ(s.per_category[0].num_gt, 2);
  EXPECT_NEAR(s.per_category[0].ap50_95, s.map50_95(), 1e-12);
  EXPECT_NEAR(s.per_category[0].ar100, 0.7, 1e-12);
}

TEST(CocoMapTest, PerfectDetectionsScoreOneInEveryAreaRange) {
  // areas 100 (small), 2500 (medium), 22500 (large) on two images
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10), Gt(1, 1, 100, 100, 50, 50),
                                  Gt(2, 1, 0, 0, 150, 150)};
  std::vector<DetBox> dets;
  for (const GtBox& g : gts) dets.push_back({g.image_id, g.category_id, g.box, 0.9});
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, dets));
  // Image 1 has two GTs but keeps only one detection at maxDets=1, so AR@1 = 2/3.
  ExpectStats(s, {1, 1, 1, 1, 1, 1, 2.0 / 3.0, 1, 1, 1, 1, 1}, 1e-12);
}

TEST(CocoMapTest, NoDetectionsGiveZeroNotMinusOne) {
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes({Gt(1, 1, 0, 0, 10, 10)}, {}));
  ExpectStats(s, {0, 0, 0, 0, -1, -1, 0, 0, 0, 0, -1, -1}, 0.0);
}

TEST(CocoMapTest, NoGroundTruthGivesMinusOne) {
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes({}, {}));
  for (double v : s.stats) EXPECT_EQ(v, -1.0);
  EXPECT_TRUE(s.per_category.empty());
}

// A detection on a crowd region is ignored (neither TP nor FP), and a crowd GT can absorb several
// detections; IoU against crowd is inter / det_area.
TEST(CocoMapTest, CrowdGroundTruthIsIgnored) {
  const std::vector<GtBox> with_crowd = {Gt(1, 1, 0, 0, 10, 10), Gt(1, 1, 100, 0, 100, 100, true)};
  const std::vector<DetBox> dets = {Det(1, 1, 110, 10, 20, 20, 0.99),  // inside crowd: inter/da = 1
                                    Det(1, 1, 150, 50, 20, 20, 0.98),  // inside crowd again
                                    Det(1, 1, 0, 0, 10, 10, 0.5)};
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(with_crowd, dets));
  EXPECT_DOUBLE_EQ(s.map50_95(), 1.0);
  EXPECT_DOUBLE_EQ(s.ar100(), 1.0);
  EXPECT_EQ(s.per_category[0].num_gt, 1);
  // The same region as a normal GT: the two high-scoring detections are no longer free.
  std::vector<GtBox> no_crowd = with_crowd;
  no_crowd[1].iscrowd = false;
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s2, EvaluateCocoBoxes(no_crowd, dets));
  EXPECT_LT(s2.map50_95(), 0.5);
}

// Only a crowd GT: nothing to recall, so -1, and detections on it do not count as errors.
TEST(CocoMapTest, OnlyCrowdGroundTruthIsUndefined) {
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes({Gt(1, 1, 0, 0, 50, 50, true)},
                                                           {Det(1, 1, 0, 0, 50, 50, 0.9)}));
  EXPECT_EQ(s.map50_95(), -1.0);
  EXPECT_EQ(s.ar100(), -1.0);
}

// The GT `area` field picks the range, not the box, and both bounds are inclusive.
TEST(CocoMapTest, AreaRangesUseAreaFieldWithInclusiveBounds) {
  GtBox g = Gt(1, 1, 0, 0, 10, 10);
  g.area = 32.0 * 32.0;  // on the small/medium boundary
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes({g}, {Det(1, 1, 0, 0, 10, 10, 0.9)}));
  EXPECT_DOUBLE_EQ(s.map_small(), 1.0);
  EXPECT_DOUBLE_EQ(s.map_medium(), 1.0);
  EXPECT_EQ(s.map_large(), -1.0);
  EXPECT_DOUBLE_EQ(s.ar_small(), 1.0);
  EXPECT_DOUBLE_EQ(s.ar_medium(), 1.0);

  g.area = 10000.0;  // a 10x10 box annotated as large
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats l, EvaluateCocoBoxes({g}, {Det(1, 1, 0, 0, 10, 10, 0.9)}));
  EXPECT_EQ(l.map_small(), -1.0);
  EXPECT_DOUBLE_EQ(l.map_large(), 1.0);
}

// In a range, an unmatched detection of another size is ignored, a matched one is not.
TEST(CocoMapTest, UnmatchedDetectionOutsideAreaRangeIsIgnored) {
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10)};                // small
  const std::vector<DetBox> dets = {Det(1, 1, 200, 200, 150, 150, 0.99),  // large, unmatched
                                    Det(1, 1, 0, 0, 10, 10, 0.5)};
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, dets));
  EXPECT_DOUBLE_EQ(s.map_small(), 1.0);   // the large FP is outside the small range: ignored
  EXPECT_NEAR(s.map50_95(), 0.5, 1e-12);  // area=all: it is an FP ranked first
}

TEST(CocoMapTest, MaxDetsCutsPerImage) {
  // Image 1: the top detection is an FP, so AR@1 = 0 while AR@10 = 1.
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10)};
  std::vector<DetBox> dets = {Det(1, 1, 50, 50, 10, 10, 0.9), Det(1, 1, 0, 0, 10, 10, 0.8)};
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, dets));
  EXPECT_EQ(s.ar1(), 0.0);
  EXPECT_DOUBLE_EQ(s.ar10(), 1.0);
  EXPECT_DOUBLE_EQ(s.ar100(), 1.0);
  EXPECT_DOUBLE_EQ(s.map50_95(), 0.5);

  // 100 higher-scoring false positives push the true positive past maxDets = 100.
  dets.clear();
  for (int i = 0; i < 100; ++i) dets.push_back(Det(1, 1, 500 + 20 * i, 500, 10, 10, 0.9));
  dets.push_back(Det(1, 1, 0, 0, 10, 10, 0.1));
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats cut, EvaluateCocoBoxes(gts, dets));
  EXPECT_EQ(cut.map50_95(), 0.0);
  EXPECT_EQ(cut.ar100(), 0.0);
  dets.erase(dets.begin());  // 99 FPs: the TP is the 100th and counts
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats kept, EvaluateCocoBoxes(gts, dets));
  EXPECT_DOUBLE_EQ(kept.ar100(), 1.0);
  EXPECT_NEAR(kept.map50_95(), 0.01, 1e-12);  // precision 1/100 at recall 1
}

TEST(CocoMapTest, MultiClassExcludesClassesWithoutGroundTruth) {
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10), Gt(1, 3, 40, 40, 20, 20)};
  const std::vector<DetBox> dets = {
      Det(1, 1, 0, 0, 10, 10, 0.9),                                    // class 1: perfect
      Det(1, 3, 40, 40, 20, 20, 0.3), Det(1, 3, 80, 80, 20, 20, 0.6),  // class 3: AP 0.5
      Det(1, 7, 0, 0, 10, 10, 0.99)};  // class 7 has no GT: ignored entirely
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, dets));
  ASSERT_EQ(s.per_category.size(), 2u);
  EXPECT_EQ(s.per_category[0].category_id, 1);
  EXPECT_DOUBLE_EQ(s.per_category[0].ap50_95, 1.0);
  EXPECT_EQ(s.per_category[1].category_id, 3);
  EXPECT_DOUBLE_EQ(s.per_category[1].ap50_95, 0.5);
  EXPECT_DOUBLE_EQ(s.map50_95(), 0.75);
  EXPECT_DOUBLE_EQ(s.map50(), 0.75);

  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats only3, EvaluateCocoBoxes(gts, dets, 3));
  EXPECT_DOUBLE_EQ(only3.map50_95(), 0.5);
  ASSERT_EQ(only3.per_category.size(), 1u);
  // A category with detections but no GT is undefined, not 0.
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats only7, EvaluateCocoBoxes(gts, dets, 7));
  EXPECT_EQ(only7.map50_95(), -1.0);
  EXPECT_EQ(only7.per_category[0].ap50_95, -1.0);
}

// Equal scores keep input order (numpy mergesort), so the order of tied detections matters.
TEST(CocoMapTest, TiedScoresKeepInputOrder) {
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10)};
  const DetBox tp = Det(1, 1, 0, 0, 10, 10, 0.5);
  const DetBox fp = Det(1, 1, 50, 50, 10, 10, 0.5);
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats fp_first, EvaluateCocoBoxes(gts, {fp, tp}));
  EXPECT_DOUBLE_EQ(fp_first.map50_95(), 0.5);
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats tp_first, EvaluateCocoBoxes(gts, {tp, fp}));
  EXPECT_DOUBLE_EQ(tp_first.map50_95(), 1.0);
  // Across images the tie is broken by image id order, not input order.
  const std::vector<GtBox> two = {Gt(1, 1, 0, 0, 10, 10), Gt(2, 1, 0, 0, 10, 10)};
  const DetBox fp_img1 = Det(1, 1, 50, 50, 10, 10, 0.5);
  const DetBox tp_img2 = Det(2, 1, 0, 0, 10, 10, 0.5);
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats a, EvaluateCocoBoxes(two, {tp_img2, fp_img1}));
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats b, EvaluateCocoBoxes(two, {fp_img1, tp_img2}));
  EXPECT_DOUBLE_EQ(a.map50_95(), b.map50_95());
}

// A GT already matched is not available to a later, lower-scoring detection.
TEST(CocoMapTest, DuplicateDetectionIsFalsePositive) {
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10)};
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, {Det(1, 1, 0, 0, 10, 10, 0.9),
                                                                 Det(1, 1, 0, 0, 10, 10, 0.8)}));
  EXPECT_DOUBLE_EQ(s.map50_95(), 1.0);  // the FP comes after full recall: envelope keeps 1
  GPOS_ASSERT_OK_AND_ASSIGN(
      CocoStats s2, EvaluateCocoBoxes({gts[0], Gt(1, 1, 30, 30, 10, 10)},
                                      {Det(1, 1, 0, 0, 10, 10, 0.9), Det(1, 1, 0, 0, 10, 10, 0.8),
                                       Det(1, 1, 30, 30, 10, 10, 0.7)}));
  // rc = .5, .5, 1; pr = 1, .5, 2/3 -> envelope 1, 2/3, 2/3: 51 recall thresholds at 1, 50 at 2/3.
  EXPECT_NEAR(s2.map50_95(), (51.0 + 50.0 * 2.0 / 3.0) / 101.0, 1e-12);
}

TEST(CocoMapTest, ImagesWithoutGroundTruthViaOptions) {
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10)};
  const std::vector<DetBox> dets = {Det(2, 1, 0, 0, 10, 10, 0.9), Det(1, 1, 0, 0, 10, 10, 0.8)};
  EXPECT_THAT(EvaluateCocoBoxes(gts, dets),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("dets[0].image_id = 2 is not an image of the ground-truth set")));
  CocoEvalOptions options;
  options.image_ids = {1, 2};
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, dets, options));
  EXPECT_DOUBLE_EQ(s.map50_95(), 0.5);  // the detection on the empty image is a false positive
  options.image_ids = {2};
  EXPECT_THAT(EvaluateCocoBoxes(gts, dets, options),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("gts[0].image_id = 1 is not in options.image_ids")));
}

TEST(CocoMapTest, RejectsBadBoxes) {
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10)};
  EXPECT_THAT(EvaluateCocoBoxes(gts, {Det(1, 1, 0, 0, -1, 10, 0.9)}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("dets[0].box has negative width")));
  EXPECT_THAT(EvaluateCocoBoxes(gts, {Det(1, 1, 0, 0, 10, 10, NAN)}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("dets[0].score is not finite")));
  EXPECT_THAT(EvaluateCocoBoxes({Gt(1, 1, INFINITY, 0, 10, 10)}, {}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("gts[0].box is not finite")));
  GtBox bad_area = gts[0];
  bad_area.area = -5;
  EXPECT_THAT(
      EvaluateCocoBoxes({bad_area}, {}),
      StatusIs(StatusCode::kInvalidArgument, HasSubstr("gts[0].area must be finite and >= 0")));
}

// Randomized cases (seeded generator, crowd GTs, area-field overrides, boundary sizes, tied
// scores, detections on images without GT) with expected stats from
// testdata/pycocotools_port.py, a line-by-line transcription of cocoeval.py. Regenerate with
// `python3 gpos/eval/testdata/pycocotools_port.py emit 11 4`.
struct RawGt {
  int64_t image;
  int cat;
  double x, y, w, h, area;
  bool crowd;
};
struct RawDet {
  int64_t image;
  int cat;
  double x, y, w, h, score;
};
struct ReferenceCase {
  std::vector<RawGt> gts;
  std::vector<RawDet> dets;
  std::array<double, 12> stats;
};

const std::vector<ReferenceCase>& ReferenceCases() {
  static const auto* cases = new std::vector<ReferenceCase>{
      {// seed 11, case 1
       {{1, 3, 300, 97, 96, 97, 9312.0, false},
        {1, 1, 48, 228, 153, 148, 22644.0, false},
        {1, 3, 231, 80, 9, 8, 72.0, true},
        {1, 3, 15, 237, 6, 6, 36.0, false},
        {1, 1, 150, 255, 95, 99, 9405.0, false},
        {1, 1, 42, 130, 33, 34, 1122.0, false},
        {4, 1, 106, 298, 17, 17, 289.0, false},
        {4, 3, 65, 300, 51, 50, 2550.0, false},
        {4, 3, 78, 159, 88, 92, 9216.0, false}},
       {{1, 3, 231, 75, 7, 8, 0.1},
        {1, 3, 225, 77, 6, 2, 0.9},
        {1, 3, 18, 241, 3, 12, 0.5},
        {1, 1, 42, 136, 28, 30, 0.1},
        {2, 2, 90, 286, 25, 58, 0.5},
        {2, 2, 196, 59, 51, 54, 0.2},
        {2, 2, 155, 10, 27, 24, 0.2},
        {3, 1, 226, 132, 2, 99, 0.8},
        {4, 1, 108, 295, 21, 17, 0.7},
        {4, 1, 100, 293, 12, 11, 0.5},
        {4, 3, 76, 159, 91, 93, 0.3},
        {4, 1, 74, 156, 89, 94, 0.7},
        {4, 1, 143, 108, 118, 118, 0.2},
        {4, 1, 137, 210, 58, 32, 0.5},
        {4, 2, 188, 271, 74, 17, 0.5},
        {4, 2, 169, 267, 75, 18, 0.2}},
       {0.050259311645450104, 0.061291843470061315, 0.042904290429042889, 0, 0.31914191419141846,
        0.25247524752475242, 0.17499999999999999, 0.17499999999999999, 0.17499999999999999, 0,
        0.45000000000000001, 0.25}},
      {// seed 11, case 2
       {{1, 1, 291, 183, 5, 6, 500.0, false},
        {1, 1, 96, 36, 51, 52, 2652.0, true},
        {1, 1, 291, 246, 98, 98, 9604.0, false},
        {1, 1, 144, 48, 34, 29, 986.0, false},
        {1, 2, 49, 167, 93, 99, 9207.0, false},
        {1, 1, 191, 6, 88, 91, 8008.0, false},
        {2, 2, 254, 109, 20, 21, 420.0, false},
        {2, 2, 55, 121, 5, 9, 45.0, false},
        {2, 2, 5, 50, 34, 32, 1088.0, false},
        {2, 1, 212, 266, 98, 98, 9604.0, false},
        {3, 1, 163, 37, 87, 91, 7917.0, false},
        {3, 3, 124, 23, 95, 99, 9405.0, false}},
       {{1, 1, 101, 35, 51, 49, 0.1},
        {1, 1, 290, 241, 104, 103, 0.9},
        {1, 2, 293, 249, 97, 104, 0.5},
        {1, 2, 45, 167, 89, 98, 0.9},
        {1, 2, 49, 173, 89, 99, 0.3},
        {1, 2, 240, 51, 2, 114, 0.2},
        {1, 1, 139, 153, 44, 28, 0.5},
        {2, 2, 257, 113, 26, 15, 0.3},
        {2, 2, 250, 110, 22, 24, 0.5},
        {2, 2, 57, 121, 8, 7, 0.5},
        {2, 2, 7, 48, 38, 37, 0.1},
        {2, 3, 21, 80, 53, 97, 0.2},
        {3, 3, 58, 25, 80, 54, 0.5},
        {3, 1, 182, 270, 20, 16, 0.5},
        {3, 3, 213, 233, 77, 34, 0.6395931585299719},
        {3, 2, 271, 70, 38, 94, 0.12887161402710545},
        {4, 2, 259, 183, 36, 35, 0.5},
        {4, 3, 142, 122, 25, 32, 0.5},
        {4, 3, 20, 31, 2, 35, 0.2},
        {4, 3, 19, 52, 29, 70, 0.2}},
       {0.13910891089108909, 0.22167216721672123, 0.14191419141914188, 0.075742574257425727,
        0.2415841584158413, 0.20198019801980197, 0.13611111111111107, 0.16944444444444445,
        0.16944444444444445, 0.074999999999999997, 0.29999999999999999, 0.20000000000000001}},
      {// seed 11, case 3
       {{1, 3, 252, 249, 52, 48, 2496.0, true},
        {1, 2, 178, 1, 147, 150, 1024.0, false},
        {2, 3, 183, 111, 18, 18, 324.0, false},
        {2, 1, 226, 94, 151, 148, 5000.0, false},
        {3, 1, 241, 190, 29, 35, 1015.0, false},
        {3, 1, 212, 80, 153, 148, 22644.0, false},
        {3, 1, 136, 264, 95, 99, 9405.0, false},
        {3, 2, 76, 65, 28, 29, 812.0, false},
        {3, 1, 239, 42, 94, 97, 500.0, false},
        {4, 2, 44, 131, 91, 92, 8372.0, false},
        {4, 2, 288, 240, 49, 49, 2401.0, false}},
       {{1, 3, 251, 254, 46, 54, 0.5},
        {1, 2, 257, 245, 56, 48, 0.5},
        {1, 2, 270, 149, 36, 114, 0.8},
        {1, 3, 58, 155, 83, 20, 0.5},
        {1, 1, 234, 8, 75, 62, 0.2},
        {2, 3, 185, 112, 16, 19, 0.5},
        {2, 1, 221, 95, 148, 148, 0.3},
        {2, 1, 226, 96, 157, 150, 0.7741704976152636},
        {3, 1, 245, 185, 35, 36, 0.7},
        {3, 1, 208, 78, 152, 146, 0.7},
        {3, 1, 135, 259, 99, 95, 0.5},
        {3, 2, 82, 60, 32, 30, 0.5},
        {3, 2, 77, 62, 26, 32, 0.11332472010022265},
        {3, 3, 77, 148, 81, 49, 0.8},
        {4, 2, 40, 134, 86, 88, 0.9},
        {4, 1, 205, 18, 108, 60, 0.2}},
       {0.30022002200220022, 0.49724972497249931, 0.39823982398239716, 0.27574257425742577,
        0.56782178217821766, 0.80099009900990104, 0.32499999999999996, 0.48999999999999999,
        0.48999999999999999, 0.33333333333333331, 0.56666666666666665, 0.80000000000000004}},
      {// seed 11, case 4
       {{1, 3, 30, 92, 87, 90, 7830.0, false},
        {1, 3, 16, 264, 52, 50, 2600.0, false},
        {1, 2, 89, 84, 99, 98, 9702.0, false},
        {1, 3, 131, 120, 97, 99, 9603.0, false},
        {2, 3, 65, 250, 34, 29, 986.0, false},
        {2, 2, 267, 20, 33, 31, 1023.0, false},
        {2, 1, 284, 152, 28, 31, 868.0, false},
        {2, 1, 129, 60, 148, 149, 22052.0, false},
        {2, 1, 158, 172, 18, 19, 9216.0, false},
        {3, 3, 265, 93, 34, 30, 1020.0, false},
        {3, 2, 184, 29, 31, 29, 899.0, false},
        {4, 2, 273, 230, 35, 31, 1085.0, false}},
       {{1, 3, 28, 86, 84, 93, 0.1},
        {1, 3, 26, 91, 83, 93, 0.5},
        {1, 3, 21, 262, 58, 44, 0.3},
        {1, 2, 92, 90, 104, 95, 0.1},
        {1, 2, 83, 89, 98, 101, 0.7384659463573741},
        {1, 3, 132, 115, 101, 101, 0.5},
        {1, 1, 254, 232, 8, 41, 0.8},
        {2, 3, 59, 255, 33, 32, 0.6946833499669843},
        {2, 3, 61, 251, 34, 26, 0.3811312495077257},
        {2, 1, 125, 66, 150, 155, 0.3},
        {2, 1, 159, 178, 16, 20, 0.9},
        {2, 2, 104, 276, 50, 54, 0.8},
        {3, 2, 179, 23, 30, 29, 0.44993480356907767},
        {3, 2, 183, 27, 37, 31, 0.5},
        {3, 3, 122, 250, 6, 25, 0.5},
        {3, 1, 106, 159, 53, 55, 0.5},
        {3, 3, 280, 133, 41, 93, 0.45169261594246624},
        {4, 2, 271, 229, 34, 34, 0.1}},
       {0.21092566399497104, 0.34716328775734717, 0.27172717271727198, 0.14306930693069306,
        0.18366336633663366, 0.61798679867986794, 0.19666666666666671, 0.4005555555555555,
        0.4005555555555555, 0.18333333333333332, 0.36666666666666664, 0.6333333333333333}},
  };
  return *cases;
}

TEST(CocoMapReferenceTest, MatchesPycocotoolsTranscription) {
  int index = 0;
  for (const ReferenceCase& c : ReferenceCases()) {
    std::vector<GtBox> gts;
    std::vector<DetBox> dets;
    CocoEvalOptions options;
    for (const RawGt& g : c.gts) {
      gts.push_back({g.image, g.cat, Box2d::FromXywh(g.x, g.y, g.w, g.h), g.area, g.crowd});
      options.image_ids.push_back(g.image);
    }
    for (const RawDet& d : c.dets) {
      dets.push_back({d.image, d.cat, Box2d::FromXywh(d.x, d.y, d.w, d.h), d.score});
      options.image_ids.push_back(d.image);
    }
    GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, dets, options));
    SCOPED_TRACE("reference case " + std::to_string(++index));
    ExpectStats(s, c.stats, 1e-12);
  }
}

TEST(CocoMapTest, FormatMatchesPycocotoolsSummary) {
  const std::vector<GtBox> gts = {Gt(1, 1, 0, 0, 10, 10), Gt(1, 1, 20, 20, 10, 10)};
  const std::vector<DetBox> dets = {Det(1, 1, 50, 50, 10, 10, 0.95), Det(1, 1, 0, 0, 10, 10, 0.90),
                                    Det(1, 1, 21, 21, 10, 10, 0.80)};
  GPOS_ASSERT_OK_AND_ASSIGN(CocoStats s, EvaluateCocoBoxes(gts, dets));
  const std::string text = FormatCocoStats(s);
  EXPECT_THAT(
      text,
      HasSubstr(
          " Average Precision  (AP) @[ IoU=0.50:0.95 | area=   all | maxDets=100 ] = 0.418\n"));
  EXPECT_THAT(
      text,
      HasSubstr(
          " Average Precision  (AP) @[ IoU=0.50      | area=   all | maxDets=100 ] = 0.667\n"));
  EXPECT_THAT(
      text,
      HasSubstr(
          " Average Precision  (AP) @[ IoU=0.50:0.95 | area=medium | maxDets=100 ] = -1.000\n"));
  EXPECT_THAT(
      text,
      HasSubstr(
          " Average Recall     (AR) @[ IoU=0.50:0.95 | area=   all | maxDets=  1 ] = 0.000\n"));
}

}  // namespace
}  // namespace gpos::eval
