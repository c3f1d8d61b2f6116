// apps/gpos/cmd_bench.cc: `gpos bench models` — latency of every shipped model on each backend
// (OpenCV DNN on the ONNX file, LibTorch on the checkpoint), 1 and 2 threads, median and p99.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <thread>
#include <opencv2/core.hpp>

#include "apps/gpos/commands.h"
#include "gpos/core/json.h"
#include "gpos/eval/stats.h"
#include "gpos/stages/detector/hand_detector.h"
#include "gpos/stages/hands/hand_models.h"

namespace gpos::cli {

namespace {

struct BenchArgs {
  std::string models = "models";
  std::string json;
  int iterations = 50;
  int warmup = 5;
};

StatusOr<Json> Percentiles(const std::vector<double>& ms) {
  GPOS_ASSIGN_OR_RETURN(double median, eval::Percentile(ms, 50.0));
  GPOS_ASSIGN_OR_RETURN(double p99, eval::Percentile(ms, 99.0));
  return Json{{"median_ms", median}, {"p99_ms", p99}, {"min_ms", *std::min_element(ms.begin(), ms.end())},
              {"runs", ms.size()}};
}

Status RunBenchModels(const BenchArgs& a) {
  namespace fs = std::filesystem;
  GPOS_ASSIGN_OR_RETURN(Json manifest, ReadJsonFile((fs::path(a.models) / "manifest.json").string()));
  if (a.iterations < 1) return InvalidArgumentError("--iterations must be >= 1");
  Json out = {{"models", Json::array()}, {"hardware_threads", std::thread::hardware_concurrency()}};
  if (!manifest.contains("models") || !manifest["models"].is_array())
    return InvalidArgumentError((fs::path(a.models) / "manifest.json").string() + ": no \"models\" list");
  for (const Json& e : manifest["models"]) {
    if (e.value("task", "") != "detector") continue;  // the per-hand networks: below, together
    Json model = {{"name", e["name"]}, {"task", e["task"]}, {"runs", Json::array()}};
    for (const char* kind : {"onnx", "pt"}) {
      if (!e["files"].contains(kind)) continue;
      for (int threads : {1, 2}) {
        detector::HandDetectorOptions o;
        o.model_path = (fs::path(a.models) / e["files"][kind]["path"].get<std::string>()).string();
        o.expected_sha256 = e["files"][kind]["sha256"].get<std::string>();
        o.threads = threads;
        GPOS_ASSIGN_OR_RETURN(auto det, detector::HandDetector::Create(o));
        cv::Mat frame(480, 640, CV_8UC3);
        cv::RNG rng(1);
        rng.fill(frame, cv::RNG::UNIFORM, 0, 256);
        std::vector<double> ms;
        for (int i = 0; i < a.warmup + a.iterations; ++i) {
          const auto t0 = std::chrono::steady_clock::now();
          GPOS_RETURN_IF_ERROR(det->Process(frame).status());
          const double t = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
          if (i >= a.warmup) ms.push_back(t);
        }
        GPOS_ASSIGN_OR_RETURN(Json r, Percentiles(ms));
        r["backend"] = det->backend();
        r["threads"] = threads;
        r["batch"] = 1;
        r["input"] = "640x480 frame -> " + std::to_string(det->codec().input_width_px) + "x" +
                     std::to_string(det->codec().input_height_px);
        std::cout << e["name"].get<std::string>() << "  " << det->backend() << "  threads " << threads
                  << "  median " << r["median_ms"].get<double>() << " ms  p99 " << r["p99_ms"].get<double>() << " ms\n";
        model["runs"].push_back(r);
      }
    }
    out["models"].push_back(model);
  }
  // The per-hand stages (landmarks + pose + gesture heads) as the pipeline runs them: one thread,
  // K hands of a 640x480 frame cropped and batched through each network.
  const Json* lm = nullptr;
  const Json* pose = nullptr;
  const Json& entries = manifest["models"];  // pointers below point into the manifest itself
  for (const Json& e : entries) {
    if (e.value("task", "") == "landmarks") lm = &e;
    if (e.value("task", "") == "pose") pose = &e;
  }
  if (lm && pose) {
    hands::HandModelsOptions o;
    o.landmarks_path = (fs::path(a.models) / (*lm)["files"]["onnx"]["path"].get<std::string>()).string();
    o.landmarks_sha256 = (*lm)["files"]["onnx"]["sha256"].get<std::string>();
    o.pose_path = (fs::path(a.models) / (*pose)["files"]["onnx"]["path"].get<std::string>()).string();
    o.pose_sha256 = (*pose)["files"]["onnx"]["sha256"].get<std::string>();
    o.threads = 1;
    GPOS_ASSIGN_OR_RETURN(auto m, hands::HandModels::Create(o));
    cv::Mat frame(480, 640, CV_8UC3);
    cv::RNG rng(2);
    rng.fill(frame, cv::RNG::UNIFORM, 0, 256);
    Json model = {{"name", "hands"}, {"task", "landmarks + pose + gesture"}, {"runs", Json::array()}};
    for (int k : {1, 2, 4, 8}) {
      std::vector<double> ms;
      for (int i = 0; i < a.warmup + a.iterations; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        std::vector<hands::HandCropInput> in;
        for (int h = 0; h < k; ++h)
          in.push_back(hands::CropHand(frame, Box2d::FromXywh(60 + 60 * h, 200, 42, 42), 15.0 * h, m->input_size()));
        GPOS_RETURN_IF_ERROR(m->Run(in).status());
        const double t = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        if (i >= a.warmup) ms.push_back(t);
      }
      GPOS_ASSIGN_OR_RETURN(Json r, Percentiles(ms));
      r["backend"] = "opencv";
      r["threads"] = 1;
      r["hands"] = k;
      r["per_hand_median_ms"] = r["median_ms"].get<double>() / k;
      r["input"] = std::to_string(m->input_size()) + " px aligned crops";
      std::cout << "hands  opencv  threads 1  " << k << " hand(s)  median " << r["median_ms"].get<double>()
                << " ms  p99 " << r["p99_ms"].get<double>() << " ms  per hand " << r["per_hand_median_ms"].get<double>()
                << " ms\n";
      model["runs"].push_back(r);
    }
    out["models"].push_back(model);
  }
  if (!a.json.empty()) GPOS_RETURN_IF_ERROR(WriteJsonFile(a.json, out));
  return OkStatus();
}

}  // namespace

void AddBenchCommand(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "Measure speed");
  bench->require_subcommand(1);
  auto* cmd = bench->add_subcommand("models", "Latency of every shipped model per backend and thread count");
  static BenchArgs a;
  cmd->add_option("--models", a.models, "folder with manifest.json")->capture_default_str();
  cmd->add_option("--json", a.json, "write the results here")->capture_default_str();
  cmd->add_option("--iterations", a.iterations, "timed runs per configuration")->capture_default_str();
  cmd->add_option("--warmup", a.warmup, "untimed runs first")->capture_default_str();
  cmd->footer(
      "Each run is one whole detector stage call on a 640x480 frame: resize, network, decoding,\n"
      "NMS, association. Run it on a quiet machine; compare configurations of one run.\n"
      "Example:\n  gpos bench models --json runs/bench_models.json");
  cmd->callback([] {
    Status s = RunBenchModels(a);
    if (!s.ok()) Fail(s);
  });
}

}  // namespace gpos::cli
