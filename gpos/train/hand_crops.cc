// gpos/train/hand_crops.cc: aligned hand crops and their targets (see the header).
#include "gpos/train/hand_crops.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <thread>

#include "gpos/core/frame.h"
#include "gpos/core/progress.h"
#include "gpos/data/hagrid.h"
#include "gpos/data/hanco.h"
#include "gpos/data/twin.h"

namespace gpos::train {

namespace {

double AffineScale(const cv::Matx23d& A) {
  return std::sqrt(std::abs(A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0)));
}

Vec2d Apply(const cv::Matx23d& A, const Vec2d& p) {
  return {A(0, 0) * p.x() + A(0, 1) * p.y() + A(0, 2), A(1, 0) * p.x() + A(1, 1) * p.y() + A(1, 2)};
}

// B o A: first A, then B.
cv::Matx23d Compose(const cv::Matx23d& B, const cv::Matx23d& A) {
  cv::Matx33d a(A(0, 0), A(0, 1), A(0, 2), A(1, 0), A(1, 1), A(1, 2), 0, 0, 1);
  cv::Matx33d b(B(0, 0), B(0, 1), B(0, 2), B(1, 0), B(1, 1), B(1, 2), 0, 0, 1);
  cv::Matx33d c = b * a;
  return cv::Matx23d(c(0, 0), c(0, 1), c(0, 2), c(1, 0), c(1, 1), c(1, 2));
}

}  // namespace

Vec2d CropToFrame(const cv::Matx23d& A, const Vec2d& p) {
  cv::Matx23d inv;
  cv::invertAffineTransform(A, inv);
  return Apply(inv, p);
}

StatusOr<std::vector<data::HandSample>> LoadHandSamples(const std::string& spec) {
  const std::string hanco = "hanco:", hagrid = "hagrid:";
  if (spec.rfind(hanco, 0) == 0) {
    data::HancoOptions o;
    o.root = spec.substr(hanco.size());
    GPOS_RETURN_IF_ERROR(o.Validate().WithContext(spec));
    return data::LoadHanco(o);
  }
  if (spec.rfind(hagrid, 0) == 0) {
    const std::string rest = spec.substr(hagrid.size());
    const size_t at = rest.rfind('@');
    if (at == std::string::npos)
      return InvalidArgumentError(spec + ": expected hagrid:ANNOTATIONS_DIR@IMAGES_DIR");
    data::HagridOptions o;
    o.annotations_dir = rest.substr(0, at);
    o.images_dir = rest.substr(at + 1);
    GPOS_ASSIGN_OR_RETURN(std::vector<data::HagridRecord> recs, data::ReadHagrid(o));
    return data::HagridToHands(recs);
  }
  return data::LoadTwinHands(spec);
}

StatusOr<HandTrainItem> PrepareHandItem(const data::HandSample& s, int size) {
  if (size < 16) return InvalidArgumentError("hand crop size must be >= 16, got " + std::to_string(size));
  const std::string what = "hand sample " + s.sample_id + " (" + s.image_path + ")";
  cv::Mat img = cv::imread(s.image_path, cv::IMREAD_COLOR);
  if (img.empty()) return NotFoundError(what + ": cannot read the image");
  HandTrainItem it;
  it.id = s.sample_id;
  cv::Mat mask;
  if (!s.mask_path.empty()) {
    mask = cv::imread(s.mask_path, cv::IMREAD_GRAYSCALE);
    if (mask.empty()) return NotFoundError(what + ": cannot read the mask " + s.mask_path);
    if (mask.size() != img.size())
      return InvalidArgumentError(what + ": mask " + s.mask_path + " is " + std::to_string(mask.cols) + "x" +
                                  std::to_string(mask.rows) + ", image " + std::to_string(img.cols) + "x" +
                                  std::to_string(img.rows));
  }
  cv::Matx23d A;  // image px -> crop px
  if (s.crop_affine) {
    if (img.cols != img.rows)
      return InvalidArgumentError(what + ": a crop must be square, got " + std::to_string(img.cols) + "x" +
                                  std::to_string(img.rows));
    const double k = static_cast<double>(size) / img.cols;
    A = cv::Matx23d(k, 0, 0, 0, k, 0);
    it.frame_to_crop = Compose(A, *s.crop_affine);
    if (img.cols != size)
      cv::resize(img, it.image, cv::Size(size, size), 0, 0, k < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
    else
      it.image = img;
    if (!mask.empty()) cv::resize(mask, it.mask, cv::Size(size, size), 0, 0, cv::INTER_NEAREST);
  } else {
    if (!(s.box.width() > 0 && s.box.height() > 0)) return InvalidArgumentError(what + ": the hand box is empty");
    A = AlignedCropAffine(s.box, s.angle_deg.value_or(0.0), size, kHandCropScale);
    it.frame_to_crop = A;
    WarpAffineCorner(img, it.image, A, cv::Size(size, size), cv::INTER_LINEAR);
    if (!mask.empty()) WarpAffineCorner(mask, it.mask, A, cv::Size(size, size), cv::INTER_NEAREST);
  }
  if (!it.mask.empty()) it.mask = it.mask > 0;
  for (int k = 0; k < kNumHandKeypoints; ++k) {
    it.keypoints[k] = Apply(A, s.keypoints_px[k]);
    it.weight[k] = s.keypoint_weight[k];
  }
  it.box = data::TransformBox(A, s.box);
  if (!s.crop_affine) {
    it.frame_box = s.box;
  } else if (s.source_box) {
    it.frame_box = *s.source_box;
  } else {
    cv::Matx23d inv;
    cv::invertAffineTransform(*s.crop_affine, inv);
    it.frame_box = data::TransformBox(inv, s.box);
  }
  if (s.keypoints_cam_m) {
    const HandKeypoints3d& X = *s.keypoints_cam_m;
    HandKeypoints3d rel;
    for (int k = 0; k < kNumHandKeypoints; ++k) rel[k] = CameraToAligned(it.frame_to_crop, (X[k] - X[0]) * 1000.0);
    it.rel_mm = rel;
    if (s.camera && s.camera->fx > 0 && X[0].z() > 0) {
      const Vec2d& w = it.keypoints[kWrist];
      it.cam_t = Vec3d(w.x() / size - 0.5, w.y() / size - 0.5,
                       std::log(X[0].z() * 1000.0 / (s.camera->fx * AffineScale(it.frame_to_crop))));
    }
  }
  it.ok = s.is_ok ? (*s.is_ok ? 1 : 0) : -1;
  it.hagrid_class = s.gesture_class;
  it.gesture = s.gesture;
  return it;
}

StatusOr<std::vector<HandTrainItem>> PrepareHandItems(const std::vector<data::HandSample>& samples, int size,
                                                      int threads, const std::string& what, bool quiet) {
  std::vector<HandTrainItem> items(samples.size());
  const int nt = std::max(1, threads);
  std::vector<Status> errors(nt);
  std::unique_ptr<ProgressBar> bar;
  if (!quiet) bar = std::make_unique<ProgressBar>("load " + what, static_cast<int64_t>(samples.size()), "crop");
  std::vector<std::thread> pool;
  for (int t = 0; t < nt; ++t)
    pool.emplace_back([&, t] {
      for (size_t i = t; i < samples.size(); i += nt) {
        auto r = PrepareHandItem(samples[i], size);
        if (!r.ok()) {
          errors[t] = r.status();
          return;
        }
        items[i] = std::move(*r);
        if (bar) bar->Tick();
      }
    });
  for (auto& th : pool) th.join();
  if (bar) bar->Done();
  for (const Status& e : errors) GPOS_RETURN_IF_ERROR(e.WithContext(what));
  return items;
}

void ApplyCropAffine(const cv::Matx23d& B, HandTrainItem& it) {
  for (auto& p : it.keypoints) p = Apply(B, p);
  it.box = data::TransformBox(B, it.box);
  it.frame_to_crop = Compose(B, it.frame_to_crop);
  if (it.rel_mm)
    for (auto& v : *it.rel_mm) {
      const Eigen::Vector2d xy = CropRotation(B) * v.head<2>();
      v.head<2>() = xy;
    }
  if (it.cam_t) {
    const double S = it.image.cols;
    const Vec2d w = it.keypoints[kWrist];
    (*it.cam_t)(0) = w.x() / S - 0.5;
    (*it.cam_t)(1) = w.y() / S - 0.5;
    (*it.cam_t)(2) -= std::log(std::max(1e-12, AffineScale(B)));
  }
}

StatusOr<HandTrainItem> AugmentHandItem(const HandTrainItem& src, const HandAugmentOptions& aug, std::mt19937_64& rng) {
  HandTrainItem it = src;
  it.image = src.image.clone();
  it.mask = src.mask.empty() ? cv::Mat() : src.mask.clone();
  HandCrop c;
  c.image = it.image;
  c.keypoints_px = it.keypoints;
  c.keypoint_weight = it.weight;
  c.mask = it.mask;
  c.box_px = it.box;
  GPOS_ASSIGN_OR_RETURN(HandAugmentRecord r, AugmentHandCrop(c, aug, rng));
  it.image = c.image;
  it.mask = c.mask;
  if (r.rotated) {
    ApplyCropAffine(r.affine, it);  // keypoints, box, frame affine, 3D targets
    it.weight = c.keypoint_weight;
  }
  return it;
}

}  // namespace gpos::train
