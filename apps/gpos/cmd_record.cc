// apps/gpos/cmd_record.cc: `gpos record` (placeholder registration; the io work fills it in).
#include "apps/gpos/commands.h"

namespace gpos::cli {
void AddRecordCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("record", "Record an RGB-D source into a gpos recording folder");
  cmd->callback([] { Fail(UnimplementedError("record: not built yet")); });
}
}  // namespace gpos::cli
