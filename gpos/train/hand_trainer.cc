// gpos/train/hand_trainer.cc: the landmark, pose and gesture training loops (see the header).
#include "gpos/train/hand_trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <random>

#include "gpos/core/log.h"
#include "gpos/train/train_util.h"
#include "gpos/core/progress.h"
#include "gpos/eval/classification.h"
#include "gpos/eval/keypoints2d.h"
#include "gpos/eval/keypoints3d.h"
#include "gpos/eval/roc.h"
#include "gpos/nn/caching_allocator.h"
#include "gpos/nn/checkpoint.h"
#include "gpos/nn/detector_net.h"
#include "gpos/nn/landmark_net.h"
#include "gpos/nn/pose_net.h"
#include "gpos/stages/hands/heatmap_codec.h"
#include "gpos/train/hand_crops.h"

namespace gpos::train {

namespace {

constexpr const char* kGestureMlpFormat = "gpos-gesture-mlp";

// N x 3 x S x S float BGR 0..255.
torch::Tensor ImagesTensor(const std::vector<const HandTrainItem*>& items) {
  const int64_t n = static_cast<int64_t>(items.size());
  const int S = items[0]->image.cols;
  torch::Tensor t = torch::empty({n, S, S, 3}, torch::kUInt8);
  for (int64_t i = 0; i < n; ++i) {
    const cv::Mat img = items[i]->image.isContinuous() ? items[i]->image : items[i]->image.clone();
    std::memcpy(t[i].data_ptr<uint8_t>(), img.data, static_cast<size_t>(S) * S * 3);
  }
  return t.permute({0, 3, 1, 2}).to(torch::kFloat).contiguous();
}

struct HeatBatch {
  torch::Tensor heat, weight;  // N x 21 x H x H, N x 21
};

StatusOr<HeatBatch> HeatTargets(const std::vector<const HandTrainItem*>& items, const hands::HeatmapCodec& codec) {
  const int64_t n = static_cast<int64_t>(items.size());
  const int H = codec.options().heatmap_size;
  HeatBatch b;
  b.heat = torch::empty({n, kNumHandKeypoints, H, H});
  b.weight = torch::empty({n, kNumHandKeypoints});
  for (int64_t i = 0; i < n; ++i) {
    hands::HandKeypointWeights w;
    for (int k = 0; k < kNumHandKeypoints; ++k) w[k] = std::clamp(items[i]->weight[k], 0.0, 1.0);
    GPOS_ASSIGN_OR_RETURN(hands::HeatmapTargets t, codec.Encode(items[i]->keypoints, w));
    std::memcpy(b.heat[i].data_ptr<float>(), t.heatmaps.data(), t.heatmaps.size() * sizeof(float));
    std::memcpy(b.weight[i].data_ptr<float>(), t.target_weight.data(), kNumHandKeypoints * sizeof(float));
  }
  return b;
}

torch::Tensor PoseTargets(const std::vector<const HandTrainItem*>& items) {
  const int64_t n = static_cast<int64_t>(items.size());
  torch::Tensor t = torch::zeros({n, kNumHandKeypoints, 3});
  auto a = t.accessor<float, 3>();
  for (int64_t i = 0; i < n; ++i)
    for (int k = 0; k < kNumHandKeypoints; ++k)
      for (int d = 0; d < 3; ++d) a[i][k][d] = static_cast<float>((*items[i]->rel_mm)[k](d));
  return t;
}

torch::Tensor CamTargets(const std::vector<const HandTrainItem*>& items, torch::Tensor* mask) {
  const int64_t n = static_cast<int64_t>(items.size());
  torch::Tensor t = torch::zeros({n, 3});
  *mask = torch::zeros({n, 1});
  for (int64_t i = 0; i < n; ++i)
    if (items[i]->cam_t) {
      for (int d = 0; d < 3; ++d) t[i][d] = (*items[i]->cam_t)(d);
      (*mask)[i][0] = 1;
    }
  return t;
}

// The landmark network, loaded frozen for predicting heatmaps.
struct FrozenLandmarks {
  nn::LandmarkNet net{nullptr};
  std::string sha256;
};

StatusOr<FrozenLandmarks> LoadFrozenLandmarks(const std::string& path, int input_size) {
  GPOS_ASSIGN_OR_RETURN(nn::LoadedLandmarkNet m, nn::LoadLandmarkCheckpoint(path));
  if (m.net_options.input_size != input_size)
    return InvalidArgumentError("--landmarks " + path + ": the model takes " + std::to_string(m.net_options.input_size) +
                                " px crops, training uses --input-size " + std::to_string(input_size));
  m.net->eval();
  for (auto& p : m.net->parameters()) p.set_requires_grad(false);
  nn::ToChannelsLast(*m.net);
  return FrozenLandmarks{m.net, m.sha256};
}

torch::Tensor PredictHeat(FrozenLandmarks& lm, const torch::Tensor& images) {
  torch::NoGradGuard g;
  return lm.net->forward(images.contiguous(torch::MemoryFormat::ChannelsLast)).contiguous();
}

// Keypoints decoded from a batch of heatmaps, crop px.
StatusOr<std::vector<hands::DecodedHand>> DecodeHeat(const torch::Tensor& heat, const hands::HeatmapCodec& codec) {
  torch::Tensor c = heat.contiguous();
  return codec.DecodeBatch(c.data_ptr<float>(), static_cast<size_t>(c.numel()), static_cast<int>(c.size(0)));
}

}  // namespace

const char* HandModelName(HandModel m) {
  switch (m) {
    case HandModel::kLandmarks: return "landmarks";
    case HandModel::kPose: return "pose";
    case HandModel::kGesture: return "gesture";
  }
  return "?";
}

int DefaultEpochs(HandModel m) { return m == HandModel::kGesture ? 6 : 20; }
double DefaultLr(HandModel m) { return m == HandModel::kGesture ? 1e-3 : 2e-3; }

Status TrainHandsOptions::Validate() const {
  const std::string w = std::string("train ") + HandModelName(model) + ": ";
  if (data.empty()) return InvalidArgumentError(w + "--data is required");
  if (out.empty()) return InvalidArgumentError(w + "--out is required");
  if (epochs < 0) return InvalidArgumentError(w + "--epochs must be >= 0 (0 = default), got " + std::to_string(epochs));
  if (batch <= 0) return InvalidArgumentError(w + "--batch must be > 0, got " + std::to_string(batch));
  if (lr < 0 || lr > 1) return InvalidArgumentError(w + "--lr must be in (0, 1] (0 = default)");
  if (threads <= 0) return InvalidArgumentError(w + "--threads must be > 0");
  if (input_size < 32 || input_size % 32 != 0)
    return InvalidArgumentError(w + "--input-size must be a multiple of 32, >= 32, got " + std::to_string(input_size));
  if (model != HandModel::kLandmarks && landmarks.empty())
    return InvalidArgumentError(w + "--landmarks (the trained landmark checkpoint) is required");
  if (model == HandModel::kPose && heatmaps != "predicted" && heatmaps != "truth")
    return InvalidArgumentError(w + "--heatmaps must be predicted or truth, got " + heatmaps);
  if (model == HandModel::kGesture) {
    if (gesture_input != "f_local" && gesture_input != "kp2d" && gesture_input != "kp3d")
      return InvalidArgumentError(w + "--gesture-input must be f_local, kp2d or kp3d, got " + gesture_input);
    if (gesture_input != "kp2d" && pose.empty())
      return InvalidArgumentError(w + "--pose (the stage-1 pose checkpoint) is required for --gesture-input " +
                                  gesture_input);
    if (pos_weight < 0) return InvalidArgumentError(w + "--pos-weight must be >= 0 (0 = balanced)");
    if (train_trunk && gesture_input != "f_local")
      return InvalidArgumentError(w + "--train-trunk needs --gesture-input f_local, got " + gesture_input);
    if (!(pose_loss_weight >= 0)) return InvalidArgumentError(w + "--pose-loss-weight must be >= 0");
  }
  if (!init.empty() && model == HandModel::kGesture)
    return InvalidArgumentError(w + "--init is for landmarks and pose; gesture starts from --pose");
  return augmentation.Validate().WithContext(w + "augmentation");
}

StatusOr<TrainHandsResult> TrainHands(const TrainHandsOptions& opt) {
  GPOS_RETURN_IF_ERROR(opt.Validate());
  TrainHandsOptions o = opt;
  if (o.epochs == 0) o.epochs = DefaultEpochs(o.model);
  if (o.lr == 0) o.lr = DefaultLr(o.model);
  if (!o.crop_errors.empty()) {
    GPOS_ASSIGN_OR_RETURN(o.augmentation.crop_errors, LoadCropGeometryErrors(o.crop_errors));
  }
  const std::string what = std::string("train ") + HandModelName(o.model);
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed_s = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  TrainHandsResult result;
  try {
    torch::set_num_threads(o.threads);
    torch::manual_seed(o.seed);
    nn::InstallCachingCpuAllocator(kTrainingCpuCacheBytes);
    const int S = o.input_size;
    hands::HeatmapCodecOptions copt;
    copt.input_size_px = S;
    copt.heatmap_size = S / 2;
    GPOS_ASSIGN_OR_RETURN(hands::HeatmapCodec codec, hands::HeatmapCodec::Create(copt));

    // ---- data ----
    std::vector<data::HandSample> samples;
    for (const std::string& d : o.data) {
      GPOS_ASSIGN_OR_RETURN(std::vector<data::HandSample> s, LoadHandSamples(d));
      if (s.empty()) return InvalidArgumentError(what + ": --data " + d + " has no hand samples");
      samples.insert(samples.end(), s.begin(), s.end());
    }
    if (o.max_train_items >= 0 && static_cast<int>(samples.size()) > o.max_train_items) samples.resize(o.max_train_items);
    GPOS_ASSIGN_OR_RETURN(std::vector<HandTrainItem> train, PrepareHandItems(samples, S, o.threads, "training set", o.quiet));
    std::vector<HandTrainItem> val;
    if (!o.val.empty()) {
      GPOS_ASSIGN_OR_RETURN(std::vector<data::HandSample> vs, LoadHandSamples(o.val));
      if (static_cast<int>(vs.size()) > o.max_val_items) vs.resize(o.max_val_items);
      GPOS_ASSIGN_OR_RETURN(val, PrepareHandItems(vs, S, o.threads, "validation set", o.quiet));
    }
    // Keep the crops each model can learn from.
    auto keep = [&](std::vector<HandTrainItem>& v, const std::string& set) -> Status {
      std::vector<HandTrainItem> k;
      for (auto& it : v) {
        bool use = true;
        if (o.model == HandModel::kPose) use = it.rel_mm.has_value();
        if (o.model == HandModel::kGesture) use = it.ok >= 0 || (o.hagrid18 && o.gesture_input == "f_local" && it.hagrid_class >= 0);
        if (use) k.push_back(std::move(it));
      }
      if (k.empty())
        return InvalidArgumentError(what + ": the " + set + " has no crops with " +
                                    (o.model == HandModel::kPose ? "3D keypoints" : "gesture labels"));
      v = std::move(k);
      return OkStatus();
    };
    GPOS_RETURN_IF_ERROR(keep(train, "training set"));
    if (!val.empty()) GPOS_RETURN_IF_ERROR(keep(val, "validation set"));

    // ---- networks ----
    nn::LandmarkNet lnet{nullptr};
    nn::PoseNet pnet{nullptr};
    nn::MlpClassifier mlp{nullptr};
    FrozenLandmarks frozen_lm;
    std::string init_sha;
    std::vector<torch::Tensor> params;
    if (o.model != HandModel::kLandmarks) {
      GPOS_ASSIGN_OR_RETURN(frozen_lm, LoadFrozenLandmarks(o.landmarks, S));
    }
    if (o.model == HandModel::kLandmarks) {
      nn::LandmarkNetOptions lo;
      lo.input_size = S;
      lo.width = o.width;
      GPOS_RETURN_IF_ERROR(lo.Validate().WithContext(what));
      lnet = nn::LandmarkNet(lo);
      if (!o.init.empty()) {
        GPOS_ASSIGN_OR_RETURN(nn::LoadedLandmarkNet init, nn::LoadLandmarkCheckpoint(o.init));
        if (init.net_options.ToJson() != lo.ToJson())
          return InvalidArgumentError("--init " + o.init + ": its net options " + init.net_options.ToJson().dump() +
                                      " differ from this run's " + lo.ToJson().dump());
        CopyWeights(*init.net, *lnet);
        init_sha = init.sha256;
      }
      nn::ToChannelsLast(*lnet);  // plain convolutions: ~10x faster training on this CPU (nn/landmark_net.h)
      lnet->train();
      params = lnet->parameters();
    } else if (o.model == HandModel::kPose || o.gesture_input == "f_local" || o.gesture_input == "kp3d") {
      if (o.model == HandModel::kPose) {
        nn::PoseNetOptions po;
        po.input_size = S;
        po.feature_dim = o.feature_dim;
        GPOS_RETURN_IF_ERROR(po.Validate().WithContext(what));
        pnet = nn::PoseNet(po);
        if (!o.init.empty()) {
          GPOS_ASSIGN_OR_RETURN(nn::LoadedPoseNet init, nn::LoadPoseCheckpoint(o.init));
          if (init.net_options.ToJson() != po.ToJson())
            return InvalidArgumentError("--init " + o.init + ": its net options " + init.net_options.ToJson().dump() +
                                        " differ from this run's " + po.ToJson().dump());
          CopyWeights(*init.net, *pnet);
          init_sha = init.sha256;
        }
        pnet->train();
        params = pnet->TrunkParameters();
      } else {
        GPOS_ASSIGN_OR_RETURN(nn::LoadedPoseNet base, nn::LoadPoseCheckpoint(o.pose));
        if (base.net_options.input_size != S)
          return InvalidArgumentError("--pose " + o.pose + ": the model takes " +
                                      std::to_string(base.net_options.input_size) + " px crops, not " + std::to_string(S));
        pnet = base.net;
        init_sha = base.sha256;
        pnet->SetTrunkFrozen(!o.train_trunk);
        pnet->train();
        if (o.gesture_input == "f_local") {
          params = pnet->GestureParameters();
          if (o.train_trunk) {
            auto t = pnet->TrunkParameters();
            params.insert(params.end(), t.begin(), t.end());
          }
          if (o.hagrid18) {
            auto h = pnet->HagridParameters();
            params.insert(params.end(), h.begin(), h.end());
          }
        } else {
          pnet->eval();
          for (auto& p : pnet->parameters()) p.set_requires_grad(false);
        }
      }
    }
    if (o.model == HandModel::kGesture && o.gesture_input != "f_local") {
      mlp = nn::MlpClassifier(o.gesture_input == "kp2d" ? 2 * kNumHandKeypoints : 3 * kNumHandKeypoints, 96, 1);
      mlp->train();
      params = mlp->parameters();
    }
    torch::optim::AdamW optim(params, torch::optim::AdamWOptions(o.lr).weight_decay(o.weight_decay));

    // BCE positive weight (gesture): balanced by default.
    double pos_weight = o.pos_weight;
    if (o.model == HandModel::kGesture && pos_weight == 0) {
      int64_t pos = 0, neg = 0;
      for (const auto& it : train) {
        pos += it.ok == 1;
        neg += it.ok == 0;
      }
      pos_weight = pos > 0 ? static_cast<double>(neg) / pos : 1.0;
    }

    // ---- one step's loss ----
    struct StepOut {
      torch::Tensor loss;
      Json parts;
    };
    auto gesture_features = [&](const torch::Tensor& images, const std::vector<const HandTrainItem*>& items)
        -> StatusOr<torch::Tensor> {
      torch::Tensor heat = PredictHeat(frozen_lm, images);
      if (o.gesture_input == "kp2d") {
        GPOS_ASSIGN_OR_RETURN(std::vector<hands::DecodedHand> d, DecodeHeat(heat, codec));
        torch::Tensor f = torch::empty({static_cast<int64_t>(items.size()), 2 * kNumHandKeypoints});
        for (size_t i = 0; i < d.size(); ++i)
          for (int k = 0; k < kNumHandKeypoints; ++k) {
            f[i][2 * k] = d[i].points_px[k].x() / S - 0.5;
            f[i][2 * k + 1] = d[i].points_px[k].y() / S - 0.5;
          }
        return f;
      }
      torch::NoGradGuard g;
      nn::PoseNetOutput out = pnet->forward(images, heat);
      return (out.pose_mm / 100.0).reshape({out.pose_mm.size(0), -1});
    };
    auto step_loss = [&](const std::vector<const HandTrainItem*>& items) -> StatusOr<StepOut> {
      StepOut r;
      torch::Tensor images = ImagesTensor(items);
      if (o.model == HandModel::kLandmarks) {
        GPOS_ASSIGN_OR_RETURN(HeatBatch t, HeatTargets(items, codec));
        torch::Tensor out = lnet->forward(images.contiguous(torch::MemoryFormat::ChannelsLast));
        torch::Tensor w = t.weight.unsqueeze(-1).unsqueeze(-1);
        r.loss = ((out - t.heat).pow(2) * w).mean() * 1000.0;
        r.parts = {{"mse_x1e3", r.loss.item<double>()}};
        return r;
      }
      if (o.model == HandModel::kPose) {
        torch::Tensor heat;
        if (o.heatmaps == "truth") {
          GPOS_ASSIGN_OR_RETURN(HeatBatch t, HeatTargets(items, codec));
          heat = t.heat;
        } else {
          heat = PredictHeat(frozen_lm, images);
        }
        nn::PoseNetOutput out = pnet->forward(images, heat);
        torch::Tensor cam_m;
        torch::Tensor cam = CamTargets(items, &cam_m);
        torch::Tensor pose_l = (out.pose_mm - PoseTargets(items)).abs().mean() / 10.0;
        torch::Tensor cam_l = ((out.cam_t - cam).abs() * cam_m).sum() / (3 * cam_m.sum() + 1e-6);
        r.loss = pose_l + cam_l;
        r.parts = {{"pose_l1_cm", pose_l.item<double>()}, {"cam_l1", cam_l.item<double>()}};
        return r;
      }
      // gesture
      const int64_t n = static_cast<int64_t>(items.size());
      torch::Tensor ok = torch::zeros({n}), ok_m = torch::zeros({n});
      std::vector<int64_t> cls(n, -1);
      for (int64_t i = 0; i < n; ++i) {
        if (items[i]->ok >= 0) {
          ok[i] = static_cast<float>(items[i]->ok);
          ok_m[i] = 1;
        }
        cls[i] = items[i]->hagrid_class;
      }
      torch::Tensor logit, hagrid, pose_loss;
      if (o.gesture_input == "f_local") {
        torch::Tensor heat = PredictHeat(frozen_lm, images);
        nn::PoseNetOutput out = pnet->forward(images, heat);
        logit = out.ok_logit;
        hagrid = out.hagrid_logits;
        if (o.train_trunk && o.pose_loss_weight > 0) {
          // Over the crops with 3D truth (a 2D-only set such as HaGRID has none).
          std::vector<int64_t> idx;
          std::vector<const HandTrainItem*> with3d;
          for (int64_t i = 0; i < n; ++i)
            if (items[i]->rel_mm) idx.push_back(i), with3d.push_back(items[i]);
          if (!idx.empty()) {
            torch::Tensor sel = torch::tensor(idx);
            torch::Tensor cam_m;
            torch::Tensor cam = CamTargets(with3d, &cam_m);
            pose_loss = (out.pose_mm.index_select(0, sel) - PoseTargets(with3d)).abs().mean() / 10.0 +
                        ((out.cam_t.index_select(0, sel) - cam).abs() * cam_m).sum() / (3 * cam_m.sum() + 1e-6);
          }
        }
      } else {
        GPOS_ASSIGN_OR_RETURN(torch::Tensor f, gesture_features(images, items));
        logit = mlp->forward(f).reshape({-1});
      }
      torch::Tensor bce = torch::binary_cross_entropy_with_logits(
          logit, ok, /*weight=*/ok_m, /*pos_weight=*/torch::full({1}, pos_weight), at::Reduction::Sum) /
          (ok_m.sum() + 1e-6);
      r.loss = bce;
      r.parts = {{"bce", bce.item<double>()}};
      if (pose_loss.defined()) {
        r.loss = r.loss + o.pose_loss_weight * pose_loss;
        r.parts["pose_cam_l1"] = pose_loss.item<double>();
      }
      if (hagrid.defined() && o.hagrid18) {
        std::vector<int64_t> idx, lab;
        for (int64_t i = 0; i < n; ++i)
          if (cls[i] >= 0) {
            idx.push_back(i);
            lab.push_back(cls[i]);
          }
        if (!idx.empty()) {
          torch::Tensor ce = torch::nn::functional::cross_entropy(hagrid.index_select(0, torch::tensor(idx)),
                                                                  torch::tensor(lab));
          r.loss = r.loss + ce;
          r.parts["ce18"] = ce.item<double>();
        }
      }
      return r;
    };

    // ---- validation ----
    auto validate = [&]() -> StatusOr<Json> {
      torch::NoGradGuard g;
      if (lnet) lnet->eval();
      if (pnet) pnet->eval();
      if (mlp) mlp->eval();
      std::vector<eval::Keypoints2dInstance> kp2;
      std::vector<eval::Keypoints3dSample> kp3;
      std::vector<int> ok_labels, hagrid_labels, hagrid_pred;
      std::vector<double> ok_scores;
      const size_t bs = 64;
      for (size_t i = 0; i < val.size(); i += bs) {
        std::vector<const HandTrainItem*> items;
        for (size_t k = i; k < std::min(val.size(), i + bs); ++k) items.push_back(&val[k]);
        torch::Tensor images = ImagesTensor(items);
        if (o.model == HandModel::kLandmarks) {
          GPOS_ASSIGN_OR_RETURN(std::vector<hands::DecodedHand> d,
                                DecodeHeat(lnet->forward(images.contiguous(torch::MemoryFormat::ChannelsLast)), codec));
          for (size_t k = 0; k < items.size(); ++k) {
            eval::Keypoints2dInstance in;
            for (int j = 0; j < kNumHandKeypoints; ++j) {
              in.pred_px.push_back(CropToFrame(items[k]->frame_to_crop, d[k].points_px[j]));
              in.gt_px.push_back(CropToFrame(items[k]->frame_to_crop, items[k]->keypoints[j]));
              in.gt_visible.push_back(items[k]->weight[j]);
            }
            in.gt_box_px = items[k]->frame_box;
            kp2.push_back(std::move(in));
          }
          continue;
        }
        torch::Tensor heat = PredictHeat(frozen_lm, images);
        if (o.model == HandModel::kPose && o.heatmaps == "truth") {
          GPOS_ASSIGN_OR_RETURN(HeatBatch t, HeatTargets(items, codec));
          heat = t.heat;
        }
        // The predicted 3D pose against the truth, for the crops that have one (every pose crop).
        auto add_pose = [&](const torch::Tensor& pose_mm) {
          torch::Tensor p = pose_mm.contiguous();
          auto a = p.accessor<float, 3>();
          for (size_t k = 0; k < items.size(); ++k) {
            if (!items[k]->rel_mm) continue;
            eval::Keypoints3dSample s;
            for (int j = 0; j < kNumHandKeypoints; ++j) {
              s.gt_m.push_back((*items[k]->rel_mm)[j] * 1e-3);
              s.pred_m.push_back(Vec3d(a[k][j][0], a[k][j][1], a[k][j][2]) * 1e-3);
            }
            kp3.push_back(std::move(s));
          }
        };
        if (o.model == HandModel::kPose) {
          add_pose(pnet->forward(images, heat).pose_mm);
          continue;
        }
        torch::Tensor logit, hag;
        if (o.gesture_input == "f_local") {
          nn::PoseNetOutput out = pnet->forward(images, heat);
          logit = out.ok_logit;
          hag = out.hagrid_logits;
          if (o.train_trunk) add_pose(out.pose_mm);  // the trunk moves: watch its 3D pose too
        } else {
          GPOS_ASSIGN_OR_RETURN(torch::Tensor f, gesture_features(images, items));
          logit = mlp->forward(f).reshape({-1});
        }
        torch::Tensor prob = torch::sigmoid(logit).contiguous();
        torch::Tensor am = hag.defined() ? hag.argmax(1).contiguous() : torch::Tensor();
        for (size_t k = 0; k < items.size(); ++k) {
          if (items[k]->ok >= 0) {
            ok_labels.push_back(items[k]->ok);
            ok_scores.push_back(prob[k].item<double>());
          }
          if (am.defined() && items[k]->hagrid_class >= 0) {
            hagrid_labels.push_back(items[k]->hagrid_class);
            hagrid_pred.push_back(static_cast<int>(am[k].item<int64_t>()));
          }
        }
      }
      if (lnet) lnet->train();
      if (pnet && o.model == HandModel::kPose) pnet->train();
      if (pnet && o.model == HandModel::kGesture && o.gesture_input == "f_local") pnet->train();
      if (mlp) mlp->train();
      Json j = {{"items", val.size()}};
      if (o.model == HandModel::kLandmarks) {
        for (double thr : {0.05, 0.1, 0.2}) {
          GPOS_ASSIGN_OR_RETURN(eval::PckResult p, eval::PckAccuracy(kp2, thr));
          char key[32];
          std::snprintf(key, sizeof(key), "pck_%g", thr);
          std::string k = key;
          std::replace(k.begin(), k.end(), '.', '_');
          j[k] = p.mean;
        }
        GPOS_ASSIGN_OR_RETURN(eval::EpeResult e, eval::KeypointEpe(kp2));
        j["epe_px"] = e.mean_px;
      } else {
        // Pose: always; gesture: with --train-trunk (kp3 is empty otherwise).
        if (o.model == HandModel::kPose || !kp3.empty()) {
          GPOS_ASSIGN_OR_RETURN(eval::FreiHandResult r, eval::EvaluateFreiHand(kp3));
          j["mpjpe_mm"] = r.unaligned.mpjpe_mm();
          j["pa_mpjpe_mm"] = r.aligned.mpjpe_mm();
        }
        if (!ok_labels.empty()) {
          auto auc = eval::RocAuc(ok_labels, ok_scores);
          j["gesture_auc"] = auc.ok() ? Json(*auc) : Json();
          int64_t tp = 0, p = 0, tn = 0, n = 0;
          for (size_t k = 0; k < ok_labels.size(); ++k) {
            if (ok_labels[k] == 1) {
              ++p;
              tp += ok_scores[k] >= 0.5;
            } else {
              ++n;
              tn += ok_scores[k] < 0.5;
            }
          }
          j["gesture_tp"] = p ? static_cast<double>(tp) / p : 0.0;
          j["gesture_tn"] = n ? static_cast<double>(tn) / n : 0.0;
          j["ok_crops"] = p;
          j["not_ok_crops"] = n;
        }
        if (!hagrid_labels.empty()) {
          GPOS_ASSIGN_OR_RETURN(eval::ClassificationMetrics cm,
                                eval::EvaluateClassification(hagrid_labels, hagrid_pred, nn::kNumHagridClasses));
          j["hagrid18_f1"] = cm.weighted_f1;
          j["hagrid18_macro_f1"] = cm.macro_f1;
          j["hagrid18_accuracy"] = cm.accuracy;
        }
      }
      return j;
    };

    // ---- loop ----
    const int64_t n = static_cast<int64_t>(train.size());
    const int64_t steps_per_epoch = std::max<int64_t>(1, n / o.batch);
    const WarmupCosineSchedule schedule = WarmupCosineSchedule::Make(o.lr, steps_per_epoch * o.epochs, o.warmup_frac);
    {
      std::error_code ec;
      const auto parent = std::filesystem::path(o.out).parent_path();
      if (!parent.empty()) std::filesystem::create_directories(parent, ec);
    }
    const std::string log_path = o.out + ".log.jsonl";
    JsonlLog log(log_path);
    if (!log.ok()) return InvalidArgumentError(what + ": cannot open the log " + log_path);
    Json base_meta = {
        {"model", HandModelName(o.model)},
        {"codec", {{"input_size_px", S}, {"heatmap_size", copt.heatmap_size}, {"sigma_cells", copt.sigma_cells}}},
        {"crop", {{"scale", kHandCropScale}, {"alignment", "AlignedCropAffine (core/frame.h)"},
                  {"color", "BGR 0..255"}}},
        {"seed", o.seed},
        {"init", o.init},
        {"init_sha256", init_sha},
        {"landmarks", o.landmarks},
        {"landmarks_sha256", frozen_lm.sha256},
        {"pose", o.pose},
        {"train_data", o.data},
        {"train_items", n},
        {"val_data", o.val},
        {"hyper", {{"epochs", o.epochs}, {"batch", o.batch}, {"lr", o.lr}, {"weight_decay", o.weight_decay},
                   {"augment", o.augment}, {"heatmaps", o.heatmaps}, {"gesture_input", o.gesture_input},
                   {"pos_weight", pos_weight}, {"hagrid18", o.hagrid18}, {"threads", o.threads},
                   {"train_trunk", o.train_trunk}, {"pose_loss_weight", o.pose_loss_weight}}},
        {"augmentation", {{"low_res_low_light", o.augmentation.low_res_low_light},
                          {"rotation_deg", {o.augmentation.rotation_min_deg, o.augmentation.rotation_max_deg}},
                          {"rotation", o.augmentation.rotation},
                          {"scale_jitter", o.augmentation.scale_jitter},
                          {"shift_jitter", o.augmentation.shift_jitter_frac},
                          {"gloves", o.augmentation.gloves}, {"glove_prob", o.augmentation.glove_prob},
                          {"crop_errors", o.crop_errors},
                          {"crop_errors_n", o.augmentation.crop_errors.size()}}}};
    if (o.model == HandModel::kPose || o.model == HandModel::kGesture)
      base_meta["pose_target"] = "root-relative mm, aligned crop frame (train/hand_crops.h)";
    log.Write({{"type", "start"}, {"meta", base_meta}});
    int64_t step = 0;
    auto save = [&](int epochs_done, const Json& val_metrics) -> Status {
      Json meta = base_meta;
      meta["epochs_done"] = epochs_done;
      meta["step"] = step;
      meta["train_seconds"] = elapsed_s();
      if (!val_metrics.is_null()) meta["val"] = val_metrics;
      if (lnet) return nn::SaveLandmarkCheckpoint(o.out, lnet, meta);
      if (mlp) {
        meta["input"] = o.gesture_input;
        return nn::SaveModuleCheckpoint(o.out, *mlp, meta, kGestureMlpFormat, 1, nullptr, "gesture classifier");
      }
      const bool frozen = pnet->trunk_frozen();
      pnet->SetTrunkFrozen(false);
      Status s = nn::SavePoseCheckpoint(o.out, pnet, meta);
      pnet->SetTrunkFrozen(frozen);
      return s;
    };

    bool stop = false;
    for (int epoch = 0; epoch < o.epochs && !stop; ++epoch) {
      std::vector<int64_t> order(n);
      std::iota(order.begin(), order.end(), 0);
      std::mt19937_64 order_rng(MixSeed(o.seed, 1000 + epoch));
      std::shuffle(order.begin(), order.end(), order_rng);
      std::unique_ptr<ProgressBar> bar;
      if (!o.quiet)
        bar = std::make_unique<ProgressBar>("epoch " + std::to_string(epoch + 1) + "/" + std::to_string(o.epochs),
                                            steps_per_epoch, "step");
      double epoch_loss = 0;
      int64_t s = 0;
      for (; s < steps_per_epoch; ++s) {
        std::vector<HandTrainItem> aug;
        std::vector<const HandTrainItem*> items;
        aug.reserve(o.batch);
        for (int64_t k = 0; k < o.batch; ++k) {
          const int64_t idx = order[(s * o.batch + k) % n];
          if (o.augment) {
            std::mt19937_64 rng(MixSeed(MixSeed(o.seed, epoch), idx));
            GPOS_ASSIGN_OR_RETURN(HandTrainItem a, AugmentHandItem(train[idx], o.augmentation, rng));
            aug.push_back(std::move(a));
          } else {
            aug.push_back(train[idx]);
          }
        }
        for (const auto& a : aug) items.push_back(&a);
        const double lr = schedule.At(step);
        for (auto& g : optim.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
        optim.zero_grad();
        GPOS_ASSIGN_OR_RETURN(StepOut r, step_loss(items));
        r.loss.backward();
        torch::nn::utils::clip_grad_norm_(params, 10.0);
        optim.step();
        ++step;
        const double loss = r.loss.item<double>();
        if (!std::isfinite(loss)) return InternalError(what + ": loss is not finite at step " + std::to_string(step));
        result.step_losses.push_back(loss);
        epoch_loss += loss;
        if (bar) {
          char suffix[64];
          std::snprintf(suffix, sizeof(suffix), "loss %.4f  lr %.2e", loss, lr);
          bar->SetSuffix(suffix);
          bar->Tick();
        }
        if (step % o.log_every_steps == 0) {
          Json j = {{"type", "step"}, {"epoch", epoch}, {"step", step}, {"loss", loss}, {"lr", lr},
                    {"elapsed_s", elapsed_s()}};
          j.update(r.parts);
          log.Write(j);
        }
        if ((o.max_steps >= 0 && step >= o.max_steps) || (o.max_minutes > 0 && elapsed_s() > o.max_minutes * 60)) {
          stop = true;
          ++s;
          break;
        }
      }
      if (bar) bar->Done();
      log.Write({{"type", "epoch"}, {"epoch", epoch + 1}, {"complete", s >= steps_per_epoch},
                 {"mean_loss", epoch_loss / std::max<int64_t>(1, s)}, {"step", step}, {"elapsed_s", elapsed_s()}});
      Json vm;
      if (!val.empty()) {
        GPOS_ASSIGN_OR_RETURN(vm, validate());
        result.last_val = vm;
        Json j = vm;
        j["type"] = "val";
        j["epoch"] = epoch + 1;
        j["step"] = step;
        log.Write(j);
        Log()->info("epoch {}: val {}", epoch + 1, vm.dump());
      }
      GPOS_RETURN_IF_ERROR(save(epoch + 1, vm));
      if (s >= steps_per_epoch) result.epochs_done = epoch + 1;
    }
    result.steps = step;
    result.seconds = elapsed_s();
    log.Write({{"type", "end"}, {"step", step}, {"elapsed_s", result.seconds}});
  } catch (...) {
    return nn::StatusFromTorchException().WithContext(what);
  }
  return result;
}

}  // namespace gpos::train
