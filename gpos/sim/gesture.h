// gpos/sim/gesture.h: the hand gestures the digital twin can pose.
//
// The first 18 are HaGRID's classes in HaGRID's order (so a class index here is a HaGRID label);
// the rest are the twin's own hard negatives close to "ok". Only kOk is the positive class of the
// gpos confirmation gesture. Poses for each gesture come from MakeGesturePose() in hand_model.h.
//
//   Gesture g = *GestureFromName("peace_inverted");
//   const char* name = GestureName(g);          // "peace_inverted"
//   bool hagrid = IsHagridGesture(g);            // true
#pragma once

#include <optional>
#include <string_view>

namespace gpos::sim {

enum class Gesture : int {
  // HaGRID (v1/v2 core 18), in HaGRID's order.
  kCall = 0,  // thumb + little finger out, others curled ("phone")
  kDislike,   // thumbs down
  kFist,
  kFour,           // four fingers up, thumb folded
  kLike,           // thumbs up
  kMute,           // index up (on the lips), others curled, palm sideways
  kOk,             // thumb and index tips touching in a ring, other three extended
  kOne,            // index up
  kPalm,           // all five extended and spread
  kPeace,          // index + middle in a V
  kPeaceInverted,  // V pointing down
  kRock,           // index + little up
  kStop,           // flat hand, fingers together
  kStopInverted,   // flat hand pointing down
  kThree,          // thumb + index + middle
  kThree2,         // index + middle + ring
  kTwoUp,          // index + middle together, up
  kTwoUpInverted,  // index + middle together, down
  // The twin's own classes (hard negatives and distractors).
  kRelaxed,      // every joint mildly flexed
  kHolding,      // a grasp, as if holding a coil edge or a cable
  kAlmostOk,     // the "ok" ring open by 8-25 mm between the tip surfaces
  kPinchCurled,  // thumb-index pinch with middle, ring and little curled
  kNumGestures
};

inline constexpr int kNumGestures = static_cast<int>(Gesture::kNumGestures);
inline constexpr int kNumHagridGestures = 18;

// HaGRID's names ("call", "dislike", ..., "two_up_inverted"), then "relaxed", "holding",
// "almost_ok", "pinch_curled". "unknown" for out-of-range values.
const char* GestureName(Gesture g);
// Inverse of GestureName (exact, case-sensitive). nullopt for unknown names.
std::optional<Gesture> GestureFromName(std::string_view name);
// True for the 18 HaGRID classes.
bool IsHagridGesture(Gesture g);
// True only for kOk (the confirmation gesture); the near-misses are negatives.
bool IsOk(Gesture g);
// True for the gestures whose fingers point down relative to the forearm (peace_inverted,
// stop_inverted, two_up_inverted); their HandPose carries the wrist rotation.
bool IsInvertedGesture(Gesture g);

}  // namespace gpos::sim
