// gpos/data/coco_wholebody.cc: COCO-WholeBody v1.0 reader (see the header for the rules).
#include "gpos/data/coco_wholebody.h"

#include <algorithm>
#include <filesystem>
#include <unordered_map>

#include "gpos/core/json.h"
#include "gpos/data/json_fields.h"

namespace gpos::data {
namespace {
namespace fs = std::filesystem;
using internal::Field;
using internal::IntField;
using internal::NumbersField;

constexpr int kKptValues = kNumHandKeypoints * 3;

StatusOr<Box2d> XywhField(const Json& obj, const char* key, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(std::vector<double> v, NumbersField(obj, key, where, 4));
  if (v[2] < 0 || v[3] < 0)
    return InvalidArgumentError(where + ": \"" + key + "\" has a negative size [" + std::to_string(v[0]) +
                                ", " + std::to_string(v[1]) + ", " + std::to_string(v[2]) + ", " +
                                std::to_string(v[3]) + "]");
  return Box2d::FromXywh(v[0], v[1], v[2], v[3]);
}

StatusOr<CocoWholeBodyHand> ParseHand(const Json& ann, const std::string& side, const std::string& where) {
  CocoWholeBodyHand h;
  GPOS_ASSIGN_OR_RETURN(h.valid, internal::BoolField(ann, side + "hand_valid", where));
  GPOS_ASSIGN_OR_RETURN(h.box, XywhField(ann, (side + "hand_box").c_str(), where));
  GPOS_ASSIGN_OR_RETURN(std::vector<double> k, NumbersField(ann, side + "hand_kpts", where, kKptValues));
  double max_value = *std::max_element(k.begin(), k.end());
  for (int i = 0; i < kNumHandKeypoints; ++i) {
    h.keypoints_px[i] = Vec2d(k[3 * i], k[3 * i + 1]);
    h.visibility[i] = k[3 * i + 2];
  }
  h.emitted = h.valid && max_value > 0;
  return h;
}

std::string ImagePath(const std::string& root, const std::string& file_name) {
  if (root.empty()) return file_name;
  return (fs::path(root) / file_name).string();
}

KeypointWeights Weights(const CocoWholeBodyHand& h) {
  KeypointWeights w{};
  for (int i = 0; i < kNumHandKeypoints; ++i) w[i] = WeightFromVisibility(h.visibility[i]);
  return w;
}

// Persons grouped by image index, in file order.
std::vector<std::vector<const CocoWholeBodyPerson*>> PersonsByImage(const CocoWholeBody& cwb) {
  std::unordered_map<int64_t, size_t> index;
  for (size_t i = 0; i < cwb.images.size(); ++i) index[cwb.images[i].id] = i;
  std::vector<std::vector<const CocoWholeBodyPerson*>> out(cwb.images.size());
  for (const CocoWholeBodyPerson& p : cwb.persons) {
    auto it = index.find(p.image_id);
    if (it != index.end()) out[it->second].push_back(&p);  // ReadCocoWholeBody guarantees a match
  }
  return out;
}
}  // namespace

StatusOr<CocoWholeBody> ReadCocoWholeBody(const std::string& json_path) {
  GPOS_ASSIGN_OR_RETURN(Json root, ReadJsonFile(json_path));
  CocoWholeBody out;
  out.path = json_path;
  if (!root.is_object())
    return InvalidArgumentError(json_path + ": top level must be a JSON object, got " + internal::TypeName(root));
  GPOS_ASSIGN_OR_RETURN(const Json* images, Field(root, "images", json_path));
  GPOS_ASSIGN_OR_RETURN(const Json* annotations, Field(root, "annotations", json_path));
  if (!images->is_array())
    return InvalidArgumentError(json_path + ": \"images\" must be an array, got " + internal::TypeName(*images));
  if (!annotations->is_array())
    return InvalidArgumentError(json_path + ": \"annotations\" must be an array, got " +
                                internal::TypeName(*annotations));

  std::unordered_map<int64_t, size_t> image_index;
  for (size_t i = 0; i < images->size(); ++i) {
    const Json& im = (*images)[i];
    std::string where = json_path + ": images[" + std::to_string(i) + "]";
    CocoWholeBodyImage img;
    GPOS_ASSIGN_OR_RETURN(img.id, IntField(im, "id", where));
    where = json_path + ": image " + std::to_string(img.id);
    GPOS_ASSIGN_OR_RETURN(img.file_name, internal::StringField(im, "file_name", where));
    GPOS_ASSIGN_OR_RETURN(int64_t w, IntField(im, "width", where));
    GPOS_ASSIGN_OR_RETURN(int64_t h, IntField(im, "height", where));
    if (w <= 0 || h <= 0)
      return InvalidArgumentError(where + ": image size must be positive, got " + std::to_string(w) + "x" +
                                  std::to_string(h));
    img.width = static_cast<int>(w);
    img.height = static_cast<int>(h);
    if (!image_index.emplace(img.id, out.images.size()).second)
      return InvalidArgumentError(where + ": duplicate image id");
    out.images.push_back(std::move(img));
  }

  for (size_t i = 0; i < annotations->size(); ++i) {
    const Json& ann = (*annotations)[i];
    std::string where = json_path + ": annotations[" + std::to_string(i) + "]";
    CocoWholeBodyPerson p;
    GPOS_ASSIGN_OR_RETURN(p.id, IntField(ann, "id", where));
    where = json_path + ": annotation " + std::to_string(p.id);
    GPOS_ASSIGN_OR_RETURN(int64_t iscrowd, IntField(ann, "iscrowd", where));
    if (iscrowd != 0) {
      ++out.crowd_skipped;
      continue;
    }
    GPOS_ASSIGN_OR_RETURN(p.image_id, IntField(ann, "image_id", where));
    if (image_index.find(p.image_id) == image_index.end())
      return InvalidArgumentError(where + ": image_id " + std::to_string(p.image_id) + " is not in \"images\"");
    GPOS_ASSIGN_OR_RETURN(p.box, XywhField(ann, "bbox", where));
    GPOS_ASSIGN_OR_RETURN(p.left, ParseHand(ann, "left", where));
    GPOS_ASSIGN_OR_RETURN(p.right, ParseHand(ann, "right", where));
    out.persons.push_back(std::move(p));
  }
  return out;
}

std::vector<DetectionSample> CocoWholeBodyToDetection(const CocoWholeBody& cwb,
                                                      const CocoWholeBodyOptions& options) {
  std::vector<std::vector<const CocoWholeBodyPerson*>> by_image = PersonsByImage(cwb);
  std::vector<DetectionSample> out;
  out.reserve(cwb.images.size());
  for (size_t i = 0; i < cwb.images.size(); ++i) {
    const CocoWholeBodyImage& img = cwb.images[i];
    if (by_image[i].empty() && !options.keep_images_without_persons) continue;
    DetectionSample s;
    s.image_path = ImagePath(options.image_root, img.file_name);
    s.width = img.width;
    s.height = img.height;
    s.image_id = img.id;
    for (const CocoWholeBodyPerson* p : by_image[i]) {
      int body_index = static_cast<int>(s.objects.size());
      DetObject body;
      body.category = kBody;
      body.box = p->box;
      body.annotation_id = p->id;
      s.objects.push_back(body);
      for (const auto& [hand, side] :
           {std::pair<const CocoWholeBodyHand*, const char*>{&p->left, "left"}, {&p->right, "right"}}) {
        if (!hand->emitted) continue;
        DetObject o;
        o.category = kHand;
        o.box = hand->box;
        o.annotation_id = p->id;
        o.keypoints = hand->keypoints_px;
        o.keypoint_weight = Weights(*hand);
        o.angle_deg = AngleFromKeypoints(hand->keypoints_px, o.keypoint_weight);
        o.assoc_px = AssociationVector(hand->box, p->box);
        o.body_index = body_index;
        o.side = side;
        s.objects.push_back(std::move(o));
      }
    }
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<HandSample> CocoWholeBodyToHands(const CocoWholeBody& cwb, const CocoWholeBodyOptions& options) {
  std::vector<std::vector<const CocoWholeBodyPerson*>> by_image = PersonsByImage(cwb);
  std::vector<HandSample> out;
  for (size_t i = 0; i < cwb.images.size(); ++i) {
    const CocoWholeBodyImage& img = cwb.images[i];
    for (const CocoWholeBodyPerson* p : by_image[i]) {
      for (const auto& [hand, side] :
           {std::pair<const CocoWholeBodyHand*, const char*>{&p->left, "left"}, {&p->right, "right"}}) {
        if (!hand->emitted) continue;
        HandSample h;
        h.sample_id = "ann " + std::to_string(p->id) + " " + side;
        h.image_path = ImagePath(options.image_root, img.file_name);
        h.image_width_px = img.width;
        h.image_height_px = img.height;
        h.box = hand->box;
        h.keypoints_px = hand->keypoints_px;
        h.keypoint_weight = Weights(*hand);
        h.angle_deg = AngleFromKeypoints(h.keypoints_px, h.keypoint_weight);
        h.side = side;
        out.push_back(std::move(h));
      }
    }
  }
  return out;
}

StatusOr<std::vector<DetectionSample>> LoadCocoWholeBodyDetection(const std::string& json_path,
                                                                  const CocoWholeBodyOptions& options) {
  GPOS_ASSIGN_OR_RETURN(CocoWholeBody cwb, ReadCocoWholeBody(json_path));
  return CocoWholeBodyToDetection(cwb, options);
}

StatusOr<std::vector<HandSample>> LoadCocoWholeBodyHands(const std::string& json_path,
                                                         const CocoWholeBodyOptions& options) {
  GPOS_ASSIGN_OR_RETURN(CocoWholeBody cwb, ReadCocoWholeBody(json_path));
  return CocoWholeBodyToHands(cwb, options);
}

cv::Matx23d TopdownCropAffine(const Box2d& box, int out_w_px, int out_h_px, double padding) {
  double aspect = static_cast<double>(out_w_px) / out_h_px;
  double sw = std::max(box.width(), 0.0) * padding;
  double sh = std::max(box.height(), 0.0) * padding;
  // mmpose _fix_aspect_ratio: enlarge the shorter side.
  if (sw > sh * aspect) {
    sh = sw / aspect;
  } else {
    sw = sh * aspect;
  }
  // A degenerate box still gives an invertible map (1 px square).
  sw = std::max(sw, 1.0);
  sh = std::max(sh, 1.0 / aspect);
  Vec2d c = box.center();
  double kx = out_w_px / sw, ky = out_h_px / sh;
  return cv::Matx23d(kx, 0, out_w_px * 0.5 - kx * c.x(), 0, ky, out_h_px * 0.5 - ky * c.y());
}

}  // namespace gpos::data
