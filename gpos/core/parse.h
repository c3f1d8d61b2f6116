// gpos/core/parse.h: numbers and times in option and spec strings ("--link-fault pull@6.5:300ms",
// "--camera-fault delay@2.5:200ms").
#pragma once

#include <array>
#include <optional>
#include <string>

namespace gpos {

// A finite number filling all of s ("6.5", "-2", "1e-3"); nullopt for "", " 6", "6x", "inf", 1e999.
std::optional<double> ParseFiniteNumber(const std::string& s);

// A time in seconds: "6.5", "6.5s" or "300ms" (-> 0.3); nullopt otherwise. The sign is the caller's
// to check.
std::optional<double> ParseSeconds(const std::string& s);

// Three finite numbers separated by commas, "3,0,-1.5" (each as ParseFiniteNumber: no spaces);
// nullopt otherwise ("3,0", "3,0,0,1", "3, 0, 0", "3,x,0").
std::optional<std::array<double, 3>> ParseFiniteTriple(const std::string& s);

}  // namespace gpos
