// apps/gpos/pipeline_flags.h: the options of the hand path (pipeline.h) that several commands
// share (gpos run, eval benchmark, bench pipeline, bench scenarios), defined once so that their
// names, help and defaults cannot drift apart.
#pragma once

#include <CLI/CLI.hpp>

#include "gpos/core/json.h"
#include "gpos/pipeline/pipeline.h"

namespace gpos::cli {

// --refine-crops, --dedup-iou and, where the command tracks hands across frames (with_tracking),
// --track-crops, --continue-threshold and --held-crops; defaults: *p's.
void AddHandPathFlags(CLI::App* cmd, pipeline::PipelineOptions* p, bool with_tracking);

// The same options as JSON, for a command's results (refine_crops, dedup_min_iou, and with
// tracking track_crops, continue_threshold, held_crops).
Json HandPathOptionsJson(const pipeline::PipelineOptions& p, bool with_tracking);

// Copies every option AddHandPathFlags sets (with tracking) from `from` into `to`, leaving the
// rest of `to` as it is: for a command that builds each run's options elsewhere (bench
// scenarios). Afterwards HandPathOptionsJson(*to, true) == HandPathOptionsJson(from, true).
void CopyHandPathOptions(const pipeline::PipelineOptions& from, pipeline::PipelineOptions* to);

}  // namespace gpos::cli
