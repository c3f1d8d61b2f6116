// apps/gpos/cmd_record.cc: `gpos record`: copy any frame source (recording:, tum:, sim:, ...)
// into a gpos recording folder (docs/recording-format.md), with a progress bar on stderr.
//
// The output is written to OUT.partial/ and renamed to OUT only when every frame is written, so
// an error or Ctrl-C never leaves a complete-looking OUT (an error also removes OUT.partial).
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <string>

#include "apps/gpos/commands.h"
#include "gpos/io/frame_source.h"
#include "gpos/io/recording.h"

namespace gpos::cli {
namespace {

struct RecordArgs {
  std::string source;
  std::string out;
  int64_t frames = 0;  // 0 = all
  bool overwrite = false;
};

// "[#########-----------]  45%  135/300 frames  62.1 frames/s  ETA 2.7 s" every ~5 % (every 100
// frames when the total is unknown). Redraws in place on a terminal, one line per update otherwise.
class Progress {
 public:
  explicit Progress(std::optional<int64_t> total) : total_(total), tty_(isatty(STDERR_FILENO) != 0) {
    step_ = total_ ? std::max<int64_t>(1, *total_ / 20) : 100;
  }
  void Update(int64_t done, bool final_update = false) {
    if (final_update ? done == last_done_ : done % step_ != 0) return;
    last_done_ = done;
    const double elapsed_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    const double fps = elapsed_s > 0 ? done / elapsed_s : 0.0;
    char line[160];
    if (total_ && *total_ > 0) {
      const double frac = std::min(1.0, static_cast<double>(done) / *total_);
      const int filled = static_cast<int>(frac * 20 + 0.5);
      const double eta_s = fps > 0 ? (*total_ - done) / fps : 0.0;
      std::snprintf(line, sizeof(line), "[%s%s] %3d%%  %lld/%lld frames  %.1f frames/s  ETA %.1f s",
                    std::string(filled, '#').c_str(), std::string(20 - filled, '-').c_str(),
                    static_cast<int>(frac * 100 + 0.5), static_cast<long long>(done),
                    static_cast<long long>(*total_), fps, eta_s);
    } else {
      std::snprintf(line, sizeof(line), "%lld frames  %.1f frames/s", static_cast<long long>(done), fps);
    }
    std::cerr << (tty_ ? "\r" : "") << line << (tty_ && !final_update ? "" : "\n") << std::flush;
  }

 private:
  std::optional<int64_t> total_;
  bool tty_;
  int64_t step_;
  int64_t last_done_ = -1;
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

Status RunRecord(const RecordArgs& args) {
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<io::FrameSource> src, io::OpenFrameSource(args.source));
  io::RecordingInfo info;
  info.camera = src->camera();
  info.source = src->description();
  if (auto T = src->T_scanner_from_camera()) {
    info.T_scanner_from_camera = *T;
  } else {
    info.T_scanner_from_camera = Isometry3d::Identity();
    info.source += "; T_scanner_from_camera unknown, identity written";
  }
  info.has_truth = src->has_truth();
  auto created = io::RecordingWriter::Create(args.out, info, args.overwrite);
  if (created.status().code() == StatusCode::kAlreadyExists)
    return AlreadyExistsError(args.out + ": already exists; pass --overwrite to replace it");
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<io::RecordingWriter> writer, std::move(created));

  std::optional<int64_t> total = src->frame_count();
  if (args.frames > 0) total = total ? std::min(*total, args.frames) : args.frames;
  Progress progress(total);
  int64_t written = 0;
  while (args.frames == 0 || written < args.frames) {
    GPOS_ASSIGN_OR_RETURN(std::optional<Frame> frame, src->Next());
    if (!frame) break;
    std::optional<Json> truth = src->TruthForLastFrame();
    GPOS_RETURN_IF_ERROR(writer->Append(*frame, truth ? &*truth : nullptr));
    progress.Update(++written);
  }
  if (written == 0) return InvalidArgumentError(args.source + ": the source produced no frames; nothing recorded");
  progress.Update(written, /*final_update=*/true);
  GPOS_RETURN_IF_ERROR(writer->Finish());
  std::cout << "wrote " << written << " frames (" << info.camera.width_px << "x" << info.camera.height_px
            << (src->has_depth() ? ", colour + depth" : ", colour only") << (info.has_truth ? ", truth" : "")
            << ") to " << writer->dir() << "\n";
  return OkStatus();
}

}  // namespace

void AddRecordCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("record", "Record an RGB-D source into a gpos recording folder");
  auto args = std::make_shared<RecordArgs>();
  cmd->add_option("--source", args->source,
                  "Frame source: recording:DIR (or a bare recording DIR), tum:DIR, sim:SCENARIO")
      ->required()
      ->capture_default_str();
  cmd->add_option("--out", args->out, "Output recording folder (written as OUT.partial, renamed when complete)")
      ->required()
      ->capture_default_str();
  cmd->add_option("--frames", args->frames, "Record at most this many frames (0 = all)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--overwrite", args->overwrite, "Replace OUT if it is an existing gpos recording")
      ->capture_default_str();
  cmd->footer(
      "Examples:\n"
      "  gpos record --source tum:/data/rgbd_dataset_freiburg1_xyz --out runs/fr1_xyz --frames 300\n"
      "  gpos record --source sim:ok_hold --out runs/ok_hold\n"
      "  gpos record --source runs/ok_hold --out runs/ok_hold_first10 --frames 10\n"
      "Format: docs/recording-format.md");
  cmd->callback([args] {
    Status s = RunRecord(*args);
    if (!s.ok()) Fail(s);
  });
}

}  // namespace gpos::cli
