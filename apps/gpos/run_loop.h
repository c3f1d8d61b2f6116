// apps/gpos/run_loop.h: the runtime pipeline on a frame source — the loop behind `gpos run` and
// `gpos demo`: duty cycle, per-frame lines at a readable rate, and with an output folder an
// annotated video (annotated.avi, MJPG), the per-frame results (results.jsonl), the frame with the
// highest OK score annotated (keyframe.png) and a summary (summary.json: frames, pipeline runs,
// the compute the duty cycle saved, dropped stale frames, and on sources with ground truth the
// target error against the truth surface point over the frames with an OK target). The
// confirmation workflow (workflow/confirmation.h) runs on the results: its events are printed and,
// with an output folder, written to the audit log (audit.jsonl).
//
// With a table (--table sim | modbus://HOST:PORT, motion_link.h) the loop is the whole system:
// every frame the camera verdict and the start-up checks go to the motion gate, the workflow's
// start_motion goes to the gate (a refusal cancels the request, with the gate's reason), its stops
// go to the gate at once, the gate is ticked (heartbeat, supervision) on every frame and its
// arrival / stop goes back to the workflow. With no table a confirmed request is reported and
// cancelled ("no table connected"), so nothing moves.
//
// Time: for the twin and recordings with the simulated table ("sim"), one virtual clock — each
// frame's capture time — drives the workflow, the gate and the table, so the closed loop is exact
// whatever the render speed; wall-clock latencies of the decisions are measured on top (summary
// "latency"). Live sources and external tables (modbus://) run on the steady clock; frames of a
// recording or the twin are then stamped with their arrival time (so the camera rules judge the
// real rate).
//
// Truth (the twin): the summary gives the truth surface point under the ring at confirmation, and
// at arrival "error_mm", the distance of that point from the isocentre in the two axes the table
// moves (y, z), with "lateral_offset_mm" (x, which the table cannot correct) apart.
#pragma once

#include <string>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/control/motion_gate.h"
#include "gpos/control/table_model.h"
#include "gpos/pipeline/bore_zone.h"
#include "gpos/pipeline/pipeline.h"
#include "gpos/sim/scenario.h"
#include "gpos/workflow/camera_health.h"
#include "gpos/workflow/confirmation.h"
#include "gpos/workflow/duty_cycle.h"

namespace gpos::cli {

struct RunArgs {
  std::string source, out;
  double print_hz = 2.0;
  int limit = -1;
  bool realtime = false;
  bool no_duty_cycle = false;
  bool quiet = false;          // no per-frame lines
  bool print_summary = true;   // the summary line on stderr at the end
  bool progress = false;       // a progress bar over the source's frames (when it knows their count)
  double fps = 30.0;  // annotated video
  bool write_video = true;    // with --out: annotated.avi
  bool write_results = true;  // with --out: results.jsonl and keyframe.png
  pipeline::PipelineOptions p;
  workflow::DutyCycleOptions duty;
  workflow::ConfirmationOptions confirmation;

  // The table ("" = none: nothing can move).
  std::string table;
  std::string mac_key;                 // "" = the development key (motion_link.h)
  std::string calib;                   // calibration file (replaces the source's own transform)
  control::MotionGateOptions gate;
  control::TableModelOptions sim_model;  // "sim" only
  std::string software = "gpos run";     // for the audit header
  workflow::CameraHealthOptions camera;  // SAFETY 11
  pipeline::BoreZone bore_zone;          // SAFETY 15 (face and radius: the table's / the twin's room)
  // The camera's pose against the room (calib/room_pose.h): a fault above this displacement at the
  // table. 2.5 mm: at 640x480 the estimate of an unmoved camera stays under 1.2 mm on the twin
  // (dark rooms and people included) and a 3 mm knock reads 2.2-3.3 mm, so a knock of about 3 mm
  // or more is caught; `gpos calibrate --check` measures 2 mm with the board at full resolution.
  double camera_moved_mm = 2.5;
  // Prompts (events.h): a sound command template run on pending, confirmed, warning, moving,
  // done, cancelled, stop and fault ("espeak-ng '{text}'"; "" = none), and a light file.
  std::string sound_command;
  std::string light_file;
  std::string camera_fault;             // io::ParseFaultSpec form, e.g. "freeze@6" ("" = none)
  // Injected events for fault runs (scenario seconds; < 0 = never).
  double operator_stop_at_s = -1;       // the console's stop
  std::string table_fault;              // "sim": stall | wrong_direction | overspeed | frozen_feedback | drive
  double table_fault_after_s = 1.0;     // ... this long after the motion started
  double manual_input_after_s = -1;     // "sim": a hand on the table's manual controls
  std::string link_fault;               // "sim": the cable pulled, "pull@6.5[:1]" (motion_link.h)
  bool reset_after_stop = false;        // a deliberate reset 2 s after any stop (tests SAFETY 17)
};

// The OK hold (s) a hold-to-run twin scenario needs so that the technician keeps the enable through
// `fraction` of the motion that brings its truth target to the isocentre (1 = the whole motion,
// plus 3 s of margin): the dwell, the warning, ~0.5 s of confirmation latency, then the motion at
// the table's speeds (the slow zone around the twin's own gantry face). 0 without a target.
double HoldForMotion(const sim::ScenarioPlayer& p, const control::TableModelOptions& m,
                     const workflow::ConfirmationOptions& c, double fraction = 1.0);

// Runs until the source ends (or --limit); the summary is returned and, with an output folder,
// written there.
StatusOr<Json> RunPipelineOnSource(const RunArgs& args);

}  // namespace gpos::cli
