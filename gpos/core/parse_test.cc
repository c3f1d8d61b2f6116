#include "gpos/core/parse.h"

#include <gtest/gtest.h>

namespace gpos {
namespace {

TEST(ParseTest, FiniteNumberFillsTheWholeString) {
  EXPECT_EQ(ParseFiniteNumber("6.5"), 6.5);
  EXPECT_EQ(ParseFiniteNumber("-2"), -2.0);
  EXPECT_EQ(ParseFiniteNumber("1e-3"), 1e-3);
  for (const char* bad : {"", " 6", "6 ", "6x", "x", "inf", "nan", "1e999"})
    EXPECT_FALSE(ParseFiniteNumber(bad).has_value()) << bad;
}

TEST(ParseTest, SecondsTakeNoUnitSOrMs) {
  EXPECT_EQ(ParseSeconds("6.5"), 6.5);
  EXPECT_EQ(ParseSeconds("6.5s"), 6.5);
  EXPECT_DOUBLE_EQ(*ParseSeconds("300ms"), 0.3);
  EXPECT_EQ(ParseSeconds("-1"), -1.0);  // the sign is the caller's to check
  for (const char* bad : {"", "s", "ms", "1mss", "1 s", "1m", "x", "1e999ms"})
    EXPECT_FALSE(ParseSeconds(bad).has_value()) << bad;
}

TEST(ParseTest, FiniteTripleIsThreeNumbersAndTwoCommas) {
  const auto t = ParseFiniteTriple("3,0,-1.5");
  ASSERT_TRUE(t.has_value());
  EXPECT_EQ((*t)[0], 3.0);
  EXPECT_EQ((*t)[1], 0.0);
  EXPECT_EQ((*t)[2], -1.5);
  for (const char* bad : {"", "3,0", "3,0,0,1", "3, 0, 0", "3,x,0", ",,", "3,0,inf", "3,,0"})
    EXPECT_FALSE(ParseFiniteTriple(bad).has_value()) << bad;
}

}  // namespace
}  // namespace gpos
