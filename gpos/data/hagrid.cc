// gpos/data/hagrid.cc: HaGRID v1 / 2.0 / v2-1M reader (see the header for the mapping).
#include "gpos/data/hagrid.h"

#include <algorithm>
#include <filesystem>
#include <iterator>

#include "gpos/core/json.h"
#include "gpos/data/json_fields.h"

namespace gpos::data {
namespace {
namespace fs = std::filesystem;
using internal::AsNumbers;
using internal::OptionalField;
using internal::TypeName;

std::string Idx(const std::string& key, size_t i) { return key + "[" + std::to_string(i) + "]"; }

StatusOr<const Json*> ArrayField(const Json& rec, const char* key, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, internal::Field(rec, key, where));
  if (!v->is_array())
    return InvalidArgumentError(where + ": \"" + key + "\" must be an array, got " + TypeName(*v));
  return v;
}

Box2d NormToPx(const std::array<double, 4>& b, const cv::Size& size, bool clamp) {
  Box2d px{b[0] * size.width, b[1] * size.height, (b[0] + b[2]) * size.width, (b[1] + b[3]) * size.height};
  return clamp ? px.ClippedTo(size.width, size.height) : px;
}

StatusOr<std::array<double, 4>> NormBox(const Json& j, const std::string& what, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(std::vector<double> v, AsNumbers(j, what, where, 4));
  if (v[2] < 0 || v[3] < 0) return InvalidArgumentError(where + ": \"" + what + "\" has a negative size");
  return std::array<double, 4>{v[0], v[1], v[2], v[3]};
}

// One landmark list: [] -> nullopt, else 21 points of [x, y] (or [x, y, z]) normalised.
StatusOr<std::optional<HandKeypoints2d>> ParseLandmarks(const Json& j, const std::string& what,
                                                        const std::string& where, const cv::Size& size) {
  if (!j.is_array()) return InvalidArgumentError(where + ": \"" + what + "\" must be an array, got " + TypeName(j));
  if (j.empty()) return std::optional<HandKeypoints2d>();
  if (j.size() != kNumHandKeypoints)
    return InvalidArgumentError(where + ": \"" + what + "\" has " + std::to_string(j.size()) +
                                " points, expected 21 or 0");
  HandKeypoints2d kp{};
  for (int i = 0; i < kNumHandKeypoints; ++i) {
    const Json& p = j[i];
    std::string pw = Idx(what, i);
    if (!p.is_array() || (p.size() != 2 && p.size() != 3))
      return InvalidArgumentError(where + ": \"" + pw + "\" must be [x, y] (or [x, y, z]), got " + p.dump());
    GPOS_ASSIGN_OR_RETURN(double x, internal::AsNumber(p[0], pw, where));
    GPOS_ASSIGN_OR_RETURN(double y, internal::AsNumber(p[1], pw, where));
    kp[i] = Vec2d(x * size.width, y * size.height);
  }
  return std::optional<HandKeypoints2d>(kp);
}

// A list field that may be missing / null; elements may be null. Returns nullptr when absent.
StatusOr<const Json*> OptionalList(const Json& rec, const char* key, const std::string& where) {
  const Json* v = OptionalField(rec, key);
  if (v == nullptr) return static_cast<const Json*>(nullptr);
  if (!v->is_array())
    return InvalidArgumentError(where + ": \"" + key + "\" must be an array or null, got " + TypeName(*v));
  return v;
}

Status ParseMeta(const Json& rec, const std::string& where, HagridRecord& r) {
  const Json* meta = OptionalField(rec, "meta");
  if (meta == nullptr) return OkStatus();
  if (!meta->is_object()) return InvalidArgumentError(where + ": \"meta\" must be an object, got " + TypeName(*meta));
  GPOS_ASSIGN_OR_RETURN(const Json* age, OptionalList(*meta, "age", where + ": meta"));
  if (age != nullptr) {
    for (size_t i = 0; i < age->size(); ++i) {
      if ((*age)[i].is_null()) {
        r.age_years.push_back(std::nullopt);
        continue;
      }
      GPOS_ASSIGN_OR_RETURN(double a, internal::AsNumber((*age)[i], Idx("meta.age", i), where));
      r.age_years.push_back(a);
    }
  }
  for (const auto& [key, out] : {std::pair<const char*, std::vector<std::string>*>{"gender", &r.gender},
                                 {"race", &r.race}}) {
    GPOS_ASSIGN_OR_RETURN(const Json* list, OptionalList(*meta, key, where + ": meta"));
    if (list == nullptr) continue;
    for (size_t i = 0; i < list->size(); ++i) {
      if ((*list)[i].is_null()) {
        out->push_back("");
        continue;
      }
      GPOS_ASSIGN_OR_RETURN(std::string s, internal::AsString((*list)[i], Idx(std::string("meta.") + key, i), where));
      out->push_back(std::move(s));
    }
  }
  return OkStatus();
}

StatusOr<HagridRecord> ParseRecord(const std::string& key, const Json& rec, const std::string& gesture,
                                   const std::string& where, const cv::Size& size, const HagridOptions& o) {
  HagridRecord r;
  r.key = key;
  r.gesture = gesture;
  r.width_px = size.width;
  r.height_px = size.height;
  if (!rec.is_object()) return InvalidArgumentError(where + ": record must be an object, got " + TypeName(rec));
  GPOS_ASSIGN_OR_RETURN(const Json* bboxes, ArrayField(rec, "bboxes", where));
  GPOS_ASSIGN_OR_RETURN(const Json* labels, ArrayField(rec, "labels", where));
  if (labels->size() != bboxes->size())
    return InvalidArgumentError(where + ": \"labels\" has " + std::to_string(labels->size()) + " entries, \"bboxes\" has " +
                                std::to_string(bboxes->size()));
  // v1 "landmarks", v2-1M "hand_landmarks"; 2.0 has neither.
  const char* lm_key = rec.contains("hand_landmarks") ? "hand_landmarks" : "landmarks";
  const Json* landmarks = OptionalField(rec, lm_key);
  if (landmarks != nullptr) {
    if (!landmarks->is_array())
      return InvalidArgumentError(where + ": \"" + lm_key + "\" must be an array, got " + TypeName(*landmarks));
    if (landmarks->size() != bboxes->size())
      return InvalidArgumentError(where + ": \"" + lm_key + "\" has " + std::to_string(landmarks->size()) +
                                  " entries, \"bboxes\" has " + std::to_string(bboxes->size()));
  }
  for (size_t i = 0; i < bboxes->size(); ++i) {
    HagridHand h;
    GPOS_ASSIGN_OR_RETURN(h.bbox_norm, NormBox((*bboxes)[i], Idx("bboxes", i), where));
    h.box_px = NormToPx(h.bbox_norm, size, o.clamp_boxes);
    GPOS_ASSIGN_OR_RETURN(h.label, internal::AsString((*labels)[i], Idx("labels", i), where));
    if (landmarks != nullptr) {
      GPOS_ASSIGN_OR_RETURN(h.landmarks_px, ParseLandmarks((*landmarks)[i], Idx(lm_key, i), where, size));
    }
    r.hands.push_back(std::move(h));
  }
  if (const Json* v = OptionalField(rec, "user_id")) {
    GPOS_ASSIGN_OR_RETURN(r.user_id, internal::AsString(*v, "user_id", where));
  }
  if (const Json* v = OptionalField(rec, "leading_hand")) {
    GPOS_ASSIGN_OR_RETURN(r.leading_hand, internal::AsString(*v, "leading_hand", where));
    if (r.leading_hand != "left" && r.leading_hand != "right")
      return InvalidArgumentError(where + ": \"leading_hand\" must be \"left\" or \"right\", got \"" + r.leading_hand + "\"");
  }
  if (const Json* v = OptionalField(rec, "leading_conf")) {
    GPOS_ASSIGN_OR_RETURN(double c, internal::AsNumber(*v, "leading_conf", where));
    r.leading_conf = c;
  }
  GPOS_ASSIGN_OR_RETURN(const Json* united, OptionalList(rec, "united_bbox", where));
  if (united != nullptr) {
    for (size_t i = 0; i < united->size(); ++i) {
      if ((*united)[i].is_null()) {
        r.united_boxes_px.push_back(std::nullopt);
        continue;
      }
      GPOS_ASSIGN_OR_RETURN(auto b, NormBox((*united)[i], Idx("united_bbox", i), where));
      r.united_boxes_px.push_back(NormToPx(b, size, o.clamp_boxes));
    }
  }
  GPOS_ASSIGN_OR_RETURN(const Json* united_labels, OptionalList(rec, "united_label", where));
  if (united_labels != nullptr) {
    for (size_t i = 0; i < united_labels->size(); ++i) {
      if ((*united_labels)[i].is_null()) {
        r.united_labels.push_back("");
        continue;
      }
      GPOS_ASSIGN_OR_RETURN(std::string s, internal::AsString((*united_labels)[i], Idx("united_label", i), where));
      r.united_labels.push_back(std::move(s));
    }
  }
  GPOS_RETURN_IF_ERROR(ParseMeta(rec, where, r));
  return r;
}

KeypointWeights LandmarkWeights(const HagridHand& h) {
  KeypointWeights w{};
  if (h.landmarks_px) w.fill(1.0);
  return w;
}
}  // namespace

const std::array<const char*, kHagridNumClasses>& HagridClassNames() {
  static const std::array<const char*, kHagridNumClasses> kNames = {
      "call",  "dislike", "fist",          "four", "like",          "mute",  "ok",     "one",    "palm",
      "peace", "peace_inverted", "rock",   "stop", "stop_inverted", "three", "three2", "two_up", "two_up_inverted"};
  return kNames;
}

int HagridClassIndex(std::string_view label) {
  const auto& names = HagridClassNames();
  for (int i = 0; i < kHagridNumClasses; ++i)
    if (label == names[i]) return i;
  return -1;
}

StatusOr<std::vector<HagridRecord>> ReadHagridFile(const std::string& json_path, const HagridOptions& options,
                                                   int* skipped) {
  GPOS_ASSIGN_OR_RETURN(Json root, ReadJsonFile(json_path));
  if (!root.is_object())
    return InvalidArgumentError(json_path + ": top level must be an object keyed by image key, got " + TypeName(root));
  const std::string gesture = fs::path(json_path).stem().string();
  ImageSizeFn size_fn = options.image_size ? options.image_size : ImageSizeFn(ReadImageSize);
  std::vector<HagridRecord> out;
  out.reserve(root.size());
  for (auto it = root.begin(); it != root.end(); ++it) {  // nlohmann objects iterate in key order
    const std::string& key = it.key();
    std::string where = json_path + ": record " + key;
    std::string image_path = (fs::path(options.images_dir) / gesture / (key + options.image_extension)).string();
    StatusOr<cv::Size> size = size_fn(image_path);
    if (!size.ok()) {
      if (options.skip_missing_images && size.status().code() == StatusCode::kNotFound) {
        if (skipped != nullptr) ++*skipped;
        continue;
      }
      return size.status().WithContext(where);
    }
    if (size->width <= 0 || size->height <= 0)
      return InvalidArgumentError(where + ": image " + image_path + " has size " + std::to_string(size->width) + "x" +
                                  std::to_string(size->height));
    GPOS_ASSIGN_OR_RETURN(HagridRecord r, ParseRecord(key, it.value(), gesture, where, *size, options));
    r.image_path = std::move(image_path);
    out.push_back(std::move(r));
  }
  return out;
}

StatusOr<std::vector<HagridRecord>> ReadHagrid(const HagridOptions& options, int* skipped) {
  std::error_code ec;
  if (!fs::is_directory(options.annotations_dir, ec))
    return NotFoundError(options.annotations_dir + ": no such folder (HaGRID annotations)");
  std::vector<std::string> files;
  if (options.gestures.empty()) {
    for (const auto& e : fs::directory_iterator(options.annotations_dir, ec))
      if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path().string());
    if (ec) return UnavailableError(options.annotations_dir + ": cannot list (" + ec.message() + ")");
    std::sort(files.begin(), files.end());
  } else {
    for (const std::string& g : options.gestures)
      files.push_back((fs::path(options.annotations_dir) / (g + ".json")).string());
  }
  std::vector<HagridRecord> out;
  for (const std::string& f : files) {
    GPOS_ASSIGN_OR_RETURN(std::vector<HagridRecord> recs, ReadHagridFile(f, options, skipped));
    std::move(recs.begin(), recs.end(), std::back_inserter(out));
  }
  return out;
}

std::vector<HandSample> HagridToHands(const std::vector<HagridRecord>& records) {
  std::vector<HandSample> out;
  for (const HagridRecord& r : records) {
    for (size_t i = 0; i < r.hands.size(); ++i) {
      const HagridHand& hh = r.hands[i];
      HandSample h;
      h.sample_id = r.gesture + "/" + r.key + "#" + std::to_string(i);
      h.image_path = r.image_path;
      h.image_width_px = r.width_px;
      h.image_height_px = r.height_px;
      h.box = hh.box_px;
      if (hh.landmarks_px) h.keypoints_px = *hh.landmarks_px;
      h.keypoint_weight = LandmarkWeights(hh);
      h.gesture = hh.label;
      h.gesture_class = HagridClassIndex(hh.label);
      h.is_ok = hh.label == "ok";
      h.angle_deg = AngleFromKeypoints(h.keypoints_px, h.keypoint_weight);
      out.push_back(std::move(h));
    }
  }
  return out;
}

std::vector<DetectionSample> HagridToDetection(const std::vector<HagridRecord>& records) {
  std::vector<DetectionSample> out;
  out.reserve(records.size());
  for (const HagridRecord& r : records) {
    DetectionSample s;
    s.image_path = r.image_path;
    s.width = r.width_px;
    s.height = r.height_px;
    for (const HagridHand& hh : r.hands) {
      DetObject o;
      o.category = kHand;
      o.box = hh.box_px;
      o.keypoints = hh.landmarks_px;
      o.keypoint_weight = LandmarkWeights(hh);
      if (hh.landmarks_px) o.angle_deg = AngleFromKeypoints(*hh.landmarks_px, o.keypoint_weight);
      o.gesture = hh.label;
      o.is_ok = hh.label == "ok";
      s.objects.push_back(std::move(o));
    }
    out.push_back(std::move(s));
  }
  return out;
}

}  // namespace gpos::data
