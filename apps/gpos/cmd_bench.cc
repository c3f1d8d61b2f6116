// apps/gpos/cmd_bench.cc: `gpos bench models` — latency of every shipped model on each backend
// (OpenCV DNN on the ONNX file, LibTorch on the checkpoint), 1 and 2 threads, median and p99.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <iostream>
#include <thread>
#include <opencv2/core.hpp>

#include "apps/gpos/commands.h"
#include "apps/gpos/pipeline_flags.h"
#include "gpos/core/json.h"
#include "gpos/eval/stats.h"
#include "gpos/stages/detector/hand_detector.h"
#include "gpos/core/progress.h"
#include "gpos/pipeline/pipeline.h"
#include "gpos/sim/rng.h"
#include "gpos/sim/twin.h"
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
  // The per-hand stages (landmarks + pose + gesture heads) as the pipeline runs them: K hands of a
  // 640x480 frame cropped and batched through each network, on each backend with 1 and 2 threads.
  const Json* lm = nullptr;
  const Json* pose = nullptr;
  const Json& entries = manifest["models"];  // pointers below point into the manifest itself
  for (const Json& e : entries) {
    if (e.value("task", "") == "landmarks") lm = &e;
    if (e.value("task", "") == "pose") pose = &e;
  }
  if (lm && pose) {
    cv::Mat frame(480, 640, CV_8UC3);
    cv::RNG rng(2);
    rng.fill(frame, cv::RNG::UNIFORM, 0, 256);
    Json model = {{"name", "hands"}, {"task", "landmarks + pose + gesture"}, {"runs", Json::array()}};
    for (const char* kind : {"onnx", "pt"}) {
      if (!(*lm)["files"].contains(kind) || !(*pose)["files"].contains(kind)) continue;
      for (int threads : {1, 2}) {
        hands::HandModelsOptions o;
        o.landmarks_path = (fs::path(a.models) / (*lm)["files"][kind]["path"].get<std::string>()).string();
        o.landmarks_sha256 = (*lm)["files"][kind]["sha256"].get<std::string>();
        o.pose_path = (fs::path(a.models) / (*pose)["files"][kind]["path"].get<std::string>()).string();
        o.pose_sha256 = (*pose)["files"][kind]["sha256"].get<std::string>();
        o.threads = threads;
        GPOS_ASSIGN_OR_RETURN(auto m, hands::HandModels::Create(o));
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
          r["backend"] = m->backend();
          r["threads"] = threads;
          r["hands"] = k;
          r["batch"] = k;
          r["per_hand_median_ms"] = r["median_ms"].get<double>() / k;
          r["input"] = std::to_string(m->input_size()) + " px aligned crops";
          std::cout << "hands  " << m->backend() << "  threads " << threads << "  " << k << " hand(s)  median "
                    << r["median_ms"].get<double>() << " ms  p99 " << r["p99_ms"].get<double>() << " ms  per hand "
                    << r["per_hand_median_ms"].get<double>() << " ms\n";
          model["runs"].push_back(r);
        }
      }
    }
    out["models"].push_back(model);
  }
  if (!a.json.empty()) GPOS_RETURN_IF_ERROR(WriteJsonFile(a.json, out));
  return OkStatus();
}

struct PipelineBenchArgs {
  int hands = 1;
  std::string resolution = "640x480";
  std::string json;
  int frames = 60;      // distinct rendered frames, each processed `repeat` times
  int repeat = 3;
  int warmup = 10;
  int pool = 400;       // scenes rendered at most while looking for frames with K hands
  uint64_t seed = 7001;
  bool quiet = false;
  pipeline::PipelineOptions p;
};

// Peak resident set size of this process (VmHWM), MB; 0 when /proc is not there.
double PeakRssMb() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stod(line.substr(6)) / 1024.0;
  return 0;
}

// Frames of the digital twin (technicians holding and moving their hands over the table) in which
// the detector finds at least K technician hands; the pipeline runs on them with max_hands = K, so
// exactly K hands go through the per-hand stages of every timed frame.
Status RunBenchPipeline(const PipelineBenchArgs& a) {
  if (a.hands < 1 || a.hands > 8) return InvalidArgumentError("--hands must be in 1..8, got " + std::to_string(a.hands));
  if (a.frames < 1 || a.repeat < 1 || a.warmup < 0 || a.pool < a.frames)
    return InvalidArgumentError("bench pipeline: need --frames >= 1, --repeat >= 1, --warmup >= 0, --pool >= --frames");
  GPOS_ASSIGN_OR_RETURN(auto wh, sim::ParseResolution(a.resolution));
  pipeline::PipelineOptions po = a.p;
  po.max_hands = a.hands;
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<pipeline::Pipeline> pipe, pipeline::Pipeline::Create(po));
  sim::DomainOptions dom;
  dom.width_px = wh.first;
  dom.height_px = wh.second;
  dom.lighting = "normal";
  dom.gloves = "random";
  sim::Rng rng(a.seed);
  std::vector<Frame> frames;
  std::unique_ptr<ProgressBar> bar;
  if (!a.quiet) bar = std::make_unique<ProgressBar>("rendering frames with " + std::to_string(a.hands) + " hands", a.frames, "frames");
  int tried = 0;
  std::optional<PinholeCamera> camera;
  while (static_cast<int>(frames.size()) < a.frames && tried < a.pool) {
    ++tried;
    sim::SceneIntent in;
    in.technicians = std::min(4, (a.hands + 1) / 2 + 1);
    in.technician_ok = rng.Bernoulli(0.5);
    in.both_hands_over_table = true;  // hands over the table, in view
    sim::SceneSpec spec = sim::SampleScene(dom, in, rng);
    sim::SimFrame sf = sim::RenderSimFrame(spec, static_cast<FrameId>(frames.size()),
                                           Timestamp::FromSeconds(frames.size() / 30.0), rng, 2);
    GPOS_RETURN_IF_ERROR(pipe->SetCalibration(spec.room.camera, spec.room.T_scanner_from_camera));
    pipe->Reset();  // each candidate scene on its own
    GPOS_ASSIGN_OR_RETURN(pipeline::FrameResult r, pipe->Process(sf.frame));
    if (r.n_technician < a.hands) continue;
    camera = spec.room.camera;
    frames.push_back(std::move(sf.frame));
    if (bar) bar->Tick();
  }
  if (bar) bar->Done();
  if (frames.empty())
    return FailedPreconditionError("bench pipeline: none of " + std::to_string(tried) + " rendered scenes showed " +
                                   std::to_string(a.hands) + " technician hands to the detector; raise --pool");
  if (static_cast<int>(frames.size()) < a.frames)
    std::cerr << "bench pipeline: only " << frames.size() << " of " << tried << " scenes showed " << a.hands
              << " technician hands; timing those\n";
  // Timed: a 30 FPS-like stream of the frames, ids and timestamps increasing, tracking on.
  pipe->Reset();
  std::map<std::string, std::vector<double>> stage_ms;
  std::vector<double> latency;
  int hands_processed = 0, patient_processed = 0;
  const int total = a.warmup + static_cast<int>(frames.size()) * a.repeat;
  using Clock = std::chrono::steady_clock;
  Clock::time_point t0;
  for (int i = 0; i < total; ++i) {
    if (i == a.warmup) t0 = Clock::now();
    Frame f = frames[i % frames.size()];
    f.id = i;
    f.timestamp = Timestamp::FromSeconds(i / 30.0);
    const auto s = Clock::now();
    GPOS_ASSIGN_OR_RETURN(pipeline::FrameResult r, pipe->Process(f));
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - s).count();
    if (i < a.warmup) continue;
    latency.push_back(ms);
    for (const auto& [k, v] : r.stage_ms) stage_ms[k].push_back(v);
    for (const auto& h : r.hands)
      if (h.estimated) ++(h.technician ? hands_processed : patient_processed);
  }
  const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
  GPOS_ASSIGN_OR_RETURN(double p50, eval::Percentile(latency, 50.0));
  GPOS_ASSIGN_OR_RETURN(double p99, eval::Percentile(latency, 99.0));
  Json stages = Json::object();
  for (const auto& [k, v] : stage_ms) {
    if (k == "total") continue;
    GPOS_ASSIGN_OR_RETURN(double sp50, eval::Percentile(v, 50.0));
    GPOS_ASSIGN_OR_RETURN(double sp99, eval::Percentile(v, 99.0));
    stages[k] = Json{{"p50_ms", sp50}, {"p99_ms", sp99}};
  }
  Json out = {{"fps", static_cast<double>(latency.size()) / wall_s},
              {"latency_p50_ms", p50},
              {"latency_p99_ms", p99},
              {"stages", stages},
              {"rss_mb", PeakRssMb()},
              {"hands", a.hands},
              {"hands_per_frame", static_cast<double>(hands_processed) / static_cast<double>(latency.size())},
              // patient-marked hands through the hand models (frames with a technician's OK only)
              {"patient_hands_per_frame", static_cast<double>(patient_processed) / static_cast<double>(latency.size())},
              {"resolution", a.resolution},
              {"frames_timed", latency.size()},
              {"distinct_frames", frames.size()},
              {"threads", po.threads},
              {"hand_path", HandPathOptionsJson(po, true)},
              {"backend", pipe->Describe()["backend"]},
              {"hardware_threads", std::thread::hardware_concurrency()}};
  std::cout << out.dump(2) << "\n";
  if (!a.json.empty()) GPOS_RETURN_IF_ERROR(WriteJsonFile(a.json, out));
  return OkStatus();
}

}  // namespace

void AddBenchScenariosCommand(CLI::App* bench);  // cmd_bench_scenarios.cc

void AddBenchCommand(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "Measure speed");
  bench->require_subcommand(1);
  AddBenchScenariosCommand(bench);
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

  auto* pc = bench->add_subcommand("pipeline", "Throughput and latency of the whole runtime pipeline with K hands in view");
  static PipelineBenchArgs b;
  pc->add_option("--hands", b.hands, "technician hands in view (1..8): frames where the detector finds >= K, K processed")
      ->capture_default_str();
  pc->add_option("--resolution", b.resolution, "frame size WxH")->capture_default_str();
  pc->add_option("--json", b.json, "write the results here")->capture_default_str();
  pc->add_option("--frames", b.frames, "distinct rendered frames")->capture_default_str();
  pc->add_option("--repeat", b.repeat, "passes over the frames (timed)")->capture_default_str();
  pc->add_option("--warmup", b.warmup, "untimed frames first")->capture_default_str();
  pc->add_option("--pool", b.pool, "scenes rendered at most to find the frames")->capture_default_str();
  pc->add_option("--seed", b.seed, "scene seed")->capture_default_str();
  pc->add_option("--models", b.p.models_dir, "folder with manifest.json and the models")->capture_default_str();
  pc->add_option("--backend", b.p.backend, "opencv | torch")->capture_default_str();
  pc->add_option("--threads", b.p.threads, "backend threads per network")->capture_default_str();
  AddHandPathFlags(pc, &b.p, /*with_tracking=*/true);
  pc->add_flag("--quiet", b.quiet, "no progress bar");
  pc->footer(
      "Frames come from the digital twin; rendering is not timed. Latency is one Process call (a\n"
      "frame in memory to its targets); fps = timed frames / wall time; rss_mb is the peak resident set.\n"
      "Example:\n  gpos bench pipeline --hands 4 --json runs/bench_pipeline_4.json");
  pc->callback([] {
    Status s = RunBenchPipeline(b);
    if (!s.ok()) Fail(s);
  });
}

}  // namespace gpos::cli
