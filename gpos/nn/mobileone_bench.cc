// gpos/nn/mobileone_bench.cc: what MobileOne re-parameterisation buys for the pose net (default
// PoseNetOptions, 96 px crop + 48 px heatmaps, random weights):
//   BM_PoseTorch/<reparam>/<batch>   LibTorch eager forward, 1 thread: training form (0) vs
//                                    re-parameterised (1), batch 1 and 8 (time per batch)
//   BM_PoseOnnxDnn/<variant>         the exported ONNX (re-parameterised, BN folded) in OpenCV DNN,
//                                    1 thread, batch 1: the real-time path (budget 2 ms per hand);
//                                    variant 0 = default options, 1 = blocks {2, 4, 6},
//                                    2 = MobileOne's depth {2, 8, 10}, 3 = k = 4 branches
//   BM_PoseTrainStep/<cl>/<batch>    LibTorch forward + backward + Adam, 2 threads (items/s),
//                                    NCHW (cl = 0) or channels_last (cl = 1)
//
//   ninja -C build-nn gpos_bench_mobileone
//   build-nn/bin/gpos_bench_mobileone --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
// Numbers vary 2x between runs on the shared machines: compare within one run (PERF-NOTES.md).
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include <cstdio>
#include <filesystem>

#include "gpos/nn/detector_net.h"  // ToChannelsLast
#include "gpos/nn/onnx_test_util.h"
#include "gpos/nn/pose_net.h"

namespace gpos::nn {
namespace {

PoseNet MakeNet() {
  torch::manual_seed(1);
  PoseNet net(PoseNetOptions{});
  nn::testing::RandomizeBatchNorms(*net);
  net->eval();
  return net;
}

void BM_PoseTorch(benchmark::State& state) {
  torch::set_num_threads(1);
  const bool reparam = state.range(0) != 0;
  const int batch = static_cast<int>(state.range(1));
  PoseNet net = MakeNet();
  if (reparam) ReparameterizeMobileOne(*net);
  torch::NoGradGuard no_grad;
  const int S = net->options().input_size;
  torch::Tensor crop = torch::rand({batch, 3, S, S}) * 255.0, heat = torch::rand({batch, 21, S / 2, S / 2});
  for (int i = 0; i < 3; ++i) net->forward(crop, heat);
  for (auto _ : state) benchmark::DoNotOptimize(net->forward(crop, heat).pose_mm.data_ptr());
  state.SetItemsProcessed(state.iterations() * batch);
  state.SetLabel(reparam ? "re-parameterised" : "training form");
}
BENCHMARK(BM_PoseTorch)->ArgsProduct({{0, 1}, {1, 8}})->Unit(benchmark::kMillisecond);

// Variants for BM_PoseOnnxDnn/<i>: 0 = default options; the others show what depth and width cost.
PoseNetOptions Variant(int i) {
  PoseNetOptions o;
  if (i == 1) o.blocks = {2, 4, 6};
  if (i == 2) o.blocks = {2, 8, 10};  // MobileOne's depth
  if (i == 3) o.branches = 4;         // MobileOne-S0's k: same inference graph as 0
  return o;
}

void BM_PoseOnnxDnn(benchmark::State& state) {
  cv::setNumThreads(1);
  torch::manual_seed(1);
  PoseNet net(Variant(static_cast<int>(state.range(0))));
  nn::testing::RandomizeBatchNorms(*net);
  net->eval();
  state.SetLabel(net->options().ToJson().dump());
  const std::string path = (std::filesystem::temp_directory_path() / "gpos_bench_pose.pt").string();
  if (!SavePoseCheckpoint(path, net, Json::object()).ok()) return state.SkipWithError("save failed");
  auto loaded = LoadPoseCheckpoint(path);
  std::filesystem::remove(path);
  if (!loaded.ok()) return state.SkipWithError(loaded.status().ToString().c_str());
  auto bytes = ExportPoseOnnx(*loaded);
  if (!bytes.ok()) return state.SkipWithError(bytes.status().ToString().c_str());
  cv::dnn::Net dnn = nn::testing::ReadOnnx(*bytes);
  const int S = net->options().input_size;
  torch::Tensor crop = torch::rand({1, 3, S, S}) * 255.0, heat = torch::rand({1, 21, S / 2, S / 2});
  const std::vector<std::pair<std::string, torch::Tensor>> in = {{kPoseOnnxCrop, crop}, {kPoseOnnxHeatmaps, heat}};
  const std::vector<std::string> out = {kPoseOnnxPose, kPoseOnnxOk, kPoseOnnxHagrid, kPoseOnnxCamT};
  for (int i = 0; i < 3; ++i) nn::testing::RunOnnx(dnn, in, out);
  for (auto _ : state) benchmark::DoNotOptimize(nn::testing::RunOnnx(dnn, in, out));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PoseOnnxDnn)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

void BM_PoseTrainStep(benchmark::State& state) {
  torch::set_num_threads(2);
  const int batch = static_cast<int>(state.range(1));
  const bool cl = state.range(0) != 0;
  torch::manual_seed(1);
  PoseNet net(PoseNetOptions{});
  net->train();
  if (cl) ToChannelsLast(*net);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-4));
  const int S = net->options().input_size;
  torch::Tensor crop = torch::rand({batch, 3, S, S}) * 255.0, heat = torch::rand({batch, 21, S / 2, S / 2});
  torch::Tensor target = torch::randn({batch, 21, 3}) * 50.0;
  if (cl) {
    crop = crop.contiguous(torch::MemoryFormat::ChannelsLast);
    heat = heat.contiguous(torch::MemoryFormat::ChannelsLast);
  }
  state.SetLabel(cl ? "channels_last" : "NCHW");
  auto step = [&] {
    opt.zero_grad();
    PoseNetOutput o = net->forward(crop, heat);
    torch::Tensor loss = torch::mse_loss(o.pose_mm / 100.0, target / 100.0);
    loss.backward();
    opt.step();
  };
  step();
  for (auto _ : state) step();
  state.SetItemsProcessed(state.iterations() * batch);
}
BENCHMARK(BM_PoseTrainStep)->ArgsProduct({{0, 1}, {32}})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gpos::nn
