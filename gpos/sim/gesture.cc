// gpos/sim/gesture.cc: gesture names and predicates.
#include "gpos/sim/gesture.h"

#include <array>

namespace gpos::sim {
namespace {

constexpr std::array<const char*, kNumGestures> kNames = {
    "call",    "dislike",       "fist",      "four",        "like",           "mute",
    "ok",      "one",           "palm",      "peace",       "peace_inverted", "rock",
    "stop",    "stop_inverted", "three",     "three2",      "two_up",         "two_up_inverted",
    "relaxed", "holding",       "almost_ok", "pinch_curled"};

}  // namespace

const char* GestureName(Gesture g) {
  const int i = static_cast<int>(g);
  if (i < 0 || i >= kNumGestures) return "unknown";
  return kNames[i];
}

std::optional<Gesture> GestureFromName(std::string_view name) {
  for (int i = 0; i < kNumGestures; ++i) {
    if (name == kNames[i]) return static_cast<Gesture>(i);
  }
  return std::nullopt;
}

bool IsHagridGesture(Gesture g) {
  const int i = static_cast<int>(g);
  return i >= 0 && i < kNumHagridGestures;
}

bool IsOk(Gesture g) { return g == Gesture::kOk; }

bool IsInvertedGesture(Gesture g) {
  return g == Gesture::kPeaceInverted || g == Gesture::kStopInverted ||
         g == Gesture::kTwoUpInverted;
}

}  // namespace gpos::sim
