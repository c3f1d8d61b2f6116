// The sender-side checks (SAFETY 4) and the TableController contract on the in-process adapter,
// with injected time.
#include "gpos/control/sim_table_controller.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "gpos/testing/status_matchers.h"

namespace gpos::control {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr char kKey[] = "test-key-0123456789abcdef";

class SimTableControllerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    TableModelOptions o;
    o.mac_key = kKey;
    o.initial = {0.0, -170.0};
    model_.emplace(*TableModel::Create(o));
    table_.emplace(&*model_, kKey);
  }
  AbsoluteTarget Target(double z, double y, int lifetime_ms = 100) {
    AbsoluteTarget t;
    t.longitudinal_mm = z;
    t.height_mm = y;
    t.command_id = 500 + next_;
    t.sequence = next_++;
    t.issued = model_->now();
    t.expiry = Timestamp{t.issued.us + lifetime_ms * 1000};
    return t;
  }
  // Advances with heartbeats from the controller at 20 Hz.
  void RunFor(double seconds) {
    const int64_t end = model_->now().us + static_cast<int64_t>(seconds * 1e6);
    while (model_->now().us < end) {
      model_->AdvanceTo(Timestamp{std::min(end, model_->now().us + 50000)});
      GPOS_ASSERT_OK(table_->Heartbeat());
    }
  }
  std::optional<TableModel> model_;
  std::optional<SimTableController> table_;
  uint32_t next_ = 1;
};

TEST_F(SimTableControllerTest, NothingWorksBeforeConnect) {
  EXPECT_THAT(table_->SendTarget(Target(100, -170)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("not connected")));
  EXPECT_THAT(table_->ReadStatus().status(),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("not connected")));
}

TEST_F(SimTableControllerTest, MovesToTheTargetAndStopsLatched) {
  GPOS_ASSERT_OK(table_->Connect());
  GPOS_ASSERT_OK(table_->Heartbeat());
  GPOS_ASSERT_OK(table_->SendTarget(Target(300, -160)));
  RunFor(5.0);
  GPOS_ASSERT_OK_AND_ASSIGN(TableStatus s, table_->ReadStatus());
  EXPECT_EQ(s.state, TableMotionState::kIdle);
  EXPECT_NEAR(s.position_mm, 300.0, 0.5);
  EXPECT_NEAR(s.height_mm, -160.0, 0.5);
  GPOS_ASSERT_OK(table_->Stop());
  EXPECT_THAT(table_->SendTarget(Target(100, -170)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("stop_latched")));
  GPOS_ASSERT_OK(table_->Reset());
  GPOS_EXPECT_OK(table_->SendTarget(Target(100, -170)));
}

TEST_F(SimTableControllerTest, NumbersAreCheckedBeforeSending) {
  GPOS_ASSERT_OK(table_->Connect());
  GPOS_ASSERT_OK(table_->Heartbeat());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THAT(table_->SendTarget(Target(nan, -170)),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("finite")));
  EXPECT_THAT(table_->SendTarget(Target(100, -inf)),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("finite")));
  // A unit mistake (metres or micrometres for millimetres) lands outside the travel.
  EXPECT_THAT(
      table_->SendTarget(Target(150000, -170)),
      StatusIs(StatusCode::kOutOfRange,
               HasSubstr("outside travel [-1000.000, 2000.000] mm (refused, not clamped)")));
  EXPECT_THAT(table_->SendTarget(Target(100, -0.17)),
              StatusIs(StatusCode::kOutOfRange, HasSubstr("target height")));
  EXPECT_THAT(table_->SendTarget(Target(100, -170, 250)),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("lifetime")));
  AbsoluteTarget stale = Target(100, -170);
  model_->AdvanceTo(Timestamp{model_->now().us + 120000});
  GPOS_ASSERT_OK(table_->Heartbeat());
  EXPECT_THAT(table_->SendTarget(stale),
              StatusIs(StatusCode::kDeadlineExceeded, HasSubstr("expired")));
  AbsoluteTarget future = Target(100, -170);
  future.issued.us += 50000;
  future.expiry.us += 50000;
  EXPECT_THAT(table_->SendTarget(future),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("future")));
  AbsoluteTarget zero = Target(100, -170);
  zero.command_id = 0;
  EXPECT_THAT(table_->SendTarget(zero),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("non-zero")));
  // Nothing of this reached the table.
  EXPECT_EQ(model_->status().rejection_count, 0u);
  EXPECT_EQ(model_->event_count(TableEventCode::kAccepted), 0u);
}

TEST_F(SimTableControllerTest, SequenceMustIncreaseAtTheSender) {
  GPOS_ASSERT_OK(table_->Connect());
  GPOS_ASSERT_OK(table_->Heartbeat());
  AbsoluteTarget t = Target(100, -170);
  GPOS_ASSERT_OK(table_->SendTarget(t));
  EXPECT_THAT(table_->SendTarget(t),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("above the last")));
  EXPECT_EQ(model_->event_count(TableEventCode::kAccepted), 1u);
}

TEST_F(SimTableControllerTest, WrongKeyIsRejectedByTheTable) {
  SimTableController forger(&*model_, "not-the-installer-key!");
  GPOS_ASSERT_OK(forger.Connect());
  GPOS_ASSERT_OK(forger.Heartbeat());
  EXPECT_THAT(forger.SendTarget(Target(100, -170)),
              StatusIs(StatusCode::kUnauthenticated, HasSubstr("bad_mac (security event)")));
  EXPECT_EQ(model_->status().security_event_count, 1u);
}

TEST_F(SimTableControllerTest, TableRefusalsCarryTheirReason) {
  GPOS_ASSERT_OK(table_->Connect());
  // No heartbeat yet.
  EXPECT_THAT(table_->SendTarget(Target(100, -170)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("rejected: no_heartbeat")));
  GPOS_ASSERT_OK(table_->Heartbeat());
  GPOS_ASSERT_OK(table_->SendTarget(Target(500, -170)));
  EXPECT_THAT(table_->SendTarget(Target(100, -170)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("rejected: busy")));
  RunFor(0.5);
  GPOS_ASSERT_OK(table_->Stop());
  EXPECT_THAT(table_->Reset(),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("reset_while_moving")));
}

}  // namespace
}  // namespace gpos::control
