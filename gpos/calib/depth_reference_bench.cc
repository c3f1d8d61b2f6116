// Google Benchmark: the per-frame depth-scale check (calib/depth_reference.h) on a 640x480 depth
// image against a reference of 8 px cells, as the run loop does it on every frame.
#include <benchmark/benchmark.h>

#include <random>

#include "gpos/calib/depth_reference.h"

namespace gpos::calib {
namespace {

cv::Mat Room(int table_x, double scale, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 3.0);
  cv::Mat d(480, 640, CV_16UC1);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) {
      double z = 2400.0 + 1.0 * y;
      if (x >= table_x && x < table_x + 200 && y >= 160 && y < 360) z = 1700.0;
      d.at<uint16_t>(y, x) = static_cast<uint16_t>(scale * (z + n(rng)));
    }
  return d;
}

void BM_EstimateDepthScale(benchmark::State& state) {
  auto ref = BuildDepthReference({Room(80, 1.0, 1), Room(240, 1.0, 2), Room(400, 1.0, 3)});
  if (!ref.ok()) {
    state.SkipWithError(ref.status().message().c_str());
    return;
  }
  const cv::Mat frame = Room(160, 1.03, 4);
  for (auto _ : state) benchmark::DoNotOptimize(EstimateDepthScale(frame, *ref));
  state.counters["room_cells"] = ref->static_cells();
}
BENCHMARK(BM_EstimateDepthScale)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gpos::calib
