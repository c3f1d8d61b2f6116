// Hand stages latency (crop + landmarks + DARK decoding + dual-input pose + gesture heads) on
// OpenCV DNN, one thread, with K hands of a 640x480 frame batched through each network, K = 1, 2,
// 4, 8: how the per-frame cost grows with the number of hands. Weights are random (the cost does
// not depend on them); the architectures are the shipped defaults (nn/landmark_net.h,
// nn/pose_net.h, 96 px crops). Counters: p50_ms and p99_ms per frame over the timed iterations,
// per_hand_p50_ms.
//
//   build/bin/gpos_bench_hands --benchmark_min_time=3
#include <benchmark/benchmark.h>

#include <chrono>
#include <filesystem>
#include <opencv2/core.hpp>

#include "gpos/eval/stats.h"
#include "gpos/nn/landmark_net.h"
#include "gpos/nn/onnx_export.h"
#include "gpos/nn/pose_net.h"
#include "gpos/stages/hands/hand_models.h"

namespace gpos::hands {
namespace {

const std::pair<std::string, std::string>& Models() {
  static const auto* m = [] {
    const auto dir = std::filesystem::temp_directory_path() / ("gpos_bench_hands_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir);
    torch::manual_seed(1);
    nn::LandmarkNet lm(nn::LandmarkNetOptions{});
    nn::PoseNet pose(nn::PoseNetOptions{});
    const std::string lpt = (dir / "lm.pt").string(), ppt = (dir / "pose.pt").string();
    const std::string lox = (dir / "landmarks.onnx").string(), pox = (dir / "pose.onnx").string();
    if (!nn::SaveLandmarkCheckpoint(lpt, lm, Json::object()).ok() || !nn::SavePoseCheckpoint(ppt, pose, Json::object()).ok() ||
        !nn::ExportModelFile(lpt, lox).ok() || !nn::ExportModelFile(ppt, pox).ok())
      std::abort();
    return new std::pair<std::string, std::string>(lox, pox);
  }();
  return *m;
}

void BM_HandStages(benchmark::State& state) {
  const int k = static_cast<int>(state.range(0));
  HandModelsOptions o;
  o.landmarks_path = Models().first;
  o.pose_path = Models().second;
  o.threads = 1;
  auto m = HandModels::Create(o);
  if (!m.ok()) {
    state.SkipWithError(m.status().message().c_str());
    return;
  }
  cv::Mat frame(480, 640, CV_8UC3);
  cv::RNG rng(3);
  rng.fill(frame, cv::RNG::UNIFORM, 0, 256);
  auto crops = [&] {
    std::vector<HandCropInput> in;
    for (int i = 0; i < k; ++i)
      in.push_back(CropHand(frame, Box2d::FromXywh(60 + 60 * i, 200, 42, 42), 15.0 * i, (*m)->input_size()));
    return in;
  };
  for (int i = 0; i < 3; ++i) (void)(*m)->Run(crops());  // warm-up
  std::vector<double> ms;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = (*m)->Run(crops());
    benchmark::DoNotOptimize(r);
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  state.counters["p50_ms"] = *eval::Percentile(ms, 50.0);
  state.counters["p99_ms"] = *eval::Percentile(ms, 99.0);
  state.counters["per_hand_p50_ms"] = *eval::Percentile(ms, 50.0) / k;
  state.SetLabel("opencv-dnn 1 thread, " + std::to_string(k) + " hand(s) batched, 96 px crops");
}

BENCHMARK(BM_HandStages)->ArgName("hands")->Arg(1)->Arg(2)->Arg(4)->Arg(8)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace gpos::hands
