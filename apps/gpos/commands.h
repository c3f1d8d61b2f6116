// apps/gpos/commands.h: each `gpos <command>` lives in its own cmd_<name>.cc and registers itself
// on the CLI11 app. A command's callback returns its exit code through CommandResult.
//
// Conventions for every command: every option shows its default in --help (CLI11
// ->capture_default_str()), the footer gives a runnable example, bad input prints a clear
// "error: <what>: <problem>" on stderr and exits non-zero, and nothing half-written is left
// looking complete.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

#include "gpos/core/status.h"

namespace gpos::cli {

// Set by a command's callback; main() returns it.
int& ExitCode();
// Prints "error: <status message>" and sets a non-zero exit code (2 for bad input, 1 otherwise).
void Fail(const Status& s);

void AddVersionCommand(CLI::App& app);
void AddRecordCommand(CLI::App& app);
void AddSimulateCommand(CLI::App& app);
void AddDemoCommand(CLI::App& app);
void AddTrainCommand(CLI::App& app);
void AddEvalCommand(CLI::App& app);
void AddExportCommand(CLI::App& app);
void AddBenchCommand(CLI::App& app);
void AddRunCommand(CLI::App& app);
void AddTableSimCommand(CLI::App& app);
void AddCalibrateCommand(CLI::App& app);

}  // namespace gpos::cli
