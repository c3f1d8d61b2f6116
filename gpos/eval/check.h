// gpos/eval/check.h: argument checks shared by the eval metrics (internal to gpos/eval).
//
// Every metric validates its inputs the same way and names the offending argument, e.g.
//   "scores has 4 entries but labels has 3", "scores[2] is not finite (nan)".
//
//   GPOS_RETURN_IF_ERROR(
//       internal::CheckSameSize("scores", scores.size(), "labels", labels.size()));
//   GPOS_RETURN_IF_ERROR(internal::CheckAllFinite("scores", scores));
#pragma once

#include <cmath>
#include <cstddef>
#include <sstream>
#include <string>
#include <vector>

#include "gpos/core/status.h"

namespace gpos::eval::internal {

inline std::string FormatDouble(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

inline Status CheckSameSize(const char* name_a, size_t size_a, const char* name_b, size_t size_b) {
  if (size_a == size_b) return OkStatus();
  std::ostringstream os;
  os << name_a << " has " << size_a << " entries but " << name_b << " has " << size_b;
  return InvalidArgumentError(os.str());
}

inline Status CheckNotEmpty(const char* name, size_t size) {
  if (size > 0) return OkStatus();
  return InvalidArgumentError(std::string(name) + " is empty; need at least one entry");
}

inline Status CheckFinite(const std::string& name, double v) {
  if (std::isfinite(v)) return OkStatus();
  return InvalidArgumentError(name + " is not finite (" + FormatDouble(v) + ")");
}

inline Status CheckAllFinite(const char* name, const std::vector<double>& values) {
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      std::ostringstream os;
      os << name << "[" << i << "] is not finite (" << values[i] << ")";
      return InvalidArgumentError(os.str());
    }
  }
  return OkStatus();
}

}  // namespace gpos::eval::internal
