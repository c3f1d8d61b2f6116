// apps/gpos/cmd_version.cc: `gpos version`.
#include <iostream>

#include "apps/gpos/commands.h"

#ifndef GPOS_VERSION
#define GPOS_VERSION "0.0.0"
#endif
#ifndef GPOS_GIT_SHA
#define GPOS_GIT_SHA "unknown"
#endif

namespace gpos::cli {

void AddVersionCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("version", "Print the gpos version, git commit and build type");
  cmd->footer("Example:\n  gpos version");
  cmd->callback([] {
    std::cout << "gpos " << GPOS_VERSION << " (git " << GPOS_GIT_SHA << ", " << GPOS_BUILD_TYPE
              << ")\n";
  });
}

}  // namespace gpos::cli
