// apps/gpos/run_loop.cc: see the header.
//
// Live sources (openni2:, v4l2:, or --realtime) are read by a capture thread into a latest-frame
// slot (pipeline/latest_frame.h): the pipeline always works on the newest frame and the stale ones
// are dropped and counted. Recordings and the twin are processed frame by frame, none dropped.
#include "apps/gpos/run_loop.h"

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <thread>

#include "gpos/eval/stats.h"
#include "gpos/io/frame_source.h"
#include "gpos/pipeline/draw.h"
#include "gpos/pipeline/latest_frame.h"
#include "gpos/workflow/audit_log.h"
#include "gpos/workflow/confirmation.h"

namespace gpos::cli {

namespace {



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

// The perception's result reduced to what the confirmation workflow reads (confirmation.h).
workflow::WorkflowObservation ToObservation(const pipeline::FrameResult& r, bool camera_healthy) {
  workflow::WorkflowObservation o;
  o.t = r.timestamp;
  o.frame = r.frame_id;
  o.camera_healthy = camera_healthy;
  for (const pipeline::HandResult& h : r.hands) {
    workflow::HandCandidate c;
    c.track_id = h.track_id;
    c.technician = h.technician;
    c.ok_score = h.estimated ? h.est.ok_prob : 0.0;
    c.ok = h.ok;
    c.target_scanner_mm = h.target_scanner_mm_smoothed;
    c.target_from_depth = h.target_source == "depth";
    c.depth_valid_fraction = h.depth.valid_fraction;
    c.hand_height_mm = h.hand_height_mm;
    o.hands.push_back(c);
  }
  return o;
}

// Prints workflow events as they happen.
class PrintSink : public workflow::EventSink {
 public:
  explicit PrintSink(bool quiet) : quiet_(quiet) {}
  void OnEvent(const workflow::WorkflowEvent& e) override {
    events.push_back(Json{{"t_s", e.t.seconds()}, {"kind", e.kind}, {"reason", e.reason}, {"state", e.state}});
    if (quiet_) return;
    std::cout << "workflow " << e.kind << (e.reason.empty() ? "" : " (" + e.reason + ")") << " at "
              << e.t.seconds() << " s -> " << e.state << "\n";
  }
  Json events = Json::array();

 private:
  bool quiet_;
};

}  // namespace

StatusOr<Json> RunPipelineOnSource(const RunArgs& a) {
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
  // The confirmation workflow on the perception's results. No table is connected yet (the table
  // link comes with issue 6's motion gate): a confirmed request is reported and then cancelled
  // with "no table connected", so nothing can move.
  GPOS_ASSIGN_OR_RETURN(workflow::ConfirmationMachine fsm, workflow::ConfirmationMachine::Create(a.confirmation));
  PrintSink print_sink(a.quiet);
  fsm.AddSink(&print_sink);
  std::unique_ptr<workflow::AuditLog> audit;
  if (!a.out.empty()) {
    workflow::AuditHeader h;
    h.software = std::string("gpos run");
    h.models = pipe->Describe();
    h.calibration = Json{{"source", src->description()}, {"has_T_scanner_camera", src->T_scanner_from_camera().has_value()}};
    h.config = a.confirmation.ToJson();
    GPOS_ASSIGN_OR_RETURN(audit, workflow::AuditLog::Open(a.out + "/audit.jsonl", Timestamp{}, h));
    fsm.AddSink(audit.get());
  }
  std::optional<workflow::MotionRequest> confirmed;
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

  // Ground truth, where the source has it and frames are not dropped: the target error against the
  // truth surface point through the ring over the frames whose best hand gave an OK target.
  const bool truth = !live && src->has_truth();
  std::vector<double> target_err;
  std::map<int64_t, int> ok_tracks;
  int ok_frames = 0;
  double key_score = -1;
  cv::Mat keyframe;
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
      const workflow::Decision d = fsm.Observe(ToObservation(r, /*camera_healthy=*/true));
      if (d.kind == workflow::Decision::Kind::kStartMotion && d.request) {
        if (!confirmed) confirmed = d.request;
        if (!a.quiet)
          std::cout << "workflow: would move the table to bring (" << d.request->target_scanner_mm.transpose()
                    << ") mm to the isocentre; no table connected, nothing moves\n";
        fsm.Cancel(frame.timestamp, "no table connected");
      }
    } else {
      r = pipe->Skip(frame);
    }
    ++n;
    const pipeline::HandResult* best = r.best_hand >= 0 ? &r.hands[r.best_hand] : nullptr;
    if (best && best->ok) {
      ++ok_frames;
      ++ok_tracks[best->track_id];
      if (truth && best->target_source == "depth") {
        const std::optional<Json> t = src->TruthForLastFrame();
        if (t && t->contains("surface_scanner_mm") && (*t)["surface_scanner_mm"].is_array()) {
          const Json& v = (*t)["surface_scanner_mm"];
          const Vec3d truth_mm(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
          target_err.push_back((*best->target_scanner_mm_smoothed - truth_mm).norm());
        }
      }
    }
    if (!a.out.empty() && r.detector_ran && r.max_ok_score > key_score) {
      key_score = r.max_ok_score;
      keyframe = frame.color.clone();
      pipeline::DrawFrameResult(r, &keyframe, a.p.ok_threshold);
    }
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
                  {"mean_run_ms", mean_run_ms},
                  {"ok_frames", ok_frames},
                  {"events", print_sink.events}};
  if (confirmed) {
    summary["confirmed_at_s"] = confirmed->confirmed_at.seconds();
    summary["confirmed_track"] = confirmed->track_id;
    summary["confirmed_target_scanner_mm"] =
        Json{confirmed->target_scanner_mm.x(), confirmed->target_scanner_mm.y(), confirmed->target_scanner_mm.z()};
    summary["confirmed_spread_mm"] = confirmed->spread_mm;
  }
  int64_t main_track = 0;
  int main_count = 0;
  for (const auto& [id, c] : ok_tracks)
    if (c > main_count) main_track = id, main_count = c;
  summary["ok_track"] = main_track;
  summary["ok_track_frames"] = main_count;
  if (!target_err.empty()) {
    GPOS_ASSIGN_OR_RETURN(eval::Summary es, eval::Summarize(target_err));
    summary["target_error_median_mm"] = es.p50;
    summary["target_error_p95_mm"] = es.p95;
    summary["target_error_frames"] = es.count;
  }
  if (a.print_summary) std::cerr << "summary: " << summary.dump() << "\n";
  if (!a.out.empty()) {
    GPOS_RETURN_IF_ERROR(WriteJsonFile(a.out + "/summary.json", summary));
    if (!keyframe.empty() && !cv::imwrite(a.out + "/keyframe.png", keyframe))
      return UnavailableError("run: cannot write " + a.out + "/keyframe.png");
    std::cerr << "wrote " << video_path << ", " << jsonl_path << ", " << a.out << "/keyframe.png, " << a.out
              << "/summary.json\n";
  }
  GPOS_RETURN_IF_ERROR(result);
  return summary;
}

}  // namespace gpos::cli
