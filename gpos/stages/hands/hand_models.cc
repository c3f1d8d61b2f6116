// gpos/stages/hands/hand_models.cc: see the header.
#include "gpos/stages/hands/hand_models.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/core/frame.h"
#include "gpos/stages/common/onnx_model.h"
#include "gpos/stages/hands/heatmap_codec.h"
#include "gpos/stages/hands/torch_hand_nets.h"

namespace gpos::hands {

struct HandModels::Impl {
  cv::dnn::Net landmarks, pose;
  stages::OnnxModelFile landmarks_file, pose_file;
  int size = 0;
  std::unique_ptr<HeatmapCodec> codec;
  cv::Mat last_heat;
  std::string backend;      // "opencv" | "torch"
  TorchHandNetsPtr torch;   // the torch backend  // the heatmaps of the last RunLandmarks, the pose network's second input
};

Status HandModelsOptions::Validate() const {
  if (landmarks_path.empty()) return InvalidArgumentError("hand models: the landmark model path is empty");
  if (pose_path.empty()) return InvalidArgumentError("hand models: the pose model path is empty");
  if (threads < 0) return InvalidArgumentError("hand models: threads must be >= 0");
  if (backend != "auto" && backend != "opencv" && backend != "torch")
    return InvalidArgumentError("hand models: backend must be auto, opencv or torch, got " + backend);
  return OkStatus();
}

HandCropInput CropHand(const cv::Mat& bgr, const Box2d& box, double angle_deg, int size) {
  HandCropInput in;
  in.frame_to_crop = AlignedCropAffine(box, angle_deg, size, kCropScale);
  WarpAffineCorner(bgr, in.crop, in.frame_to_crop, cv::Size(size, size), cv::INTER_LINEAR);
  return in;
}

Eigen::Matrix2d CropRotation(const cv::Matx23d& A) {
  const double s = std::max(1e-12, std::sqrt(std::abs(A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0))));
  Eigen::Matrix2d R;
  R << A(0, 0) / s, A(0, 1) / s, A(1, 0) / s, A(1, 1) / s;
  return R;
}

Vec3d CameraToAligned(const cv::Matx23d& A, const Vec3d& v) {
  const Eigen::Vector2d xy = CropRotation(A) * v.head<2>();
  return {xy.x(), xy.y(), v.z()};
}

Vec3d AlignedToCamera(const cv::Matx23d& A, const Vec3d& v) {
  const Eigen::Vector2d xy = CropRotation(A).transpose() * v.head<2>();
  return {xy.x(), xy.y(), v.z()};
}

HandModels::HandModels() : impl_(std::make_unique<Impl>()) {}
HandModels::~HandModels() = default;
int HandModels::input_size() const { return impl_->size; }
const Json& HandModels::landmarks_meta() const { return impl_->landmarks_file.meta; }
const Json& HandModels::pose_meta() const { return impl_->pose_file.meta; }
const std::string& HandModels::landmarks_sha256() const { return impl_->landmarks_file.sha256; }
const std::string& HandModels::pose_sha256() const { return impl_->pose_file.sha256; }
const std::string& HandModels::backend() const { return impl_->backend; }

StatusOr<std::unique_ptr<HandModels>> HandModels::Create(const HandModelsOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  std::unique_ptr<HandModels> m(new HandModels());
  Impl& I = *m->impl_;
  auto ends_with = [](const std::string& s, const std::string& e) {
    return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
  };
  I.backend = o.backend == "auto" ? (ends_with(o.landmarks_path, ".onnx") ? "opencv" : "torch") : o.backend;
  if (I.backend == "torch") {
    TorchHandNetsInfo info;
    GPOS_ASSIGN_OR_RETURN(I.torch, LoadTorchHandNets(o.landmarks_path, o.landmarks_sha256, o.pose_path, o.pose_sha256,
                                                     o.threads, &info));
    I.size = info.input_size;
    I.landmarks_file.path = o.landmarks_path;
    I.landmarks_file.meta = info.landmarks_meta;
    I.landmarks_file.sha256 = info.landmarks_sha256;
    I.pose_file.path = o.pose_path;
    I.pose_file.meta = info.pose_meta;
    I.pose_file.sha256 = info.pose_sha256;
    HeatmapCodecOptions co;
    co.input_size_px = I.size;
    co.heatmap_size = info.heatmap_size;
    if (info.landmarks_meta.contains("codec"))
      co.sigma_cells = info.landmarks_meta["codec"].value("sigma_cells", co.sigma_cells);
    GPOS_ASSIGN_OR_RETURN(HeatmapCodec codec, HeatmapCodec::Create(co));
    I.codec = std::make_unique<HeatmapCodec>(codec);
    return m;
  }
  GPOS_ASSIGN_OR_RETURN(I.landmarks_file,
                        stages::ReadOnnxModelFile(o.landmarks_path, {{{"crop", 4, 3}}, {{"heatmaps", 4, kNumHandKeypoints}}},
                                                  o.landmarks_sha256));
  GPOS_ASSIGN_OR_RETURN(
      I.pose_file,
      stages::ReadOnnxModelFile(o.pose_path, {{{"crop", 4, 3}, {"heatmaps", 4, kNumHandKeypoints}},
                                              {{"pose_mm", 3, kNumHandKeypoints}, {"ok_logit", 2, 1},
                                               {"hagrid_logits", 2, kNumHagridClasses}, {"cam_t", 2, 3}}},
                                o.pose_sha256));
  const auto& ld = I.landmarks_file.dims.at("crop");
  const auto& lh = I.landmarks_file.dims.at("heatmaps");
  const auto& pd = I.pose_file.dims.at("crop");
  const auto& ph = I.pose_file.dims.at("heatmaps");
  if (ld[2] <= 0 || ld[2] != ld[3])
    return InvalidArgumentError("ONNX model " + o.landmarks_path + ": input \"crop\" must be square with a fixed size");
  I.size = static_cast<int>(ld[2]);
  if (pd[2] != I.size || pd[3] != I.size)
    return InvalidArgumentError("hand models: " + o.landmarks_path + " takes " + std::to_string(I.size) + " px crops, " +
                                o.pose_path + " takes " + std::to_string(pd[2]) + " px");
  if (lh[2] != ph[2] || lh[3] != ph[3])
    return InvalidArgumentError("hand models: " + o.landmarks_path + " gives " + std::to_string(lh[2]) + " x " +
                                std::to_string(lh[3]) + " heatmaps, " + o.pose_path + " takes " + std::to_string(ph[2]) +
                                " x " + std::to_string(ph[3]));
  HeatmapCodecOptions co;
  co.input_size_px = I.size;
  co.heatmap_size = static_cast<int>(lh[2]);
  if (I.landmarks_file.meta.contains("codec")) {
    const Json& c = I.landmarks_file.meta["codec"];
    co.sigma_cells = c.value("sigma_cells", co.sigma_cells);
  }
  GPOS_ASSIGN_OR_RETURN(HeatmapCodec codec, HeatmapCodec::Create(co));
  I.codec = std::make_unique<HeatmapCodec>(codec);
  try {
    I.landmarks = cv::dnn::readNetFromONNX(I.landmarks_file.bytes.data(), I.landmarks_file.bytes.size());
    I.pose = cv::dnn::readNetFromONNX(I.pose_file.bytes.data(), I.pose_file.bytes.size());
  } catch (const cv::Exception& e) {
    return InvalidArgumentError("hand models: OpenCV DNN cannot load " + o.landmarks_path + " / " + o.pose_path + ": " +
                                e.what());
  }
  for (cv::dnn::Net* n : {&I.landmarks, &I.pose}) {
    n->setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
    n->setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  }
  if (o.threads > 0) cv::setNumThreads(o.threads);
  return m;
}

namespace {

Status CheckCrops(const std::vector<HandCropInput>& hands, int size) {
  for (size_t i = 0; i < hands.size(); ++i) {
    const cv::Mat& c = hands[i].crop;
    if (c.type() != CV_8UC3 || c.cols != size || c.rows != size)
      return InvalidArgumentError("hand models: crop " + std::to_string(i) + " is " + std::to_string(c.cols) + "x" +
                                  std::to_string(c.rows) + " " + MatTypeName(c.type()) + ", expected " +
                                  std::to_string(size) + "x" + std::to_string(size) + " CV_8UC3");
  }
  return OkStatus();
}

}  // namespace

StatusOr<std::vector<HandEstimate>> HandModels::RunLandmarks(const std::vector<HandCropInput>& hands) {
  Impl& I = *impl_;
  std::vector<HandEstimate> out(hands.size());
  if (hands.empty()) return out;
  GPOS_RETURN_IF_ERROR(CheckCrops(hands, I.size));
  std::vector<cv::Mat> crops;
  for (const auto& h : hands) crops.push_back(h.crop);
  cv::Mat blob = cv::dnn::blobFromImages(crops, 1.0, cv::Size(), cv::Scalar(), /*swapRB=*/false, /*crop=*/false, CV_32F);
  cv::Mat heat;
  if (I.torch) {
    GPOS_RETURN_IF_ERROR(RunTorchLandmarks(*I.torch, blob, &heat));
  } else {
    try {
      I.landmarks.setInput(blob, "crop");
      heat = I.landmarks.forward("heatmaps").clone();
    } catch (const cv::Exception& e) {
      return InternalError(std::string("hand models: landmark network: ") + e.what());
    }
  }
  GPOS_ASSIGN_OR_RETURN(std::vector<DecodedHand> d,
                        I.codec->DecodeBatch(heat.ptr<float>(), heat.total(), static_cast<int>(hands.size())));
  for (size_t i = 0; i < hands.size(); ++i) {
    out[i].keypoints_crop_px = d[i].points_px;
    out[i].confidence = d[i].confidence;
    GPOS_ASSIGN_OR_RETURN(out[i].keypoints_frame_px, MapPointsToFrame(d[i].points_px, hands[i].frame_to_crop));
    out[i].ring_centre_frame_px = RingCentre(out[i].keypoints_frame_px);
  }
  I.last_heat = heat;
  return out;
}

StatusOr<std::vector<HandEstimate>> HandModels::Run(const std::vector<HandCropInput>& hands,
                                                    HandModelsTimings* timings) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  GPOS_ASSIGN_OR_RETURN(std::vector<HandEstimate> out, RunLandmarks(hands));
  const auto t1 = Clock::now();
  auto ms = [](Clock::time_point a, Clock::time_point b) { return std::chrono::duration<double, std::milli>(b - a).count(); };
  if (timings) *timings = HandModelsTimings{ms(t0, t1), 0.0};
  if (hands.empty()) return out;
  Impl& I = *impl_;
  std::vector<cv::Mat> crops;
  for (const auto& h : hands) crops.push_back(h.crop);
  cv::Mat blob = cv::dnn::blobFromImages(crops, 1.0, cv::Size(), cv::Scalar(), false, false, CV_32F);
  std::vector<cv::Mat> outs;
  if (I.torch) {
    GPOS_RETURN_IF_ERROR(RunTorchPose(*I.torch, blob, I.last_heat, &outs));
  } else {
    try {
      I.pose.setInput(blob, "crop");
      I.pose.setInput(I.last_heat, "heatmaps");
      I.pose.forward(outs, std::vector<cv::String>{"pose_mm", "ok_logit", "hagrid_logits", "cam_t"});
    } catch (const cv::Exception& e) {
      return InternalError(std::string("hand models: pose network: ") + e.what());
    }
  }
  const float* pose = outs[0].ptr<float>();
  const float* ok = outs[1].ptr<float>();
  const float* hag = outs[2].ptr<float>();
  const float* cam = outs[3].ptr<float>();
  for (size_t i = 0; i < hands.size(); ++i) {
    HandEstimate& e = out[i];
    for (int k = 0; k < kNumHandKeypoints; ++k) {
      const float* p = pose + (i * kNumHandKeypoints + k) * 3;
      e.pose_aligned_mm[k] = Vec3d(p[0], p[1], p[2]);
      e.pose_camera_mm[k] = AlignedToCamera(hands[i].frame_to_crop, e.pose_aligned_mm[k]);
    }
    e.ok_prob = 1.0 / (1.0 + std::exp(-static_cast<double>(ok[i])));
    const float* h = hag + i * kNumHagridClasses;
    const double mx = *std::max_element(h, h + kNumHagridClasses);
    double sum = 0;
    for (int c = 0; c < kNumHagridClasses; ++c) sum += (e.hagrid_prob[c] = std::exp(h[c] - mx));
    for (int c = 0; c < kNumHagridClasses; ++c) e.hagrid_prob[c] /= sum;
    e.hagrid_class = static_cast<int>(std::max_element(e.hagrid_prob.begin(), e.hagrid_prob.end()) - e.hagrid_prob.begin());
    e.cam_t = Vec3d(cam[i * 3], cam[i * 3 + 1], cam[i * 3 + 2]);
  }
  if (timings) timings->pose_ms = ms(t1, Clock::now());
  return out;
}

}  // namespace gpos::hands
