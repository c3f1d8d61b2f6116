// gpos/core/log.cc
#include "gpos/core/log.h"

#include <spdlog/sinks/stdout_color_sinks.h>

namespace gpos {

std::shared_ptr<spdlog::logger> Log() {
  static std::shared_ptr<spdlog::logger> logger = [] {
    auto l = spdlog::stderr_color_mt("gpos");
    l->set_pattern("[%H:%M:%S.%e] [%^%l%$] %v");
    return l;
  }();
  return logger;
}

void SetLogLevel(const std::string& level) { Log()->set_level(spdlog::level::from_str(level)); }

}  // namespace gpos
