// apps/gpos/cmd_calibrate.cc: `gpos calibrate` (placeholder: being built).
#include "apps/gpos/commands.h"

namespace gpos::cli {

void AddCalibrateCommand(CLI::App& app) { (void)app; }

}  // namespace gpos::cli
