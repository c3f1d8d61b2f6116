// gpos/sim/twin_bench.cc: Google Benchmark of the twin's per-frame cost, the figure behind
// `gpos simulate dataset` frames/s: sample a scene, build it, render, sensor models, truth, and
// the PNG encoding the dataset writer does (colour, depth, instance mask).
//
//   build/bin/gpos_bench_sim --benchmark_filter=Twin --benchmark_repetitions=5
//       --benchmark_report_aggregates_only=true   (one command line)
#include <benchmark/benchmark.h>

#include <opencv2/imgcodecs.hpp>

#include "gpos/sim/dataset.h"
#include "gpos/sim/twin.h"

namespace gpos::sim {
namespace {

void BM_TwinBenchmarkFrame(benchmark::State& state) {
  const bool encode = state.range(0) != 0;
  const int w = static_cast<int>(state.range(1)), h = static_cast<int>(state.range(2));
  int i = 0;
  std::vector<uchar> buf;
  for (auto _ : state) {
    Rng rng = Rng(7).Fork(static_cast<uint64_t>(i));
    DomainOptions d;
    d.width_px = w;
    d.height_px = h;
    SceneSpec s = SampleScene(d, DatasetIntent(DatasetTask::kBenchmark, i, rng, 0.5), rng);
    Rng sensor = rng.Fork(1);
    SimFrame f = RenderSimFrame(s, i, Timestamp{}, sensor, 1);
    if (encode) {
      cv::imencode(".png", f.frame.color, buf, DatasetPngParams(PngKind::kColor));
      cv::imencode(".png", f.frame.depth, buf, DatasetPngParams(PngKind::kDepth));
      cv::imencode(".png", f.instance, buf, DatasetPngParams(PngKind::kMask));
    }
    benchmark::DoNotOptimize(f.truth.hands.size());
    ++i;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_TwinBenchmarkFrame)
    ->Args({0, 640, 480})
    ->Args({1, 640, 480})
    ->Args({1, 1280, 720})
    ->Unit(benchmark::kMillisecond)
    ->MinTime(3.0);

void BM_TwinSampleAndBuildOnly(benchmark::State& state) {
  int i = 0;
  for (auto _ : state) {
    Rng rng = Rng(7).Fork(static_cast<uint64_t>(i++));
    SceneSpec s = SampleScene({}, DatasetIntent(DatasetTask::kBenchmark, i, rng, 0.5), rng);
    benchmark::DoNotOptimize(s.technicians.size());
  }
}
BENCHMARK(BM_TwinSampleAndBuildOnly)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gpos::sim
