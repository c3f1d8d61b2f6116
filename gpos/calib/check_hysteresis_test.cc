#include "gpos/calib/check_hysteresis.h"

#include <gtest/gtest.h>

namespace gpos::calib {
namespace {

TEST(CheckHysteresisTest, HealthyOnlyAfterVerifyGoodInARow) {
  CheckHysteresis h(3, 2);
  EXPECT_FALSE(h.healthy());
  EXPECT_FALSE(h.verified_once());
  h.Good();
  h.Good();
  EXPECT_FALSE(h.healthy());
  h.Bad("off by 3 mm");  // breaks the run before it verified
  h.Good();
  h.Good();
  EXPECT_FALSE(h.healthy());
  EXPECT_EQ(h.good_run(), 2);
  h.Good();
  EXPECT_TRUE(h.healthy());
  EXPECT_TRUE(h.verified_once());
}

TEST(CheckHysteresisTest, OneBadResultIsToleratedTheFaultCountIsNot) {
  CheckHysteresis h(2, 2);
  h.Good();
  h.Good();
  h.Bad("off by 3 mm");
  EXPECT_TRUE(h.healthy());
  EXPECT_EQ(h.bad_run(), 1);
  h.Good();  // a good result clears the bad run
  h.Bad("off by 4 mm");
  EXPECT_TRUE(h.healthy());
  h.Bad("off by 5 mm");
  EXPECT_FALSE(h.healthy());
  EXPECT_TRUE(h.verified_once());
  EXPECT_EQ(h.last_bad_reason(), "off by 5 mm");
}

TEST(CheckHysteresisTest, RecoveryNeedsVerifyGoodInARowAndSaysSo) {
  CheckHysteresis h(3, 1);
  for (int i = 0; i < 3; ++i) h.Good();
  h.Bad("moved 4.2 mm");
  ASSERT_FALSE(h.healthy());
  h.Good();
  EXPECT_FALSE(h.healthy());
  EXPECT_EQ(h.Recovering("good estimates"), "moved 4.2 mm (recovering: 1 of 3 good estimates)");
  h.Good();
  h.Good();
  EXPECT_TRUE(h.healthy());
}

}  // namespace
}  // namespace gpos::calib
