// gpos/data/coco_wholebody.h: COCO-WholeBody v1.0 (coco_wholebody_{train,val}_v1.0.json).
//
// Reads the COCO keypoints JSON with the WholeBody extras (DATASETS.md §1) and maps it to
//   DetectionSample: person `bbox` -> kBody; `{left,right}hand_box` -> kHand, for every hand that
//     mmpose would emit (below), with its 21 keypoints, angle and association vector;
//   HandSample: one per emitted hand, in the full COCO image (no crop is stored; the crop is
//     made at training time, e.g. with TopdownCropAffine).
//
// Rules (DATASETS.md §1.5, §1.6 and the §6 checklist; mmpose CocoWholeBodyHandDataset):
//   - annotations with iscrowd != 0 are skipped (not validated beyond id/iscrowd);
//   - a hand is emitted iff `{side}hand_valid` is true and max over the flat 63-value
//     `{side}hand_kpts` list (x, y and v together) is > 0;
//   - boxes are the stored ones, xywh -> xyxy as x1 = x + w, y1 = y + h (no -1), never re-derived
//     from keypoints (a stored box need not contain all its keypoints);
//   - v is parsed as a double; weight = min(1, v) for v > 0 (fractional v kept), 0 otherwise;
//   - angle_deg = HandAngleDeg(wrist 0 -> middle MCP 9) when both have v > 0, else nullopt;
//   - assoc_px = centre of the hand's own person bbox - centre of the hand box;
//   - "left"/"right" is the person's own side.
// Units: pixels of the COCO image; no camera, no 3D.
//
// Errors (kInvalidArgument unless noted), each naming the file and the entry:
//   missing file (kNotFound), not JSON, missing keys, wrong types, wrong array lengths
//   ("<file>: annotation 70: \"lefthand_kpts\" has 60 values, expected 63"), duplicate image ids,
//   an annotation whose image_id is not in `images`, negative box sizes.
//
//   GPOS_ASSIGN_OR_RETURN(CocoWholeBody cwb, ReadCocoWholeBody(dir + "/coco_wholebody_val_v1.0.json"));
//   CocoWholeBodyOptions options;
//   options.image_root = dir + "/val2017";
//   std::vector<HandSample> hands = CocoWholeBodyToHands(cwb, options);
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "gpos/core/status.h"
#include "gpos/data/samples.h"

namespace gpos::data {

struct CocoWholeBodyHand {
  bool valid = false;                // {side}hand_valid
  bool emitted = false;              // valid && max(flat kpts) > 0: becomes a sample
  Box2d box;                         // stored {side}hand_box, xyxy px
  HandKeypoints2d keypoints_px{};    // {side}hand_kpts x, y
  std::array<double, kNumHandKeypoints> visibility{};  // raw v (int, 0.0 or fractional)
};

struct CocoWholeBodyPerson {
  int64_t id = 0;
  int64_t image_id = 0;
  Box2d box;  // person bbox, xyxy px
  CocoWholeBodyHand left, right;
};

struct CocoWholeBodyImage {
  int64_t id = 0;
  std::string file_name;  // e.g. "000000000785.jpg"
  int width = 0, height = 0;
};

struct CocoWholeBody {
  std::string path;                          // the JSON file read
  std::vector<CocoWholeBodyImage> images;    // file order
  std::vector<CocoWholeBodyPerson> persons;  // non-crowd annotations, file order
  int crowd_skipped = 0;
};

struct CocoWholeBodyOptions {
  // Folder holding the images (train2017/ or val2017/); image_path = image_root / file_name.
  std::string image_root;
  // Detection: also return images without any (non-crowd) person, as negatives.
  bool keep_images_without_persons = true;
};

StatusOr<CocoWholeBody> ReadCocoWholeBody(const std::string& json_path);

// Images in file order; per person: its body, then its left and right hand when emitted.
std::vector<DetectionSample> CocoWholeBodyToDetection(const CocoWholeBody& cwb,
                                                      const CocoWholeBodyOptions& options);
// In mmpose's order: image (file order), person (file order), left then right.
std::vector<HandSample> CocoWholeBodyToHands(const CocoWholeBody& cwb, const CocoWholeBodyOptions& options);

StatusOr<std::vector<DetectionSample>> LoadCocoWholeBodyDetection(const std::string& json_path,
                                                                  const CocoWholeBodyOptions& options);
StatusOr<std::vector<HandSample>> LoadCocoWholeBodyHands(const std::string& json_path,
                                                         const CocoWholeBodyOptions& options);

// The crop mmpose trains its COCO-WholeBody-Hand models on (GetBBoxCenterScale(padding) +
// TopdownAffine, no rotation; DATASETS.md §1.6 steps 4-5): a square of side
// padding * max(w, h) around the box centre (the aspect ratio is forced to out_w / out_h by
// enlarging the shorter side), mapped onto an out_w x out_h image. Returns the 2x3 affine from
// image px to crop px.
cv::Matx23d TopdownCropAffine(const Box2d& box, int out_w_px, int out_h_px, double padding = 1.25);

}  // namespace gpos::data
