// apps/gpos/run_loop.h: the runtime pipeline on a frame source — the loop behind `gpos run` and
// `gpos demo`: duty cycle, per-frame lines at a readable rate, and with an output folder an
// annotated video (annotated.avi, MJPG), the per-frame results (results.jsonl), the frame with the
// highest OK score annotated (keyframe.png) and a summary (summary.json: frames, pipeline runs,
// the compute the duty cycle saved, dropped stale frames, and on sources with ground truth the
// target error against the truth surface point over the frames with an OK target). The
// confirmation workflow (workflow/confirmation.h) runs on the results: its events are printed and,
// with an output folder, written to the audit log (audit.jsonl); with no table connected a
// confirmed request is reported and cancelled, so nothing moves.
#pragma once

#include <string>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/pipeline/pipeline.h"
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
  double fps = 30.0;  // annotated video
  pipeline::PipelineOptions p;
  workflow::DutyCycleOptions duty;
  workflow::ConfirmationOptions confirmation;
};

// Runs until the source ends (or --limit); the summary is returned and, with an output folder,
// written there.
StatusOr<Json> RunPipelineOnSource(const RunArgs& args);

}  // namespace gpos::cli
