// gpos/stages/detector/hand_detector.cc: the detector stage over LibTorch (see the header).
#include "gpos/stages/detector/hand_detector.h"

#include <cstring>
#include <opencv2/imgproc.hpp>

#include "gpos/nn/detector_net.h"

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
  if (!(nms_iou > 0 && nms_iou <= 1))
    return InvalidArgumentError("hand detector: nms_iou must be in (0, 1], got " + std::to_string(nms_iou));
  if (max_detections <= 0) return InvalidArgumentError("hand detector: max_detections must be > 0");
  if (threads < 0) return InvalidArgumentError("hand detector: threads must be >= 0");
  return OkStatus();
}

std::vector<Detection> FinishDetections(const std::vector<RawDetection>& raw, double scale_x,
                                        double scale_y, double nms_iou, int max_detections) {
  std::vector<Detection> dets;
  dets.reserve(raw.size());
  const double s_mean = 0.5 * (scale_x + scale_y);
  for (const RawDetection& r : raw) {
    Detection d;
    d.category = r.class_index + 1;
    d.score = r.score;
    d.box = Box2d{r.box.x0 * scale_x, r.box.y0 * scale_y, r.box.x1 * scale_x, r.box.y1 * scale_y};
    d.angle_deg = r.angle_deg;  // exact for uniform scaling; approximate otherwise
    d.assoc_px = Vec2d(r.assoc_px.x() * scale_x, r.assoc_px.y() * scale_y);
    (void)s_mean;
    dets.push_back(d);
  }
  dets = NmsPerCategory(dets, nms_iou);
  if (static_cast<int>(dets.size()) > max_detections) dets.resize(max_detections);
  AttachHandsAndMarkPatient(&dets);
  return dets;
}

struct HandDetector::Impl {
  HandDetectorOptions options;
  nn::LoadedDetector model;
  DetectorCodecOptions codec_options;
  std::unique_ptr<DetectorCodec> codec;
};

HandDetector::HandDetector(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
HandDetector::~HandDetector() = default;
const DetectorCodecOptions& HandDetector::codec() const { return impl_->codec_options; }
const Json& HandDetector::meta() const { return impl_->model.meta; }
const std::string& HandDetector::sha256() const { return impl_->model.sha256; }

StatusOr<std::unique_ptr<HandDetector>> HandDetector::Create(const HandDetectorOptions& options) {
  GPOS_RETURN_IF_ERROR(options.Validate());
  auto impl = std::make_unique<Impl>();
  impl->options = options;
  GPOS_ASSIGN_OR_RETURN(impl->model, nn::LoadDetectorCheckpoint(options.model_path, options.expected_sha256));
  auto codec = CodecOptionsFromJson(impl->model.meta.value("codec", Json()));
  if (!codec.ok()) return codec.status().WithContext("detector model " + options.model_path);
  impl->codec_options = *codec;
  impl->codec = std::make_unique<DetectorCodec>(impl->codec_options);
  try {
    if (options.threads > 0) torch::set_num_threads(options.threads);
    impl->model.net->eval();
    if (options.channels_last) nn::ToChannelsLast(*impl->model.net);
  } catch (...) {
    return StatusFromCurrentException().WithContext("detector model " + options.model_path);
  }
  return std::unique_ptr<HandDetector>(new HandDetector(std::move(impl)));
}

namespace {

Status CheckImage(const cv::Mat& bgr) {
  if (bgr.empty()) return InvalidArgumentError("hand detector: image is empty");
  if (bgr.type() != CV_8UC3)
    return InvalidArgumentError("hand detector: image must be CV_8UC3 (BGR), got type " +
                                std::to_string(bgr.type()) + " with " + std::to_string(bgr.channels()) +
                                " channels");
  return OkStatus();
}

}  // namespace

StatusOr<std::vector<std::vector<Detection>>> HandDetector::ProcessBatch(const std::vector<cv::Mat>& images) {
  const DetectorCodecOptions& c = impl_->codec_options;
  const int W = c.input_width_px, H = c.input_height_px;
  std::vector<std::vector<Detection>> all;
  if (images.empty()) return all;
  for (const cv::Mat& m : images) GPOS_RETURN_IF_ERROR(CheckImage(m));
  try {
    torch::NoGradGuard no_grad;
    torch::Tensor batch = torch::empty({static_cast<int64_t>(images.size()), H, W, 3}, torch::kUInt8);
    for (size_t b = 0; b < images.size(); ++b) {
      cv::Mat resized;
      if (images[b].cols == W && images[b].rows == H)
        resized = images[b].isContinuous() ? images[b] : images[b].clone();
      else
        cv::resize(images[b], resized, cv::Size(W, H), 0, 0, cv::INTER_AREA);
      std::memcpy(batch[b].data_ptr<uint8_t>(), resized.data, static_cast<size_t>(W) * H * 3);
    }
    torch::Tensor x = batch.permute({0, 3, 1, 2}).to(torch::kFloat);
    if (impl_->options.channels_last) x = x.contiguous(torch::MemoryFormat::ChannelsLast);
    else x = x.contiguous();
    torch::Tensor out = impl_->model.net->forward(x).contiguous();
    const int64_t per = out.numel() / out.size(0);
    for (size_t b = 0; b < images.size(); ++b) {
      const float* raw = out.data_ptr<float>() + per * static_cast<int64_t>(b);
      all.push_back(DecodeRaw(raw, images[b].cols, images[b].rows));
    }
  } catch (...) {
    return StatusFromCurrentException().WithContext("hand detector");
  }
  return all;
}

StatusOr<std::vector<Detection>> HandDetector::Process(const cv::Mat& bgr) {
  GPOS_ASSIGN_OR_RETURN(auto all, ProcessBatch({bgr}));
  return std::move(all[0]);
}

StatusOr<std::vector<float>> HandDetector::RawOutput(const cv::Mat& bgr) {
  GPOS_RETURN_IF_ERROR(CheckImage(bgr));
  const DetectorCodecOptions& c = impl_->codec_options;
  try {
    torch::NoGradGuard no_grad;
    cv::Mat resized;
    cv::resize(bgr, resized, cv::Size(c.input_width_px, c.input_height_px), 0, 0, cv::INTER_AREA);
    torch::Tensor x = torch::from_blob(resized.data, {1, resized.rows, resized.cols, 3}, torch::kUInt8)
                          .permute({0, 3, 1, 2})
                          .to(torch::kFloat)
                          .contiguous(impl_->options.channels_last ? torch::MemoryFormat::ChannelsLast
                                                                   : torch::MemoryFormat::Contiguous);
    torch::Tensor out = impl_->model.net->forward(x).contiguous();
    return std::vector<float>(out.data_ptr<float>(), out.data_ptr<float>() + out.numel());
  } catch (...) {
    return StatusFromCurrentException().WithContext("hand detector");
  }
}

std::vector<Detection> HandDetector::DecodeRaw(const float* raw, int image_width, int image_height) const {
  const DetectorCodecOptions& c = impl_->codec_options;
  std::vector<RawDetection> peaks =
      impl_->codec->Decode(raw, impl_->options.score_threshold, impl_->options.max_detections * 2);
  return FinishDetections(peaks, static_cast<double>(image_width) / c.input_width_px,
                          static_cast<double>(image_height) / c.input_height_px, impl_->options.nms_iou,
                          impl_->options.max_detections);
}

}  // namespace gpos::detector
