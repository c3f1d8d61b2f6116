// Detector stage latency per 640x480 frame at batch 1: resize + network + decode + NMS +
// association, on OpenCV DNN (ONNX, the real-time path) and LibTorch (the checkpoint), 1 and 2
// threads, and at three network input sizes to show how the cost grows with resolution.
// Weights are random (the cost does not depend on them); the architecture is the shipped one
// (width 32, stride 4) below 640 px input; at 640x480 the stride-8 variant (width 24, stem). Counters: p50_ms and p99_ms over the timed iterations.
//
//   build/bin/gpos_bench_detector --benchmark_min_time=3
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <opencv2/imgproc.hpp>

#include "gpos/eval/stats.h"
#include "gpos/nn/detector_net.h"
#include "gpos/nn/onnx_export.h"
#include "gpos/stages/detector/hand_detector.h"

namespace gpos::detector {
namespace {

std::string ModelFile(int input_w, bool onnx) {
  static std::map<std::pair<int, bool>, std::string> cache;
  auto key = std::make_pair(input_w, onnx);
  if (cache.count(key)) return cache[key];
  const auto dir = std::filesystem::temp_directory_path() / ("gpos_bench_detector_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  torch::manual_seed(1);
  nn::DetectorNet net(nn::DetectorNetOptions{input_w >= 640 ? 24 : 32, input_w >= 640 ? 8 : 4});
  DetectorCodecOptions c;
  c.input_width_px = input_w;
  c.input_height_px = input_w * 3 / 4;
  c.stride = input_w >= 640 ? 8 : 4;
  const std::string pt = (dir / ("det" + std::to_string(input_w) + ".pt")).string();
  if (!nn::SaveDetectorCheckpoint(pt, net, Json{{"codec", CodecOptionsToJson(c)}}).ok()) std::abort();
  const std::string ox = (dir / ("det" + std::to_string(input_w) + ".onnx")).string();
  if (!nn::ExportModelFile(pt, ox).ok()) std::abort();
  cache[std::make_pair(input_w, false)] = pt;
  cache[std::make_pair(input_w, true)] = ox;
  return cache[key];
}

void BM_DetectorFrame(benchmark::State& state) {
  const bool onnx = state.range(0) == 0;
  const int threads = static_cast<int>(state.range(1));
  const int input_w = static_cast<int>(state.range(2));
  HandDetectorOptions o;
  o.model_path = ModelFile(input_w, onnx);
  o.threads = threads;
  auto det = HandDetector::Create(o);
  if (!det.ok()) {
    state.SkipWithError(det.status().message().c_str());
    return;
  }
  cv::Mat img(480, 640, CV_8UC3);
  cv::RNG rng(3);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  for (int i = 0; i < 3; ++i) (void)(*det)->Process(img);  // warm-up
  std::vector<double> ms;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto d = (*det)->Process(img);
    benchmark::DoNotOptimize(d);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  state.counters["p50_ms"] = *eval::Percentile(ms, 50.0);  // ms holds at least one run
  state.counters["p99_ms"] = *eval::Percentile(ms, 99.0);
  state.SetLabel(std::string(onnx ? "opencv-dnn" : "libtorch") + " input " + std::to_string(input_w) + "x" +
                 std::to_string(input_w * 3 / 4));
}

BENCHMARK(BM_DetectorFrame)
    ->ArgNames({"libtorch", "threads", "input_w"})
    ->Args({0, 1, 320})
    ->Args({0, 2, 320})
    ->Args({1, 1, 320})
    ->Args({1, 2, 320})
    ->Args({0, 1, 448})
    ->Args({0, 1, 640})
    ->Args({0, 2, 640})
    ->Args({1, 1, 640})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace gpos::detector
