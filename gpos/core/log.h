// gpos/core/log.h: the project's logger (spdlog behind one header).
//
// No macros named LOG/CHECK: Debian's libtorch brings glog's into every file that includes torch.
//   gpos::Log()->info("wrote {} frames to {}", n, dir);
#pragma once

#include <memory>
#include <spdlog/spdlog.h>

namespace gpos {

// The process-wide logger "gpos", writing to stderr.
std::shared_ptr<spdlog::logger> Log();
// "trace" | "debug" | "info" | "warn" | "error" | "off".
void SetLogLevel(const std::string& level);

}  // namespace gpos
