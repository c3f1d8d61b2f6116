// apps/gpos/main.cc: the one gpos command-line program.
#include <exception>
#include <iostream>

#include "apps/gpos/commands.h"
#include "gpos/core/log.h"
#include "gpos/core/malloc_tuning.h"
#include "gpos/sim/sim_source.h"

namespace gpos::cli {

int& ExitCode() {
  static int code = 0;
  return code;
}

void Fail(const Status& s) {
  std::cerr << "error: " << s.message() << "\n";
  ExitCode() = (s.code() == StatusCode::kInvalidArgument || s.code() == StatusCode::kNotFound ||
                s.code() == StatusCode::kDataLoss || s.code() == StatusCode::kAlreadyExists)
                   ? 2
                   : 1;
}

}  // namespace gpos::cli

int main(int argc, char** argv) {
  gpos::TuneMallocForSteadyState();  // frame buffers stay in the heap (core/malloc_tuning.h)
  CLI::App app{
      "gpos: gesture-driven patient positioning.\n"
      "A ceiling RGB-D camera sees the technician's OK sign over the coil; gpos confirms it and\n"
      "moves the table so that point reaches the isocentre, safely."};
  app.require_subcommand(1);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.footer(
      "Examples:\n"
      "  gpos simulate preview --seed 1 --out docs/preview.png\n"
      "  gpos simulate scenario ok_hold --seed 3 --out runs/ok_hold\n"
      "  gpos simulate dataset --task benchmark --count 4000 --seed 7 --out data/bench\n"
      "  gpos record --source sim:ok_hold --out runs/rec1\n"
      "  gpos train detector --data data/det_train --val data/det_val --out runs/det/detector.ckpt\n"
      "  gpos eval detector --data data/det_held --model models/detector.onnx --json runs/eval.json\n"
      "  gpos export --model models/detector.pt --out models/detector.onnx\n"
      "  gpos bench models --json runs/bench_models.json\n"
      "Run 'gpos <command> --help' for each command's options.");
  app.parse_complete_callback([&] { gpos::SetLogLevel(log_level); });
  gpos::sim::RegisterSimFrameSource();  // "sim:SCENARIO" for every command that opens a source
  gpos::cli::AddVersionCommand(app);
  gpos::cli::AddSimulateCommand(app);
  gpos::cli::AddRecordCommand(app);
  gpos::cli::AddDemoCommand(app);
  gpos::cli::AddTrainCommand(app);
  gpos::cli::AddEvalCommand(app);
  gpos::cli::AddExportCommand(app);
  gpos::cli::AddBenchCommand(app);
  gpos::cli::AddRunCommand(app);
  gpos::cli::AddTableSimCommand(app);
  gpos::cli::AddCalibrateCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  return gpos::cli::ExitCode();
}
