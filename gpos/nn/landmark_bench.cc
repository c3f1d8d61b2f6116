// gpos/nn/landmark_bench.cc: the landmark net's two budgets (default LandmarkNetOptions, 96 px):
//   BM_LandmarkOnnxDnn            exported ONNX in OpenCV DNN, 1 thread, batch 1 (budget 2.5 ms)
//   BM_LandmarkTorchForward       LibTorch eager eval forward, 1 thread, batch 1 (reference)
//   BM_LandmarkTrainStep/<cl>/<b> forward + backward + Adam on MSE, 2 threads, batch b,
//                                 NCHW (cl = 0) or channels_last (cl = 1); items/s = crops/s
//                                 (budget >= ~150 crops/s)
//
//   ninja -C build-nn gpos_bench_landmark && build-nn/bin/gpos_bench_landmark
#include <benchmark/benchmark.h>
#include <opencv2/core.hpp>

#include <filesystem>

#include "gpos/nn/detector_net.h"  // ToChannelsLast
#include "gpos/nn/landmark_net.h"
#include "gpos/nn/onnx_test_util.h"

namespace gpos::nn {
namespace {

void BM_LandmarkOnnxDnn(benchmark::State& state) {
  cv::setNumThreads(1);
  torch::manual_seed(1);
  LandmarkNet net(LandmarkNetOptions{});
  nn::testing::RandomizeBatchNorms(*net);
  net->eval();
  const std::string path = (std::filesystem::temp_directory_path() / "gpos_bench_lmk.pt").string();
  if (!SaveLandmarkCheckpoint(path, net, Json::object()).ok()) return state.SkipWithError("save failed");
  auto loaded = LoadLandmarkCheckpoint(path);
  std::filesystem::remove(path);
  if (!loaded.ok()) return state.SkipWithError(loaded.status().ToString().c_str());
  auto bytes = ExportLandmarkOnnx(*loaded);
  if (!bytes.ok()) return state.SkipWithError(bytes.status().ToString().c_str());
  cv::dnn::Net dnn = nn::testing::ReadOnnx(*bytes);
  const int S = net->options().input_size;
  torch::Tensor crop = torch::rand({1, 3, S, S}) * 255.0;
  for (int i = 0; i < 3; ++i) nn::testing::RunOnnx(dnn, {{kLandmarkOnnxInput, crop}}, {kLandmarkOnnxOutput});
  for (auto _ : state)
    benchmark::DoNotOptimize(nn::testing::RunOnnx(dnn, {{kLandmarkOnnxInput, crop}}, {kLandmarkOnnxOutput}));
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_LandmarkOnnxDnn)->Unit(benchmark::kMillisecond);

void BM_LandmarkTorchForward(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::manual_seed(1);
  LandmarkNet net(LandmarkNetOptions{});
  net->eval();
  torch::NoGradGuard no_grad;
  torch::Tensor crop = torch::rand({1, 3, 96, 96}) * 255.0;
  for (int i = 0; i < 3; ++i) net->forward(crop);
  for (auto _ : state) benchmark::DoNotOptimize(net->forward(crop).data_ptr());
}
BENCHMARK(BM_LandmarkTorchForward)->Unit(benchmark::kMillisecond);

void BM_LandmarkTrainStep(benchmark::State& state) {
  torch::set_num_threads(2);
  const bool cl = state.range(0) != 0;
  const int batch = static_cast<int>(state.range(1));
  torch::manual_seed(1);
  LandmarkNet net(LandmarkNetOptions{});
  net->train();
  if (cl) ToChannelsLast(*net);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  torch::Tensor crop = torch::rand({batch, 3, 96, 96}) * 255.0;
  torch::Tensor target = torch::rand({batch, 21, 48, 48});
  if (cl) {
    crop = crop.contiguous(torch::MemoryFormat::ChannelsLast);
    target = target.contiguous(torch::MemoryFormat::ChannelsLast);
  }
  auto step = [&] {
    opt.zero_grad();
    torch::Tensor loss = torch::mse_loss(net->forward(crop), target);
    loss.backward();
    opt.step();
  };
  step();
  for (auto _ : state) step();
  state.SetItemsProcessed(state.iterations() * batch);
  state.SetLabel(cl ? "channels_last" : "NCHW");
}
BENCHMARK(BM_LandmarkTrainStep)->ArgsProduct({{0, 1}, {32}})->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gpos::nn
