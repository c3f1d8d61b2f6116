// gpos/sim/gesture_test.cc: gesture names round-trip and the class predicates.
#include "gpos/sim/gesture.h"

#include <gtest/gtest.h>

#include <set>
#include <string>

namespace gpos::sim {
namespace {

TEST(GestureTest, NamesRoundTripAndAreUnique) {
  std::set<std::string> seen;
  for (int i = 0; i < kNumGestures; ++i) {
    const Gesture g = static_cast<Gesture>(i);
    const std::string name = GestureName(g);
    EXPECT_TRUE(seen.insert(name).second) << name;
    auto back = GestureFromName(name);
    ASSERT_TRUE(back.has_value()) << name;
    EXPECT_EQ(*back, g);
  }
  EXPECT_FALSE(GestureFromName("OK").has_value());
  EXPECT_FALSE(GestureFromName("").has_value());
  EXPECT_STREQ(GestureName(Gesture::kNumGestures), "unknown");
}

TEST(GestureTest, HagridOrder) {
  // HaGRID's class list, in its order.
  const char* kHagrid[] = {
      "call", "dislike",       "fist",  "four",   "like",           "mute",
      "ok",   "one",           "palm",  "peace",  "peace_inverted", "rock",
      "stop", "stop_inverted", "three", "three2", "two_up",         "two_up_inverted"};
  for (int i = 0; i < kNumHagridGestures; ++i) {
    EXPECT_STREQ(GestureName(static_cast<Gesture>(i)), kHagrid[i]);
    EXPECT_TRUE(IsHagridGesture(static_cast<Gesture>(i)));
  }
  EXPECT_FALSE(IsHagridGesture(Gesture::kRelaxed));
  EXPECT_FALSE(IsHagridGesture(Gesture::kPinchCurled));
  EXPECT_STREQ(GestureName(Gesture::kAlmostOk), "almost_ok");
  EXPECT_STREQ(GestureName(Gesture::kPinchCurled), "pinch_curled");
}

TEST(GestureTest, OnlyOkIsOk) {
  for (int i = 0; i < kNumGestures; ++i) {
    const Gesture g = static_cast<Gesture>(i);
    EXPECT_EQ(IsOk(g), g == Gesture::kOk) << GestureName(g);
  }
  EXPECT_TRUE(IsInvertedGesture(Gesture::kTwoUpInverted));
  EXPECT_FALSE(IsInvertedGesture(Gesture::kTwoUp));
}

}  // namespace
}  // namespace gpos::sim
