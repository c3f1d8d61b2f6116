// gpos/eval/coco_map.h: COCO box average precision and recall, computed exactly as pycocotools
// COCOeval(iouType='bbox') does. This is HaGRID's detector "mAP" (torchmetrics
// MeanAveragePrecision uses the pycocotools backend).
//
// Definition (DATASETS.md §5.1; COCO PythonAPI/pycocotools/cocoeval.py, coco.py loadRes,
// common/maskApi.c bbIou):
//   iouThrs = linspace(.5, .95, 10), recThrs = linspace(0, 1, 101), maxDets = [1, 10, 100],
//   areaRng all [0, 1e10], small [0, 32^2], medium [32^2, 96^2], large [96^2, 1e10], useCats = 1.
//   1. A GT is ignored if iscrowd, or (per area range) if its `area` FIELD (not its box area) is
//      < lo or > hi: both bounds inclusive, so area 32^2 is both small and medium. Detections get
//      area = w * h and iscrowd = 0 (loadRes).
//   2. Per (image, category): detections sorted by score, descending, stable (input order breaks
//      ties), top 100 kept; GTs sorted with non-ignored first (stable). IoU = inter / union, or
//      inter / det_area against a crowd GT; no +1 on sizes.
//   3. Greedy matching per IoU threshold t, detections in order: the GT with the largest
//      IoU >= min(t, 1 - 1e-10) wins; matched non-crowd GTs are skipped; the scan stops once a
//      non-ignored GT is held and the next GT is ignored. A detection matched to an ignored GT is
//      ignored; an unmatched detection outside the area range is ignored.
//   4. Per (category, area, maxDet): each image's top-maxDet detections are concatenated in image
//      id order and stably sorted by score; cumulative TP/FP over non-ignored detections;
//      recall = TP / npig (npig = non-ignored GTs; npig = 0 leaves -1), precision =
//      TP / (TP + FP + 2^-52), made non-increasing from the right; q(r) = precision at the first
//      index with recall >= r (searchsorted left), 0 past the last recall.
//   5. stats[0..11] = AP@[.5:.95], AP@.5, AP@.75, AP small/medium/large, AR@1, AR@10, AR@100,
//      AR small/medium/large: means over the entries > -1, so categories without GT drop out;
//      -1 when there is no entry at all. AR = the last recall of each (t, category).
// Images: every image of the GT set takes part (COCO's `images` list). Pass them in
// CocoEvalOptions::image_ids when some images have no GT boxes; otherwise the set is the image
// ids that appear in the GT boxes. A detection on an image outside the set is an error (loadRes
// asserts the same). Categories: those that appear in the GT boxes (or only_category). A
// detection of any other category is ignored, as pycocotools does.
// Not reproduced: pycocotools treats a GT whose annotation id is 0 as "unmatched" (it stores ids
// in the match arrays); boxes here carry no ids, so a match is always a match.
//
//   std::vector<eval::GtBox> gts = {{/*image_id=*/1, /*category_id=*/1,
//                                    Box2d::FromXywh(0, 0, 10, 10), /*area=*/100.0}};
//   std::vector<eval::DetBox> dets = {{1, 1, Box2d::FromXywh(0, 0, 10, 10), /*score=*/0.9}};
//   GPOS_ASSIGN_OR_RETURN(eval::CocoStats s, eval::EvaluateCocoBoxes(gts, dets));
//   // s.map50_95() == 1.0, s.stats[8] (AR@100) == 1.0
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"

namespace gpos::eval {

struct GtBox {
  int64_t image_id = 0;
  int category_id = 0;
  Box2d box;        // pixels, xyxy (COCO xywh via Box2d::FromXywh)
  double area = 0;  // COCO `area` field (segment area), px^2; used for the area ranges
  bool iscrowd = false;
};

struct DetBox {
  int64_t image_id = 0;
  int category_id = 0;
  Box2d box;         // pixels, xyxy
  double score = 0;  // higher = more confident
};

// AP of one category at area=all, maxDets=100. -1 where the category has no non-crowd GT.
struct CategoryAp {
  int category_id = 0;
  double ap50_95 = -1;
  double ap50 = -1;
  double ap75 = -1;
  double ar100 = -1;
  int64_t num_gt = 0;  // non-crowd GT boxes
};

struct CocoStats {
  // pycocotools COCOeval.stats, same order; -1 where undefined.
  std::array<double, 12> stats{};
  std::vector<CategoryAp> per_category;  // ascending category id

  double map50_95() const { return stats[0]; }
  double map50() const { return stats[1]; }
  double map75() const { return stats[2]; }
  double map_small() const { return stats[3]; }
  double map_medium() const { return stats[4]; }
  double map_large() const { return stats[5]; }
  double ar1() const { return stats[6]; }
  double ar10() const { return stats[7]; }
  double ar100() const { return stats[8]; }
  double ar_small() const { return stats[9]; }
  double ar_medium() const { return stats[10]; }
  double ar_large() const { return stats[11]; }
};

struct CocoEvalOptions {
  // Evaluate one category only (pycocotools params.catIds = [c]).
  std::optional<int> only_category;
  // Every image of the GT set, including images without boxes. Empty: the images of `gts`.
  std::vector<int64_t> image_ids;
};

StatusOr<CocoStats> EvaluateCocoBoxes(const std::vector<GtBox>& gts,
                                      const std::vector<DetBox>& dets,
                                      std::optional<int> only_category = std::nullopt);
StatusOr<CocoStats> EvaluateCocoBoxes(const std::vector<GtBox>& gts,
                                      const std::vector<DetBox>& dets,
                                      const CocoEvalOptions& options);

// The 12-line summary pycocotools prints, e.g.
// " Average Precision  (AP) @[ IoU=0.50:0.95 | area=   all | maxDets=100 ] = 0.418".
std::string FormatCocoStats(const CocoStats& stats);

}  // namespace gpos::eval
