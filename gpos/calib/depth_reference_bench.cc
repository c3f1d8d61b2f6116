// Google Benchmark: the per-frame depth-scale check (calib/depth_reference.h) on a 640x480 depth
// image against a reference of 8 px cells, as the run loop does it on every frame, and the camera
// pose check (calib/room_pose.h): its monitor per frame, and one solve.
#include <benchmark/benchmark.h>

#include <random>

#include "gpos/calib/depth_reference.h"
#include "gpos/calib/room_pose.h"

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

std::vector<Vec3d> Points() { return {Vec3d(-0.3, 0.2, 2.0), Vec3d(0.3, 0.2, 2.0)}; }

// gpos run's use: every frame sampled into the window, a solve every 15th (the cost per frame).
void BM_CameraMotionMonitorPerFrame(benchmark::State& state) {
  auto ref = BuildDepthReference({Room(80, 1.0, 1), Room(240, 1.0, 2), Room(400, 1.0, 3)});
  if (!ref.ok()) {
    state.SkipWithError(ref.status().message().c_str());
    return;
  }
  auto m = CameraMotionMonitor::Create(*ref, PinholeCamera::FromFov(640, 480, 60.0), Points());
  if (!m.ok()) {
    state.SkipWithError(m.status().message().c_str());
    return;
  }
  const cv::Mat frame = Room(160, 1.0, 4);
  for (auto _ : state) benchmark::DoNotOptimize(m->OnFrame(frame));
  state.counters["planar_cells"] = static_cast<double>(BuildRoomPlanes(*ref, PinholeCamera::FromFov(640, 480, 60.0)).p.size());
}
BENCHMARK(BM_CameraMotionMonitorPerFrame)->Unit(benchmark::kMillisecond);

void BM_SolveCameraMotion(benchmark::State& state) {
  auto ref = BuildDepthReference({Room(80, 1.0, 1), Room(240, 1.0, 2), Room(400, 1.0, 3)});
  if (!ref.ok()) {
    state.SkipWithError(ref.status().message().c_str());
    return;
  }
  const PinholeCamera cam = PinholeCamera::FromFov(640, 480, 60.0);
  const RoomPlanes planes = BuildRoomPlanes(*ref, cam);
  std::vector<uint16_t> now;
  SampleRoomPlanes(Room(160, 1.0, 4), *ref, planes, 0.5, &now);
  for (auto _ : state) benchmark::DoNotOptimize(SolveCameraMotion(planes, now, Points()));
  state.counters["planar_cells"] = static_cast<double>(planes.p.size());
}
BENCHMARK(BM_SolveCameraMotion)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gpos::calib
