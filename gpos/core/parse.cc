// gpos/core/parse.cc
#include "gpos/core/parse.h"

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>

namespace gpos {

std::optional<double> ParseFiniteNumber(const std::string& s) {
  if (s.empty() || std::isspace(static_cast<unsigned char>(s[0]))) return std::nullopt;
  errno = 0;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (end != s.c_str() + s.size() || errno == ERANGE || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::optional<double> ParseSeconds(const std::string& s) {
  if (s.size() >= 2 && s.compare(s.size() - 2, 2, "ms") == 0) {
    const auto v = ParseFiniteNumber(s.substr(0, s.size() - 2));
    if (!v) return std::nullopt;
    return *v * 1e-3;
  }
  if (!s.empty() && s.back() == 's') return ParseFiniteNumber(s.substr(0, s.size() - 1));
  return ParseFiniteNumber(s);
}

std::optional<std::array<double, 3>> ParseFiniteTriple(const std::string& s) {
  const size_t a = s.find(','), b = a == std::string::npos ? a : s.find(',', a + 1);
  if (a == std::string::npos || b == std::string::npos || s.find(',', b + 1) != std::string::npos) return std::nullopt;
  const auto x = ParseFiniteNumber(s.substr(0, a)), y = ParseFiniteNumber(s.substr(a + 1, b - a - 1)),
             z = ParseFiniteNumber(s.substr(b + 1));
  if (!x || !y || !z) return std::nullopt;
  return std::array<double, 3>{*x, *y, *z};
}

}  // namespace gpos
