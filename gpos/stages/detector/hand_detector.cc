// gpos/stages/detector/hand_detector.cc: the detector stage over LibTorch (see the header).
#include "gpos/stages/detector/hand_detector.h"

#include <algorithm>

#include <cstring>
#include <functional>
#include <opencv2/dnn.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/nn/detector_net.h"
#include "gpos/nn/onnx_export.h"
#include "gpos/stages/common/onnx_model.h"

namespace gpos::detector {

Json CodecOptionsToJson(const DetectorCodecOptions& c) {
  return Json{{"input_width_px", c.input_width_px}, {"input_height_px", c.input_height_px},
              {"stride", c.stride},                 {"assoc_scale_px", c.assoc_scale_px},
              {"sigma_alpha", c.sigma_alpha},       {"min_sigma_cells", c.min_sigma_cells},
              {"reg_radius_cells", c.reg_radius_cells}};
}

StatusOr<DetectorCodecOptions> CodecOptionsFromJson(const Json& j) {
  if (!j.is_object()) return InvalidArgumentError("detector meta: codec missing or not an object");
  DetectorCodecOptions c;
  try {
    c.input_width_px = j.at("input_width_px").get<int>();
    c.input_height_px = j.at("input_height_px").get<int>();
    c.stride = j.at("stride").get<int>();
    c.assoc_scale_px = j.at("assoc_scale_px").get<double>();
    c.sigma_alpha = j.value("sigma_alpha", c.sigma_alpha);
    c.min_sigma_cells = j.value("min_sigma_cells", c.min_sigma_cells);
    c.reg_radius_cells = j.value("reg_radius_cells", c.reg_radius_cells);
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kInvalidArgument).WithContext("detector meta: codec");
  }
  GPOS_RETURN_IF_ERROR(c.Validate());
  return c;
}

Status HandDetectorOptions::Validate() const {
  if (model_path.empty()) return InvalidArgumentError("hand detector: model_path is empty");
  if (!(score_threshold >= 0 && score_threshold <= 1))
    return InvalidArgumentError("hand detector: score_threshold must be in [0, 1], got " +
                                std::to_string(score_threshold));
  if (!(weak_hand_threshold >= 0 && weak_hand_threshold <= score_threshold))
    return InvalidArgumentError("hand detector: weak_hand_threshold must be in [0, score_threshold = " +
                                std::to_string(score_threshold) + "], got " +
                                std::to_string(weak_hand_threshold));
  if (!(nms_iou > 0 && nms_iou <= 1))
    return InvalidArgumentError("hand detector: nms_iou must be in (0, 1], got " + std::to_string(nms_iou));
  if (max_detections <= 0) return InvalidArgumentError("hand detector: max_detections must be > 0");
  if (threads < 0) return InvalidArgumentError("hand detector: threads must be >= 0");
  if (backend != "auto" && backend != "opencv" && backend != "torch")
    return InvalidArgumentError("hand detector: backend must be auto|opencv|torch, got \"" + backend + "\"");
  return OkStatus();
}

std::vector<Detection> FinishDetections(const std::vector<RawDetection>& raw, double scale_x,
                                        double scale_y, double nms_iou, int max_detections) {
  std::vector<Detection> dets;
  dets.reserve(raw.size());
  for (const RawDetection& r : raw) {
    Detection d;
    d.category = r.class_index + 1;
    d.score = r.score;
    d.box = Box2d{r.box.x0 * scale_x, r.box.y0 * scale_y, r.box.x1 * scale_x, r.box.y1 * scale_y};
    d.angle_deg = r.angle_deg;  // exact for uniform scaling; approximate otherwise
    d.assoc_px = Vec2d(r.assoc_px.x() * scale_x, r.assoc_px.y() * scale_y);
    dets.push_back(d);
  }
  dets = NmsPerCategory(dets, nms_iou);
  if (static_cast<int>(dets.size()) > max_detections) dets.resize(max_detections);
  AttachHandsAndMarkPatient(&dets);
  return dets;
}

// Runs the network on images already at the input size; returns N x C x h x w floats.
using Runner = std::function<StatusOr<std::vector<float>>(const std::vector<cv::Mat>&)>;

struct HandDetector::Impl {
  HandDetectorOptions options;
  Json meta;
  std::string sha256;
  std::string backend;
  DetectorCodecOptions codec_options;
  std::unique_ptr<DetectorCodec> codec;
  nn::LoadedDetector torch_model;
  cv::dnn::Net cv_net;
  Runner run;
};

HandDetector::HandDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HandDetector::~HandDetector() = default;
const DetectorCodecOptions& HandDetector::codec() const { return impl_->codec_options; }
const Json& HandDetector::meta() const { return impl_->meta; }
const std::string& HandDetector::sha256() const { return impl_->sha256; }
const std::string& HandDetector::backend() const { return impl_->backend; }

namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// The frame at the network's input size (INTER_AREA, as in training); no copy when it already is.
cv::Mat ToInputSize(const cv::Mat& bgr, int width, int height) {
  if (bgr.cols == width && bgr.rows == height) return bgr.isContinuous() ? bgr : bgr.clone();
  cv::Mat resized;
  cv::resize(bgr, resized, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  return resized;
}

Status CheckImage(const cv::Mat& bgr) {
  if (bgr.empty()) return InvalidArgumentError("hand detector: image is empty");
  if (bgr.type() != CV_8UC3)
    return InvalidArgumentError("hand detector: image must be CV_8UC3 (BGR), got type " +
                                std::to_string(bgr.type()) + " with " + std::to_string(bgr.channels()) +
                                " channels");
  return OkStatus();
}

}  // namespace

StatusOr<std::unique_ptr<HandDetector>> HandDetector::Create(const HandDetectorOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  impl->backend = options.backend == "auto" ? (EndsWith(options.model_path, ".onnx") ? "opencv" : "torch")
                                            : options.backend;
  Impl* p = impl.get();
  if (impl->backend == "opencv") {
    stages::OnnxExpectation e{{{nn::kOnnxInputName, 4, 3}}, {{nn::kOnnxOutputName, 4, kNumDetectorChannels}}};
    GPOS_ASSIGN_OR_RETURN(stages::OnnxModelFile f, stages::ReadOnnxModelFile(options.model_path, e, options.expected_sha256));
    impl->meta = f.meta;
    impl->sha256 = f.sha256;
    try {
      impl->cv_net = cv::dnn::readNetFromONNX(f.bytes.data(), f.bytes.size());
      impl->cv_net.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
      impl->cv_net.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
    } catch (const std::exception& ex) {
      return InvalidArgumentError("ONNX model " + options.model_path + ": OpenCV DNN cannot load it: " + ex.what());
    }
    if (impl->cv_net.empty()) return InvalidArgumentError("ONNX model " + options.model_path + ": OpenCV DNN gave an empty net");
    if (options.threads > 0) cv::setNumThreads(options.threads);
    impl->run = [p](const std::vector<cv::Mat>& imgs) -> StatusOr<std::vector<float>> {
      try {
        cv::Mat blob = cv::dnn::blobFromImages(imgs, 1.0, cv::Size(), cv::Scalar(), /*swapRB=*/false,
                                               /*crop=*/false, CV_32F);
        p->cv_net.setInput(blob, nn::kOnnxInputName);
        cv::Mat out = p->cv_net.forward(nn::kOnnxOutputName);
        if (!out.isContinuous()) out = out.clone();
        return std::vector<float>(out.ptr<float>(), out.ptr<float>() + out.total());
      } catch (const std::exception& ex) {
        return InternalError(std::string("hand detector (OpenCV DNN): ") + ex.what());
      }
    };
  } else {
    GPOS_ASSIGN_OR_RETURN(impl->torch_model,
                          nn::LoadDetectorCheckpoint(options.model_path, options.expected_sha256));
    impl->meta = impl->torch_model.meta;
    impl->sha256 = impl->torch_model.sha256;
    try {
      if (options.threads > 0) torch::set_num_threads(options.threads);
      impl->torch_model.net->eval();
      if (options.channels_last) nn::ToChannelsLast(*impl->torch_model.net);
    } catch (...) {
      return nn::StatusFromTorchException().WithContext("detector model " + options.model_path);
    }
    impl->run = [p](const std::vector<cv::Mat>& imgs) -> StatusOr<std::vector<float>> {
      try {
        torch::NoGradGuard no_grad;
        const int H = imgs[0].rows, W = imgs[0].cols;
        torch::Tensor batch = torch::empty({static_cast<int64_t>(imgs.size()), H, W, 3}, torch::kUInt8);
        for (size_t b = 0; b < imgs.size(); ++b)
          std::memcpy(batch[b].data_ptr<uint8_t>(), imgs[b].data, static_cast<size_t>(W) * H * 3);
        torch::Tensor x = batch.permute({0, 3, 1, 2}).to(torch::kFloat);
        x = x.contiguous(p->options.channels_last ? torch::MemoryFormat::ChannelsLast : torch::MemoryFormat::Contiguous);
        torch::Tensor out = p->torch_model.net->forward(x).contiguous();
        return std::vector<float>(out.data_ptr<float>(), out.data_ptr<float>() + out.numel());
      } catch (...) {
        return nn::StatusFromTorchException().WithContext("hand detector (LibTorch)");
      }
    };
  }
  auto codec = CodecOptionsFromJson(impl->meta.value("codec", Json()));
  if (!codec.ok()) return codec.status().WithContext("detector model " + options.model_path);
  impl->codec_options = *codec;
  impl->codec = std::make_unique<DetectorCodec>(impl->codec_options);
  return std::unique_ptr<HandDetector>(new HandDetector(std::move(impl)));
}

StatusOr<std::vector<std::vector<Detection>>> HandDetector::ProcessBatch(const std::vector<cv::Mat>& images) {
  const DetectorCodecOptions& c = impl_->codec_options;
  const int W = c.input_width_px, H = c.input_height_px;
  std::vector<std::vector<Detection>> all;
  if (images.empty()) return all;
  for (const cv::Mat& m : images) GPOS_RETURN_IF_ERROR(CheckImage(m));
  std::vector<cv::Mat> resized(images.size());
  for (size_t b = 0; b < images.size(); ++b) resized[b] = ToInputSize(images[b], W, H);
  GPOS_ASSIGN_OR_RETURN(std::vector<float> out, impl_->run(resized));
  const size_t per = out.size() / images.size();
  if (per != static_cast<size_t>(kNumDetectorChannels) * c.grid_width() * c.grid_height())
    return InternalError("hand detector: the network gave " + std::to_string(per) + " values per image, expected " +
                         std::to_string(kNumDetectorChannels * c.grid_width() * c.grid_height()));
  for (size_t b = 0; b < images.size(); ++b)
    all.push_back(DecodeRaw(out.data() + per * b, images[b].cols, images[b].rows));
  return all;
}

StatusOr<std::vector<Detection>> HandDetector::Process(const cv::Mat& bgr) {
  GPOS_ASSIGN_OR_RETURN(auto all, ProcessBatch({bgr}));
  return std::move(all[0]);
}

StatusOr<std::vector<float>> HandDetector::RawOutput(const cv::Mat& bgr) {
  GPOS_RETURN_IF_ERROR(CheckImage(bgr));
  const DetectorCodecOptions& c = impl_->codec_options;
  return impl_->run({ToInputSize(bgr, c.input_width_px, c.input_height_px)});
}

std::vector<Detection> HandDetector::DecodeRaw(const float* raw, int image_width, int image_height) const {
  const DetectorCodecOptions& c = impl_->codec_options;
  const HandDetectorOptions& o = impl_->options;
  const bool with_weak = o.weak_hand_threshold > 0 && o.weak_hand_threshold < o.score_threshold;
  std::vector<RawDetection> peaks =
      impl_->codec->Decode(raw, with_weak ? o.weak_hand_threshold : o.score_threshold, o.max_detections * 2);
  if (with_weak)  // bodies and the bed below the threshold are not reported
    peaks.erase(std::remove_if(peaks.begin(), peaks.end(),
                               [&](const RawDetection& r) {
                                 return r.class_index + 1 != 1 && r.score < o.score_threshold;
                               }),
                peaks.end());
  std::vector<Detection> dets =
      FinishDetections(peaks, static_cast<double>(image_width) / c.input_width_px,
                       static_cast<double>(image_height) / c.input_height_px, o.nms_iou, o.max_detections);
  for (Detection& d : dets) d.weak = d.category == 1 && d.score < o.score_threshold;
  return dets;
}

}  // namespace gpos::detector
