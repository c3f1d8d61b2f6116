// The motion gate (SAFETY 1-4, 9-12, 14-18) against the simulated table with injected time, plus a
// scripted fake controller for what the simulation cannot produce (overshoot, link errors).
#include "gpos/control/motion_gate.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <optional>

#include "gpos/control/sim_table_controller.h"
#include "gpos/control/table_model.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::control {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr char kKey[] = "test-key-0123456789abcdef";
const double kNaN = std::numeric_limits<double>::quiet_NaN();
const double kInf = std::numeric_limits<double>::infinity();

GateInputs AllOk() {
  GateInputs in;
  in.calibration_ok = in.models_ok = in.audit_ok = in.camera_healthy = true;
  return in;
}

class MotionGateTest : public ::testing::Test {
 protected:
  void SetUpTable(TableState initial) {
    TableModelOptions o;
    o.mac_key = kKey;
    o.initial = initial;
    model_.emplace(*TableModel::Create(o));
    table_.emplace(&*model_, kKey);
    GPOS_ASSERT_OK(table_->Connect());
    StatusOr<MotionGate> g = MotionGate::Create(&*table_);
    GPOS_ASSERT_OK(g.status());
    gate_.emplace(std::move(*g));
    gate_->SetInputs(AllOk());
    gate_->Tick(now());  // first heartbeat
  }
  void SetUp() override { SetUpTable({0.0, -170.0}); }

  Timestamp now() const { return model_->now(); }
  GateRequest Request(double x, double y, double z) {
    GateRequest r;
    r.target_scanner_mm = Vec3d(x, y, z);
    r.track_id = 4;
    r.confirmed_at = now();
    return r;
  }
  // Advances model time in 50 ms steps (20 Hz), ticking the gate, until it arrives, stops or the
  // time is up. Returns the last TickResult (the arriving / stopping one if any).
  TickResult RunFor(double seconds, bool until_event = true) {
    const int64_t end = model_->now().us + static_cast<int64_t>(seconds * 1e6);
    TickResult r;
    while (model_->now().us < end) {
      model_->AdvanceTo(Timestamp{std::min(end, model_->now().us + 50000)});
      r = gate_->Tick(now());
      if (until_event && (r.arrived || r.stopped)) return r;
    }
    return r;
  }
  uint64_t Accepted() const { return model_->event_count(TableEventCode::kAccepted); }
  // A refusal: the reason, and nothing reached the table.
  void ExpectRefused(const GateRequest& req, StatusCode code, const std::string& reason) {
    const uint32_t last_id = model_->status().last_accepted_id;
    const uint64_t accepted = Accepted();
    const uint64_t rejected = model_->status().rejection_count;
    const GateState before = gate_->state();
    EXPECT_THAT(gate_->Start(now(), req), StatusIs(code, HasSubstr(reason)));
    EXPECT_EQ(model_->status().last_accepted_id, last_id);
    EXPECT_EQ(Accepted(), accepted);
    EXPECT_EQ(model_->status().rejection_count, rejected) << "a command reached the table";
    EXPECT_EQ(gate_->state(), before);
    ASSERT_FALSE(gate_->events().empty());
    EXPECT_EQ(gate_->events().back().kind, GateEventKind::kRefused);
    EXPECT_THAT(gate_->events().back().detail, HasSubstr(reason));
  }

  std::optional<TableModel> model_;
  std::optional<SimTableController> table_;
  std::optional<MotionGate> gate_;
};

TEST(MotionGateStaticTest, TargetForBringsThePointToTheIsocentre) {
  const TableState t = MotionGate::TargetFor({-900.0, -170.0}, Vec3d(3.0, 40.0, -1500.0));
  EXPECT_DOUBLE_EQ(t.position_mm, 600.0);  // 1500 mm into the bore
  EXPECT_DOUBLE_EQ(t.height_mm, -210.0);   // 40 mm down
}

TEST(MotionGateStaticTest, CreateChecksItsArguments) {
  EXPECT_THAT(MotionGate::Create(nullptr).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("no table controller")));
  TableModelOptions o;
  o.mac_key = kKey;
  TableModel model = *TableModel::Create(o);
  SimTableController table(&model, kKey);
  MotionGateOptions bad;
  bad.command_lifetime_ms = 201;
  EXPECT_THAT(MotionGate::Create(&table, bad).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("command_lifetime_ms")));
  bad = {};
  bad.max_speed_mm_s = kNaN;
  EXPECT_THAT(MotionGate::Create(&table, bad).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("max_speed_mm_s")));
}

TEST_F(MotionGateTest, StartUpIsIdleAndRefusesWithoutInputs) {
  StatusOr<MotionGate> g = MotionGate::Create(&*table_);
  GPOS_ASSERT_OK(g.status());
  EXPECT_EQ(g->state(), GateState::kIdle);
  EXPECT_FALSE(g->expected().has_value());
  EXPECT_THAT(g->Start(now(), Request(0, -10, -300)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("calibration not ok")));
  EXPECT_EQ(Accepted(), 0u);
}

TEST_F(MotionGateTest, ValidRequestMovesTheTableAndArrives) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(5.0, -10.0, -300.0)));
  EXPECT_EQ(gate_->state(), GateState::kMoving);
  EXPECT_EQ(Accepted(), 1u);
  ASSERT_TRUE(model_->target().has_value());
  EXPECT_DOUBLE_EQ(model_->target()->position_mm, 300.0);
  EXPECT_DOUBLE_EQ(model_->target()->height_mm, -160.0);
  ASSERT_TRUE(gate_->expected().has_value());
  const ExpectedMotion e = *gate_->expected();
  EXPECT_EQ(model_->status().last_accepted_id, e.command_id);
  EXPECT_EQ(e.track_id, 4);
  EXPECT_NEAR(e.expected_s, 3.0, 1e-9);  // 300 mm at 100 mm/s outside the slow zone
  EXPECT_NEAR(e.timeout_s, 5.5, 1e-9);
  EXPECT_EQ(gate_->events().back().kind, GateEventKind::kCommand);

  const TickResult r = RunFor(10.0);
  EXPECT_TRUE(r.arrived) << r.detail;
  EXPECT_FALSE(r.stopped);
  EXPECT_EQ(gate_->state(), GateState::kIdle);
  EXPECT_NEAR(model_->status().position_mm, 300.0, 1.0);
  EXPECT_NEAR(model_->status().height_mm, -160.0, 1.0);
  EXPECT_EQ(gate_->events().back().kind, GateEventKind::kArrived);
  EXPECT_EQ(Accepted(), 1u);

  // Done: a second, new confirmation may move again, with a new id and sequence.
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0.0, 0.0, 100.0)));
  EXPECT_GT(gate_->expected()->command_id, e.command_id);
  EXPECT_GT(gate_->expected()->sequence, e.sequence);
  EXPECT_TRUE(RunFor(10.0).arrived);
  EXPECT_NEAR(model_->status().position_mm, 200.0, 1.0);
}

TEST_F(MotionGateTest, MotionThroughTheSlowZoneIsNotMistakenForAFault) {
  SetUpTable({-900.0, -170.0});  // the twin's loading position, inside the slow zone
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0.0, 40.0, -1500.0)));
  // 350 mm inside the slow zone at 50 mm/s + 1150 mm at 100 mm/s.
  EXPECT_NEAR(gate_->expected()->expected_s, 7.0 + 11.5, 1e-9);
  const TickResult r = RunFor(40.0);
  EXPECT_TRUE(r.arrived) << GateStopCauseName(r.cause) << ": " << r.detail;
  EXPECT_NEAR(model_->status().position_mm, 600.0, 1.0);
  EXPECT_NEAR(model_->status().height_mm, -210.0, 1.0);
}

TEST_F(MotionGateTest, NonFiniteNumbersAreRefused) {
  for (const Vec3d& p : {Vec3d(kNaN, 0, -100), Vec3d(0, kNaN, -100), Vec3d(0, 0, kNaN),
                         Vec3d(0, 0, kInf), Vec3d(0, -kInf, 0)}) {
    GateRequest r = Request(0, 0, 0);
    r.target_scanner_mm = p;
    ExpectRefused(r, StatusCode::kInvalidArgument, "must be finite");
  }
  GateRequest future = Request(0, 0, -100);
  future.confirmed_at = Timestamp{now().us + 1};
  ExpectRefused(future, StatusCode::kInvalidArgument, "after now");
}

TEST_F(MotionGateTest, OutOfTravelIsRefusedNotClamped) {
  // Travel z [-1000, 2000], y [-600, -100]; margin 5 mm; table at (0, -170).
  ExpectRefused(Request(0, 0, -1996.0), StatusCode::kOutOfRange, "refused, not clamped");
  ExpectRefused(Request(0, 0, 996.0), StatusCode::kOutOfRange, "target longitudinal -996.000");
  ExpectRefused(Request(0, 426.0, 0), StatusCode::kOutOfRange, "target height -596.000");
  ExpectRefused(Request(0, -66.0, 0), StatusCode::kOutOfRange, "target height -104.000");
  // Exactly at the margin is allowed.
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -1995.0)));
  EXPECT_DOUBLE_EQ(model_->target()->position_mm, 1995.0);
}

TEST_F(MotionGateTest, LateralOffsetIsRefused) {
  // Beyond the table top's half width (250 mm): not on the patient.
  ExpectRefused(Request(250.5, 0, -100), StatusCode::kOutOfRange, "target off the table's axis");
  ExpectRefused(Request(-251, 0, -100), StatusCode::kOutOfRange, "target off the table's axis");
  GPOS_EXPECT_OK(gate_->Start(now(), Request(-250.0, 0, -100)));
}

TEST_F(MotionGateTest, PreconditionsAreRefusedWithTheirReason) {
  struct Case {
    bool GateInputs::*flag;
    const char* reason;
  } cases[] = {{&GateInputs::calibration_ok, "calibration not ok"},
               {&GateInputs::models_ok, "models / config not ok"},
               {&GateInputs::audit_ok, "audit log not ok"},
               {&GateInputs::camera_healthy, "camera unhealthy"}};
  for (const Case& c : cases) {
    GateInputs in = AllOk();
    in.*(c.flag) = false;
    in.reason = "because";
    gate_->SetInputs(in);
    ExpectRefused(Request(0, 0, -100), StatusCode::kFailedPrecondition, c.reason);
    EXPECT_THAT(gate_->events().back().detail, HasSubstr("(because)"));
  }
  gate_->SetInputs(AllOk());
  GPOS_EXPECT_OK(gate_->Start(now(), Request(0, 0, -100)));
}

TEST_F(MotionGateTest, TableMovingIsRefused) {
  // Someone else's command (a second sender on the same table) is running.
  SimTableController other(&*model_, kKey);
  GPOS_ASSERT_OK(other.Connect());
  AbsoluteTarget t{500.0, -170.0, 900, 1, now(), {now().us + 100000}};
  GPOS_ASSERT_OK(other.SendTarget(t));
  model_->AdvanceTo(Timestamp{now().us + 100000});
  ExpectRefused(Request(0, 0, -100), StatusCode::kFailedPrecondition, "not at standstill");
  EXPECT_EQ(model_->status().last_accepted_id, 900u);
}

TEST_F(MotionGateTest, TableFaultAndManualInputAreRefused) {
  model_->ManualInput(10.0, 0.0);
  ExpectRefused(Request(0, 0, -100), StatusCode::kFailedPrecondition, "manual input");
  GPOS_ASSERT_OK(gate_->Reset(now()));  // clears the table's manual latch; moves nothing
  EXPECT_FALSE(model_->status().manual);
  EXPECT_EQ(Accepted(), 0u);
  model_->InjectFault(InjectedFault::kDrive);
  model_->AdvanceTo(Timestamp{now().us + 10000});
  ExpectRefused(Request(0, 0, -100), StatusCode::kFailedPrecondition, "table fault");
}

TEST_F(MotionGateTest, TableStopLatchedIsRefused) {
  GPOS_ASSERT_OK(table_->Stop());  // e.g. the vendor's console stop
  ExpectRefused(Request(0, 0, -100), StatusCode::kFailedPrecondition, "table stop latched");
}

TEST_F(MotionGateTest, DuplicateStartWhileMovingIsRefused) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -300)));
  const uint32_t id = model_->status().last_accepted_id;
  RunFor(0.5);
  for (int i = 0; i < 10; ++i) {
    ExpectRefused(Request(0, 0, -300), StatusCode::kFailedPrecondition, "already moving");
  }
  EXPECT_EQ(model_->status().last_accepted_id, id);
  EXPECT_EQ(Accepted(), 1u);
  EXPECT_TRUE(RunFor(10.0).arrived);
}

TEST_F(MotionGateTest, StopDuringMotionIsSentAtOnceAndLatches) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -800)));
  RunFor(2.0);
  ASSERT_EQ(model_->state(), TableMotionState::kMoving);
  const Timestamp t = now();
  EXPECT_EQ(gate_->Stop(t, GateStopCause::kOperatorStop, "console"), t);
  // Sent within the call: the table has latched the stop at the same instant.
  EXPECT_EQ(model_->state(), TableMotionState::kStopped);
  EXPECT_EQ(model_->event_count(TableEventCode::kStopCommand), 1u);
  EXPECT_EQ(gate_->state(), GateState::kLatched);
  EXPECT_EQ(gate_->latched_cause(), GateStopCause::kOperatorStop);
  EXPECT_EQ(gate_->events().back().kind, GateEventKind::kStop);
  EXPECT_THAT(gate_->events().back().detail, HasSubstr("operator_stop: console"));
  RunFor(2.0, /*until_event=*/false);
  EXPECT_EQ(model_->true_velocity_mm_s(), 0.0);
  EXPECT_LT(model_->status().position_mm, 790.0);
  EXPECT_EQ(Accepted(), 1u);
}

TEST_F(MotionGateTest, EnableLostIsAStopCause) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -800)));
  RunFor(1.0);
  gate_->Stop(now(), GateStopCause::kEnableLost, "OK sign gone");
  EXPECT_EQ(model_->state(), TableMotionState::kStopped);
  EXPECT_EQ(gate_->latched_cause(), GateStopCause::kEnableLost);
}

TEST_F(MotionGateTest, NoAutomaticResumeAfterAStop) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -800)));
  RunFor(1.0);
  gate_->Stop(now(), GateStopCause::kOperatorStop);
  RunFor(5.0, /*until_event=*/false);  // ticking on: nothing resumes
  EXPECT_EQ(Accepted(), 1u);
  ExpectRefused(Request(0, 0, -100), StatusCode::kFailedPrecondition, "latched after a stop");
  const double pos = model_->status().position_mm;
  GPOS_ASSERT_OK(gate_->Reset(now()));
  EXPECT_EQ(gate_->state(), GateState::kIdle);
  EXPECT_EQ(model_->state(), TableMotionState::kIdle);
  RunFor(3.0, /*until_event=*/false);  // Reset alone never moves
  EXPECT_EQ(Accepted(), 1u);
  EXPECT_DOUBLE_EQ(model_->status().position_mm, pos);
  // A new confirmation after the reset moves again.
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -50)));
  EXPECT_TRUE(RunFor(10.0).arrived);
  EXPECT_NEAR(model_->status().position_mm, pos + 50.0, 1.0);
}

TEST_F(MotionGateTest, ResetWhileMovingIsRefused) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -300)));
  EXPECT_THAT(gate_->Reset(now()), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("moving")));
  EXPECT_EQ(gate_->state(), GateState::kMoving);
}

TEST_F(MotionGateTest, ResetRefusedByABrakingTableStaysLatched) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -800)));
  RunFor(2.0);
  gate_->Stop(now(), GateStopCause::kOperatorStop);
  EXPECT_THAT(gate_->Reset(now()),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("reset_while_moving")));
  EXPECT_EQ(gate_->state(), GateState::kLatched);
}

struct FaultCase {
  InjectedFault fault;
  double inject_after_s;
  double z;  // request's P.z (table from 0)
  std::vector<GateStopCause> causes;
};

class MotionGateFaultTest : public MotionGateTest,
                            public ::testing::WithParamInterface<FaultCase> {};

TEST_P(MotionGateFaultTest, DetectedByTickAndStopped) {
  const FaultCase& c = GetParam();
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, c.z)));
  const Timestamp sent = now();
  ASSERT_FALSE(RunFor(c.inject_after_s).stopped);
  const double pos_at_fault = model_->status().position_mm;
  model_->InjectFault(c.fault);
  const TickResult r = RunFor(30.0);
  if (c.fault == InjectedFault::kWrongDirection) {
    // Caught within 5 mm (+ one 50 ms tick) of reversing, not only once behind the start.
    EXPECT_GT(model_->status().position_mm, pos_at_fault - 15.0) << r.detail;
  }
  ASSERT_TRUE(r.stopped) << InjectedFaultName(c.fault);
  EXPECT_FALSE(r.arrived);
  EXPECT_THAT(c.causes, ::testing::Contains(r.cause))
      << InjectedFaultName(c.fault) << " -> " << GateStopCauseName(r.cause) << ": " << r.detail;
  EXPECT_EQ(gate_->state(), GateState::kLatched);
  EXPECT_EQ(model_->status().state == TableMotionState::kStopped ||
                model_->status().state == TableMotionState::kFault,
            true);
  EXPECT_GE(model_->event_count(TableEventCode::kStopCommand), 1u);
  if (r.cause == GateStopCause::kStall) {
    // Stopped at the first tick more than stall_s (1 s) after the last millimetre of progress:
    // at most 1 s + one 50 ms tick + the braking distance's time after the fault.
    EXPECT_LE(SecondsBetween(sent, now()), c.inject_after_s + 1.0 + 0.3) << r.detail;
    EXPECT_THAT(r.detail, HasSubstr("no progress"));
  }
  EXPECT_THAT(gate_->Start(now(), Request(0, 0, -10)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("latched")));
}

INSTANTIATE_TEST_SUITE_P(
    Faults, MotionGateFaultTest,
    ::testing::Values(
        FaultCase{InjectedFault::kWrongDirection, 1.0, -500, {GateStopCause::kWrongDirection}},
        FaultCase{InjectedFault::kOverspeed, 0.2, -800, {GateStopCause::kOverspeed}},
        FaultCase{InjectedFault::kStall, 1.0, -500, {GateStopCause::kStall}},
        FaultCase{InjectedFault::kFrozenFeedback,
                  1.0,
                  -500,
                  {GateStopCause::kStall, GateStopCause::kNotAtTarget}},
        FaultCase{InjectedFault::kDrive, 1.0, -500, {GateStopCause::kTableFault}}),
    [](const ::testing::TestParamInfo<FaultCase>& i) {
      return std::string(InjectedFaultName(i.param.fault));
    });

TEST_F(MotionGateTest, ManualInputDuringMotionStops) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -500)));
  RunFor(1.0);
  model_->ManualInput(0.0, 5.0);
  const TickResult r = RunFor(1.0);
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kManualInput);
  EXPECT_EQ(gate_->state(), GateState::kLatched);
}

TEST_F(MotionGateTest, CameraUnhealthyDuringMotionStops) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -500)));
  RunFor(1.0);
  GateInputs in = AllOk();
  in.camera_healthy = false;
  in.reason = "frame age 180 ms";
  gate_->SetInputs(in);
  const TickResult r = RunFor(0.1);
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kCameraUnhealthy);
  EXPECT_THAT(r.detail, HasSubstr("frame age 180 ms"));
  EXPECT_EQ(model_->state(), TableMotionState::kStopped);
}

// gpos calibrate --table: an installer's move to an absolute table state. Waived by name:
// calibration, models, camera. Everything the table reports, the travel and supervision still hold.
TEST_F(MotionGateTest, CalibrationMoveWaivesOnlyCalibrationModelsAndCamera) {
  GateInputs in;  // nothing ok but the audit log: no calibration exists yet
  in.audit_ok = true;
  in.reason = "no calibration";
  gate_->SetInputs(in);
  EXPECT_THAT(gate_->Start(now(), Request(0, 0, -300)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("calibration not ok")));
  GPOS_ASSERT_OK(gate_->StartCalibrationMove(now(), {-400.0, -300.0}, "installer"));
  EXPECT_EQ(gate_->state(), GateState::kMoving);
  ASSERT_TRUE(gate_->expected().has_value());
  EXPECT_TRUE(gate_->expected()->calibration);
  EXPECT_THAT(gate_->events().back().detail,
              HasSubstr("as a calibration move requested by installer (waived: calibration, models, camera)"));
  ASSERT_TRUE(model_->target().has_value());
  EXPECT_DOUBLE_EQ(model_->target()->position_mm, -400.0);
  EXPECT_DOUBLE_EQ(model_->target()->height_mm, -300.0);
  // The camera is not watched during a calibration move: unhealthy does not stop it.
  const TickResult r = RunFor(10.0);
  ASSERT_TRUE(r.arrived) << r.detail;
  EXPECT_NEAR(model_->status().position_mm, -400.0, 1.0);
  EXPECT_NEAR(model_->status().height_mm, -300.0, 1.0);
  EXPECT_EQ(Accepted(), 1u);
}

TEST_F(MotionGateTest, CalibrationMoveIsRefusedLikeAnyOther) {
  GateInputs in;
  gate_->SetInputs(in);  // no audit log: never waived
  EXPECT_THAT(gate_->StartCalibrationMove(now(), {-400.0, -300.0}, "installer"),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("audit log not ok")));
  in.audit_ok = true;
  gate_->SetInputs(in);
  EXPECT_THAT(gate_->StartCalibrationMove(now(), {-400.0, -300.0}, ""),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("requested_by")));
  EXPECT_THAT(gate_->StartCalibrationMove(now(), {kNaN, -300.0}, "installer"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("finite")));
  const TableLimits l = model_->status().limits;
  EXPECT_THAT(gate_->StartCalibrationMove(now(), {l.longitudinal_max_mm - 1.0, -300.0}, "installer"),
              StatusIs(StatusCode::kOutOfRange, HasSubstr("refused, not clamped")));
  EXPECT_THAT(gate_->StartCalibrationMove(now(), {-400.0, l.height_min_mm}, "installer"),
              StatusIs(StatusCode::kOutOfRange, HasSubstr("height")));
  model_->ManualInput(0.0, 5.0);
  EXPECT_THAT(gate_->StartCalibrationMove(now(), {-400.0, -300.0}, "installer"),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("manual input")));
  EXPECT_EQ(Accepted(), 0u);
}

TEST_F(MotionGateTest, CalibrationMoveIsSupervisedStoppedAndLatched) {
  GateInputs in;
  in.audit_ok = true;
  gate_->SetInputs(in);
  GPOS_ASSERT_OK(gate_->StartCalibrationMove(now(), {-600.0, -170.0}, "installer"));
  RunFor(1.0);
  EXPECT_THAT(gate_->StartCalibrationMove(now(), {-300.0, -170.0}, "installer"),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("already moving")));
  model_->ManualInput(0.0, 5.0);
  const TickResult r = RunFor(1.0);
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kManualInput);
  EXPECT_THAT(gate_->StartCalibrationMove(now(), {-300.0, -170.0}, "installer"),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("latched")));
}

TEST_F(MotionGateTest, MissedTicksStopTheTableByItselfAndTheGateLatches) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -500)));
  RunFor(1.0);
  model_->AdvanceTo(Timestamp{now().us + 300000});  // the loop froze for 300 ms: no heartbeat
  EXPECT_EQ(model_->status().stop_cause, StopCause::kHeartbeatLost);
  const TickResult r = gate_->Tick(now());
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kTableStopped);
  EXPECT_THAT(r.detail, HasSubstr("heartbeat_lost"));
}

TEST_F(MotionGateTest, LinkLostDuringMotionStops) {
  GPOS_ASSERT_OK(gate_->Start(now(), Request(0, 0, -500)));
  RunFor(1.0);
  table_->Disconnect();
  const TickResult r = RunFor(0.1);
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kLinkLost);
  EXPECT_TRUE(gate_->stop_pending());  // the stop could not be sent either
  EXPECT_EQ(gate_->events().back().kind, GateEventKind::kStopFailed);
  // No heartbeats are sent meanwhile: the table stops itself within its 150 ms timeout.
  RunFor(0.3, /*until_event=*/false);
  EXPECT_EQ(model_->status().stop_cause, StopCause::kHeartbeatLost);
  EXPECT_THAT(gate_->Reset(now()),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("not been delivered")));
  GPOS_ASSERT_OK(table_->Connect());
  RunFor(0.1, /*until_event=*/false);  // the retry gets through
  EXPECT_FALSE(gate_->stop_pending());
  RunFor(1.0, /*until_event=*/false);
  GPOS_EXPECT_OK(gate_->Reset(now()));
  EXPECT_EQ(Accepted(), 1u);
}

// A scripted controller: status as the test sets it; records what is sent.
class FakeTable final : public TableController {
 public:
  Status Connect() override { return OkStatus(); }
  void Disconnect() override {}
  bool connected() const override { return true; }
  StatusOr<TableStatus> ReadStatus() override {
    if (!read_error.ok()) return read_error;
    return status;
  }
  Status SendTarget(const AbsoluteTarget& t) override {
    sent.push_back(t);
    if (!read_error_after_send.ok()) read_error = read_error_after_send;
    if (send_error.ok()) {
      status.state = TableMotionState::kMoving;
      status.last_accepted_id = t.command_id;
      status.last_accepted_sequence = t.sequence;
    }
    return send_error;
  }
  Status Heartbeat() override {
    ++heartbeats;
    return OkStatus();
  }
  Status Stop() override {
    ++stops;
    status.state = TableMotionState::kStopped;
    return OkStatus();
  }
  Status Reset() override { return OkStatus(); }

  TableStatus status;
  Status read_error;
  Status send_error;
  Status read_error_after_send;  // the link dies during the send
  std::vector<AbsoluteTarget> sent;
  int heartbeats = 0;
  int stops = 0;
};

class MotionGateFakeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    table_.status.limits = TableModelOptions{}.limits();
    table_.status.position_mm = 0;
    table_.status.height_mm = -170;
    gate_.emplace(*MotionGate::Create(&table_));
    gate_->SetInputs(AllOk());
  }
  GateRequest Request(double z) {
    GateRequest r;
    r.target_scanner_mm = Vec3d(0, 0, z);
    r.confirmed_at = t_;
    return r;
  }
  FakeTable table_;
  std::optional<MotionGate> gate_;
  Timestamp t_ = Timestamp::FromSeconds(10.0);
};

TEST_F(MotionGateFakeTest, CommandIsOneAbsoluteTargetWithFreshIdSequenceAndExpiry) {
  table_.status.last_accepted_id = 41;
  table_.status.last_accepted_sequence = 7;  // e.g. before a restart: start above it
  GPOS_ASSERT_OK(gate_->Start(t_, Request(-300)));
  ASSERT_EQ(table_.sent.size(), 1u);
  const AbsoluteTarget& c = table_.sent[0];
  EXPECT_DOUBLE_EQ(c.longitudinal_mm, 300.0);
  EXPECT_DOUBLE_EQ(c.height_mm, -170.0);
  EXPECT_EQ(c.command_id, 42u);
  EXPECT_EQ(c.sequence, 8u);
  EXPECT_EQ(c.issued, t_);
  EXPECT_GT(c.expiry, c.issued);
  EXPECT_LE(c.expiry.us - c.issued.us, 200000);
}

TEST_F(MotionGateFakeTest, OvershootStops) {
  GPOS_ASSERT_OK(gate_->Start(t_, Request(-300)));
  table_.status.position_mm = 306.0;
  table_.status.velocity_mm_s = 10.0;
  const TickResult r = gate_->Tick(Timestamp{t_.us + 50000});
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kOvershoot);
  EXPECT_EQ(table_.stops, 1);
}

TEST_F(MotionGateFakeTest, SlowZoneOverspeedStops) {
  table_.status.position_mm = -900.0;  // |-900 - (-850)| <= 300: slow zone
  GPOS_ASSERT_OK(gate_->Start(t_, Request(-300)));
  table_.status.position_mm = -880.0;
  table_.status.velocity_mm_s = 60.0;
  const TickResult r = gate_->Tick(Timestamp{t_.us + 50000});
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kOverspeed);
  EXPECT_THAT(r.detail, HasSubstr("slow zone"));
}

TEST_F(MotionGateFakeTest, StatusReadErrorDuringMotionStops) {
  GPOS_ASSERT_OK(gate_->Start(t_, Request(-300)));
  table_.read_error = UnavailableError("table: timeout");
  const TickResult r = gate_->Tick(Timestamp{t_.us + 50000});
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kLinkLost);
  EXPECT_EQ(table_.stops, 1);
}

TEST_F(MotionGateFakeTest, NonFiniteStatusIsRefusedAndStopsAMotion) {
  table_.status.position_mm = kNaN;
  EXPECT_THAT(gate_->Start(t_, Request(-300)),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("non-finite")));
  EXPECT_TRUE(table_.sent.empty());
  table_.status.position_mm = 0;
  GPOS_ASSERT_OK(gate_->Start(t_, Request(-300)));
  table_.status.velocity_mm_s = kInf;
  const TickResult r = gate_->Tick(Timestamp{t_.us + 50000});
  ASSERT_TRUE(r.stopped);
  EXPECT_EQ(r.cause, GateStopCause::kLinkLost);
}

TEST_F(MotionGateFakeTest, SendErrorWithUnknownOutcomeStopsTheTable) {
  table_.send_error = UnavailableError("table: timeout after write");
  table_.read_error_after_send = UnavailableError("table: gone");
  EXPECT_THAT(gate_->Start(t_, Request(-300)),
              StatusIs(StatusCode::kUnavailable, HasSubstr("table stopped")));
  EXPECT_EQ(table_.stops, 1);
  EXPECT_EQ(gate_->state(), GateState::kLatched);
}

TEST_F(MotionGateFakeTest, TableRefusalIsARefusal) {
  table_.send_error = FailedPreconditionError("table: command 1 (sequence 1) rejected: busy");
  EXPECT_THAT(gate_->Start(t_, Request(-300)),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("rejected: busy")));
  EXPECT_EQ(table_.stops, 0);
  EXPECT_EQ(gate_->state(), GateState::kIdle);
  EXPECT_EQ(gate_->events().back().kind, GateEventKind::kRefused);
}

TEST_F(MotionGateFakeTest, TickSendsAHeartbeatInEveryState) {
  gate_->Tick(t_);
  EXPECT_EQ(table_.heartbeats, 1);
  GPOS_ASSERT_OK(gate_->Start(t_, Request(-300)));  // one more, before the command
  gate_->Tick(Timestamp{t_.us + 50000});
  EXPECT_EQ(table_.heartbeats, 3);
  gate_->Stop(Timestamp{t_.us + 60000}, GateStopCause::kOperatorStop);
  gate_->Tick(Timestamp{t_.us + 100000});
  EXPECT_EQ(table_.heartbeats, 4);
  const std::vector<GateEvent> ev = gate_->TakeEvents();
  ASSERT_EQ(ev.size(), 2u);
  EXPECT_EQ(ev[0].kind, GateEventKind::kCommand);
  EXPECT_EQ(ev[1].kind, GateEventKind::kStop);
  EXPECT_THAT(ev[1].ToString(), HasSubstr("10.060000 s stop: operator_stop"));
  EXPECT_TRUE(gate_->events().empty());
}

}  // namespace
}  // namespace gpos::control
