// apps/gpos/cmd_run.cc: `gpos run --source SRC [--out DIR]` — the runtime pipeline live on a frame
// source, with the duty cycle (workflow/duty_cycle.h), per-frame results printed at a readable
// rate, and optionally an annotated video and the per-frame results as JSON lines (run_loop.h).
#include <iostream>

#include "apps/gpos/commands.h"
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
    auto s = RunPipelineOnSource(a);
    if (!s.ok()) Fail(s.status());
  });
}

}  // namespace gpos::cli
