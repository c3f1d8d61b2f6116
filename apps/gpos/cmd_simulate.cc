// apps/gpos/cmd_simulate.cc: `gpos simulate ...` (filled in by the sim work).
#include "apps/gpos/commands.h"

namespace gpos::cli {
void AddSimulateCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("simulate", "The scan-room digital twin: scenarios, datasets, previews");
  cmd->callback([] { Fail(UnimplementedError("simulate: not built yet")); });
}
void AddDemoCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("demo", "Run the demo");
  cmd->callback([] { Fail(UnimplementedError("demo: not built yet")); });
}
}  // namespace gpos::cli
