// apps/gpos/cmd_run.cc: `gpos run --source SRC [--calib FILE] [--table modbus://HOST:PORT | sim]
// [--out DIR]` — the whole system on a frame source: the runtime pipeline with the duty cycle
// (workflow/duty_cycle.h), the confirmation workflow, and with a table the motion gate on the
// table link; workflow and gate events printed as they happen, and with --out an annotated video,
// the per-frame results, the audit log and a summary (run_loop.h).
#include <iostream>

#include "apps/gpos/commands.h"
#include "apps/gpos/pipeline_flags.h"
#include "apps/gpos/motion_link.h"
#include "apps/gpos/run_loop.h"

namespace gpos::cli {

void AddRunCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("run", "Run the pipeline live on a frame source; print, and with --out write an "
                                        "annotated video and per-frame JSON lines");
  static RunArgs a;
  cmd->add_option("--source", a.source,
                  "frame source: recording:DIR (or DIR), sim:SCENARIO[?seed=S], openni2:[URI], v4l2:DEVICE, "
                  "video:FILE, tum:DIR")
      ->required();
  cmd->add_option("--out", a.out, "write annotated.avi, results.jsonl, keyframe.png and summary.json here")->capture_default_str();
  cmd->add_option("--models", a.p.models_dir, "folder with manifest.json and the models")->capture_default_str();
  cmd->add_option("--backend", a.p.backend, "opencv (ONNX files) | torch (checkpoints)")->capture_default_str();
  cmd->add_option("--threads", a.p.threads, "backend threads per network")->capture_default_str();
  AddHandPathFlags(cmd, &a.p, /*with_tracking=*/true);
  cmd->add_option("--ok-threshold", a.p.ok_threshold, "OK score threshold (0: the models' operating point, manifest.json)")->capture_default_str();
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
  cmd->add_option("--table", a.table,
                  "the table: modbus://HOST:PORT (e.g. a 'gpos table-sim'), or sim (a simulated table in this process, "
                  "on the twin's clock); none: nothing moves")
      ->capture_default_str();
  static std::string key_file;
  cmd->add_option("--key-file", key_file, "the table's command MAC key (default: the development key of table-sim)");
  cmd->add_option("--sound", a.sound_command,
                  "prompt command per workflow event, e.g. \"espeak-ng '{text}'\" ({text}, {kind}, {reason}; skipped when "
                  "the program is missing)");
  cmd->add_option("--light-file", a.light_file, "write the warning light's state (off, pending, warning, moving, stopped, "
                                                "fault) to this file on every change");
  cmd->add_option("--calib", a.calib, "calibration file (gpos calibrate); default: the source's own transform");
  cmd->add_option("--camera-moved-mm", a.camera_moved_mm,
                  "a camera displaced by more than this at the table (against the room's depth since calibration) "
                  "is a camera fault: nothing moves; a motion stops")
      ->capture_default_str();
  cmd->add_option("--bore-radius-mm", a.bore_zone.radius_mm,
                  "bore-entry zone (SAFETY 15): the bore's radius, mm (the twin's room sets its own)")
      ->capture_default_str();
  cmd->add_option("--bore-zone-margin-mm", a.bore_zone.margin_mm, "bore-entry zone: radial margin around the bore, mm")
      ->capture_default_str();
  cmd->add_option("--bore-zone-front-mm", a.bore_zone.front_mm,
                  "bore-entry zone: how far in front of the gantry face it starts, mm (the face: the table's limits)")
      ->capture_default_str();
  static std::string enable = "hold";
  cmd->add_option("--enable", enable, "motion enable: hold (keep the OK during the motion) | trigger")->capture_default_str();
  cmd->add_option("--hold", a.confirmation.hold_s, "confirmation dwell, s")->capture_default_str();
  cmd->add_option("--warning", a.confirmation.warning_s, "pre-motion warning, s (>= 1)")->capture_default_str();
  cmd->add_option("--spread-quantile", a.confirmation.spread_quantile,
                  "rule 6: the dwell's spread is this quantile of its targets' distances from their median (1: the largest; confirmation.h)")
      ->capture_default_str();
  cmd->add_option("--max-drift-mm", a.confirmation.max_drift_mm,
                  "rule 6: the dwell's thirds' and latest 5 targets' medians within this of its median, mm")
      ->capture_default_str();
  cmd->add_option("--operator-stop-at", a.operator_stop_at_s, "test: press the operator stop at this source time, s (-1: never)")
      ->capture_default_str();
  cmd->add_option("--camera-fault", a.camera_fault,
                  "test: a camera / depth fault on the source, e.g. freeze@6, delay@6:200ms, rate@6:5fps, loss@0:30%, "
                  "dropout@6-7, timeback@6, desync@6:66ms, holes@0, noise@0:5x, bias@0:3%");
  cmd->add_option("--table-fault", a.table_fault, "test (--table sim): stall | wrong_direction | overspeed | frozen_feedback | drive");
  cmd->add_option("--table-fault-after", a.table_fault_after_s, "... this long after the motion starts, s")->capture_default_str();
  cmd->add_option("--manual-input-after", a.manual_input_after_s,
                  "test (--table sim): manual table input this long after the motion starts, s (-1: never)")
      ->capture_default_str();
  cmd->add_option("--link-fault", a.link_fault,
                  "test (--table sim): the table's network cable pulled at a source time, pull@START[:DURATION], "
                  "e.g. pull@6.5 (for good) or pull@6.5:1 (plugged back in after 1 s); or the heartbeats withheld, "
                  "late@START:DURATION, e.g. late@6.5:300ms");
  cmd->footer(
      "Examples:\n"
      "  gpos run --source sim:ok_hold --out runs/run_ok_hold\n"
      "  gpos run --source sim:idle --limit 300            # the duty cycle on an idle room\n"
      "  gpos run --source openni2: --out runs/live\n"
      "  gpos run --source 'sim:ok_hold?seed=3&hold=30' --table sim --out runs/closed_loop\n"
      "  gpos table-sim --port 1502 --key-file table.key &  gpos run --source openni2: --calib calib.json \\\n"
      "      --table modbus://127.0.0.1:1502 --key-file table.key --out runs/live");
  cmd->callback([] {
    auto e = workflow::ParseEnableMode(enable);
    if (!e.ok()) return Fail(e.status());
    a.confirmation.enable = *e;
    if (!key_file.empty()) {
      auto k = ReadKeyFile(key_file);
      if (!k.ok()) return Fail(k.status());
      a.mac_key = *k;
    }
    auto s = RunPipelineOnSource(a);
    if (!s.ok()) Fail(s.status());
  });
}

}  // namespace gpos::cli
