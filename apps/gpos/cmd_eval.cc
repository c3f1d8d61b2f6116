// apps/gpos/cmd_eval.cc: `gpos eval detector` — the detector's metrics on a twin detect set
// (definitions in docs/detector.md and gpos/train/detector_metrics.h).
#include <chrono>
#include <fstream>
#include <map>
#include <iostream>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "apps/gpos/commands.h"
#include "apps/gpos/pipeline_flags.h"
#include "gpos/core/json.h"
#include "gpos/core/progress.h"
#include "gpos/data/twin.h"
#include "gpos/eval/benchmark_metrics.h"
#include "gpos/pipeline/benchmark_eval.h"
#include "gpos/stages/detector/draw.h"
#include "gpos/stages/detector/hand_detector.h"
#include "gpos/train/detector_metrics.h"
#include "gpos/train/detector_trainer.h"
#include "gpos/train/hand_eval.h"

namespace gpos::cli {

namespace {

struct EvalArgs {
  std::string data, model, json, sha256, draw_dir, crop_errors;
  int draw = 8;
  float score_threshold = 0.3f;
  int threads = 1, batch = 8, limit = -1;
};

// Truth in green (hands; ignored hands dashed grey), detections at the operating point in red
// (technician hands), orange (patient hands), blue (bodies), white (bed), each hand with its angle
// arrow and a line to the body it was attached to.
Status DrawDetections(const cv::Mat& img, const data::DetectionSample& s, const std::vector<detector::Detection>& dets,
                      const EvalArgs& a, size_t idx) {
  cv::Mat out = img.clone();
  auto rect = [](const Box2d& b) { return cv::Rect(cv::Point(int(b.x0), int(b.y0)), cv::Point(int(b.x1), int(b.y1))); };
  for (const auto& o : s.objects) {
    if (o.category != data::kHand) continue;
    const bool ignored = o.visible_fraction < data::kMinVisibleFraction;
    cv::rectangle(out, rect(o.box), ignored ? cv::Scalar(128, 128, 128) : cv::Scalar(0, 220, 0), 1);
  }
  detector::DrawDetections(dets, a.score_threshold, &out);
  std::error_code ec;
  std::filesystem::create_directories(a.draw_dir, ec);
  char name[32];
  std::snprintf(name, sizeof(name), "/%06zu.png", idx);
  if (!cv::imwrite(a.draw_dir + name, out)) return DataLossError("eval detector: cannot write " + a.draw_dir + name);
  return OkStatus();
}

Status RunEvalDetector(const EvalArgs& a) {
  GPOS_ASSIGN_OR_RETURN(std::vector<data::DetectionSample> samples, train::LoadDetectionSamples(a.data));
  if (samples.empty()) return InvalidArgumentError("eval detector: data set " + a.data + " has no images");
  if (a.limit >= 0 && static_cast<int>(samples.size()) > a.limit) samples.resize(a.limit);
  detector::HandDetectorOptions o;
  o.model_path = a.model;
  o.expected_sha256 = a.sha256;
  o.score_threshold = 0.05f;  // low for mAP; the operating point applies in the metrics
  o.threads = a.threads;
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<detector::HandDetector> det, detector::HandDetector::Create(o));
  std::vector<std::vector<detector::Detection>> dets;
  ProgressBar bar("eval detector", static_cast<int64_t>(samples.size()), "img");
  const auto t0 = std::chrono::steady_clock::now();
  for (size_t i = 0; i < samples.size(); i += a.batch) {
    std::vector<cv::Mat> imgs;
    for (size_t k = i; k < std::min(samples.size(), i + a.batch); ++k) {
      cv::Mat m = cv::imread(samples[k].image_path, cv::IMREAD_COLOR);
      if (m.empty()) return NotFoundError("eval detector: cannot read image " + samples[k].image_path);
      imgs.push_back(m);
    }
    GPOS_ASSIGN_OR_RETURN(auto d, det->ProcessBatch(imgs));
    for (size_t k = 0; k < d.size(); ++k) {
      const size_t idx = i + k;
      if (!a.draw_dir.empty() && static_cast<int>(idx) < a.draw)
        GPOS_RETURN_IF_ERROR(DrawDetections(imgs[k], samples[idx], d[k], a, idx));
    }
    for (auto& x : d) dets.push_back(std::move(x));
    bar.Tick(static_cast<int64_t>(imgs.size()));
  }
  bar.Done();
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  train::DetectorMetricsOptions mo;
  mo.score_threshold = a.score_threshold;
  GPOS_ASSIGN_OR_RETURN(train::DetectorMetrics m, train::EvaluateDetector(samples, dets, mo));
  Json j = m.ToJson();
  j["model"] = {{"path", a.model}, {"sha256", det->sha256()}};
  j["data"] = a.data;
  j["score_threshold"] = a.score_threshold;
  j["seconds"] = secs;
  std::cout << j.dump(2) << "\n";
  if (!a.json.empty()) GPOS_RETURN_IF_ERROR(WriteJsonFile(a.json, j));
  if (!a.crop_errors.empty()) {
    if (m.crop_errors.empty())
      return FailedPreconditionError("eval detector: no detected hand with a true angle: nothing for " + a.crop_errors);
    GPOS_RETURN_IF_ERROR(train::WriteCropGeometryErrors(a.crop_errors, m.crop_errors));
    std::cerr << "wrote " << a.crop_errors << ": " << m.crop_errors.size() << " crop errors\n";
  }
  return OkStatus();
}

struct BenchmarkArgs {
  pipeline::BenchmarkEvalOptions e;
  std::string json, roc;
};

Status RunEvalBenchmark(const BenchmarkArgs& a) {
  GPOS_ASSIGN_OR_RETURN(pipeline::BenchmarkEvalResult r, pipeline::EvaluateBenchmark(a.e));
  std::cout << r.summary.dump(2) << "\n";
  if (!a.json.empty()) GPOS_RETURN_IF_ERROR(WriteJsonFile(a.json, r.summary));
  if (!a.roc.empty()) {
    if (!r.metrics.roc) return FailedPreconditionError("eval benchmark: --roc needs both okay and non-okay frames");
    const std::string name = std::filesystem::path(a.e.data).lexically_normal().filename().string();
    GPOS_RETURN_IF_ERROR(eval::WriteRocPng(a.roc, *r.metrics.roc, "OK, image level: " + name,
                                           r.summary["threshold"].get<double>()));
    std::cerr << "wrote " << a.roc << "\n";
  }
  return OkStatus();
}

}  // namespace

void AddEvalCommand(CLI::App& app) {
  auto* ev = app.add_subcommand("eval", "Evaluate the networks");
  ev->require_subcommand(1);
  ev->footer("Examples:\n  gpos eval detector --data data/det_val --model models/detector.pt --json runs/eval.json\n"
             "  gpos eval hands --data data/hands_held_dark --models models --json runs/eval_hands.json");
  auto* cmd = ev->add_subcommand("detector", "Hand mAP, angle error, association, patient filter, Det rate");
  static EvalArgs a;
  cmd->add_option("--data", a.data, "twin detect set (gpos simulate dataset --task detect), or coco-wholebody:ANNOTATIONS.json@IMAGE_ROOT")->required();
  cmd->add_option("--model", a.model, "detector model (.pt)")->required();
  cmd->add_option("--json", a.json, "write the metrics here too")->capture_default_str();
  cmd->add_option("--sha256", a.sha256, "expected sha256 of the model file ('' = do not check)")
      ->capture_default_str();
  cmd->add_option("--score-threshold", a.score_threshold,
                  "operating point for angle/assoc/patient/det_rate (mAP uses every detection >= 0.05)")
      ->capture_default_str();
  cmd->add_option("--threads", a.threads, "LibTorch threads")->capture_default_str();
  cmd->add_option("--batch", a.batch, "images per forward pass")->capture_default_str();
  cmd->add_option("--draw-dir", a.draw_dir, "write annotated images here (truth green, detections red/orange/blue)")
      ->capture_default_str();
  cmd->add_option("--draw", a.draw, "how many images to draw with --draw-dir")->capture_default_str();
  cmd->add_option("--limit", a.limit, "evaluate only the first N images (-1: all)")->capture_default_str();
  cmd->add_option("--crop-errors", a.crop_errors,
                  "write, per detected hand, how its crop differs from the true box's crop (JSON lines: angle_deg, "
                  "scale, shift, iou): `gpos train landmarks|pose|gesture --crop-errors` and `gpos eval hands "
                  "--crop-errors` replay them")
      ->capture_default_str();
  cmd->footer(
      "Examples:\n"
      "  gpos eval detector --data data/det_heldout_dark --model models/detector-1a2b3c4d_20261213.pt "
      "--json runs/eval_dark.json\n"
      "  gpos eval detector --data data/det_errors --model models/detector.onnx --crop-errors runs/crop_errors.jsonl");
  cmd->callback([] {
    if (a.batch <= 0) return Fail(InvalidArgumentError("--batch must be > 0"));
    Status s = RunEvalDetector(a);
    if (!s.ok()) Fail(s);
  });

  auto* hc = ev->add_subcommand("hands", "2D PCK / EPE, 3D MPJPE / PA-MPJPE, OK AUC / TP / TN, HaGRID-18 F1 of the "
                                         "runtime hand models on hand crops");
  static train::EvalHandsOptions h;
  static std::string json;
  hc->add_option("--data", h.data, "hand crops: a `gpos simulate dataset --task hands` folder, hanco:ROOT or "
                 "hagrid:ANNOTATIONS_DIR@IMAGES_DIR")->required();
  hc->add_option("--models", h.models, "folder with landmarks.onnx and pose.onnx (checksums from its manifest.json)")
      ->capture_default_str();
  hc->add_option("--landmarks", h.landmarks_path, "landmark ONNX model instead of MODELS/landmarks.onnx (not checksummed)")
      ->capture_default_str();
  hc->add_option("--pose", h.pose_path, "pose ONNX model instead of MODELS/pose.onnx (not checksummed)")
      ->capture_default_str();
  hc->add_option("--json", json, "write the metrics here too")->capture_default_str();
  hc->add_option("--threads", h.threads, "OpenCV DNN threads")->capture_default_str();
  hc->add_option("--batch", h.batch, "hands per forward pass")->capture_default_str();
  hc->add_option("--limit", h.limit, "evaluate only the first N crops (-1: all)")->capture_default_str();
  hc->add_option("--draw", h.draw, "write a contact sheet of the first crops with their predictions (PNG)")
      ->capture_default_str();
  hc->add_option("--draw-count", h.draw_count, "crops on the contact sheet")->capture_default_str();
  hc->add_option("--scores", h.scores, "write one JSON line per crop here: id, gesture, is_ok, ok_score, thumb_index_tip_mm (for ROC / threshold studies)")
      ->capture_default_str();
  hc->add_flag("--quiet", h.quiet, "no progress bars");
  hc->add_option("--crop-errors", h.crop_errors,
                 "place each crop as the detector would: apply one of these measured errors (`gpos eval detector "
                 "--crop-errors`) to it ('' = true-box crops)")
      ->capture_default_str();
  hc->add_option("--crop-error-seed", h.crop_error_seed, "which error each crop gets")->capture_default_str();
  hc->footer(
      "Examples:\n"
      "  gpos eval hands --data data/hands_held_dark --models models --json runs/eval_hands_dark.json\n"
      "  gpos eval hands --data data/hands_held_gloves --models models --draw docs/images/hands_gloves.png\n"
      "  gpos eval hands --data data/hands_held_dim --models models --crop-errors runs/crop_errors_held.jsonl");
  auto* bc = ev->add_subcommand("benchmark", "The paper's Table 1 metrics of the whole runtime pipeline on a benchmark "
                                             "folder: Det, TP, TN, RMSE px, AUC, FPS, target error in scanner mm");
  static BenchmarkArgs b;
  bc->add_option("--data", b.e.data, "benchmark folder (gpos simulate dataset --task benchmark)")->required();
  bc->add_option("--json", b.json, "write the metrics here too")->capture_default_str();
  bc->add_option("--roc", b.roc, "write the ROC curve of the image-level score here (PNG)")->capture_default_str();
  bc->add_option("--models", b.e.pipeline.models_dir, "folder with manifest.json and the models")->capture_default_str();
  bc->add_option("--backend", b.e.pipeline.backend, "opencv (ONNX files) | torch (checkpoints)")->capture_default_str();
  bc->add_option("--threads", b.e.pipeline.threads, "backend threads per network")->capture_default_str();
  bc->add_option("--ok-threshold", b.e.pipeline.ok_threshold,
                 "OK score threshold T for TP / TN (0: the models' operating point, manifest.json)")->capture_default_str();
  bc->add_option("--detector-threshold", b.e.pipeline.detector_threshold, "detection score threshold")->capture_default_str();
  AddHandPathFlags(bc, &b.e.pipeline, /*with_tracking=*/false);  // each frame on its own
  bc->add_option("--limit", b.e.limit, "evaluate only the first N frames (-1: all)")->capture_default_str();
  bc->add_option("--results", b.e.results, "write every frame's result here (JSON lines)")->capture_default_str();
  bc->add_option("--draw-dir", b.e.draw_dir, "write annotated frames here (truth ring centre magenta)")->capture_default_str();
  bc->add_option("--draw", b.e.draw, "how many frames to draw with --draw-dir")->capture_default_str();
  bc->add_flag("--quiet", b.e.quiet, "no progress bar");
  bc->footer(
      "FPS counts the pipeline's own time per frame (detector to target), not PNG decoding.\n"
      "Examples:\n"
      "  gpos simulate dataset --task benchmark --count 400 --seed 9201 --lighting dark --out data/bench_dark\n"
      "  gpos eval benchmark --data data/bench_dark --json runs/bench_dark.json --roc docs/images/roc_dark.png");
  bc->callback([] {
    Status s = RunEvalBenchmark(b);
    if (!s.ok()) Fail(s);
  });

  hc->callback([] {
    auto r = train::EvaluateHands(h);
    if (!r.ok()) return Fail(r.status());
    std::cout << r->dump(2) << "\n";
    if (!json.empty()) {
      Status s = WriteJsonFile(json, *r);
      if (!s.ok()) return Fail(s);
    }
  });
}

}  // namespace gpos::cli
