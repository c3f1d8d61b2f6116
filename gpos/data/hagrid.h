// gpos/data/hagrid.h: HaGRID v1 (2022), 2.0 (2023) and v2-1M (2024) gesture annotations.
//
// Layout (DATASETS.md §3.2): one `<gesture>.json` per class in an annotations folder, images at
// `<images_dir>/<gesture>/<key>.jpg` (key = the JSON key, a UUID string). Each file is a dict
// keyed by image key (§3.3); per record:
//   bboxes        [[x, y, w, h], ...] normalised to [0, 1] by image width / height, one per hand
//   labels        ["ok", "no_gesture", ...] one per hand, same order
//   landmarks     (v1) / hand_landmarks (v2-1M): per hand 21 [x, y] normalised MediaPipe points,
//                 or [] (auto-markup gaps); absent in 2.0
//   leading_hand  (v1) "left" | "right";  leading_conf (v1) float;  user_id  hex string
//   united_bbox / united_label (v2-1M): missing, null, or a list whose elements may be null
//   meta          (v2-1M) {age: [float], gender: [str], race: [str]}
// Pixels: x * W, y * H with W x H the image's real (stored) size, read from the image header
// (ReadImageSize) or from an injected ImageSizeFn; boxes are clamped to the image (v2 loader).
//
// Mapping (one HandSample / kHand DetObject per box; no bodies in HaGRID):
//   gesture = the box label; gesture_class = HagridClassIndex(label): 0..17 for the 18 gestures,
//   -1 for "no_gesture" (the idle second hand) and for labels outside the 18 (v2-1M extras such as
//   "grabbing"); is_ok = (label == "ok") — always known, so no_gesture boxes are OK negatives;
//   keypoints = landmarks in px with weight 1, or weight 0 everywhere when the list is [] or absent;
//   angle_deg from the landmarks (wrist -> middle MCP), nullopt without landmarks.
// Class order (index = class id), the project's contract shared with the twin (sim/gesture.h):
//   call dislike fist four like mute ok one palm peace peace_inverted rock stop stop_inverted
//   three three2 two_up two_up_inverted. NOTE: HaGRID's own v1 configs order them differently
//   (... peace rock stop stop_inverted three two_up two_up_inverted three2 peace_inverted
//   no_gesture); map by name, never by index, when comparing with HaGRID checkpoints.
//
// Errors name the file and the record ("<dir>/ok.json: record 6f1c...: \"labels\" has 1 entries,
// \"bboxes\" has 2"): missing file / folder (kNotFound), not JSON, missing keys, wrong types,
// wrong lengths, an image whose size cannot be read (unless skip_missing_images).
//
//   HagridOptions o;
//   o.annotations_dir = "hagrid/annotations/train";
//   o.images_dir = "hagrid/hagrid_dataset";
//   o.gestures = {"ok", "palm"};
//   GPOS_ASSIGN_OR_RETURN(std::vector<HagridRecord> recs, ReadHagrid(o));
//   std::vector<HandSample> hands = HagridToHands(recs);
#pragma once

#include <array>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "gpos/core/status.h"
#include "gpos/data/image_size.h"
#include "gpos/data/samples.h"

namespace gpos::data {

inline constexpr int kHagridNumClasses = 18;
inline constexpr char kHagridNoGesture[] = "no_gesture";
const std::array<const char*, kHagridNumClasses>& HagridClassNames();
// 0..17 for the 18 gestures, -1 for anything else (no_gesture, v2-1M extras, typos).
int HagridClassIndex(std::string_view label);

struct HagridHand {
  Box2d box_px;          // clamped to the image when HagridOptions::clamp_boxes
  std::array<double, 4> bbox_norm{};  // as stored: x, y, w, h normalised
  std::string label;
  std::optional<HandKeypoints2d> landmarks_px;  // nullopt when absent or []
};

struct HagridRecord {
  std::string key;          // the JSON key (image file stem)
  std::string gesture;      // the annotation file's gesture (its stem)
  std::string image_path;   // <images_dir>/<gesture>/<key><image_extension>
  int width_px = 0, height_px = 0;
  std::vector<HagridHand> hands;
  std::string user_id;      // "" when absent
  // v1 only.
  std::string leading_hand;  // "left" | "right" | ""
  std::optional<double> leading_conf;
  // v2-1M only: the box around both hands of a two-handed gesture; elements may be null.
  std::vector<std::optional<Box2d>> united_boxes_px;
  std::vector<std::string> united_labels;  // "" for a null element
  // v2-1M meta (auto-labelled); null elements -> nullopt / "".
  std::vector<std::optional<double>> age_years;
  std::vector<std::string> gender, race;
};

struct HagridOptions {
  std::string annotations_dir;         // holds <gesture>.json
  std::string images_dir;              // holds <gesture>/<key>.jpg
  std::vector<std::string> gestures;   // file stems to read; empty = every *.json, sorted
  std::string image_extension = ".jpg";
  ImageSizeFn image_size;              // empty = ReadImageSize (header only)
  bool clamp_boxes = true;             // clamp pixel boxes to the image
  // Skip (and count) records whose image cannot be opened, instead of failing: for partial
  // downloads such as the 100-per-class subsample.
  bool skip_missing_images = false;
};

// Reads one <gesture>.json; records in key order. `skipped` (optional) counts missing images.
StatusOr<std::vector<HagridRecord>> ReadHagridFile(const std::string& json_path, const HagridOptions& options,
                                                   int* skipped = nullptr);
// Every selected gesture file, in the order of options.gestures (or sorted file names).
StatusOr<std::vector<HagridRecord>> ReadHagrid(const HagridOptions& options, int* skipped = nullptr);

// One HandSample per box, record order then box order; sample_id "<gesture>/<key>#<box index>".
std::vector<HandSample> HagridToHands(const std::vector<HagridRecord>& records);
// One DetectionSample per record with a kHand object per box (body_index -1, gesture = label).
std::vector<DetectionSample> HagridToDetection(const std::vector<HagridRecord>& records);

}  // namespace gpos::data
