// gpos/data/twin.cc: readers for the twin's detect / hands / benchmark datasets.
#include "gpos/data/twin.h"

#include <cmath>
#include <filesystem>
#include <map>
#include <unordered_map>

#include "gpos/core/json.h"
#include "gpos/data/hagrid.h"
#include "gpos/data/json_fields.h"

namespace gpos::data {
namespace {
namespace fs = std::filesystem;
using internal::AsNumbers;
using internal::Field;
using internal::NumbersField;
using internal::OptionalField;
using internal::TypeName;

std::string Abs(const std::string& dir, const std::string& rel) {
  return fs::absolute(fs::path(dir) / rel).lexically_normal().string();
}

Status CheckDir(const std::string& dir, const char* what) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError(dir + ": no such folder (twin " + std::string(what) + " dataset)");
  return OkStatus();
}

// Optional string / number / integer: absent or null leaves `out` unchanged.
Status OptString(const Json& obj, const char* key, const std::string& where, std::string& out) {
  if (const Json* v = OptionalField(obj, key)) {
    GPOS_ASSIGN_OR_RETURN(out, internal::AsString(*v, key, where));
  }
  return OkStatus();
}
Status OptNumber(const Json& obj, const char* key, const std::string& where, double& out) {
  if (const Json* v = OptionalField(obj, key)) {
    GPOS_ASSIGN_OR_RETURN(out, internal::AsNumber(*v, key, where));
  }
  return OkStatus();
}
Status OptInt(const Json& obj, const char* key, const std::string& where, int& out) {
  if (const Json* v = OptionalField(obj, key)) {
    GPOS_ASSIGN_OR_RETURN(int64_t i, internal::AsInt(*v, key, where));
    out = static_cast<int>(i);
  }
  return OkStatus();
}

StatusOr<std::optional<TableState>> OptTable(const Json& obj, const std::string& where) {
  const Json* t = OptionalField(obj, "table");
  if (t == nullptr) return std::optional<TableState>();
  std::string w = where + ": table";
  TableState s;
  GPOS_ASSIGN_OR_RETURN(s.position_mm, internal::NumberField(*t, "position_mm", w));
  GPOS_ASSIGN_OR_RETURN(s.height_mm, internal::NumberField(*t, "height_mm", w));
  return std::optional<TableState>(s);
}

StatusOr<Vec2d> Vec2Field(const Json& obj, const char* key, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(std::vector<double> v, NumbersField(obj, key, where, 2));
  return Vec2d(v[0], v[1]);
}

// [x, y, z] or null (key required).
StatusOr<std::optional<Vec3d>> NullableVec3(const Json& obj, const char* key, const std::string& where,
                                            bool required) {
  if (required) GPOS_RETURN_IF_ERROR(Field(obj, key, where).status());
  const Json* v = OptionalField(obj, key);
  if (v == nullptr) return std::optional<Vec3d>();
  GPOS_ASSIGN_OR_RETURN(std::vector<double> p, AsNumbers(*v, key, where, 3));
  return std::optional<Vec3d>(Vec3d(p[0], p[1], p[2]));
}

// 21 x [x, y, v] with v in {0, 1, 2} -> points and weights min(1, v).
Status Keypoints2d(const Json& obj, const char* key, const std::string& where, HandKeypoints2d& kp,
                   KeypointWeights& w) {
  GPOS_ASSIGN_OR_RETURN(const Json* arr, Field(obj, key, where));
  GPOS_ASSIGN_OR_RETURN(std::vector<double> v, internal::AsMatrix(*arr, kNumHandKeypoints, 3, key, where));
  for (int i = 0; i < kNumHandKeypoints; ++i) {
    double vis = v[3 * i + 2];
    if (vis != 0 && vis != 1 && vis != 2)
      return InvalidArgumentError(where + ": \"" + key + "[" + std::to_string(i) + "]\" visibility must be 0, 1 or 2, got " +
                                  std::to_string(vis));
    kp[i] = Vec2d(v[3 * i], v[3 * i + 1]);
    w[i] = WeightFromVisibility(vis);
  }
  return OkStatus();
}

StatusOr<HandKeypoints3d> Keypoints3d(const Json& arr, const char* key, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(std::vector<double> v, internal::AsMatrix(arr, kNumHandKeypoints, 3, key, where));
  HandKeypoints3d out{};
  for (int i = 0; i < kNumHandKeypoints; ++i) out[i] = Vec3d(v[3 * i], v[3 * i + 1], v[3 * i + 2]);
  return out;
}

// The side ("left" | "right") of a hand.
StatusOr<std::string> SideField(const Json& obj, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(std::string side, internal::StringField(obj, "side", where));
  if (side != "left" && side != "right")
    return InvalidArgumentError(where + ": \"side\" must be \"left\" or \"right\", got \"" + side + "\"");
  return side;
}

// angle_deg: a number, or null when the writer had none.
StatusOr<std::optional<double>> AngleField(const Json& obj, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Field(obj, "angle_deg", where));
  if (v->is_null()) return std::optional<double>();
  GPOS_ASSIGN_OR_RETURN(double a, internal::AsNumber(*v, "angle_deg", where));
  return std::optional<double>(a);
}

// The image's "camera": either a camera ({width, height, fx, ...}) or, as the writer emits it,
// {"camera": {...}, "T_scanner_camera": 4x4 mm}.
Status ImageCamera(const Json& im, const std::string& where, TwinDetectImage& out) {
  const Json* c = OptionalField(im, "camera");
  if (c == nullptr) return OkStatus();
  if (!c->is_object()) return InvalidArgumentError(where + ": \"camera\" must be an object, got " + TypeName(*c));
  if (c->contains("camera")) {
    GPOS_ASSIGN_OR_RETURN(PinholeCamera cam, CameraFromJson((*c)["camera"], where + ": camera.camera"));
    out.camera = cam;
    if (const Json* T = OptionalField(*c, "T_scanner_camera")) {
      GPOS_ASSIGN_OR_RETURN(Isometry3d iso, TransformFromJsonMm(*T, where + ": camera.T_scanner_camera"));
      out.T_scanner_from_camera = iso;
    }
    return OkStatus();
  }
  GPOS_ASSIGN_OR_RETURN(PinholeCamera cam, CameraFromJson(*c, where + ": camera"));
  out.camera = cam;
  return OkStatus();
}

StatusOr<Box2d> XywhBox(const Json& ann, const std::string& where) {
  GPOS_ASSIGN_OR_RETURN(std::vector<double> b, NumbersField(ann, "bbox", where, 4));
  if (b[2] < 0 || b[3] < 0) return InvalidArgumentError(where + ": \"bbox\" has a negative size");
  return Box2d::FromXywh(b[0], b[1], b[2], b[3]);
}

// Gesture / HaGRID class consistency: the class is the name's index in HagridClassNames().
Status CheckHagridClass(const std::string& gesture, int64_t cls, const std::string& where) {
  if (cls < -1 || cls >= kHagridNumClasses)
    return InvalidArgumentError(where + ": \"hagrid_class\" must be -1..17, got " + std::to_string(cls));
  int expected = HagridClassIndex(gesture);
  if (expected != cls)
    return InvalidArgumentError(where + ": \"hagrid_class\" " + std::to_string(cls) + " does not match gesture \"" +
                                gesture + "\" (expected " + std::to_string(expected) + ")");
  return OkStatus();
}
}  // namespace

// ---------------------------------------------------------------------------------------- detect

StatusOr<std::vector<TwinDetectImage>> ReadTwinDetect(const std::string& dir) {
  GPOS_RETURN_IF_ERROR(CheckDir(dir, "detect"));
  const std::string path = (fs::path(dir) / "annotations.json").string();
  GPOS_ASSIGN_OR_RETURN(Json root, ReadJsonFile(path));
  for (const char* key : {"images", "categories", "annotations"}) {
    GPOS_ASSIGN_OR_RETURN(const Json* v, Field(root, key, path));
    if (!v->is_array())
      return InvalidArgumentError(path + ": \"" + key + "\" must be an array, got " + TypeName(*v));
  }

  // Categories by name -> our ids.
  std::unordered_map<int64_t, int> category_of;
  for (size_t i = 0; i < root["categories"].size(); ++i) {
    const Json& c = root["categories"][i];
    std::string where = path + ": categories[" + std::to_string(i) + "]";
    GPOS_ASSIGN_OR_RETURN(int64_t id, internal::IntField(c, "id", where));
    GPOS_ASSIGN_OR_RETURN(std::string name, internal::StringField(c, "name", where));
    int ours = name == "hand" ? kHand : name == "body" ? kBody : name == "bed" ? kBed : 0;
    if (ours == 0)
      return InvalidArgumentError(where + ": unknown category \"" + name + "\", expected hand, body or bed");
    category_of[id] = ours;
  }

  std::vector<TwinDetectImage> out;
  std::unordered_map<int64_t, size_t> image_index;
  for (size_t i = 0; i < root["images"].size(); ++i) {
    const Json& im = root["images"][i];
    std::string where = path + ": images[" + std::to_string(i) + "]";
    TwinDetectImage t;
    GPOS_ASSIGN_OR_RETURN(t.sample.image_id, internal::IntField(im, "id", where));
    where = path + ": image " + std::to_string(t.sample.image_id);
    GPOS_ASSIGN_OR_RETURN(std::string file, internal::StringField(im, "file_name", where));
    t.sample.image_path = Abs(dir, file);
    GPOS_ASSIGN_OR_RETURN(int64_t w, internal::IntField(im, "width", where));
    GPOS_ASSIGN_OR_RETURN(int64_t h, internal::IntField(im, "height", where));
    if (w <= 0 || h <= 0) return InvalidArgumentError(where + ": image size must be positive");
    t.sample.width = static_cast<int>(w);
    t.sample.height = static_cast<int>(h);
    std::string depth, mask;
    GPOS_RETURN_IF_ERROR(OptString(im, "depth_file", where, depth));
    GPOS_RETURN_IF_ERROR(OptString(im, "mask_file", where, mask));
    if (!depth.empty()) t.sample.depth_path = Abs(dir, depth);
    if (!mask.empty()) t.sample.mask_path = Abs(dir, mask);
    GPOS_RETURN_IF_ERROR(OptString(im, "lighting", where, t.lighting));
    GPOS_RETURN_IF_ERROR(OptString(im, "gloves", where, t.gloves));
    GPOS_RETURN_IF_ERROR(OptString(im, "coil", where, t.coil));
    GPOS_RETURN_IF_ERROR(OptNumber(im, "camera_height_m", where, t.camera_height_m));
    GPOS_ASSIGN_OR_RETURN(t.table, OptTable(im, where));
    GPOS_RETURN_IF_ERROR(ImageCamera(im, where, t));
    if (!image_index.emplace(t.sample.image_id, out.size()).second)
      return InvalidArgumentError(where + ": duplicate image id");
    out.push_back(std::move(t));
  }

  // Objects in file order; hands' body_id resolved after each image's objects are known.
  struct PendingLink {
    size_t image;
    size_t object;
    int64_t body_id;
    std::string where;
  };
  std::vector<PendingLink> links;
  std::map<std::pair<size_t, int64_t>, size_t> object_of;  // (image, annotation id) -> index
  for (size_t i = 0; i < root["annotations"].size(); ++i) {
    const Json& ann = root["annotations"][i];
    std::string where = path + ": annotations[" + std::to_string(i) + "]";
    DetObject o;
    GPOS_ASSIGN_OR_RETURN(o.annotation_id, internal::IntField(ann, "id", where));
    where = path + ": annotation " + std::to_string(o.annotation_id);
    if (const Json* c = OptionalField(ann, "iscrowd")) {
      GPOS_ASSIGN_OR_RETURN(int64_t crowd, internal::AsInt(*c, "iscrowd", where));
      if (crowd != 0) continue;
    }
    GPOS_ASSIGN_OR_RETURN(int64_t image_id, internal::IntField(ann, "image_id", where));
    auto im = image_index.find(image_id);
    if (im == image_index.end())
      return InvalidArgumentError(where + ": image_id " + std::to_string(image_id) + " is not in \"images\"");
    GPOS_ASSIGN_OR_RETURN(int64_t cat_id, internal::IntField(ann, "category_id", where));
    auto cat = category_of.find(cat_id);
    if (cat == category_of.end())
      return InvalidArgumentError(where + ": category_id " + std::to_string(cat_id) + " is not in \"categories\"");
    o.category = cat->second;
    GPOS_ASSIGN_OR_RETURN(o.box, XywhBox(ann, where));
    if (o.category == kBody) {
      GPOS_ASSIGN_OR_RETURN(o.is_patient, internal::BoolField(ann, "is_patient", where));
    } else if (o.category == kHand) {
      GPOS_ASSIGN_OR_RETURN(o.angle_deg, AngleField(ann, where));
      GPOS_ASSIGN_OR_RETURN(o.assoc_px, Vec2Field(ann, "assoc_px", where));
      GPOS_ASSIGN_OR_RETURN(o.is_patient, internal::BoolField(ann, "is_patient", where));
      GPOS_ASSIGN_OR_RETURN(o.side, SideField(ann, where));
      GPOS_ASSIGN_OR_RETURN(o.gesture, internal::StringField(ann, "gesture", where));
      GPOS_ASSIGN_OR_RETURN(bool ok, internal::BoolField(ann, "is_ok", where));
      o.is_ok = ok;
      if (ann.contains("visible_fraction")) {
        GPOS_ASSIGN_OR_RETURN(o.visible_fraction, internal::NumberField(ann, "visible_fraction", where));
        if (!(o.visible_fraction >= 0 && o.visible_fraction <= 1))
          return InvalidArgumentError(where + ": \"visible_fraction\" must be in [0, 1]");
      }
      HandKeypoints2d kp{};
      GPOS_RETURN_IF_ERROR(Keypoints2d(ann, "keypoints", where, kp, o.keypoint_weight));
      o.keypoints = kp;
      GPOS_ASSIGN_OR_RETURN(const Json* body, Field(ann, "body_id", where));
      int64_t body_id = -1;
      if (!body->is_null()) {
        GPOS_ASSIGN_OR_RETURN(body_id, internal::AsInt(*body, "body_id", where));
      }
      if (body_id >= 0) links.push_back({im->second, out[im->second].sample.objects.size(), body_id, where});
    }
    std::vector<DetObject>& objects = out[im->second].sample.objects;
    if (!object_of.emplace(std::make_pair(im->second, o.annotation_id), objects.size()).second)
      return InvalidArgumentError(where + ": duplicate annotation id");
    objects.push_back(std::move(o));
  }
  for (const PendingLink& l : links) {
    auto it = object_of.find({l.image, l.body_id});
    std::vector<DetObject>& objects = out[l.image].sample.objects;
    if (it == object_of.end() || objects[it->second].category != kBody)
      return InvalidArgumentError(l.where + ": body_id " + std::to_string(l.body_id) +
                                  " is not a body annotation of the same image");
    objects[l.object].body_index = static_cast<int>(it->second);
  }
  return out;
}

StatusOr<std::vector<DetectionSample>> LoadTwinDetect(const std::string& dir) {
  GPOS_ASSIGN_OR_RETURN(std::vector<TwinDetectImage> images, ReadTwinDetect(dir));
  std::vector<DetectionSample> out;
  out.reserve(images.size());
  for (TwinDetectImage& t : images) out.push_back(std::move(t.sample));
  return out;
}

// ----------------------------------------------------------------------------------------- hands

StatusOr<std::vector<TwinHandCrop>> ReadTwinHands(const std::string& dir) {
  GPOS_RETURN_IF_ERROR(CheckDir(dir, "hands"));
  // dataset.json (optional) gives the crop size.
  int crop_size_px = 0;
  const std::string meta_path = (fs::path(dir) / "dataset.json").string();
  std::error_code ec;
  if (fs::exists(meta_path, ec)) {
    GPOS_ASSIGN_OR_RETURN(Json meta, ReadJsonFile(meta_path));
    GPOS_RETURN_IF_ERROR(OptInt(meta, "crop_size_px", meta_path, crop_size_px));
  }
  const std::string path = (fs::path(dir) / "labels.jsonl").string();
  std::vector<TwinHandCrop> out;
  Status s = internal::ForEachJsonLine(path, [&](int line, const std::string& where, const Json& j) -> Status {
    TwinHandCrop c;
    c.line = line;
    HandSample& h = c.sample;
    GPOS_ASSIGN_OR_RETURN(std::string crop, internal::StringField(j, "crop", where));
    h.image_path = Abs(dir, crop);
    h.sample_id = crop;
    h.image_width_px = h.image_height_px = crop_size_px;
    std::string mask;
    GPOS_RETURN_IF_ERROR(OptString(j, "mask", where, mask));
    if (!mask.empty()) h.mask_path = Abs(dir, mask);
    GPOS_RETURN_IF_ERROR(OptInt(j, "frame", where, c.frame));
    GPOS_ASSIGN_OR_RETURN(h.gesture, internal::StringField(j, "gesture", where));
    GPOS_ASSIGN_OR_RETURN(int64_t cls, internal::IntField(j, "hagrid_class", where));
    GPOS_RETURN_IF_ERROR(CheckHagridClass(h.gesture, cls, where));
    h.gesture_class = static_cast<int>(cls);
    GPOS_ASSIGN_OR_RETURN(bool ok, internal::BoolField(j, "is_ok", where));
    h.is_ok = ok;
    GPOS_RETURN_IF_ERROR(OptString(j, "role", where, c.role));
    GPOS_ASSIGN_OR_RETURN(h.side, SideField(j, where));
    GPOS_ASSIGN_OR_RETURN(h.angle_deg, AngleField(j, where));
    GPOS_ASSIGN_OR_RETURN(const Json* box, Field(j, "box", where));
    GPOS_ASSIGN_OR_RETURN(Box2d source_box, BoxFromJson(*box, where + ": \"box\""));
    h.source_box = source_box;
    GPOS_ASSIGN_OR_RETURN(const Json* affine, Field(j, "affine", where));
    GPOS_ASSIGN_OR_RETURN(std::vector<double> a, internal::AsMatrix(*affine, 2, 3, "affine", where));
    cv::Matx23d A(a[0], a[1], a[2], a[3], a[4], a[5]);
    if (std::abs(A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0)) < 1e-12)
      return InvalidArgumentError(where + ": \"affine\" is singular");
    h.crop_affine = A;
    h.box = TransformBox(A, source_box);
    GPOS_RETURN_IF_ERROR(Keypoints2d(j, "keypoints_crop_px", where, h.keypoints_px, h.keypoint_weight));
    GPOS_ASSIGN_OR_RETURN(const Json* k3, Field(j, "keypoints_cam_m", where));
    GPOS_ASSIGN_OR_RETURN(HandKeypoints3d cam_m, Keypoints3d(*k3, "keypoints_cam_m", where));
    h.keypoints_cam_m = cam_m;
    if (const Json* rel = OptionalField(j, "root_relative_mm")) {
      GPOS_ASSIGN_OR_RETURN(HandKeypoints3d r, Keypoints3d(*rel, "root_relative_mm", where));
      c.root_relative_mm = r;
    }
    GPOS_ASSIGN_OR_RETURN(const Json* cam, Field(j, "camera", where));
    GPOS_ASSIGN_OR_RETURN(PinholeCamera camera, CameraFromJson(*cam, where + ": \"camera\""));
    h.camera = camera;
    GPOS_RETURN_IF_ERROR(OptNumber(j, "tip_gap_mm", where, c.tip_gap_mm));
    GPOS_RETURN_IF_ERROR(OptNumber(j, "visible_fraction", where, c.visible_fraction));
    GPOS_RETURN_IF_ERROR(OptNumber(j, "hand_size_px", where, c.hand_size_px));
    GPOS_RETURN_IF_ERROR(OptString(j, "lighting", where, c.lighting));
    GPOS_RETURN_IF_ERROR(OptString(j, "gloves", where, c.gloves));
    out.push_back(std::move(c));
    return OkStatus();
  });
  GPOS_RETURN_IF_ERROR(s);
  return out;
}

StatusOr<std::vector<HandSample>> LoadTwinHands(const std::string& dir) {
  GPOS_ASSIGN_OR_RETURN(std::vector<TwinHandCrop> crops, ReadTwinHands(dir));
  std::vector<HandSample> out;
  out.reserve(crops.size());
  for (TwinHandCrop& c : crops) out.push_back(std::move(c.sample));
  return out;
}

// ------------------------------------------------------------------------------------- benchmark

StatusOr<BenchmarkSet> ReadTwinBenchmark(const std::string& dir) {
  GPOS_RETURN_IF_ERROR(CheckDir(dir, "benchmark"));
  BenchmarkSet set;
  const std::string cam_path = (fs::path(dir) / "camera.json").string();
  GPOS_ASSIGN_OR_RETURN(Json cam_json, ReadJsonFile(cam_path));
  GPOS_ASSIGN_OR_RETURN(const Json* cam, Field(cam_json, "camera", cam_path));
  GPOS_ASSIGN_OR_RETURN(set.camera, CameraFromJson(*cam, cam_path + ": \"camera\""));
  GPOS_RETURN_IF_ERROR(OptString(cam_json, "depth_unit", cam_path, set.depth_unit));
  if (set.depth_unit != "mm")
    return InvalidArgumentError(cam_path + ": \"depth_unit\" must be \"mm\", got \"" + set.depth_unit + "\"");
  // A fixed extrinsic may be given here; the writer puts a note string instead and one per line.
  std::optional<Isometry3d> fixed_T;
  if (const Json* T = OptionalField(cam_json, "T_scanner_camera"); T != nullptr && T->is_array()) {
    GPOS_ASSIGN_OR_RETURN(Isometry3d iso, TransformFromJsonMm(*T, cam_path + ": \"T_scanner_camera\""));
    fixed_T = iso;
  }

  const std::string path = (fs::path(dir) / "labels.jsonl").string();
  Status s = internal::ForEachJsonLine(path, [&](int line, const std::string& where, const Json& j) -> Status {
    BenchmarkFrame f;
    f.line = line;
    GPOS_ASSIGN_OR_RETURN(std::string image, internal::StringField(j, "image", where));
    f.color_path = Abs(dir, image);
    GPOS_ASSIGN_OR_RETURN(std::string depth, internal::StringField(j, "depth", where));
    f.depth_path = Abs(dir, depth);
    std::string mask;
    GPOS_RETURN_IF_ERROR(OptString(j, "mask", where, mask));
    if (!mask.empty()) f.mask_path = Abs(dir, mask);
    GPOS_ASSIGN_OR_RETURN(std::string label, internal::StringField(j, "label", where));
    if (label != "okay" && label != "non-okay")
      return InvalidArgumentError(where + ": \"label\" must be \"okay\" or \"non-okay\", got \"" + label + "\"");
    f.okay = label == "okay";
    GPOS_RETURN_IF_ERROR(Field(j, "center_px", where).status());
    if (const Json* c = OptionalField(j, "center_px")) {
      GPOS_ASSIGN_OR_RETURN(std::vector<double> p, AsNumbers(*c, "center_px", where, 2));
      f.center_px = Vec2d(p[0], p[1]);
    }
    GPOS_ASSIGN_OR_RETURN(std::optional<Vec3d> c_mm, NullableVec3(j, "center_scanner_mm", where, true));
    if (c_mm) f.center_scanner_m = MmToMetres(*c_mm);
    GPOS_ASSIGN_OR_RETURN(std::optional<Vec3d> s_mm, NullableVec3(j, "surface_scanner_mm", where, false));
    if (s_mm) f.surface_scanner_m = MmToMetres(*s_mm);
    if (const Json* T = OptionalField(j, "T_scanner_camera")) {
      GPOS_ASSIGN_OR_RETURN(f.T_scanner_from_camera, TransformFromJsonMm(*T, where + ": \"T_scanner_camera\""));
    } else if (fixed_T) {
      f.T_scanner_from_camera = *fixed_T;
    } else {
      return InvalidArgumentError(where + ": missing key \"T_scanner_camera\" (and camera.json has no fixed one)");
    }
    GPOS_RETURN_IF_ERROR(OptString(j, "lighting", where, f.lighting));
    GPOS_RETURN_IF_ERROR(OptString(j, "gloves", where, f.gloves));
    GPOS_RETURN_IF_ERROR(OptString(j, "coil", where, f.coil));
    GPOS_RETURN_IF_ERROR(OptNumber(j, "camera_height_m", where, f.camera_height_m));
    GPOS_ASSIGN_OR_RETURN(f.table, OptTable(j, where));
    GPOS_RETURN_IF_ERROR(OptInt(j, "n_hands", where, f.n_hands));
    set.frames.push_back(std::move(f));
    return OkStatus();
  });
  GPOS_RETURN_IF_ERROR(s);
  return set;
}

}  // namespace gpos::data
