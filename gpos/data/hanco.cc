// gpos/data/hanco.cc: HanCo reader (see the header for layout and mapping).
#include "gpos/data/hanco.h"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <set>

#include "gpos/core/json.h"
#include "gpos/data/json_fields.h"

namespace gpos::data {
namespace {
namespace fs = std::filesystem;

std::string Pad(int value, int width) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%0*d", width, value);
  return buf;
}

// Parses "0001" / "00000007" (exactly `digits` digits) into an int; -1 otherwise.
int ParseDigits(const std::string& s, size_t digits) {
  if (s.size() != digits) return -1;
  for (char c : s)
    if (!std::isdigit(static_cast<unsigned char>(c))) return -1;
  return std::stoi(s);
}

StatusOr<std::vector<Json>> CameraList(const Json& calib, const char* key, const std::string& path) {
  GPOS_ASSIGN_OR_RETURN(const Json* list, internal::Field(calib, key, path));
  if (!list->is_array())
    return InvalidArgumentError(path + ": \"" + key + "\" must be an array, got " + internal::TypeName(*list));
  return std::vector<Json>(list->begin(), list->end());
}

// meta.json is_train, read once.
struct HancoMeta {
  std::vector<std::vector<bool>> is_train;  // [sequence][frame]
};

StatusOr<HancoMeta> ReadMeta(const std::string& path) {
  GPOS_ASSIGN_OR_RETURN(Json j, ReadJsonFile(path));
  GPOS_ASSIGN_OR_RETURN(const Json* is_train, internal::Field(j, "is_train", path));
  if (!is_train->is_array())
    return InvalidArgumentError(path + ": \"is_train\" must be an array, got " + internal::TypeName(*is_train));
  HancoMeta meta;
  for (size_t s = 0; s < is_train->size(); ++s) {
    const Json& seq = (*is_train)[s];
    std::string what = "is_train[" + std::to_string(s) + "]";
    if (!seq.is_array())
      return InvalidArgumentError(path + ": \"" + what + "\" must be an array, got " + internal::TypeName(seq));
    std::vector<bool> frames;
    frames.reserve(seq.size());
    for (size_t f = 0; f < seq.size(); ++f) {
      GPOS_ASSIGN_OR_RETURN(bool b, internal::AsBool(seq[f], what + "[" + std::to_string(f) + "]", path));
      frames.push_back(b);
    }
    meta.is_train.push_back(std::move(frames));
  }
  return meta;
}
}  // namespace

Status HancoOptions::Validate() const {
  if (root.empty()) return InvalidArgumentError("HanCo: root folder is not set");
  if (cameras.empty()) return InvalidArgumentError("HanCo: no cameras selected");
  for (int c : cameras)
    if (c < 0 || c >= kHancoCameras)
      return InvalidArgumentError("HanCo: camera " + std::to_string(c) + " out of range, expected 0..7");
  for (int s : sequences)
    if (s < 0 || s > 9999)
      return InvalidArgumentError("HanCo: sequence " + std::to_string(s) + " out of range, expected 0..9999");
  if (rgb_variant.empty() || rgb_variant.find('/') != std::string::npos)
    return InvalidArgumentError("HanCo: rgb_variant must be a folder name like \"rgb\" or \"rgb_merged\", got \"" +
                                rgb_variant + "\"");
  return OkStatus();
}

HancoView ProjectHanco(const HandKeypoints3d& xyz_world_m, const Eigen::Matrix3d& K, const Eigen::Matrix4d& M) {
  HancoView v;
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  const Vec3d t = M.topRightCorner<3, 1>();
  for (int i = 0; i < kNumHandKeypoints; ++i) {
    Vec3d xc = R * xyz_world_m[i] + t;
    v.keypoints_cam_m[i] = xc;
    v.in_front[i] = xc.z() > 0;
    if (v.in_front[i]) {
      Vec3d uvw = K * (xc / xc.z());
      v.keypoints_px[i] = Vec2d(uvw.x(), uvw.y());
    } else {
      v.keypoints_px[i] = Vec2d::Zero();
    }
  }
  return v;
}

std::string HancoPath(const std::string& root, const std::string& folder, int sequence, int camera, int frame) {
  fs::path p = fs::path(root) / folder / Pad(sequence, 4);
  if (camera >= 0) return (p / ("cam" + std::to_string(camera)) / (Pad(frame, 8) + ".jpg")).string();
  return (p / (Pad(frame, 8) + ".json")).string();
}

StatusOr<HancoFrame> ReadHancoFrame(const std::string& root, int sequence, int frame) {
  HancoFrame f;
  f.sequence = sequence;
  f.frame = frame;
  const std::string xyz_path = HancoPath(root, "xyz", sequence, -1, frame);
  GPOS_ASSIGN_OR_RETURN(Json xyz, ReadJsonFile(xyz_path));
  GPOS_ASSIGN_OR_RETURN(std::vector<double> pts, internal::AsMatrix(xyz, kNumHandKeypoints, 3, "xyz", xyz_path));
  for (int i = 0; i < kNumHandKeypoints; ++i) f.xyz_world_m[i] = Vec3d(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);

  const std::string calib_path = HancoPath(root, "calib", sequence, -1, frame);
  GPOS_ASSIGN_OR_RETURN(Json calib, ReadJsonFile(calib_path));
  GPOS_ASSIGN_OR_RETURN(std::vector<Json> ks, CameraList(calib, "K", calib_path));
  GPOS_ASSIGN_OR_RETURN(std::vector<Json> ms, CameraList(calib, "M", calib_path));
  if (ks.size() != ms.size())
    return InvalidArgumentError(calib_path + ": \"K\" has " + std::to_string(ks.size()) + " cameras but \"M\" has " +
                                std::to_string(ms.size()));
  for (size_t c = 0; c < ks.size(); ++c) {
    GPOS_ASSIGN_OR_RETURN(std::vector<double> k, internal::AsMatrix(ks[c], 3, 3, "K[" + std::to_string(c) + "]", calib_path));
    GPOS_ASSIGN_OR_RETURN(std::vector<double> m, internal::AsMatrix(ms[c], 4, 4, "M[" + std::to_string(c) + "]", calib_path));
    f.K.push_back(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(k.data()));
    f.M.push_back(Eigen::Map<const Eigen::Matrix<double, 4, 4, Eigen::RowMajor>>(m.data()));
  }
  return f;
}

StatusOr<std::vector<int>> ListHancoFrames(const std::string& root, int sequence) {
  fs::path dir = fs::path(root) / "xyz" / Pad(sequence, 4);
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError(dir.string() + ": no such folder (HanCo sequence)");
  std::vector<int> frames;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (e.path().extension() != ".json") continue;
    int fid = ParseDigits(e.path().stem().string(), 8);
    if (fid >= 0) frames.push_back(fid);
  }
  if (ec) return UnavailableError(dir.string() + ": cannot list (" + ec.message() + ")");
  std::sort(frames.begin(), frames.end());
  return frames;
}

StatusOr<std::vector<int>> ListHancoSequences(const std::string& root) {
  fs::path dir = fs::path(root) / "xyz";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return NotFoundError(dir.string() + ": no such folder (HanCo xyz/)");
  std::vector<int> seqs;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (!e.is_directory()) continue;
    int sid = ParseDigits(e.path().filename().string(), 4);
    if (sid >= 0) seqs.push_back(sid);
  }
  if (ec) return UnavailableError(dir.string() + ": cannot list (" + ec.message() + ")");
  std::sort(seqs.begin(), seqs.end());
  return seqs;
}

StatusOr<std::vector<HandSample>> LoadHanco(const HancoOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  const std::string& root = options.root;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) return NotFoundError(root + ": no such folder (HanCo root)");

  std::vector<int> sequences = options.sequences;
  if (sequences.empty()) {
    GPOS_ASSIGN_OR_RETURN(sequences, ListHancoSequences(root));
  }
  const bool use_meta = options.rgb_variant != "rgb" && options.non_train_frames_use_rgb;
  HancoMeta meta;
  const std::string meta_path = (fs::path(root) / "meta.json").string();
  if (use_meta) {
    if (!fs::exists(meta_path, ec))
      return NotFoundError(meta_path + ": needed to send non-green-screen frames to rgb/ with rgb_variant \"" +
                           options.rgb_variant + "\" (or set non_train_frames_use_rgb = false)");
    GPOS_ASSIGN_OR_RETURN(meta, ReadMeta(meta_path));
  }
  const bool masks = options.with_masks && fs::is_directory(fs::path(root) / "mask_hand", ec);
  const int max_camera = *std::max_element(options.cameras.begin(), options.cameras.end());

  std::vector<HandSample> out;
  for (int sid : sequences) {
    GPOS_ASSIGN_OR_RETURN(std::vector<int> frames, ListHancoFrames(root, sid));
    for (int fid : frames) {
      GPOS_ASSIGN_OR_RETURN(HancoFrame f, ReadHancoFrame(root, sid, fid));
      if (static_cast<int>(f.K.size()) <= max_camera)
        return InvalidArgumentError(HancoPath(root, "calib", sid, -1, fid) + ": \"K\" has " +
                                    std::to_string(f.K.size()) + " cameras, camera " + std::to_string(max_camera) +
                                    " requested");
      std::string folder = options.rgb_variant;
      if (use_meta) {
        if (sid >= static_cast<int>(meta.is_train.size()) || fid >= static_cast<int>(meta.is_train[sid].size()))
          return InvalidArgumentError(meta_path + ": \"is_train\" has no entry for sequence " + std::to_string(sid) +
                                      " frame " + std::to_string(fid));
        if (!meta.is_train[sid][fid]) folder = "rgb";
      }
      for (int cid : options.cameras) {
        HancoView v = ProjectHanco(f.xyz_world_m, f.K[cid], f.M[cid]);
        HandSample h;
        h.sample_id = Pad(sid, 4) + "/cam" + std::to_string(cid) + "/" + Pad(fid, 8);
        h.image_path = HancoPath(root, folder, sid, cid, fid);
        h.image_width_px = kHancoImageSizePx;
        h.image_height_px = kHancoImageSizePx;
        h.keypoints_px = v.keypoints_px;
        h.keypoints_cam_m = v.keypoints_cam_m;
        std::vector<Vec2d> pts;
        for (int i = 0; i < kNumHandKeypoints; ++i) {
          h.keypoint_weight[i] = v.in_front[i] ? 1.0 : 0.0;
          if (v.in_front[i]) pts.push_back(v.keypoints_px[i]);
        }
        h.box = BoundingBox(pts);
        PinholeCamera cam;
        cam.width_px = kHancoImageSizePx;
        cam.height_px = kHancoImageSizePx;
        cam.fx = f.K[cid](0, 0);
        cam.fy = f.K[cid](1, 1);
        cam.cx = f.K[cid](0, 2);
        cam.cy = f.K[cid](1, 2);
        Status valid = cam.Validate();
        if (!valid.ok()) return valid.WithContext(HancoPath(root, "calib", sid, -1, fid) + ": K[" + std::to_string(cid) + "]");
        h.camera = cam;
        h.angle_deg = AngleFromKeypoints(h.keypoints_px, h.keypoint_weight);
        h.side = "right";
        if (masks) h.mask_path = HancoPath(root, "mask_hand", sid, cid, fid);
        out.push_back(std::move(h));
      }
    }
  }
  return out;
}

}  // namespace gpos::data
