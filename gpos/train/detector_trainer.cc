// gpos/train/detector_trainer.cc: the detector training loop (see the header).
#include "gpos/train/detector_trainer.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <thread>

#include "gpos/core/log.h"
#include "gpos/train/train_util.h"
#include "gpos/core/progress.h"
#include "gpos/data/coco_wholebody.h"
#include "gpos/data/twin.h"
#include "gpos/nn/caching_allocator.h"
#include "gpos/nn/detector_net.h"
#include "gpos/stages/detector/hand_detector.h"
#include "gpos/train/detector_augment.h"

namespace gpos::train {

namespace {

constexpr float kDecodeThresholdForMap = 0.05f;

struct LossParts {
  torch::Tensor total, heat, off, size, angle, assoc, giou;
};

// 1 - GIoU between predicted and target boxes at the supervised cells of one class, in cell units
// (both boxes relative to the cell: centre (dx, dy), size exp(log w), exp(log h)).
torch::Tensor GiouLossSum(const torch::Tensor& pred, const torch::Tensor& tgt, const torch::Tensor& m) {
  auto corners = [](const torch::Tensor& r) {
    const torch::Tensor cx = r.narrow(1, 0, 1), cy = r.narrow(1, 1, 1);
    const torch::Tensor w = torch::exp(r.narrow(1, 2, 1).clamp(-6.0, 6.0));
    const torch::Tensor h = torch::exp(r.narrow(1, 3, 1).clamp(-6.0, 6.0));
    return std::array<torch::Tensor, 6>{cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2, w, h};
  };
  const auto p = corners(pred), t = corners(tgt);
  const torch::Tensor iw = (torch::min(p[2], t[2]) - torch::max(p[0], t[0])).clamp_min(0);
  const torch::Tensor ih = (torch::min(p[3], t[3]) - torch::max(p[1], t[1])).clamp_min(0);
  const torch::Tensor inter = iw * ih;
  const torch::Tensor uni = p[4] * p[5] + t[4] * t[5] - inter + 1e-7;
  const torch::Tensor cw = torch::max(p[2], t[2]) - torch::min(p[0], t[0]);
  const torch::Tensor ch = torch::max(p[3], t[3]) - torch::min(p[1], t[1]);
  const torch::Tensor c = cw * ch + 1e-7;
  const torch::Tensor giou = inter / uni - (c - uni) / c;
  return ((1 - giou) * m).sum();
}

LossParts DetectorLoss(const torch::Tensor& out, const torch::Tensor& heat_t, const torch::Tensor& reg_t,
                       const torch::Tensor& box_m, const torch::Tensor& angle_m, const torch::Tensor& assoc_m,
                       double giou_weight, double assoc_weight) {
  LossParts l;
  const torch::Tensor p = torch::sigmoid(out.narrow(1, 0, detector::kNumDetectorClasses)).clamp(1e-4, 1 - 1e-4);
  const torch::Tensor pos = heat_t.eq(1.0f).to(torch::kFloat);
  const torch::Tensor neg_w = torch::pow(1 - heat_t, 4) * (1 - pos);
  const torch::Tensor pos_l = torch::log(p) * torch::pow(1 - p, 2) * pos;
  const torch::Tensor neg_l = torch::log(1 - p) * torch::pow(p, 2) * neg_w;
  const torch::Tensor num_pos = pos.sum().clamp_min(1.0);
  l.heat = -(pos_l.sum() + neg_l.sum()) / num_pos;
  const torch::Tensor reg = out.narrow(1, 3, detector::kNumRegChannels);
  auto masked_l1 = [&](int ch, const torch::Tensor& m) {
    const torch::Tensor d = (reg.narrow(1, ch, 2) - reg_t.narrow(1, ch, 2)).abs() * m;
    return d.sum() / (2 * m.sum() + 1e-4);
  };
  // Box terms: each class over its own channels and cells, normalised by all supervised cells.
  torch::Tensor off_sum = torch::zeros({}), size_sum = torch::zeros({}), giou_sum = torch::zeros({});
  for (int c = 0; c < detector::kNumDetectorClasses; ++c) {
    const torch::Tensor m = box_m.narrow(1, c, 1);
    const int b = detector::kRegBox + 4 * c;
    off_sum = off_sum + ((reg.narrow(1, b, 2) - reg_t.narrow(1, b, 2)).abs() * m).sum();
    size_sum = size_sum + ((reg.narrow(1, b + 2, 2) - reg_t.narrow(1, b + 2, 2)).abs() * m).sum();
    if (giou_weight > 0) giou_sum = giou_sum + GiouLossSum(reg.narrow(1, b, 4), reg_t.narrow(1, b, 4), m);
  }
  const torch::Tensor box_n = 2 * box_m.sum() + 1e-4;
  l.off = off_sum / box_n;
  l.size = size_sum / box_n;
  l.giou = giou_sum / (box_m.sum() + 1e-4);
  l.angle = masked_l1(detector::kRegAngle, angle_m);
  l.assoc = masked_l1(detector::kRegAssoc, assoc_m);
  l.total = l.heat + l.off + l.size + l.angle + assoc_weight * l.assoc + giou_weight * l.giou;
  return l;
}

// Preloaded data: images at the input size + the samples (with original image sizes).
struct LoadedSet {
  std::vector<data::DetectionSample> samples;
  std::vector<TrainSample> prepared;
};

StatusOr<LoadedSet> LoadSet(const std::vector<std::string>& dirs, int W, int H, int limit, int threads,
                            const std::string& what) {
  LoadedSet set;
  for (const std::string& d : dirs) {
    GPOS_ASSIGN_OR_RETURN(std::vector<data::DetectionSample> s, LoadDetectionSamples(d));
    if (s.empty()) return InvalidArgumentError(what + " " + d + ": no images");
    set.samples.insert(set.samples.end(), s.begin(), s.end());
  }
  if (limit >= 0 && static_cast<int>(set.samples.size()) > limit) set.samples.resize(limit);
  set.prepared.resize(set.samples.size());
  std::vector<Status> errors(std::max(1, threads));
  std::vector<std::thread> pool;
  ProgressBar bar("load " + what, static_cast<int64_t>(set.samples.size()), "img");
  for (int t = 0; t < std::max(1, threads); ++t)
    pool.emplace_back([&, t] {
      for (size_t i = t; i < set.samples.size(); i += std::max(1, threads)) {
        auto p = PrepareTrainSample(set.samples[i], W, H);
        if (!p.ok()) {
          errors[t] = p.status();
          return;
        }
        set.prepared[i] = std::move(*p);
        bar.Tick();
      }
    });
  for (auto& th : pool) th.join();
  bar.Done();
  for (const Status& e : errors) GPOS_RETURN_IF_ERROR(e);
  return set;
}

struct Batch {
  torch::Tensor images, heat, reg, box_m, angle_m, assoc_m;
};

Batch MakeBatch(const std::vector<TrainSample>& items, const detector::DetectorCodec& codec) {
  const auto& c = codec.options();
  const int64_t n = static_cast<int64_t>(items.size());
  const int gw = c.grid_width(), gh = c.grid_height();
  Batch b;
  b.images = torch::empty({n, c.input_height_px, c.input_width_px, 3}, torch::kUInt8);
  b.heat = torch::empty({n, detector::kNumDetectorClasses, gh, gw});
  b.reg = torch::empty({n, detector::kNumRegChannels, gh, gw});
  b.box_m = torch::empty({n, detector::kNumDetectorClasses, gh, gw});
  b.angle_m = torch::empty({n, 1, gh, gw});
  b.assoc_m = torch::empty({n, 1, gh, gw});
  for (int64_t i = 0; i < n; ++i) {
    const cv::Mat& img = items[i].image;
    std::memcpy(b.images[i].data_ptr<uint8_t>(), img.data, img.total() * 3);
    detector::DetectorTargets t = codec.Encode(items[i].objects);
    std::memcpy(b.heat[i].data_ptr<float>(), t.heat.data(), t.heat.size() * sizeof(float));
    std::memcpy(b.reg[i].data_ptr<float>(), t.reg.data(), t.reg.size() * sizeof(float));
    std::memcpy(b.box_m[i].data_ptr<float>(), t.box_mask.data(), t.box_mask.size() * sizeof(float));
    std::memcpy(b.angle_m[i].data_ptr<float>(), t.angle_mask.data(), t.angle_mask.size() * sizeof(float));
    std::memcpy(b.assoc_m[i].data_ptr<float>(), t.assoc_mask.data(), t.assoc_mask.size() * sizeof(float));
  }
  b.images = b.images.permute({0, 3, 1, 2}).to(torch::kFloat).contiguous(torch::MemoryFormat::ChannelsLast);
  return b;
}

StatusOr<DetectorMetrics> Validate(nn::DetectorNet& net, const LoadedSet& val,
                                   const detector::DetectorCodec& codec) {
  net->eval();
  torch::NoGradGuard no_grad;
  std::vector<std::vector<detector::Detection>> dets;
  const auto& c = codec.options();
  const size_t bs = 8;
  for (size_t i = 0; i < val.prepared.size(); i += bs) {
    std::vector<TrainSample> items(val.prepared.begin() + i,
                                   val.prepared.begin() + std::min(val.prepared.size(), i + bs));
    Batch b = MakeBatch(items, codec);
    torch::Tensor out = net->forward(b.images).contiguous();
    const int64_t per = out.numel() / out.size(0);
    for (size_t k = 0; k < items.size(); ++k) {
      const data::DetectionSample& s = val.samples[i + k];
      auto raw = codec.Decode(out.data_ptr<float>() + per * static_cast<int64_t>(k), kDecodeThresholdForMap, 200);
      dets.push_back(detector::FinishDetections(raw, static_cast<double>(s.width) / c.input_width_px,
                                                static_cast<double>(s.height) / c.input_height_px, 0.5, 100));
    }
  }
  net->train();
  return EvaluateDetector(val.samples, dets);
}

}  // namespace

StatusOr<std::vector<data::DetectionSample>> LoadDetectionSamples(const std::string& d) {
  std::vector<data::DetectionSample> s;
  const std::string cwb = "coco-wholebody:";
  if (d.rfind(cwb, 0) == 0) {
    // coco-wholebody:ANNOTATIONS.json@IMAGE_ROOT (persons -> bodies, hand boxes -> hands, angle
    // from the hand keypoints, association to the annotation's own person; no bed, no patient).
    const std::string spec = d.substr(cwb.size());
    const size_t at = spec.rfind('@');
    if (at == std::string::npos)
      return InvalidArgumentError(d + ": expected coco-wholebody:ANNOTATIONS.json@IMAGE_ROOT");
    data::CocoWholeBodyOptions co;
    co.image_root = spec.substr(at + 1);
    GPOS_ASSIGN_OR_RETURN(s, data::LoadCocoWholeBodyDetection(spec.substr(0, at), co));
  } else {
    GPOS_ASSIGN_OR_RETURN(s, data::LoadTwinDetect(d));
  }
  return s;
}

Status TrainDetectorOptions::Validate() const {
  if (data_dirs.empty()) return InvalidArgumentError("train detector: --data is required");
  if (out.empty()) return InvalidArgumentError("train detector: --out is required");
  if (!init.empty() && !resume.empty())
    return InvalidArgumentError("train detector: --init and --resume exclude each other");
  if (!(giou_weight >= 0)) return InvalidArgumentError("train detector: --giou-weight must be >= 0");
  if (!(assoc_weight > 0)) return InvalidArgumentError("train detector: --assoc-weight must be > 0");
  if (epochs <= 0) return InvalidArgumentError("train detector: --epochs must be > 0, got " + std::to_string(epochs));
  if (batch <= 0) return InvalidArgumentError("train detector: --batch must be > 0, got " + std::to_string(batch));
  if (!(lr > 0) || lr > 1) return InvalidArgumentError("train detector: --lr must be in (0, 1]");
  if (threads <= 0) return InvalidArgumentError("train detector: --threads must be > 0");
  if (net_width < 4 || net_width % 2 != 0)
    return InvalidArgumentError("train detector: --width must be even and >= 4");
  if (net_stride != 4 && net_stride != 8)
    return InvalidArgumentError("train detector: --stride must be 4 or 8, got " + std::to_string(net_stride));
  if (net_context < 0 || net_context > 2)
    return InvalidArgumentError("train detector: --context must be 0, 1 or 2, got " + std::to_string(net_context));
  if (input_width_px % (4 * net_stride) != 0 || input_height_px % (4 * net_stride) != 0)
    return InvalidArgumentError("train detector: --input " + std::to_string(input_width_px) + "x" +
                                std::to_string(input_height_px) + " must be multiples of " +
                                std::to_string(4 * net_stride) + " for --stride " + std::to_string(net_stride));
  detector::DetectorCodecOptions c;
  c.input_width_px = input_width_px;
  c.input_height_px = input_height_px;
  c.stride = net_stride;
  return c.Validate().WithContext("train detector: --input");
}

StatusOr<TrainDetectorResult> TrainDetector(const TrainDetectorOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  TrainDetectorResult result;
  try {
    torch::set_num_threads(o.threads);
    torch::manual_seed(o.seed);
    nn::InstallCachingCpuAllocator(kTrainingCpuCacheBytes);
    detector::DetectorCodecOptions copt;
    copt.input_width_px = o.input_width_px;
    copt.input_height_px = o.input_height_px;
    copt.stride = o.net_stride;
    detector::DetectorCodec codec(copt);

    GPOS_ASSIGN_OR_RETURN(LoadedSet train,
                          LoadSet(o.data_dirs, copt.input_width_px, copt.input_height_px, o.max_train_images,
                                  o.threads, "training set"));
    LoadedSet val;
    if (!o.val_dir.empty()) {
      GPOS_ASSIGN_OR_RETURN(val, LoadSet({o.val_dir}, copt.input_width_px, copt.input_height_px,
                                         o.max_val_images, o.threads, "validation set"));
    }

    nn::DetectorNetOptions nopt;
    nopt.width = o.net_width;
    nopt.stride = o.net_stride;
    nopt.context = o.net_context;
    nn::DetectorNet net(nopt);
    nn::ToChannelsLast(*net);
    net->train();
    torch::optim::AdamW opt(net->parameters(),
                            torch::optim::AdamWOptions(o.lr).weight_decay(o.weight_decay));
    int start_epoch = 0;
    int64_t start_epoch_step = 0;  // steps of start_epoch already done (a run stopped mid-epoch)
    int64_t step = 0;
    double prior_seconds = 0;
    if (!o.init.empty()) {
      GPOS_ASSIGN_OR_RETURN(nn::LoadedDetector init, nn::LoadDetectorCheckpoint(o.init));
      if (init.net_options.width != nopt.width || init.net_options.stride != nopt.stride ||
          init.net_options.context > nopt.context)
        return InvalidArgumentError("--init " + o.init + ": net width " + std::to_string(init.net_options.width) +
                                    " stride " + std::to_string(init.net_options.stride) + " context " +
                                    std::to_string(init.net_options.context) + ", training uses width " +
                                    std::to_string(nopt.width) + " stride " + std::to_string(nopt.stride) +
                                    " context " + std::to_string(nopt.context));
      // A net with more context blocks than --init's: those blocks keep their identity start.
      const std::vector<std::string> fresh = CopyMatchingWeights(*init.net, *net);
      Log()->info("initialised from {} (sha256 {}){}", o.init, init.sha256,
                  fresh.empty() ? std::string()
                                : "; " + std::to_string(fresh.size()) + " tensors new (" + fresh.front() + " ...)");
    }
    if (!o.resume.empty()) {
      GPOS_ASSIGN_OR_RETURN(Json meta, nn::LoadDetectorTrainingState(o.resume, net, opt));
      auto codec_meta = detector::CodecOptionsFromJson(meta.value("codec", Json()));
      if (!codec_meta.ok()) return codec_meta.status().WithContext("resume " + o.resume);
      if (codec_meta->input_width_px != copt.input_width_px || codec_meta->input_height_px != copt.input_height_px)
        return InvalidArgumentError("resume " + o.resume + ": checkpoint input size " +
                                    std::to_string(codec_meta->input_width_px) + "x" +
                                    std::to_string(codec_meta->input_height_px) + " differs from --input");
      start_epoch = meta.value("epoch", 0);
      start_epoch_step = meta.value("epoch_step", int64_t{0});
      step = meta.value("step", int64_t{0});
      prior_seconds = meta.value("train_seconds", 0.0);
      Log()->info("resumed from {}: epoch {}, step {}", o.resume, start_epoch, step);
      nn::ToChannelsLast(*net);
    }

    const int64_t n = static_cast<int64_t>(train.prepared.size());
    const int64_t steps_per_epoch = std::max<int64_t>(1, n / o.batch);
    const WarmupCosineSchedule schedule = WarmupCosineSchedule::Make(o.lr, steps_per_epoch * o.epochs, o.warmup_frac);
    const std::string log_path = o.log_path.empty() ? o.out + ".log.jsonl" : o.log_path;
    {
      std::error_code ec;
      const auto parent = std::filesystem::path(o.out).parent_path();
      if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    }
    JsonlLog log(log_path);
    if (!log.ok()) return InvalidArgumentError("train detector: cannot open log " + log_path);
    Json base_meta = {{"codec", detector::CodecOptionsToJson(copt)},
                      {"seed", o.seed},
                      {"init", o.init},
                      {"train_data", o.data_dirs},
                      {"train_images", n},
                      {"val_data", o.val_dir},
                      {"hyper", {{"epochs", o.epochs}, {"batch", o.batch}, {"lr", o.lr},
                                 {"weight_decay", o.weight_decay}, {"augment", o.augment}, {"width", o.net_width}, {"stride", o.net_stride}, {"context", o.net_context}, {"giou_weight", o.giou_weight}, {"assoc_weight", o.assoc_weight},
                                 {"threads", o.threads}}},
                      {"preprocess", {{"color", "BGR"}, {"range", "0..255, normalised inside the net"},
                                      {"resize", "INTER_AREA to the input size"}}}};
    log.Write({{"type", "start"}, {"meta", base_meta}, {"start_epoch", start_epoch}, {"step", step}});
    // epoch: the epoch to continue with; epoch_step: its steps already done.
    auto save = [&](int epoch_next, int64_t epoch_step, const std::optional<DetectorMetrics>& m) -> Status {
      Json meta = base_meta;
      meta["epoch"] = epoch_next;
      meta["epoch_step"] = epoch_step;
      meta["step"] = step;
      meta["train_seconds"] = prior_seconds + elapsed_s();
      if (m) meta["val"] = m->ToJson();
      GPOS_RETURN_IF_ERROR(nn::SaveDetectorCheckpoint(o.out, net, meta, &opt));
      return nn::SaveDetectorCheckpoint(o.out + ".weights.pt", net, meta, nullptr);
    };

    AugmentOptions aug;
    bool stop = false;
    int epoch = start_epoch;
    for (; epoch < o.epochs && !stop; ++epoch) {
      std::vector<int64_t> order(n);
      std::iota(order.begin(), order.end(), 0);
      std::mt19937_64 order_rng(MixSeed(o.seed, 1000 + epoch));
      std::shuffle(order.begin(), order.end(), order_rng);
      ProgressBar bar("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(o.epochs), steps_per_epoch, "step");
      double epoch_loss = 0;
      int64_t epoch_steps = 0;
      const int64_t first_s = epoch == start_epoch ? start_epoch_step : 0;
      if (first_s > 0) bar.Tick(first_s);
      int64_t s = first_s;
      for (; s < steps_per_epoch; ++s) {
        std::vector<TrainSample> items;
        for (int64_t k = 0; k < o.batch; ++k) {
          const int64_t idx = order[(s * o.batch + k) % n];
          if (o.augment) {
            std::mt19937_64 rng(MixSeed(MixSeed(o.seed, epoch), idx));
            items.push_back(Augment(train.prepared[idx], aug, rng));
          } else {
            items.push_back(train.prepared[idx]);
          }
        }
        Batch b = MakeBatch(items, codec);
        const double lr = schedule.At(step);
        for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
        opt.zero_grad();
        torch::Tensor out = net->forward(b.images);
        LossParts l = DetectorLoss(out, b.heat, b.reg, b.box_m, b.angle_m, b.assoc_m, o.giou_weight, o.assoc_weight);
        l.total.backward();
        torch::nn::utils::clip_grad_norm_(net->parameters(), 10.0);
        opt.step();
        ++step;
        const double loss = l.total.item<double>();
        if (!std::isfinite(loss)) return InternalError("train detector: loss is not finite at step " + std::to_string(step));
        result.step_losses.push_back(loss);
        epoch_loss += loss;
        ++epoch_steps;
        char suffix[96];
        std::snprintf(suffix, sizeof(suffix), "loss %.3f  lr %.2e", loss, lr);
        bar.SetSuffix(suffix);
        bar.Tick();
        if (step % o.log_every_steps == 0)
          log.Write({{"type", "step"}, {"epoch", epoch}, {"step", step}, {"loss", loss},
                     {"heat", l.heat.item<double>()}, {"off", l.off.item<double>()},
                     {"size", l.size.item<double>()}, {"angle", l.angle.item<double>()},
                     {"assoc", l.assoc.item<double>()}, {"giou", l.giou.item<double>()}, {"lr", lr}, {"elapsed_s", elapsed_s()}});
        if ((o.max_steps >= 0 && step >= o.max_steps) ||
            (o.max_minutes > 0 && elapsed_s() > o.max_minutes * 60)) {
          stop = true;
          ++s;
          break;
        }
      }
      bar.Done();
      const bool epoch_complete = s >= steps_per_epoch;
      log.Write({{"type", "epoch"}, {"epoch", epoch + 1}, {"complete", epoch_complete},
                 {"mean_loss", epoch_loss / std::max<int64_t>(1, epoch_steps)}, {"step", step},
                 {"elapsed_s", elapsed_s()}});
      std::optional<DetectorMetrics> m;
      const bool last = epoch + 1 == o.epochs || stop;
      if (!val.samples.empty() && ((epoch + 1) % o.val_every_epochs == 0 || last)) {
        GPOS_ASSIGN_OR_RETURN(DetectorMetrics vm, Validate(net, val, codec));
        m = vm;
        result.last_val = vm;
        Json j = vm.ToJson();
        j["type"] = "val";
        j["epoch"] = epoch + 1;
        j["step"] = step;
        log.Write(j);
        Log()->info("epoch {}: val hand_map50 {:.3f} map50_95 {:.3f} angle_mae {:.1f} assoc {:.3f} det {:.3f}",
                    epoch + 1, vm.hand_map50, vm.hand_map50_95, vm.angle_mae_deg, vm.assoc_acc, vm.det_rate);
      }
      // An interrupted epoch is saved with its steps done; a resume continues it in the same order
      // with the same augmentations, so the result equals an uninterrupted run.
      GPOS_RETURN_IF_ERROR(save(epoch_complete ? epoch + 1 : epoch, epoch_complete ? 0 : s, m));
      if (epoch_complete) result.epochs_done = epoch + 1 - start_epoch;
    }
    result.steps = step;
    result.seconds = elapsed_s();
    log.Write({{"type", "end"}, {"step", step}, {"elapsed_s", result.seconds}});
  } catch (...) {
    return nn::StatusFromTorchException().WithContext("train detector");
  }
  return result;
}

}  // namespace gpos::train
