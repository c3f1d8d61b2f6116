// gpos/pipeline/benchmark_eval.h: the whole runtime pipeline evaluated on a benchmark folder (the
// digital twin's `--task benchmark` output, or any folder in that format, docs/datasets.md) — the
// paper's Table 1 metrics (eval/benchmark_metrics.h) plus FPS, per-stage times and a breakdown by
// lighting and gloves. `gpos eval benchmark` prints and writes what this returns.
//
// Each frame is a scene of its own: tracking is off, the calibration is the frame's
// T_scanner_camera from labels.jsonl. FPS counts the pipeline's own time per frame (Process), not
// PNG decoding. The image-level score is FrameResult::max_ok_score; the ring centre and the target
// are those of the best-scoring technician hand; the target is compared with the truth surface
// point through the ring (surface_scanner_mm), the point that the table brings to the isocentre.
//
//   BenchmarkEvalOptions o; o.data = "data/bench_dark";
//   GPOS_ASSIGN_OR_RETURN(BenchmarkEvalResult r, EvaluateBenchmark(o));
//   r.summary["tp_rate"], r.summary["fps"], ...
#pragma once

#include <string>

#include "gpos/core/json.h"
#include "gpos/core/status.h"
#include "gpos/eval/benchmark_metrics.h"
#include "gpos/pipeline/pipeline.h"

namespace gpos::pipeline {

struct BenchmarkEvalOptions {
  std::string data;          // benchmark folder
  PipelineOptions pipeline;  // models, backend, thresholds (track is forced off)
  int limit = -1;            // first N frames only (-1: all)
  std::string results;       // per-frame results as JSON lines here ("" = none)
  std::string draw_dir;      // annotated frames here ("" = none)
  int draw = 12;             // how many
  bool quiet = false;        // no progress bar
};

struct BenchmarkEvalResult {
  eval::BenchmarkMetrics metrics;
  // metrics.ToJson() + fps, data, threshold, pipeline, stages {name: {mean_ms, p50_ms, p99_ms}},
  // by_group {"lighting=dim": metrics, "gloves=blue": metrics, ...}.
  Json summary;
};

StatusOr<BenchmarkEvalResult> EvaluateBenchmark(const BenchmarkEvalOptions& options);

}  // namespace gpos::pipeline
