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

#include "apps/gpos/motion_link.h"
#include "gpos/calib/calibration_file.h"
#include "gpos/calib/depth_reference.h"
#include "gpos/calib/room_pose.h"
#include "gpos/core/progress.h"
#include "gpos/eval/stats.h"
#include "gpos/io/fault_source.h"
#include "gpos/io/frame_fingerprint.h"
#include "gpos/io/frame_source.h"
#include "gpos/pipeline/bore_zone.h"
#include "gpos/pipeline/draw.h"
#include "gpos/pipeline/latest_frame.h"
#include "gpos/workflow/audit_log.h"
#include "gpos/workflow/confirmation.h"
#include "gpos/workflow/events.h"
#include "gpos/sim/sim_source.h"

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
  // A skipped frame (duty cycle) has no hands at all; else the detector must have seen the
  // patient's body (category 2, marked the patient's) for the association to mean anything.
  o.patient_seen = !r.detector_ran;
  for (const auto& d : r.detections) o.patient_seen = o.patient_seen || (d.category == 2 && d.is_patient);
  for (const pipeline::HandResult& h : r.hands) {
    workflow::HandCandidate c;
    c.track_id = h.track_id;
    c.technician = h.technician;
    c.ok_score = h.estimated ? h.est.ok_prob : 0.0;
    c.second_ok_score = h.estimated ? h.ok_score_either() : 0.0;  // dual_crops: the higher crop's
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

double WallMs(std::chrono::steady_clock::time_point a, std::chrono::steady_clock::time_point b) {
  return std::chrono::duration<double, std::milli>(b - a).count();
}

control::GateStopCause CauseOfWorkflowStop(const std::string& reason) {
  if (reason == "operator stop") return control::GateStopCause::kOperatorStop;
  if (reason == "enable lost") return control::GateStopCause::kEnableLost;
  if (reason.rfind("hand in the bore-entry zone", 0) == 0) return control::GateStopCause::kHandInBoreZone;
  // The camera's own faults (rule 11), as the workflow words them: "camera unhealthy", "camera
  // stale", "timestamp not increasing", "frame id not increasing".
  if (reason.rfind("camera", 0) == 0 || reason.find("not increasing") != std::string::npos)
    return control::GateStopCause::kCameraUnhealthy;
  return control::GateStopCause::kOther;
}

std::optional<Vec3d> TruthVec(const std::optional<Json>& t, const char* key) {
  if (!t || !t->contains(key) || !(*t)[key].is_array() || (*t)[key].size() != 3) return std::nullopt;
  const Json& v = (*t)[key];
  return Vec3d(v[0].get<double>(), v[1].get<double>(), v[2].get<double>());
}

Json Vec3ToJson(const Vec3d& v) { return Json{v.x(), v.y(), v.z()}; }

}  // namespace

double HoldForMotion(const sim::ScenarioPlayer& p, const control::TableModelOptions& m,
                     const workflow::ConfirmationOptions& c, double fraction) {
  if (!p.target_scanner_mm()) return 0;
  const Vec3d t = *p.target_scanner_mm();
  const double from = p.initial_table().position_mm, to = from - t.z();
  const double face = p.base_spec().room.gantry_face_z_m * 1e3;
  const double lo = std::min(from, to), hi = std::max(from, to);
  const double slow = std::max(0.0, std::min(hi, face + m.slow_zone_mm) - std::max(lo, face - m.slow_zone_mm));
  const double longitudinal_s = slow / m.slow_zone_speed_mm_s + (hi - lo - slow) / m.speed_limit_mm_s;
  const double vertical_s = std::fabs(t.y()) / m.height_speed_limit_mm_s;
  // From the start of the hold: the dwell, the warning, ~0.5 s of confirmation latency, then the
  // motion (fraction of it; 1 + 3 s margin for a full motion).
  const double motion = std::max(longitudinal_s, vertical_s);
  return c.hold_s + c.warning_s + 0.5 + (fraction >= 1 ? motion + 3.0 : fraction * motion);
}


StatusOr<Json> RunPipelineOnSource(const RunArgs& a) {
  GPOS_RETURN_IF_ERROR(a.confirmation.Validate());  // bad workflow options fail before any work
  if (!a.table.empty()) {  // a bad --table fails before anything slow starts
    MotionLinkOptions check;
    check.table = a.table;
    if (!a.mac_key.empty()) check.mac_key = a.mac_key;
    GPOS_RETURN_IF_ERROR(check.Validate());
    if (a.table != "sim") GPOS_RETURN_IF_ERROR(ParseModbusUrl(a.table).status());
  }
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<io::FrameSource> src, io::OpenFrameSource(a.source));
  io::FaultyFrameSource* faulty = nullptr;  // with --camera-fault: the wrapper (arrival times)
  if (!a.camera_fault.empty()) {
    GPOS_ASSIGN_OR_RETURN(io::FaultSpec spec, io::ParseFaultSpec(a.camera_fault));
    GPOS_ASSIGN_OR_RETURN(std::unique_ptr<io::FaultyFrameSource> w, io::FaultyFrameSource::Create(std::move(src), spec));
    faulty = w.get();
    src = std::move(w);
  }
  // The calibration: a file from `gpos calibrate` (checked: checksum on load, residual accepted,
  // the camera's image size the source's), else the source's own transform (the twin's truth, a
  // recording's camera file).
  std::optional<calib::Calibration> cal;
  Status cal_accepted = OkStatus();
  if (!a.calib.empty()) {
    GPOS_ASSIGN_OR_RETURN(calib::Calibration c, calib::LoadCalibration(a.calib));
    if (c.camera.width_px != src->camera().width_px || c.camera.height_px != src->camera().height_px)
      return InvalidArgumentError("--calib " + a.calib + ": calibrated for a " + std::to_string(c.camera.width_px) + "x" +
                                  std::to_string(c.camera.height_px) + " image, the source gives " +
                                  std::to_string(src->camera().width_px) + "x" + std::to_string(src->camera().height_px));
    cal_accepted = calib::CheckAccepted(c);
    if (!cal_accepted.ok()) std::cerr << "warning: " << cal_accepted.message() << ": nothing will move\n";
    cal = std::move(c);
  }
  // Held crops end where the workflow's hold-to-run enable does: the same score and frame count.
  pipeline::PipelineOptions po = a.p;
  po.held_min_ok = a.confirmation.enable_ok_threshold;
  po.held_max_low = a.confirmation.max_gap_frames + 1;
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<pipeline::Pipeline> pipe, pipeline::Pipeline::Create(po));
  if (cal)
    GPOS_RETURN_IF_ERROR(pipe->SetCalibration(cal->camera, cal->T_scanner_camera));
  else
    GPOS_RETURN_IF_ERROR(pipe->SetCalibration(src->camera(), src->T_scanner_from_camera()));
  std::cerr << "source: " << src->description() << (src->has_depth() ? "" : " (no depth: no targets)") << "\n"
            << "models: " << pipe->models().detector.path << ", " << pipe->models().landmarks.path << ", "
            << pipe->models().pose.path << " (" << pipe->Describe()["backend"].get<std::string>()
            << (a.p.verify_checksums ? ", checksums verified" : ", checksums NOT verified") << ")\n";
  if (cal)
    std::cerr << "calibration: " << a.calib << " (" << cal->date << ", residual " << cal->residual_mm << " mm, "
              << cal->residual_px << " px, " << cal->views << " views)\n";
  else if (!src->T_scanner_from_camera())
    std::cerr << "warning: the source has no T_scanner_camera: hands are found but no target is given\n";
  const bool live = a.realtime || IsLiveSpec(a.source);
  sim::SimFrameSource* twin = dynamic_cast<sim::SimFrameSource*>(faulty ? faulty->inner() : src.get());
  GPOS_ASSIGN_OR_RETURN(workflow::CameraHealthMonitor camera_health, workflow::CameraHealthMonitor::Create(a.camera));
  // The depth camera's scale against the room (calib/depth_reference.h, SAFETY 8): the reference is
  // the calibration file's; on the twin without --calib, built from the installer's views of the
  // scenario's empty room. With depth but no reference the scale is unverified: the camera counts
  // as unhealthy, so nothing moves. A depth-scale fault is a camera fault (it stops a motion).
  std::optional<calib::DepthScaleMonitor> depth_scale;
  std::string depth_scale_missing, depth_ref_from;
  if (src->has_depth()) {
    std::optional<calib::DepthReference> ref;
    if (cal && cal->depth_reference) {
      ref = cal->depth_reference;
      depth_ref_from = a.calib;
    } else if (cal) {
      depth_scale_missing = "depth scale unverified: " + a.calib + " has no depth reference (re-run gpos calibrate)";
    } else if (twin) {
      GPOS_ASSIGN_OR_RETURN(calib::DepthReference r, calib::BuildDepthReference(twin->RenderRoomDepthViews(3)));
      ref = std::move(r);
      depth_ref_from = "the twin's empty room at 3 table states";
    } else {
      depth_scale_missing = "depth scale unverified: no depth reference (--calib FILE from gpos calibrate)";
    }
    if (ref) {
      if (ref->width_px != src->camera().width_px || ref->height_px != src->camera().height_px)
        return InvalidArgumentError("depth reference (" + depth_ref_from + ") is for " + std::to_string(ref->width_px) +
                                    "x" + std::to_string(ref->height_px) + " depth images, the source gives " +
                                    std::to_string(src->camera().width_px) + "x" + std::to_string(src->camera().height_px));
      std::cerr << "depth scale: checked against " << ref->static_cells() << " room cells of " << ref->cols * ref->rows
                << " (" << depth_ref_from << ")\n";
      GPOS_ASSIGN_OR_RETURN(calib::DepthScaleMonitor m, calib::DepthScaleMonitor::Create(std::move(*ref)));
      depth_scale = std::move(m);
    } else {
      std::cerr << "warning: " << depth_scale_missing << ": nothing will move\n";
    }
  }
  // The camera's pose against the same room (calib/room_pose.h, SAFETY 9): a camera knocked since
  // its calibration makes every target wrong by the displacement at the table, so it counts as a
  // camera fault too (refused; a motion stops). The points at the table: the box where targets are
  // measured, x +-250 mm, y -200..100 mm, z -2500..-400 mm (scanner frame).
  std::optional<calib::CameraMotionMonitor> camera_pose;
  std::vector<double> camera_pose_mm;
  int camera_pose_bad_checks = 0, camera_pose_estimates = 0;
  {
    const std::optional<Isometry3d> T = cal ? std::optional<Isometry3d>(cal->T_scanner_camera) : src->T_scanner_from_camera();
    if (depth_scale && T) {
      std::vector<Vec3d> pts;
      for (double x : {-0.25, 0.0, 0.25})
        for (double y : {-0.2, 0.1})
          for (double z : {-2.5, -1.75, -1.0, -0.4}) pts.push_back(T->inverse() * Vec3d(x, y, z));
      calib::CameraMotionOptions co;
      co.max_displacement_mm = a.camera_moved_mm;
      GPOS_ASSIGN_OR_RETURN(calib::CameraMotionMonitor m,
                            calib::CameraMotionMonitor::Create(depth_scale->reference(), cal ? cal->camera : src->camera(), pts, co));
      camera_pose = std::move(m);
      std::cerr << "camera pose: checked against the same room every " << co.estimate_every << " frames (a camera moved by more than "
                << a.camera_moved_mm << " mm at the table is a fault)\n";
    }
  }
  // The camera's verdict with the depth scale's and the camera pose's folded in.
  std::vector<double> depth_scales;
  int depth_scale_bad_checks = 0;
  auto with_depth_scale = [&](workflow::CameraVerdict v) {
    std::string why = depth_scale_missing;
    if (depth_scale && !depth_scale->last().healthy)
      why = depth_scale->last().reason.empty() ? "depth scale not yet verified" : depth_scale->last().reason;
    if (camera_pose && !camera_pose->last().healthy) {
      const std::string r = camera_pose->last().reason.empty() ? "camera position not yet verified" : camera_pose->last().reason;
      why = why.empty() ? r : why + "; " + r;
    }
    if (!why.empty()) {
      v.healthy = false;
      v.reason = v.reason.empty() ? why : v.reason + "; " + why;
    }
    return v;
  };

  std::ofstream jsonl;
  cv::VideoWriter video;
  std::string video_path, jsonl_path;
  if (!a.out.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(a.out, ec);
    if (ec) return UnavailableError("run: cannot create " + a.out + ": " + ec.message());
    if (a.write_results) {
      jsonl_path = a.out + "/results.jsonl";
      jsonl.open(jsonl_path);
      if (!jsonl) return UnavailableError("run: cannot write " + jsonl_path);
    }
    video_path = a.out + "/annotated.avi";
    if (a.write_video && !video.open(video_path, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), a.fps,
                                     cv::Size(src->camera().width_px, src->camera().height_px)))
      return UnavailableError("run: cannot open the video writer for " + video_path + " (MJPG)");
  }

  // One clock for the workflow, the gate and the table: virtual (each frame's capture time) for
  // non-live sources with the simulated table or no table, steady otherwise (run_loop.h "Time").
  const bool virtual_time = !live && (a.table.empty() || a.table == "sim");
  ManualClock virtual_clock;
  SteadyClock steady;
  const Clock* clock = virtual_time ? static_cast<const Clock*>(&virtual_clock) : &steady;

  std::unique_ptr<MotionLink> link;
  std::optional<control::InjectedFault> table_fault;
  if (!a.table_fault.empty()) {
    GPOS_ASSIGN_OR_RETURN(control::InjectedFault f, control::ParseInjectedFault(a.table_fault, "--table-fault"));
    table_fault = f;
  }
  std::optional<LinkFault> link_fault;
  if (!a.link_fault.empty()) {
    GPOS_ASSIGN_OR_RETURN(LinkFault f, ParseLinkFault(a.link_fault));
    link_fault = f;
  }
  if (!a.table.empty()) {
    MotionLinkOptions lo;
    lo.table = a.table;
    if (!a.mac_key.empty()) lo.mac_key = a.mac_key;
    lo.gate = a.gate;
    lo.sim_model = a.sim_model;
    if (twin) {
      // The simulated table in the twin's room: its bore face, a travel that reaches the twin's
      // table (which starts 20-350 mm in front of the gantry).
      const sim::RoomSpec& room = twin->player().base_spec().room;
      lo.sim_initial = room.table;
      lo.sim_model.bore_face_mm = room.gantry_face_z_m * 1e3;
      lo.sim_model.longitudinal_min_mm = std::min(lo.sim_model.longitudinal_min_mm, -1500.0);
    }
    GPOS_ASSIGN_OR_RETURN(link, MotionLink::Open(lo, clock));
    std::cerr << "table: " << link->description() << (virtual_time ? " (virtual time: the frames' clock)" : "")
              << "\n";
    if ((table_fault || link_fault || a.manual_input_after_s >= 0) && !link->sim_table())
      return InvalidArgumentError("--table-fault / --link-fault / --manual-input-after need --table sim");
  } else if (table_fault || link_fault || a.manual_input_after_s >= 0) {
    return InvalidArgumentError("--table-fault / --link-fault / --manual-input-after need --table sim");
  }

  // The bore-entry zone (SAFETY 15, pipeline/bore_zone.h): the gantry face from the table's own
  // limits once it has reported them (the twin's room otherwise), the bore radius from the twin's
  // room or --bore-radius-mm.
  pipeline::BoreZone bore = a.bore_zone;
  if (twin) {
    bore.face_z_mm = twin->player().base_spec().room.gantry_face_z_m * 1e3;
    bore.radius_mm = twin->player().base_spec().room.bore_radius_m * 1e3;
    bore.table_half_width_mm = twin->player().base_spec().room.table_width_m * 0.5e3 + 50.0;
  }
  GPOS_RETURN_IF_ERROR(bore.Validate());
  const PinholeCamera& zone_camera = cal ? cal->camera : src->camera();
  const std::optional<Isometry3d> zone_T = cal ? std::optional<Isometry3d>(cal->T_scanner_camera) : src->T_scanner_from_camera();
  int bore_frames = 0;  // processed frames with a technician hand in the zone
  Json bore_first = nullptr;
  GPOS_ASSIGN_OR_RETURN(workflow::DutyCycle duty, workflow::DutyCycle::Create(a.duty));
  GPOS_ASSIGN_OR_RETURN(workflow::ConfirmationMachine fsm, workflow::ConfirmationMachine::Create(a.confirmation));
  PrintSink print_sink(a.quiet);
  fsm.AddSink(&print_sink);
  std::unique_ptr<workflow::CommandSink> sound;
  if (!a.sound_command.empty()) {
    workflow::CommandSinkOptions so;
    for (const char* k : {"pending", "confirmed", "warning", "moving", "done", "cancelled", "stop", "fault"})
      so.commands[k] = a.sound_command;
    GPOS_ASSIGN_OR_RETURN(sound, workflow::CommandSink::Create(so));
    fsm.AddSink(sound.get());
  }
  std::unique_ptr<workflow::FileLightHook> light;
  if (!a.light_file.empty()) {
    GPOS_ASSIGN_OR_RETURN(light, workflow::FileLightHook::Create(a.light_file));
    fsm.AddSink(light.get());
  }
  std::unique_ptr<workflow::AuditLog> audit;
  if (!a.out.empty()) {
    workflow::AuditHeader h;
    h.software = a.software;
    h.models = pipe->Describe();
    if (cal)
      h.calibration = Json{{"file", a.calib}, {"date", cal->date}, {"residual_mm", cal->residual_mm},
                           {"residual_px", cal->residual_px}, {"views", cal->views}, {"accepted", cal_accepted.ok()}};
    else
      h.calibration = Json{{"source", src->description()}, {"has_T_scanner_camera", src->T_scanner_from_camera().has_value()}};
    h.calibration["depth_reference"] = depth_scale ? Json(depth_ref_from) : Json(depth_scale_missing);
    h.config = a.confirmation.ToJson();
    if (link) h.config["table"] = link->description();
    GPOS_ASSIGN_OR_RETURN(audit, workflow::AuditLog::Open(a.out + "/audit.jsonl", clock->Now(), h));
    fsm.AddSink(audit.get());
  }
  // The gate's start-up verdicts (SAFETY 9): the models were verified on load (or not), the
  // calibration is the source's own (the twin's truth, a recording's camera file) until --calib.
  control::GateInputs inputs;
  inputs.calibration_ok = cal ? cal_accepted.ok() : src->T_scanner_from_camera().has_value();
  inputs.models_ok = a.p.verify_checksums;
  inputs.audit_ok = audit != nullptr;
  std::string inputs_reason;
  if (!inputs.calibration_ok) inputs_reason += cal ? cal_accepted.message() + "; " : std::string("no calibration; ");
  if (!inputs.models_ok) inputs_reason += "model checksums not verified; ";
  if (!inputs.audit_ok) inputs_reason += "no audit log (--out); ";

  std::optional<workflow::MotionRequest> confirmed;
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

  // The closed loop's record.
  Json camera_events = Json::array();
  Json commands = Json::array(), stops = Json::array(), refusals = Json::array(), gate_events = Json::array();
  int motions = 0, arrivals = 0;
  std::optional<Vec3d> truth_at_confirmation;     // truth surface point under the ring (scanner mm)
  std::optional<TableState> table_at_confirmation;  // the table then
  std::optional<Json> arrival;                    // final table, error
  std::optional<Timestamp> motion_started_at, fault_injected_at, manual_at;
  std::optional<double> link_pulled_at_s, link_restored_at_s;  // --link-fault pull, source seconds
  int withheld_ticks = 0;                                      // --link-fault late
  bool late_done = false;
  std::optional<double> late_gap_s;                            // the gap it made, s
  std::optional<Timestamp> last_sent_tick;
  bool operator_stop_done = false, reset_done = false;
  std::optional<Timestamp> last_stop_at;
  std::vector<double> start_latency_ms, stop_latency_ms;
  std::chrono::steady_clock::time_point frame_wall;
  bool snap_confirmed = false;
  int snap_motions = 0, snap_stops = 0, snap_arrivals = 0;

  auto drain_gate = [&] {
    if (!link) return;
    for (const control::GateEvent& e : link->gate().TakeEvents()) {
      gate_events.push_back(Json{{"t_s", e.t.seconds()}, {"kind", control::GateEventKindName(e.kind)}, {"detail", e.detail}});
      if (!a.quiet) std::cout << "gate " << control::GateEventKindName(e.kind) << " at " << e.t.seconds() << " s: " << e.detail << "\n";
      if (audit) audit->Append("gate", e.t, Json{{"kind", control::GateEventKindName(e.kind)}, {"detail", e.detail}}).IgnoreError();
    }
  };
  // Sends a stop to the gate for the workflow's stop decision; records the latency from `since`
  // (the event that called for it: the last enable frame, the operator's press) to the stop on
  // the wire: the virtual part (frames) plus the wall time of processing and sending.
  auto send_stop = [&](Timestamp now, control::GateStopCause cause, const std::string& why, Timestamp since) {
    if (!link) return;
    const bool was_moving = link->gate().state() == control::GateState::kMoving;
    link->gate().Stop(now, cause, why);
    const double ms = SecondsBetween(since, now) * 1e3 + WallMs(frame_wall, std::chrono::steady_clock::now());
    Json sj = {{"t_s", now.seconds()}, {"cause", control::GateStopCauseName(cause)}, {"reason", why},
               {"while_moving", was_moving}, {"latency_ms", ms}, {"by", "workflow"}};
    if (const auto& st = link->gate().last_status())
      sj["table_at_stop"] = {{"position_mm", st->position_mm}, {"height_mm", st->height_mm}};
    stops.push_back(sj);
    if (was_moving) stop_latency_ms.push_back(ms);
    last_stop_at = now;
  };
  std::string camera_why;  // the camera monitor's latest reason ("" when healthy)
  // Acts on a workflow decision.
  std::function<void(const workflow::Decision&, Timestamp)> act = [&](const workflow::Decision& d, Timestamp now) {
    if (d.kind == workflow::Decision::Kind::kStartMotion && d.request) {
      if (!confirmed) confirmed = d.request;
      if (!link) {
        if (!a.quiet)
          std::cout << "workflow: would move the table to bring (" << d.request->target_scanner_mm.transpose()
                    << ") mm to the isocentre; no table connected, nothing moves\n";
        act(fsm.Cancel(now, "no table connected"), now);
        return;
      }
      control::GateRequest req;
      req.target_scanner_mm = d.request->target_scanner_mm;
      req.track_id = static_cast<int>(d.request->track_id);
      req.confirmed_at = d.request->confirmed_at;
      const Status s = link->gate().Start(now, req);
      const Timestamp due = Timestamp{d.request->confirmed_at.us + static_cast<int64_t>(a.confirmation.warning_s * 1e6 + 0.5)};
      const double ms = SecondsBetween(due, now) * 1e3 + WallMs(frame_wall, std::chrono::steady_clock::now());
      if (s.ok()) {
        ++motions;
        motion_started_at = now;
        start_latency_ms.push_back(ms);
        const control::ExpectedMotion& e = *link->gate().expected();
        commands.push_back(Json{{"t_s", now.seconds()},
                                {"command_id", e.command_id},
                                {"target_scanner_mm", Vec3ToJson(e.target_scanner_mm)},
                                {"from", {{"position_mm", e.start.position_mm}, {"height_mm", e.start.height_mm}}},
                                {"to", {{"position_mm", e.target.position_mm}, {"height_mm", e.target.height_mm}}},
                                {"expected_s", e.expected_s},
                                {"latency_ms", ms}});
        if (!a.quiet)
          std::cout << "table: moving to " << e.target.position_mm << " mm, height " << e.target.height_mm
                    << " mm (command " << e.command_id << ", expected " << e.expected_s << " s)\n";
        act(fsm.MotionStarted(now), now);
      } else {
        refusals.push_back(Json{{"t_s", now.seconds()}, {"reason", s.message()}});
        if (!a.quiet) std::cout << "gate refused: " << s.message() << "\n";
        act(fsm.Cancel(now, "gate refused: " + s.message()), now);
      }
    } else if (d.kind == workflow::Decision::Kind::kStop) {
      const control::GateStopCause cause = CauseOfWorkflowStop(d.reason);
      Timestamp since = now;
      // Rule 14 counts from the last frame that kept the enable, as the workflow judged it (the
      // confirming track at >= enable_ok_threshold, the hysteresis below the OK threshold).
      if (cause == control::GateStopCause::kEnableLost) since = fsm.last_enable_time();
      if (cause == control::GateStopCause::kOperatorStop && a.operator_stop_at_s >= 0)
        since = Timestamp::FromSeconds(a.operator_stop_at_s);
      std::string why = d.reason;
      if (cause == control::GateStopCause::kCameraUnhealthy && !camera_why.empty()) why += ": " + camera_why;
      if (cause == control::GateStopCause::kEnableLost)  // the workflow's evidence says why
        for (const workflow::WorkflowEvent& e : d.events)
          if (e.reason == "enable lost" && e.evidence.contains("why")) {
            why += ": " + e.evidence["why"].get<std::string>();
            break;
          }
      send_stop(now, cause, why, since);
    }
  };

  std::function<void(Timestamp)> gate_tick = [&](Timestamp now) {
    if (link_fault && link_fault->kind == LinkFault::Kind::kLate && !late_done && now.seconds() >= link_fault->at_s) {
      // --link-fault late: the deciding loop stalls (no heartbeat, no supervision) until GAP after
      // the last tick before START; the next heartbeat then reaches the table GAP after that one.
      const double since_last = last_sent_tick ? SecondsBetween(*last_sent_tick, now) : 0.0;
      if (last_sent_tick && since_last < link_fault->duration_s - 1e-6) {
        if (withheld_ticks++ == 0 && !a.quiet)
          std::cout << "table-sim: heartbeats withheld from " << now.seconds() << " s, "
                    << link_fault->duration_s * 1e3 << " ms after the last one\n";
        return;
      }
      late_done = true;
      late_gap_s = since_last;
    }
    last_sent_tick = now;
    const control::TickResult tr = link->gate().Tick(now);
    if (tr.arrived) {
      ++arrivals;
      const control::TableStatus& st = *link->gate().last_status();
      Json j = {{"t_s", now.seconds()}, {"table", {{"position_mm", st.position_mm}, {"height_mm", st.height_mm}}}};
      if (truth_at_confirmation && table_at_confirmation) {
        const Vec3d moved = *truth_at_confirmation +
                            Vec3d(0, st.height_mm - table_at_confirmation->height_mm,
                                  st.position_mm - table_at_confirmation->position_mm);
        j["truth_point_after_scanner_mm"] = Vec3ToJson(moved);
        j["error_mm"] = std::hypot(moved.y(), moved.z());
        j["lateral_offset_mm"] = moved.x();
      }
      arrival = j;
      if (!a.quiet)
        std::cout << "table: arrived at " << st.position_mm << " mm, height " << st.height_mm << " mm"
                  << (j.contains("error_mm") ? ", target point " + std::to_string(j["error_mm"].get<double>()) +
                                                   " mm from the isocentre (y, z)"
                                             : std::string())
                  << "\n";
      act(fsm.MotionDone(now), now);
    } else if (tr.stopped) {
      Json sj = {{"t_s", now.seconds()}, {"cause", control::GateStopCauseName(tr.cause)}, {"reason", tr.detail},
                 {"while_moving", true}, {"by", "gate"}};
      if (const auto& st = link->gate().last_status())
        sj["table_at_stop"] = {{"position_mm", st->position_mm}, {"height_mm", st->height_mm}};
      stops.push_back(sj);
      last_stop_at = now;
      const bool fault = tr.cause != control::GateStopCause::kManualInput &&
                         tr.cause != control::GateStopCause::kCameraUnhealthy &&
                         tr.cause != control::GateStopCause::kOperatorStop;
      const std::string why = std::string(control::GateStopCauseName(tr.cause)) + ": " + tr.detail;
      act(fault ? fsm.MotionFault(now, why) : fsm.Cancel(now, why), now);
    }
    if (twin && link->gate().last_status())
      twin->SetTable(TableState{link->gate().last_status()->position_mm, link->gate().last_status()->height_mm});
    drain_gate();
  };

  // One heartbeat with no frame: the camera's staleness, the workflow's timers, the gate's
  // heartbeat and supervision.
  std::optional<Timestamp> last_tick;
  std::optional<Timestamp> last_processed_t;  // the last frame given to the pipeline
  std::string last_camera_reason = "no frames yet";
  std::function<void(Timestamp)> heartbeat = [&](Timestamp k) {
    last_tick = k;
    const workflow::CameraVerdict v = with_depth_scale(camera_health.Check(k));
    camera_why = v.reason;
    frame_wall = std::chrono::steady_clock::now();
    if (link) {
      control::GateInputs in = inputs;
      in.camera_healthy = v.healthy;
      in.reason = inputs_reason + (v.healthy ? "" : "camera: " + v.reason);
      link->gate().SetInputs(in);
    }
    act(fsm.Tick(k), k);
    if (link) gate_tick(k);
  };

  std::unique_ptr<ProgressBar> bar;
  if (a.progress && src->frame_count())
    bar = std::make_unique<ProgressBar>("frames", a.limit >= 0 ? std::min<int64_t>(a.limit, *src->frame_count())
                                                              : *src->frame_count(), "frames");
  while (a.limit < 0 || n < a.limit) {
    auto f = next_frame();
    if (!f.ok()) {
      result = f.status();
      break;
    }
    if (!*f) break;
    Frame& frame = **f;
    frame_wall = std::chrono::steady_clock::now();
    if (!virtual_time && !live) frame.timestamp = steady.Now();  // a replay on the steady clock: arrival time
    const Timestamp now = virtual_time ? (faulty ? faulty->arrival() : frame.timestamp) : steady.Now();
    // The heartbeat between frames (SAFETY 2, 11): on virtual time, the ticks a 20 Hz heartbeat
    // would have made since the last frame (a dropout or a delay shows here, as on a live system).
    if (virtual_time && last_tick) {
      for (Timestamp k{last_tick->us + 50000}; k < now; k.us += 50000) {
        virtual_clock.Set(k);
        heartbeat(k);
      }
    }
    if (virtual_time) virtual_clock.Set(now);
    const double t = frame.timestamp.seconds();
    if (depth_scale) {
      const calib::DepthScaleVerdict dv = depth_scale->OnFrame(frame.depth);
      if (dv.estimate.valid) depth_scales.push_back(dv.estimate.scale);
      depth_scale_bad_checks += !dv.estimate.ok;
    }
    if (camera_pose) {
      const calib::CameraMotionVerdict cv = camera_pose->OnFrame(frame.depth);
      if (camera_pose->estimates() != camera_pose_estimates) {
        camera_pose_estimates = camera_pose->estimates();
        if (cv.estimate.valid) camera_pose_mm.push_back(cv.estimate.displacement_mm);
        camera_pose_bad_checks += cv.estimate.valid && !cv.estimate.ok;  // over the limit
      }
    }
    const workflow::CameraVerdict verdict = with_depth_scale(camera_health.OnFrame(
        {frame.id, frame.timestamp, faulty ? faulty->last_depth_capture() : std::nullopt, now, io::FrameFingerprint(frame)}));
    const bool camera_healthy = verdict.healthy;
    camera_why = verdict.reason;
    // A new spell when the camera turns unhealthy or the kind of fault changes ("starting",
    // "stale", "frozen", "rate", ...), not on every changing number.
    // The words before the first ':', '(', ';' or number: "stale", "depth scale", "camera position
    // not yet verified", "camera moved since calibration".
    auto kind_of = [](const std::string& r) {
      std::string k = r.substr(0, r.find_first_of(":(;0123456789"));
      while (!k.empty() && k.back() == ' ') k.pop_back();
      return k;
    };
    if (!camera_healthy && (last_camera_reason.empty() || kind_of(verdict.reason) != kind_of(last_camera_reason))) {
      camera_events.push_back(Json{{"t_s", now.seconds()}, {"frame", frame.id}, {"reason", verdict.reason}});
      if (audit) audit->Append("camera", now, Json{{"healthy", false}, {"reason", verdict.reason}}).IgnoreError();
    } else if (camera_healthy && !last_camera_reason.empty() && audit) {
      audit->Append("camera", now, Json{{"healthy", true}}).IgnoreError();
    }
    last_camera_reason = camera_healthy ? "" : verdict.reason;
    if (link) {
      control::GateInputs in = inputs;
      in.camera_healthy = camera_healthy;
      in.reason = inputs_reason + (camera_healthy ? "" : "camera: " + verdict.reason);
      link->gate().SetInputs(in);
    }
    // Injected events (fault runs).
    if (link && a.operator_stop_at_s >= 0 && !operator_stop_done && t >= a.operator_stop_at_s) {
      operator_stop_done = true;
      if (!a.quiet) std::cout << "operator: stop pressed at " << t << " s\n";
      act(fsm.OperatorStop(now), now);
    }
    if (link && link_fault && link_fault->kind == LinkFault::Kind::kPull && link->sim_table() &&
        link_fault->ActiveAt(t) != link->sim_table()->link_down()) {
      const bool down = link_fault->ActiveAt(t);
      link->sim_table()->SetLinkDown(down);
      (down ? link_pulled_at_s : link_restored_at_s) = t;
      if (!a.quiet) std::cout << "table-sim: link " << (down ? "pulled" : "plugged back in") << " at " << t << " s\n";
    }
    if (link && motion_started_at && link->sim_table()) {
      const double since = SecondsBetween(*motion_started_at, now);
      if (table_fault && !fault_injected_at && since >= a.table_fault_after_s) {
        fault_injected_at = now;
        link->sim_table()->WithModel([&](control::TableModel& m) { m.InjectFault(*table_fault); });
        if (!a.quiet) std::cout << "table-sim: fault " << control::InjectedFaultName(*table_fault) << " injected at " << t << " s\n";
      }
      if (a.manual_input_after_s >= 0 && !manual_at && since >= a.manual_input_after_s) {
        manual_at = now;
        link->sim_table()->WithModel([&](control::TableModel& m) { m.ManualInput(5.0, 0.0); });
        if (!a.quiet) std::cout << "table-sim: manual input at " << t << " s\n";
      }
    }
    if (link && a.reset_after_stop && last_stop_at && !reset_done && SecondsBetween(*last_stop_at, now) >= 2.0 &&
        link->gate().state() != control::GateState::kMoving) {
      reset_done = true;
      const Status rs = link->gate().Reset(now);
      act(fsm.Reset(now, rs.ok() ? "operator reset" : "operator reset (gate: " + rs.message() + ")"), now);
    }

    pipeline::FrameResult r;
    const bool busy = fsm.state() != workflow::State::kIdle ||
                      (link && link->gate().state() == control::GateState::kMoving);
    // A frame whose capture time does not advance (a camera clock that went back) is not given to
    // the pipeline (its tracks and filters need time to advance); the workflow still sees it, with
    // the camera unhealthy, so a dwell cancels and a motion stops.
    const bool time_ok = !last_processed_t || frame.timestamp > *last_processed_t;
    const bool run = time_ok && (a.no_duty_cycle || busy || duty.ShouldRun(t));
    if (!time_ok) {
      r.frame_id = frame.id;
      r.timestamp = frame.timestamp;
      act(fsm.Observe(ToObservation(r, /*camera_healthy=*/false)), now);
    } else if (run) {
      last_processed_t = frame.timestamp;
      // Hold-to-run: the confirming hand stays estimated through the warning and the motion where
      // the detector loses it over the moving scene (PipelineOptions::held_crops).
      const bool holding = fsm.options().enable == workflow::EnableMode::kHold &&
                           (fsm.state() == workflow::State::kWarning || fsm.state() == workflow::State::kMoving);
      pipe->SetHeldTrack(holding ? fsm.track() : std::nullopt);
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
      const workflow::Decision d = fsm.Observe(ToObservation(r, camera_healthy));
      if (d.has_event("confirmed") && truth) {
        truth_at_confirmation = TruthVec(src->TruthForLastFrame(), "surface_scanner_mm");
        table_at_confirmation = frame.table;
      }
      act(d, now);
      // A technician hand in the bore-entry zone while the table moves or is about to: stop at once
      // (or never start), latched like any stop (SAFETY 15, 17).
      if (link && (fsm.state() == workflow::State::kWarning || fsm.state() == workflow::State::kMoving)) {
        if (link->gate().last_status()) bore.face_z_mm = link->gate().last_status()->limits.bore_face_mm;
        std::optional<double> top;
        if (link->gate().last_status()) top = link->gate().last_status()->height_mm;
        const pipeline::BoreZoneCheck bz = pipeline::CheckBoreZone(r, frame.depth, zone_camera, zone_T, bore, top);
        if (!bz.intrusions.empty()) {
          ++bore_frames;
          if (bore_first.is_null())
            bore_first = Json{{"t_s", now.seconds()}, {"frame", frame.id}, {"what", bz.Describe()},
                              {"point_scanner_mm", Vec3ToJson(bz.intrusions[0].point_scanner_mm)},
                              {"state", fsm.state_name()}};
          act(fsm.Cancel(now, "hand in the bore-entry zone: " + bz.Describe()), now);
        }
      }
    } else {
      last_processed_t = frame.timestamp;
      r = pipe->Skip(frame);
    }
    if (link) gate_tick(now);
    last_tick = now;
    ++n;
    if (bar) {
      bar->SetSuffix(std::string("workflow ") + fsm.state_name() +
                     (link ? std::string(", gate ") + control::GateStateName(link->gate().state()) : std::string()));
      bar->Tick();
    }
    const pipeline::HandResult* best = r.best_hand >= 0 ? &r.hands[r.best_hand] : nullptr;
    if (best && best->ok) {
      ++ok_frames;
      ++ok_tracks[best->track_id];
      if (truth && best->target_source == "depth" && !motion_started_at) {
        if (auto tv = TruthVec(src->TruthForLastFrame(), "surface_scanner_mm"))
          target_err.push_back((*best->target_scanner_mm_smoothed - *tv).norm());
      }
    }
    if (!a.out.empty() && a.write_results && r.detector_ran && r.max_ok_score > key_score) {
      key_score = r.max_ok_score;
      keyframe = frame.color.clone();
      pipeline::DrawFrameResult(r, &keyframe, pipe->ok_threshold());
    }
    // Annotated snapshots of the moments that matter (with --out): confirmation, motion start,
    // every stop, arrival — one per kind and second.
    if (!a.out.empty() && a.write_results) {
      std::string tag;
      if (confirmed && !snap_confirmed) tag = "confirmed", snap_confirmed = true;
      else if (motions > snap_motions) tag = "motion_start", snap_motions = motions;
      else if (static_cast<int>(stops.size()) > snap_stops) tag = "stop", snap_stops = static_cast<int>(stops.size());
      else if (arrivals > snap_arrivals) tag = "arrived", snap_arrivals = arrivals;
      if (!tag.empty()) {
        cv::Mat img = frame.color.clone();
        pipeline::DrawFrameResult(r, &img, pipe->ok_threshold());
        char name[64];
        std::snprintf(name, sizeof(name), "/event_%07.3fs_%s.png", t, tag.c_str());
        cv::imwrite(a.out + name, img);
      }
    }
    if (jsonl) jsonl << r.ToJson().dump() << "\n";
    if (video.isOpened()) {
      cv::Mat img = frame.color.clone();
      pipeline::DrawFrameResult(r, &img, pipe->ok_threshold());
      video.write(img);
    }
    const auto wall_now = std::chrono::steady_clock::now();
    if (!a.quiet && (a.print_hz <= 0 || std::chrono::duration<double>(wall_now - last_print).count() >= 1.0 / a.print_hz)) {
      std::cout << OneLine(r, pipe->ok_threshold()) << "\n";
      last_print = wall_now;
    }
  }
  // The source ended (or failed) while the table moves: the camera is gone, stop (SAFETY 15).
  if (link && link->gate().state() == control::GateState::kMoving) {
    const Timestamp now = clock->Now();
    frame_wall = std::chrono::steady_clock::now();
    act(fsm.Cancel(now, "camera unhealthy: the source ended during the motion"), now);
    if (link->gate().state() == control::GateState::kMoving)
      send_stop(now, control::GateStopCause::kCameraUnhealthy, "the source ended", now);
    drain_gate();
  }
  if (bar) bar->Done();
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
    summary["confirmed_target_scanner_mm"] = Vec3ToJson(confirmed->target_scanner_mm);
    summary["confirmed_spread_mm"] = confirmed->spread_mm;
    summary["confirmed_drift_mm"] = confirmed->drift_mm;
    summary["confirmed_dwell_s"] = confirmed->dwell_s;
    if (truth_at_confirmation) {
      summary["truth_target_scanner_mm"] = Vec3ToJson(*truth_at_confirmation);
      summary["confirmed_target_error_mm"] = (confirmed->target_scanner_mm - *truth_at_confirmation).norm();
    }
  }
  {
    Json ds = {{"reference", depth_scale ? Json(depth_ref_from) : Json(nullptr)},
               {"checks", depth_scale ? n : 0}, {"bad_checks", depth_scale_bad_checks}};
    if (!depth_scale_missing.empty()) ds["missing"] = depth_scale_missing;
    if (depth_scale) ds["room_cells"] = depth_scale->reference().static_cells();
    if (!depth_scales.empty()) {
      std::vector<double> sc = depth_scales;
      std::sort(sc.begin(), sc.end());
      ds["scale_median"] = sc[sc.size() / 2];
      ds["scale_min"] = sc.front();
      ds["scale_max"] = sc.back();
    }
    summary["depth_scale"] = ds;
    Json cp = {{"estimates", camera_pose_estimates}, {"bad_estimates", camera_pose_bad_checks},
               {"unverified", camera_pose ? camera_pose->unverified() : 0},
               {"limit_mm", camera_pose ? Json(a.camera_moved_mm) : Json(nullptr)}};
    if (!camera_pose_mm.empty()) {
      std::vector<double> v = camera_pose_mm;
      std::sort(v.begin(), v.end());
      cp["displacement_median_mm"] = v[v.size() / 2];
      cp["displacement_max_mm"] = v.back();
    }
    if (camera_pose && !camera_pose->last().healthy) cp["last_reason"] = camera_pose->last().reason;
    summary["camera_pose"] = cp;
  }
  summary["bore_zone"] = {{"face_z_mm", bore.face_z_mm}, {"radius_mm", bore.radius_mm}, {"margin_mm", bore.margin_mm},
                          {"front_mm", bore.front_mm}, {"inside_mm", bore.inside_mm},
                          {"intrusion_frames", bore_frames}, {"first_intrusion", bore_first}};
  summary["table"] = link ? link->description() : std::string("none");
  summary["motions"] = motions;
  summary["arrivals"] = arrivals;
  summary["commands"] = commands;
  summary["stops"] = stops;
  summary["refusals"] = refusals;
  summary["gate_events"] = gate_events;
  if (arrival) {
    summary["arrival"] = *arrival;
    if (arrival->contains("error_mm")) {
      summary["error_mm"] = (*arrival)["error_mm"];
      summary["lateral_offset_mm"] = (*arrival)["lateral_offset_mm"];
    }
  }
  // The table's last report to the gate; the simulated table's own state when there is one (what
  // it did after the link was lost, too: "reported" says which).
  if (link && link->sim_table()) {
    const control::TableStatus st = link->sim_table()->status();
    summary["final_table"] = {{"position_mm", st.position_mm}, {"height_mm", st.height_mm},
                              {"state", st.ToString()}, {"reported", "the simulated table itself"}};
  } else if (link && link->gate().last_status()) {
    const control::TableStatus& st = *link->gate().last_status();
    summary["final_table"] = {{"position_mm", st.position_mm}, {"height_mm", st.height_mm},
                              {"state", st.ToString()}, {"reported", "the table's last status read"}};
  }
  summary["latency"] = {{"start_ms", start_latency_ms}, {"stop_ms", stop_latency_ms}};
  summary["camera_unhealthy"] = camera_events;
  if (faulty) summary["camera_fault"] = io::FaultSpecToString(faulty->spec());
  if (link_fault) {
    Json lf = {{"spec", link_fault->ToString()}, {"pulled_at_s", nullptr}, {"restored_at_s", nullptr},
               {"dropped_requests", link && link->sim_table() ? link->sim_table()->stats().dropped : 0},
               {"withheld_ticks", withheld_ticks}, {"heartbeat_gap_ms", nullptr}};
    if (late_gap_s) lf["heartbeat_gap_ms"] = *late_gap_s * 1e3;
    if (link_pulled_at_s) lf["pulled_at_s"] = *link_pulled_at_s;
    if (link_restored_at_s) lf["restored_at_s"] = *link_restored_at_s;
    summary["link_fault"] = lf;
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
    if (a.print_summary)
      std::cerr << "wrote " << (a.write_video ? video_path + ", " : "") << (a.write_results ? jsonl_path + ", " + a.out + "/keyframe.png, " : "")
                << a.out << "/audit.jsonl, " << a.out << "/summary.json\n";
  }
  GPOS_RETURN_IF_ERROR(result);
  return summary;
}

}  // namespace gpos::cli
