// gpos/sim/dataset.cc: writing detect / hands / benchmark datasets from the twin.
#include "gpos/sim/dataset.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "gpos/core/progress.h"

namespace gpos::sim {
namespace fs = std::filesystem;
namespace {

// PNG settings: DatasetPngParams (measured fastest on twin frames).
Status WritePng(const fs::path& p, const cv::Mat& m, PngKind kind) {
  const std::vector<int> params = DatasetPngParams(kind);
  try {
    if (!cv::imwrite(p.string(), m, params)) return DataLossError(p.string() + ": cannot write PNG");
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kDataLoss).WithContext(p.string());
  }
  return OkStatus();
}

std::string Name6(int i) {
  char b[16];
  std::snprintf(b, sizeof(b), "%06d", i);
  return b;
}

Json Kp2dJson(const HandTruth& h) {
  Json kp = Json::array();
  for (int k = 0; k < kNumHandKeypoints; ++k)
    kp.push_back({h.keypoints_px[k].x(), h.keypoints_px[k].y(),
                  h.keypoint_visible[k] ? 2 : (h.keypoint_in_image[k] ? 1 : 0)});
  return kp;
}

// Renders frames [first, first + n) on `threads` threads. `files(i, frame)` runs on the worker that
// rendered frame i (image encoding and writing, which dominate a serial loop otherwise); then
// `sink(i, spec, frame)` runs on the calling thread in index order (indexes, JSON).
using FrameFiles = std::function<Status(int, const SimFrame&)>;
template <typename Sink>
Status RenderFrames(const DatasetOptions& o, int first, int n, const std::function<SceneSpec(int, Rng&)>& make,
                    const FrameFiles& files, Sink&& sink) {
  std::vector<std::optional<std::pair<SceneSpec, SimFrame>>> slots(n);
  std::vector<Status> errors(n);
  std::atomic<int> next{0};
  auto worker = [&] {
    for (int k = next++; k < n; k = next++) {
      int i = first + k;
      Rng rng = Rng(o.seed).Fork(static_cast<uint64_t>(i));
      SceneSpec spec = make(i, rng);
      Rng sensor = rng.Fork(0xC0FFEE);
      SimFrame f = RenderSimFrame(spec, i, Timestamp::FromSeconds(i / 30.0), sensor, 1);
      if (files) errors[k] = files(i, f);
      slots[k] = std::make_pair(std::move(spec), std::move(f));
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < o.threads; ++t) pool.emplace_back(worker);
  worker();
  for (auto& t : pool) t.join();
  for (int k = 0; k < n; ++k) {
    GPOS_RETURN_IF_ERROR(errors[k]);
    GPOS_RETURN_IF_ERROR(sink(first + k, slots[k]->first, slots[k]->second));
  }
  return OkStatus();
}

Status PrepareOut(const DatasetOptions& o, fs::path& partial) {
  fs::path out(o.out);
  if (fs::exists(out) && !o.overwrite)
    return AlreadyExistsError(o.out + ": already exists (use --overwrite to replace it)");
  partial = fs::path(o.out + ".partial");
  std::error_code ec;
  fs::remove_all(partial, ec);
  fs::create_directories(partial, ec);
  if (ec) return UnavailableError(partial.string() + ": cannot create folder (" + ec.message() + ")");
  return OkStatus();
}

Status Commit(const DatasetOptions& o, const fs::path& partial) {
  std::error_code ec;
  fs::remove_all(o.out, ec);
  fs::rename(partial, o.out, ec);
  if (ec) return DataLossError(o.out + ": cannot move the finished dataset into place (" + ec.message() + ")");
  return OkStatus();
}

Json DomainJson(const DatasetOptions& o) {
  return Json{{"lighting", o.domain.lighting}, {"gloves", o.domain.gloves},
              {"camera_height_m", o.domain.camera_height_m},
              {"resolution", std::to_string(o.domain.width_px) + "x" + std::to_string(o.domain.height_px)}};
}

Json FrameCameraJson(const SceneSpec& s) {
  return Json{{"camera", CameraToJson(s.room.camera)}, {"T_scanner_camera", TransformToJsonMm(s.room.T_scanner_from_camera)}};
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace

std::vector<int> DatasetPngParams(PngKind kind) {
  // Only the zlib strategy, no IMWRITE_PNG_COMPRESSION: OpenCV 4.6 then writes with the PNG "sub"
  // filter at zlib level 1 instead of libpng's adaptive choice among all five filters per row,
  // which is what cost most of the time (measured on twin frames, 20 of each, one thread:
  // colour 23.1 -> 12.5 ms, depth 14.7 -> 8.1 ms, masks 4.9 -> 1.7 ms per image; files 9 % larger
  // for colour, 2 % for depth, the same for masks). Pixels are lossless either way.
  const int strategy = kind == PngKind::kDepth ? cv::IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY : cv::IMWRITE_PNG_STRATEGY_RLE;
  return {cv::IMWRITE_PNG_STRATEGY, strategy};
}

StatusOr<DatasetTask> ParseDatasetTask(const std::string& s) {
  if (s == "detect") return DatasetTask::kDetect;
  if (s == "hands") return DatasetTask::kHands;
  if (s == "benchmark") return DatasetTask::kBenchmark;
  return InvalidArgumentError("--task must be detect|hands|benchmark, got \"" + s + "\"");
}

const char* DatasetTaskName(DatasetTask t) {
  switch (t) {
    case DatasetTask::kDetect: return "detect";
    case DatasetTask::kHands: return "hands";
    case DatasetTask::kBenchmark: return "benchmark";
  }
  return "detect";
}

Status DatasetOptions::Validate() const {
  GPOS_RETURN_IF_ERROR(domain.Validate());
  if (count <= 0 || count > 10000000) return InvalidArgumentError("--count must be in [1, 10000000], got " + std::to_string(count));
  if (out.empty()) return InvalidArgumentError("--out is required");
  if (threads < 1 || threads > 64) return InvalidArgumentError("--threads must be in [1, 64]");
  if (crop_size_px < 16 || crop_size_px > 512) return InvalidArgumentError("--crop-size must be in [16, 512]");
  if (!(ok_fraction > 0 && ok_fraction <= 1)) return InvalidArgumentError("--ok-fraction must be in (0, 1]");
  if (!(okay_fraction >= 0 && okay_fraction <= 1)) return InvalidArgumentError("--okay-fraction must be in [0, 1]");
  if (!(held_almost_ok_fraction >= 0 && held_almost_ok_fraction <= 1))
    return InvalidArgumentError("--held-almost-ok-fraction must be in [0, 1], got " + std::to_string(held_almost_ok_fraction));
  if (held_almost_ok_fraction > 0 && task == DatasetTask::kDetect)
    return InvalidArgumentError("--held-almost-ok-fraction is for --task hands or benchmark, not detect");
  if (!(second_ok_fraction >= 0 && second_ok_fraction <= 1))
    return InvalidArgumentError("--second-ok-fraction must be in [0, 1], got " + std::to_string(second_ok_fraction));
  if (second_ok_fraction > 0 && task != DatasetTask::kHands)
    return InvalidArgumentError("--second-ok-fraction is for --task hands only, not " + std::string(DatasetTaskName(task)));
  return OkStatus();
}

SceneIntent DatasetIntent(DatasetTask task, int index, Rng& rng, double okay_fraction, double held_almost_ok_fraction,
                          double second_ok_fraction) {
  SceneIntent in;
  switch (task) {
    case DatasetTask::kDetect:
      in.technician_ok = rng.Bernoulli(0.35);
      in.patient_ok = rng.Bernoulli(0.1);
      in.second_ok = in.technician_ok && rng.Bernoulli(0.05);
      break;
    case DatasetTask::kHands:
      in.technician_ok = rng.Bernoulli(0.6);
      in.patient_ok = rng.Bernoulli(0.15);
      in.technicians = rng.Choice({0.0, 0.4, 0.4, 0.2});
      if (in.technician_ok && in.technicians == 0) in.technicians = 1;
      break;
    case DatasetTask::kBenchmark:
      in.technician_ok = rng.Uniform() < okay_fraction;
      in.patient_ok = !in.technician_ok && rng.Bernoulli(0.15);
      in.technicians = rng.Choice({0.0, 0.6, 0.3, 0.1});
      if (in.technicians == 0) in.technicians = 1;  // a benchmark frame shows at least one technician
      break;
  }
  // Drawn only when asked for, so that the data of earlier seeds stay byte for byte the same.
  if (held_almost_ok_fraction > 0 && in.technician_ok) in.held_almost_ok = rng.Uniform() < held_almost_ok_fraction;
  if (second_ok_fraction > 0 && in.technician_ok && rng.Uniform() < second_ok_fraction) {
    in.second_ok = true;
    if (in.technicians >= 0 && in.technicians < 2) in.technicians = 2;
  }
  (void)index;
  return in;
}

StatusOr<DatasetStats> WriteDataset(const DatasetOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  fs::path dir;
  GPOS_RETURN_IF_ERROR(PrepareOut(o, dir));
  DatasetStats stats;
  const auto start = std::chrono::steady_clock::now();
  std::optional<ProgressBar> bar;
  if (!o.quiet)
    bar.emplace(std::string("simulate ") + DatasetTaskName(o.task), o.count,
                o.task == DatasetTask::kHands ? "crops" : "frames");
  std::vector<double> sizes;
  // The benchmark uses one camera model (intrinsics) for all its rooms, as a product would;
  // each room has its own pose (T_scanner_camera per frame in labels.jsonl).
  std::optional<PinholeCamera> fixed_camera;
  if (o.task == DatasetTask::kBenchmark) {
    Rng r = Rng(o.seed).Fork(0xCA3E7A);
    fixed_camera = PinholeCamera::FromFov(o.domain.width_px, o.domain.height_px, r.Uniform(76, 86));
    fixed_camera->distortion.k1 = -0.04;
    fixed_camera->distortion.k2 = 0.01;
  }
  auto make = [&](int i, Rng& rng) {
    SceneIntent intent = DatasetIntent(o.task, i, rng, o.okay_fraction, o.held_almost_ok_fraction, o.second_ok_fraction);
    SceneSpec s = SampleScene(o.domain, intent, rng);
    if (fixed_camera) s.room.camera = *fixed_camera;
    return s;
  };
  // Frames rendered between two ordered hand-offs: large enough that uneven frame times even out.
  const int chunk = std::max(8, 16 * o.threads);

  if (o.task == DatasetTask::kDetect || o.task == DatasetTask::kBenchmark) {
    bool detect = o.task == DatasetTask::kDetect;
    for (const char* sub : {detect ? "images" : "color", "depth", "masks"}) fs::create_directories(dir / sub);
    Json images = Json::array(), annotations = Json::array();
    std::ofstream labels;
    if (!detect) labels.open(dir / "labels.jsonl");
    int ann_id = 1;
    for (int first = 0; first < o.count; first += chunk) {
      int n = std::min(chunk, o.count - first);
      FrameFiles files = [&](int i, const SimFrame& f) -> Status {
        const std::string name = Name6(i) + ".png";
        GPOS_RETURN_IF_ERROR(WritePng(dir / (detect ? "images" : "color") / name, f.frame.color, PngKind::kColor));
        GPOS_RETURN_IF_ERROR(WritePng(dir / "depth" / name, f.frame.depth, PngKind::kDepth));
        return WritePng(dir / "masks" / name, f.instance, PngKind::kMask);
      };
      GPOS_RETURN_IF_ERROR(RenderFrames(o, first, n, make, files, [&](int i, const SceneSpec& spec, const SimFrame& f) -> Status {
        std::string name = Name6(i) + ".png";
        std::string img = std::string(detect ? "images/" : "color/") + name;
        const FrameTruth& t = f.truth;
        for (const HandTruth& h : t.hands) sizes.push_back(h.hand_size_px);
        stats.hands += static_cast<int>(t.hands.size());
        if (detect) {
          images.push_back({{"id", i + 1}, {"file_name", img}, {"width", f.frame.color.cols},
                            {"height", f.frame.color.rows}, {"depth_file", "depth/" + name},
                            {"mask_file", "masks/" + name}, {"lighting", t.lighting}, {"gloves", t.gloves},
                            {"coil", t.coil}, {"camera_height_m", t.camera_height_m},
                            {"table", {{"position_mm", t.table.position_mm}, {"height_mm", t.table.height_mm}}},
                            {"camera", FrameCameraJson(spec)}});
          std::vector<int> body_ids;
          for (const BodyTruth& b : t.bodies) {
            body_ids.push_back(ann_id);
            annotations.push_back({{"id", ann_id++}, {"image_id", i + 1}, {"category_id", 2},
                                   {"bbox", {b.box.x0, b.box.y0, b.box.width(), b.box.height()}},
                                   {"area", b.box.area()}, {"iscrowd", 0}, {"role", RoleName(b.role)},
                                   {"is_patient", b.role == Role::kPatient}, {"rule_patient", b.rule_patient},
                                   {"instance_id", b.instance}});
          }
          annotations.push_back({{"id", ann_id++}, {"image_id", i + 1}, {"category_id", 3},
                                 {"bbox", {t.bed_box.x0, t.bed_box.y0, t.bed_box.width(), t.bed_box.height()}},
                                 {"area", t.bed_box.area()}, {"iscrowd", 0}, {"instance_id", 1}});
          for (const HandTruth& h : t.hands) {
            annotations.push_back({{"id", ann_id++}, {"image_id", i + 1}, {"category_id", 1},
                                   {"bbox", {h.box.x0, h.box.y0, h.box.width(), h.box.height()}},
                                   {"area", h.box.area()}, {"iscrowd", 0}, {"angle_deg", h.angle_deg},
                                   {"assoc_px", {h.assoc_px.x(), h.assoc_px.y()}},
                                   {"body_id", body_ids[h.body]}, {"role", RoleName(h.role)},
                                   {"is_patient", h.role == Role::kPatient},
                                   {"side", h.side == 0 ? "left" : "right"}, {"gesture", GestureName(h.gesture)},
                                   {"is_ok", h.is_ok}, {"keypoints", Kp2dJson(h)},
                                   {"num_keypoints", static_cast<int>(h.visible_fraction * 21 + 0.5)},
                                   {"visible_fraction", h.visible_fraction}, {"instance_id", h.instance}});
          }
          stats.ok_items += t.okay;
        } else {
          Json line = {{"image", img}, {"depth", "depth/" + name}, {"mask", "masks/" + name},
                       {"label", t.okay ? "okay" : "non-okay"},
                       {"center_px", t.center_px ? Json{t.center_px->x(), t.center_px->y()} : Json(nullptr)},
                       {"center_scanner_mm", t.center_scanner_mm ? Json{t.center_scanner_mm->x(), t.center_scanner_mm->y(), t.center_scanner_mm->z()} : Json(nullptr)},
                       {"surface_scanner_mm", t.surface_scanner_mm ? Json{t.surface_scanner_mm->x(), t.surface_scanner_mm->y(), t.surface_scanner_mm->z()} : Json(nullptr)},
                       {"T_scanner_camera", TransformToJsonMm(spec.room.T_scanner_from_camera)},
                       {"lighting", t.lighting}, {"gloves", t.gloves}, {"coil", t.coil},
                       {"camera_height_m", t.camera_height_m},
                       {"table", {{"position_mm", t.table.position_mm}, {"height_mm", t.table.height_mm}}},
                       {"n_hands", t.hands.size()}, {"truth", t.ToJson()}};
          labels << line.dump() << "\n";
          stats.ok_items += t.okay;
        }
        stats.frames++;
        stats.items++;
        if (bar) bar->Tick();
        return OkStatus();
      }));
    }
    if (detect) {
      Json coco = {{"info", {{"description", "gpos digital twin detection set"}, {"version", "1"},
                             {"seed", o.seed}, {"domain", DomainJson(o)}}},
                   {"categories", {{{"id", 1}, {"name", "hand"}}, {{"id", 2}, {"name", "body"}}, {{"id", 3}, {"name", "bed"}}}},
                   {"keypoint_names", HandKeypointNames()},
                   {"images", images},
                   {"annotations", annotations}};
      GPOS_RETURN_IF_ERROR(WriteJsonFile((dir / "annotations.json").string(), coco, -1));
    } else {
      labels.close();
      if (!labels) return DataLossError((dir / "labels.jsonl").string() + ": write failed");
      GPOS_RETURN_IF_ERROR(WriteJsonFile((dir / "camera.json").string(),
                                         Json{{"camera", CameraToJson(*fixed_camera)},
                                              {"T_scanner_camera", "per frame in labels.jsonl"},
                                              {"depth_unit", "mm"}}));
    }
  } else {
    // hands: crops until `count` are written, OK share capped at ok_fraction.
    fs::create_directories(dir / "crops");
    fs::create_directories(dir / "masks");
    std::ofstream labels(dir / "labels.jsonl");
    int written = 0, ok_written = 0;
    for (int first = 0; written < o.count; first += chunk) {
      GPOS_RETURN_IF_ERROR(RenderFrames(o, first, chunk, make, nullptr, [&](int i, const SceneSpec& spec, const SimFrame& f) -> Status {
        stats.frames++;
        for (size_t hi = 0; hi < f.truth.hands.size() && written < o.count; ++hi) {
          const HandTruth& h = f.truth.hands[hi];
          if (h.visible_fraction < 0.3 || h.mask_pixels < 30) continue;
          if (h.is_ok && ok_written + 1 > o.ok_fraction * (written + 1) + 1e-9) continue;
          cv::Matx23d A = AlignedCropAffine(h.box, h.angle_deg, o.crop_size_px, o.crop_scale);
          cv::Mat crop, mask;
          WarpAffineCorner(f.frame.color, crop, A, cv::Size(o.crop_size_px, o.crop_size_px), cv::INTER_LINEAR);
          cv::Mat inst = (f.instance == h.instance);
          WarpAffineCorner(inst, mask, A, cv::Size(o.crop_size_px, o.crop_size_px), cv::INTER_NEAREST);
          std::string name = Name6(written) + ".png";
          GPOS_RETURN_IF_ERROR(WritePng(dir / "crops" / name, crop, PngKind::kColor));
          GPOS_RETURN_IF_ERROR(WritePng(dir / "masks" / name, mask, PngKind::kMask));
          Json kp = Json::array(), k3 = Json::array(), rel = Json::array();
          for (int k = 0; k < kNumHandKeypoints; ++k) {
            const Vec2d& p = h.keypoints_px[k];
            double x = A(0, 0) * p.x() + A(0, 1) * p.y() + A(0, 2);
            double y = A(1, 0) * p.x() + A(1, 1) * p.y() + A(1, 2);
            int v = h.keypoint_visible[k] ? 2 : (h.keypoint_in_image[k] ? 1 : 0);
            kp.push_back({x, y, v});
            const Vec3d& c = h.keypoints_cam_m[k];
            k3.push_back({c.x(), c.y(), c.z()});
            Vec3d r = (c - h.keypoints_cam_m[kWrist]) * 1000.0;
            rel.push_back({r.x(), r.y(), r.z()});
          }
          int hagrid = IsHagridGesture(h.gesture) ? static_cast<int>(h.gesture) : -1;
          Json line = {{"crop", "crops/" + name}, {"mask", "masks/" + name}, {"frame", i},
                       {"gesture", GestureName(h.gesture)}, {"hagrid_class", hagrid}, {"is_ok", h.is_ok},
                       {"role", RoleName(h.role)}, {"side", h.side == 0 ? "left" : "right"},
                       {"angle_deg", h.angle_deg}, {"box", BoxToJson(h.box)},
                       {"affine", {{A(0, 0), A(0, 1), A(0, 2)}, {A(1, 0), A(1, 1), A(1, 2)}}},
                       {"keypoints_crop_px", kp}, {"keypoints_cam_m", k3}, {"root_relative_mm", rel},
                       {"cam_translation_m", {h.keypoints_cam_m[kWrist].x(), h.keypoints_cam_m[kWrist].y(), h.keypoints_cam_m[kWrist].z()}},
                       {"camera", CameraToJson(spec.room.camera)},
                       {"tip_gap_mm", h.tip_gap_mm}, {"visible_fraction", h.visible_fraction},
                       {"hand_size_px", h.hand_size_px}, {"lighting", f.truth.lighting}, {"gloves", f.truth.gloves}};
          labels << line.dump() << "\n";
          sizes.push_back(h.hand_size_px);
          ++written;
          ok_written += h.is_ok;
          stats.hands++;
          if (bar) bar->Tick();
        }
        return OkStatus();
      }));
    }
    labels.close();
    if (!labels) return DataLossError((dir / "labels.jsonl").string() + ": write failed");
    stats.items = written;
    stats.ok_items = ok_written;
  }
  if (bar) bar->Done();
  stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  stats.hand_size_px_median = Median(sizes);
  Json meta = {{"format", "gpos-sim-dataset"}, {"version", 1}, {"task", DatasetTaskName(o.task)},
               {"seed", o.seed}, {"count", o.count}, {"domain", DomainJson(o)},
               {"frames", stats.frames}, {"items", stats.items}, {"hands", stats.hands},
               {"ok_items", stats.ok_items}, {"hand_size_px_median", stats.hand_size_px_median},
               {"crop_size_px", o.crop_size_px}, {"crop_scale", o.crop_scale}, {"ok_fraction", o.ok_fraction},
               {"okay_fraction", o.okay_fraction}, {"generator", "gpos simulate dataset"}};
  if (o.held_almost_ok_fraction > 0) meta["held_almost_ok_fraction"] = o.held_almost_ok_fraction;
  if (o.second_ok_fraction > 0) meta["second_ok_fraction"] = o.second_ok_fraction;
  GPOS_RETURN_IF_ERROR(WriteJsonFile((dir / "dataset.json").string(), meta));
  GPOS_RETURN_IF_ERROR(Commit(o, dir));
  return stats;
}

}  // namespace gpos::sim
