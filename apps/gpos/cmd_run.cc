// apps/gpos/cmd_run.cc: `gpos run --source SRC [--out DIR]` — the runtime pipeline live on a frame
// source, with the duty cycle (workflow/duty_cycle.h), per-frame results printed at a readable
// rate, and optionally an annotated video and the per-frame results as JSON lines.
//
// Live sources (openni2:, v4l2:, or --realtime) are read by a capture thread into a latest-frame
// slot (pipeline/latest_frame.h): the pipeline always works on the newest frame and the stale ones
// are dropped and counted. Recordings and the twin are processed frame by frame, none dropped.
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "apps/gpos/commands.h"
#include "gpos/core/json.h"
#include "gpos/io/frame_source.h"
#include "gpos/pipeline/draw.h"
#include "gpos/pipeline/latest_frame.h"
#include "gpos/pipeline/pipeline.h"
#include "gpos/workflow/duty_cycle.h"

namespace gpos::cli {

namespace {

struct RunArgs {
  std::string source, out;
  double print_hz = 2.0;
  int limit = -1;
  bool realtime = false;
  bool no_duty_cycle = false;
  bool quiet = false;
  double fps = 30.0;  // annotated video
  pipeline::PipelineOptions p;
  workflow::DutyCycleOptions duty;
};

bool IsLiveSpec(const std::string& spec) { return spec.rfind("openni2:", 0) == 0 || spec.rfind("v4l2:", 0) == 0; }

std::string OneLine(const pipeline::FrameResult& r, double ok_threshold) {
  char buf[256];
  if (!r.detector_ran) {
    std::snprintf(buf, sizeof(buf), "frame %6lld  t %7.3f s  idle (detector skipped)", static_cast<long long>(r.frame_id),
                  r.timestamp.seconds());
    return buf;
  }
  std::string s;
  std::snprintf(buf, sizeof(buf), "frame %6lld  t %7.3f s  %5.1f ms  technician %d patient %d", static_cast<long long>(r.frame_id),
                r.timestamp.seconds(), r.stage_ms.count("total") ? r.stage_ms.at("total") : 0.0, r.n_technician, r.n_patient);
  s = buf;
  if (r.best_hand >= 0) {
    const pipeline::HandResult& h = r.hands[r.best_hand];
    std::snprintf(buf, sizeof(buf), "  best #%lld OK %.2f%s", static_cast<long long>(h.track_id), h.est.ok_prob,
                  h.est.ok_prob >= ok_threshold ? " (OK)" : "");
    s += buf;
    if (h.est.ok_prob >= ok_threshold) {
      if (h.target_scanner_mm_smoothed) {
        const Vec3d& m = *h.target_scanner_mm_smoothed;
        std::snprintf(buf, sizeof(buf), "  target %.1f, %.1f, %.1f mm [%s]", m.x(), m.y(), m.z(), h.target_source.c_str());
        s += buf;
      } else {
        s += "  no target: " + h.no_target_reason;
      }
    }
  }
  return s;
}

Status RunLive(const RunArgs& a) {
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<io::FrameSource> src, io::OpenFrameSource(a.source));
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<pipeline::Pipeline> pipe, pipeline::Pipeline::Create(a.p));
  GPOS_RETURN_IF_ERROR(pipe->SetCalibration(src->camera(), src->T_scanner_from_camera()));
  std::cerr << "source: " << src->description() << (src->has_depth() ? "" : " (no depth: no targets)") << "\n"
            << "models: " << pipe->models().detector.path << ", " << pipe->models().landmarks.path << ", "
            << pipe->models().pose.path << " (" << pipe->Describe()["backend"].get<std::string>()
            << (a.p.verify_checksums ? ", checksums verified" : ", checksums NOT verified") << ")\n";
  if (!src->T_scanner_from_camera())
    std::cerr << "warning: the source has no T_scanner_camera: hands are found but no target is given\n";

  std::ofstream jsonl;
  cv::VideoWriter video;
  std::string video_path, jsonl_path;
  if (!a.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.out, ec);
    if (ec) return UnavailableError("run: cannot create " + a.out + ": " + ec.message());
    jsonl_path = a.out + "/results.jsonl";
    jsonl.open(jsonl_path);
    if (!jsonl) return UnavailableError("run: cannot write " + jsonl_path);
    video_path = a.out + "/annotated.avi";
    if (!video.open(video_path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), a.fps,
                    cv::Size(src->camera().width_px, src->camera().height_px)))
      return UnavailableError("run: cannot open the video writer for " + video_path + " (MJPG)");
  }

  GPOS_ASSIGN_OR_RETURN(workflow::DutyCycle duty, workflow::DutyCycle::Create(a.duty));
  const bool live = a.realtime || IsLiveSpec(a.source);
  pipeline::LatestSlot<Frame> slot;
  std::atomic<bool> stop{false};
  Status capture_status = OkStatus();
  std::thread capture;
  if (live) {
    capture = std::thread([&] {
      while (!stop) {
        auto f = src->Next();
        if (!f.ok()) {
          capture_status = f.status();
          break;
        }
        if (!*f) break;
        slot.Put(std::move(**f));
      }
      slot.Close();
    });
  }
  auto next_frame = [&]() -> StatusOr<std::optional<Frame>> {
    if (!live) return src->Next();
    std::optional<Frame> f = slot.Take(std::chrono::milliseconds(2000));
    if (!f) {
      if (!slot.closed()) return DeadlineExceededError("run: no frame from " + a.source + " for 2 s");
      return std::optional<Frame>();
    }
    return f;
  };

  int64_t n = 0, detector_runs = 0;
  double busy_ms = 0, detect_ms = 0;
  auto last_print = std::chrono::steady_clock::now() - std::chrono::hours(1);
  Status result = OkStatus();
  while (a.limit < 0 || n < a.limit) {
    auto f = next_frame();
    if (!f.ok()) {
      result = f.status();
      break;
    }
    if (!*f) break;
    const Frame& frame = **f;
    const double t = frame.timestamp.seconds();
    pipeline::FrameResult r;
    const bool run = a.no_duty_cycle || duty.ShouldRun(t);
    if (run) {
      auto pr = pipe->Process(frame);
      if (!pr.ok()) {
        result = pr.status();
        break;
      }
      r = std::move(*pr);
      ++detector_runs;
      busy_ms += r.stage_ms["total"];
      detect_ms += r.stage_ms["detect"];
      duty.Report(t, r.n_technician > 0);
    } else {
      r = pipe->Skip(frame);
    }
    ++n;
    if (jsonl) jsonl << r.ToJson().dump() << "\n";
    if (video.isOpened()) {
      cv::Mat img = frame.color.clone();
      pipeline::DrawFrameResult(r, &img, a.p.ok_threshold);
      video.write(img);
    }
    const auto now = std::chrono::steady_clock::now();
    if (!a.quiet && (a.print_hz <= 0 || std::chrono::duration<double>(now - last_print).count() >= 1.0 / a.print_hz)) {
      std::cout << OneLine(r, a.p.ok_threshold) << "\n";
      last_print = now;
    }
  }
  stop = true;
  slot.Close();
  if (capture.joinable()) capture.join();
  if (result.ok() && !capture_status.ok()) result = capture_status;
  if (video.isOpened()) video.release();

  // The duty cycle's saving: detector runs vs frames, and the compute that full rate would have
  // spent (the mean cost of a run times the skipped frames).
  const double mean_run_ms = detector_runs > 0 ? busy_ms / detector_runs : 0;
  Json summary = {{"source", src->description()},
                  {"frames", n},
                  {"pipeline_runs", detector_runs},
                  {"duty_cycle", !a.no_duty_cycle},
                  {"runs_fraction", n > 0 ? static_cast<double>(detector_runs) / n : 0.0},
                  {"compute_ms", busy_ms},
                  {"compute_ms_at_full_rate_est", mean_run_ms * n},
                  {"compute_saved_fraction", n > 0 ? 1.0 - static_cast<double>(detector_runs) / n : 0.0},
                  {"dropped_stale_frames", slot.dropped_count()},
                  {"mean_run_ms", mean_run_ms}};
  std::cerr << "summary: " << summary.dump() << "\n";
  if (!a.out.empty()) {
    GPOS_RETURN_IF_ERROR(WriteJsonFile(a.out + "/summary.json", summary));
    std::cerr << "wrote " << video_path << ", " << jsonl_path << ", " << a.out << "/summary.json\n";
  }
  return result;
}

}  // namespace

void AddRunCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("run", "Run the pipeline live on a frame source; print, and with --out write an "
                                        "annotated video and per-frame JSON lines");
  static RunArgs a;
  cmd->add_option("--source", a.source,
                  "frame source: recording:DIR (or DIR), sim:SCENARIO[?seed=S], openni2:[URI], v4l2:DEVICE, "
                  "video:FILE, tum:DIR")
      ->required();
  cmd->add_option("--out", a.out, "write annotated.avi, results.jsonl and summary.json here")->capture_default_str();
  cmd->add_option("--models", a.p.models_dir, "folder with manifest.json and the models")->capture_default_str();
  cmd->add_option("--backend", a.p.backend, "opencv (ONNX files) | torch (checkpoints)")->capture_default_str();
  cmd->add_option("--threads", a.p.threads, "backend threads per network")->capture_default_str();
  cmd->add_option("--ok-threshold", a.p.ok_threshold, "OK score threshold")->capture_default_str();
  cmd->add_option("--print-hz", a.print_hz, "result lines per second at most (0: every frame)")->capture_default_str();
  cmd->add_option("--limit", a.limit, "stop after N frames (-1: the whole source)")->capture_default_str();
  cmd->add_option("--idle-period", a.duty.idle_period_frames, "duty cycle: with no technician, run every Nth frame")
      ->capture_default_str();
  cmd->add_option("--wake-hold", a.duty.wake_hold_s, "duty cycle: stay at full rate this long after a technician (s)")
      ->capture_default_str();
  cmd->add_flag("--no-duty-cycle", a.no_duty_cycle, "run the pipeline on every frame");
  cmd->add_flag("--realtime", a.realtime, "read the source in a capture thread, dropping stale frames (on for live cameras)");
  cmd->add_flag("--no-verify-models", [](int64_t) { a.p.verify_checksums = false; },
                "run models without manifest checksums (development only)");
  cmd->add_flag("--quiet", a.quiet, "no per-frame lines");
  cmd->footer(
      "Examples:\n"
      "  gpos run --source sim:ok_hold --out runs/run_ok_hold\n"
      "  gpos run --source sim:idle --limit 300            # the duty cycle on an idle room\n"
      "  gpos run --source openni2: --out runs/live");
  cmd->callback([] {
    Status s = RunLive(a);
    if (!s.ok()) Fail(s);
  });
}

}  // namespace gpos::cli
