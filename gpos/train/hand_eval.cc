// gpos/train/hand_eval.cc: see the header.
#include "gpos/train/hand_eval.h"

#include <array>
#include <chrono>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/core/progress.h"
#include "gpos/eval/classification.h"
#include "gpos/eval/keypoints2d.h"
#include "gpos/eval/keypoints3d.h"
#include "gpos/eval/roc.h"
#include "gpos/stages/hands/hand_models.h"
#include "gpos/train/hand_crops.h"

namespace gpos::train {

namespace {

// The manifest's sha256 of models/<file>, "" when there is no manifest entry.
std::string ManifestSha(const std::string& dir, const std::string& file) {
  const std::string path = (std::filesystem::path(dir) / "manifest.json").string();
  auto j = ReadJsonFile(path);
  if (!j.ok()) return "";
  const Json models = j->value("models", Json::array());  // named: a temporary's items() would dangle
  for (const Json& m : models) {
    const Json files = m.value("files", Json::object());
    for (const auto& [kind, f] : files.items())
      if (f.value("path", "") == file) return f.value("sha256", "");
  }
  return "";
}

// A grid of crops, each with its predicted skeleton (green: confident, red: not), the OK
// probability, and a green / red frame for right / wrong OK decisions.
Status DrawSheet(const std::vector<HandTrainItem>& items, const std::vector<hands::HandEstimate>& est,
                 const std::string& path, int count) {
  const int n = std::min<int>(count, static_cast<int>(est.size()));
  if (n == 0) return OkStatus();
  const int S = items[0].image.cols, cell = 2 * S, cols = 8, rows = (n + cols - 1) / cols;
  cv::Mat sheet(rows * cell, cols * cell, CV_8UC3, cv::Scalar(40, 40, 40));
  const auto& parents = HandKeypointParents();
  for (int i = 0; i < n; ++i) {
    cv::Mat big;
    cv::resize(items[i].image, big, cv::Size(cell, cell), 0, 0, cv::INTER_NEAREST);
    auto P = [&](const Vec2d& p) { return cv::Point(int(p.x() * 2), int(p.y() * 2)); };
    for (int k = 1; k < kNumHandKeypoints; ++k)
      cv::line(big, P(est[i].keypoints_crop_px[parents[k]]), P(est[i].keypoints_crop_px[k]),
               est[i].confidence[k] > 0.3f ? cv::Scalar(0, 230, 0) : cv::Scalar(0, 0, 230), 1, cv::LINE_AA);
    char t[32];
    std::snprintf(t, sizeof(t), "ok %.2f", est[i].ok_prob);
    cv::putText(big, t, cv::Point(3, 14), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    if (items[i].ok >= 0) {
      const bool right = (est[i].ok_prob >= 0.5) == (items[i].ok == 1);
      cv::rectangle(big, cv::Rect(0, 0, cell, cell), right ? cv::Scalar(0, 200, 0) : cv::Scalar(0, 0, 255), 2);
    }
    big.copyTo(sheet(cv::Rect((i % cols) * cell, (i / cols) * cell, cell, cell)));
  }
  std::error_code ec;
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  if (!cv::imwrite(path, sheet)) return DataLossError("eval hands: cannot write " + path);
  return OkStatus();
}

}  // namespace

StatusOr<Json> EvaluateHands(const EvalHandsOptions& o) {
  if (o.data.empty()) return InvalidArgumentError("eval hands: --data is required");
  if (o.models.empty() && (o.landmarks_path.empty() || o.pose_path.empty()))
    return InvalidArgumentError("eval hands: --models (or both --landmarks and --pose) is required");
  if (o.batch <= 0) return InvalidArgumentError("eval hands: --batch must be > 0");
  hands::HandModelsOptions mo;
  mo.landmarks_path = o.landmarks_path.empty() ? (std::filesystem::path(o.models) / "landmarks.onnx").string() : o.landmarks_path;
  mo.pose_path = o.pose_path.empty() ? (std::filesystem::path(o.models) / "pose.onnx").string() : o.pose_path;
  if (!o.models.empty()) {
    if (o.landmarks_path.empty()) mo.landmarks_sha256 = ManifestSha(o.models, "landmarks.onnx");
    if (o.pose_path.empty()) mo.pose_sha256 = ManifestSha(o.models, "pose.onnx");
  }
  mo.threads = o.threads;
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<hands::HandModels> models, hands::HandModels::Create(mo));
  const int S = models->input_size();
  GPOS_ASSIGN_OR_RETURN(std::vector<data::HandSample> samples, LoadHandSamples(o.data));
  if (samples.empty()) return InvalidArgumentError("eval hands: --data " + o.data + " has no hand samples");
  if (o.limit >= 0 && static_cast<int>(samples.size()) > o.limit) samples.resize(o.limit);
  GPOS_ASSIGN_OR_RETURN(std::vector<HandTrainItem> items, PrepareHandItems(samples, S, 2, "eval set", o.quiet));
  if (!o.crop_errors.empty()) {
    HandAugmentOptions place;  // geometry only: the measured error, nothing uniform, no colour
    place.low_res_low_light = false;
    place.gloves = false;
    place.rotation_min_deg = place.rotation_max_deg = 0;
    GPOS_ASSIGN_OR_RETURN(place.crop_errors, LoadCropGeometryErrors(o.crop_errors));
    for (size_t i = 0; i < items.size(); ++i) {
      std::mt19937_64 rng(o.crop_error_seed * 0x9E3779B97F4A7C15ull + i);
      GPOS_ASSIGN_OR_RETURN(items[i], AugmentHandItem(items[i], place, rng));
    }
  }

  std::vector<hands::HandEstimate> est;
  std::unique_ptr<ProgressBar> bar;
  if (!o.quiet) bar = std::make_unique<ProgressBar>("eval hands", static_cast<int64_t>(items.size()), "crop");
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < items.size(); i += o.batch) {
    std::vector<hands::HandCropInput> in;
    for (size_t k = i; k < std::min(items.size(), i + o.batch); ++k) in.push_back({items[k].image, items[k].frame_to_crop});
    GPOS_ASSIGN_OR_RETURN(std::vector<hands::HandEstimate> e, models->Run(in));
    for (auto& x : e) est.push_back(std::move(x));
    if (bar) bar->Tick(static_cast<int64_t>(in.size()));
  }
  if (bar) bar->Done();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::vector<eval::Keypoints2dInstance> kp2;
  std::vector<eval::Keypoints3dSample> kp3;
  std::vector<int> ok_labels, hag_labels, hag_pred;
  std::vector<double> ok_scores;
  for (size_t i = 0; i < items.size(); ++i) {
    const HandTrainItem& it = items[i];
    eval::Keypoints2dInstance in;
    for (int k = 0; k < kNumHandKeypoints; ++k) {
      in.pred_px.push_back(est[i].keypoints_frame_px[k]);
      in.gt_px.push_back(CropToFrame(it.frame_to_crop, it.keypoints[k]));
      in.gt_visible.push_back(it.weight[k]);
    }
    in.gt_box_px = it.frame_box;
    kp2.push_back(std::move(in));
    if (it.rel_mm) {
      eval::Keypoints3dSample s;
      for (int k = 0; k < kNumHandKeypoints; ++k) {
        s.gt_m.push_back((*it.rel_mm)[k] * 1e-3);  // aligned frame; the same rotation as the prediction's
        s.pred_m.push_back(est[i].pose_aligned_mm[k] * 1e-3);
      }
      kp3.push_back(std::move(s));
    }
    if (it.ok >= 0) {
      ok_labels.push_back(it.ok);
      ok_scores.push_back(est[i].ok_prob);
    }
    if (it.hagrid_class >= 0) {
      hag_labels.push_back(it.hagrid_class);
      hag_pred.push_back(est[i].hagrid_class);
    }
  }
  Json j = {{"data", o.data},
            {"crop_errors", o.crop_errors.empty() ? Json(nullptr) : Json(o.crop_errors)},
            {"landmarks_model", mo.landmarks_path},
            {"landmarks_sha256", models->landmarks_sha256()},
            {"pose_model", mo.pose_path},
            {"pose_sha256", models->pose_sha256()},
            {"n_crops", items.size()},
            {"seconds", secs},
            {"ms_per_hand", 1000.0 * secs / std::max<size_t>(1, items.size())},
            {"batch", o.batch},
            {"threads", o.threads}};
  for (double thr : {0.05, 0.1, 0.2}) {
    GPOS_ASSIGN_OR_RETURN(eval::PckResult p, eval::PckAccuracy(kp2, thr));
    j[thr == 0.05 ? "pck_0_05" : thr == 0.1 ? "pck_0_1" : "pck_0_2"] = p.num_valid_keypoints ? Json(p.mean) : Json();
  }
  GPOS_ASSIGN_OR_RETURN(eval::EpeResult epe, eval::KeypointEpe(kp2));
  j["epe_px"] = epe.num_valid ? Json(epe.mean_px) : Json();
  j["n_3d"] = kp3.size();
  j["mpjpe_mm"] = Json();
  j["pa_mpjpe_mm"] = Json();
  if (!kp3.empty()) {
    GPOS_ASSIGN_OR_RETURN(eval::FreiHandResult r, eval::EvaluateFreiHand(kp3));
    j["mpjpe_mm"] = r.unaligned.mpjpe_mm();
    j["pa_mpjpe_mm"] = r.aligned.mpjpe_mm();
  }
  int64_t pos = 0, neg = 0, tp = 0, tn = 0;
  for (size_t k = 0; k < ok_labels.size(); ++k) {
    if (ok_labels[k] == 1) {
      ++pos;
      tp += ok_scores[k] >= 0.5;
    } else {
      ++neg;
      tn += ok_scores[k] < 0.5;
    }
  }
  j["n_ok"] = pos;
  j["n_not_ok"] = neg;
  j["gesture_tp"] = pos ? Json(static_cast<double>(tp) / pos) : Json();
  j["gesture_tn"] = neg ? Json(static_cast<double>(tn) / neg) : Json();
  j["gesture_auc"] = Json();
  if (pos > 0 && neg > 0) {
    GPOS_ASSIGN_OR_RETURN(double auc, eval::RocAuc(ok_labels, ok_scores));
    j["gesture_auc"] = auc;
  }
  // Per true gesture: how many crops, and the share the OK head calls OK at 0.5 (for "ok" that is
  // the TP rate, for every other gesture its false-OK rate: the hard negatives such as almost_ok
  // and pinch_curled are the ones that matter for safety).
  {
    std::map<std::string, std::array<double, 3>> by;  // n, called OK, sum of scores
    for (size_t i = 0; i < items.size(); ++i) {
      if (items[i].ok < 0 || items[i].gesture.empty()) continue;
      auto& a = by[items[i].gesture];
      a[0] += 1;
      a[1] += est[i].ok_prob >= 0.5;
      a[2] += est[i].ok_prob;
    }
    Json g = Json::object();
    for (const auto& [name, a] : by)
      g[name] = {{"n", static_cast<int64_t>(a[0])}, {"ok_rate", a[1] / a[0]}, {"mean_ok_score", a[2] / a[0]}};
    j["ok_rate_by_gesture"] = g;
  }
  j["n_hagrid"] = hag_labels.size();
  j["hagrid18_f1"] = Json();
  j["hagrid18_macro_f1"] = Json();
  if (!hag_labels.empty()) {
    GPOS_ASSIGN_OR_RETURN(eval::ClassificationMetrics cm,
                          eval::EvaluateClassification(hag_labels, hag_pred, hands::kNumHagridClasses));
    j["hagrid18_f1"] = cm.weighted_f1;
    j["hagrid18_macro_f1"] = cm.macro_f1;
  }
  if (!o.draw.empty()) GPOS_RETURN_IF_ERROR(DrawSheet(items, est, o.draw, o.draw_count));
  if (!o.scores.empty()) {
    std::string text;
    for (size_t i = 0; i < items.size(); ++i) {
      Json line = {{"id", items[i].id}, {"gesture", items[i].gesture},
                   {"is_ok", items[i].ok < 0 ? Json(nullptr) : Json(items[i].ok == 1)}, {"ok_score", est[i].ok_prob},
                   // the predicted 3D thumb-tip to index-tip distance (ring closure), mm
                   {"thumb_index_tip_mm", (est[i].pose_aligned_mm[kThumbTip] - est[i].pose_aligned_mm[kIndexTip]).norm()}};
      text += line.dump() + "\n";
    }
    GPOS_RETURN_IF_ERROR(WriteTextFileAtomic(o.scores, text).WithContext("eval hands: --scores"));
  }
  return j;
}

}  // namespace gpos::train
