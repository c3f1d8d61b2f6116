// The depth-scale check against the room: the reference keeps what stayed put across the views and
// drops what moved (the table); the check finds a scale error of 2-5 % either way and passes a
// healthy camera with people in front of the room, noise and holes; too little room visible is
// "unverified", never "ok"; the monitor's start-up, fault and recovery counts; the file form's
// round trip and its errors.
#include "gpos/calib/depth_reference.h"

#include <random>

#include "gpos/testing/status_matchers.h"

namespace gpos::calib {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr int kW = 160, kH = 120;

// A room seen from the ceiling: a floor whose depth grows along y (the camera is tilted), a wall
// strip at the top, and a table top 700 mm nearer than the floor at `table_x` (px), `table_dz` mm
// nearer still (its height). noise_mm: Gaussian per pixel; scale: the camera's scale error.
cv::Mat Room(int table_x, double table_dz, double noise_mm = 0, double scale = 1.0, uint32_t seed = 1) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0.0, 1.0);
  cv::Mat d(kH, kW, CV_16UC1);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      double z = y < 16 ? 3200.0 - 3.0 * x : 2400.0 + 4.0 * y;  // wall, floor
      if (x >= table_x && x < table_x + 50 && y >= 40 && y < 90) z = 1700.0 - table_dz;
      d.at<uint16_t>(y, x) = static_cast<uint16_t>(std::lround(scale * (z + noise_mm * n(rng))));
    }
  return d;
}

DepthReference Reference() {
  auto r = BuildDepthReference({Room(20, 0, 2, 1.0, 1), Room(60, 100, 2, 1.0, 2), Room(100, 200, 2, 1.0, 3)});
  EXPECT_TRUE(r.ok()) << r.status().message();
  return *r;
}

TEST(DepthReference, KeepsTheRoomAndDropsWhatMoved) {
  const DepthReference r = Reference();
  EXPECT_EQ(r.cols, 20);
  EXPECT_EQ(r.rows, 15);
  EXPECT_EQ(r.views, 3);
  // Table cells (the table moved and changed height between the views) are not room.
  for (int cy = 5; cy < 11; ++cy)
    for (int cx = 3; cx < 19; ++cx) EXPECT_EQ(r.mm[cy * r.cols + cx], 0) << cx << "," << cy;
  // A floor cell and a wall cell: the median of the views, near the truth at the cell centre.
  EXPECT_NEAR(r.mm[13 * r.cols + 1], 2400.0 + 4.0 * 107.5, 4.0);
  EXPECT_NEAR(r.mm[0 * r.cols + 10], 3200.0 - 3.0 * 83.5, 4.0);
  EXPECT_GT(r.static_cells(), 150);
  EXPECT_LT(r.static_cells(), r.cols * r.rows);
}

TEST(DepthReference, BuildRefusesBadInput) {
  EXPECT_THAT(BuildDepthReference({Room(20, 0)}), StatusIs(StatusCode::kInvalidArgument, HasSubstr("at least 2 views")));
  cv::Mat f(kH, kW, CV_32FC1, cv::Scalar(1.0f));
  EXPECT_THAT(BuildDepthReference({Room(20, 0), f}), StatusIs(StatusCode::kInvalidArgument, HasSubstr("view 1")));
  EXPECT_THAT(BuildDepthReference({Room(20, 0), cv::Mat(60, 80, CV_16UC1, cv::Scalar(2000))}),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("80x60")));
  cv::Mat zero(kH, kW, CV_16UC1, cv::Scalar(0));
  EXPECT_THAT(BuildDepthReference({zero, zero}), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("no cell")));
  DepthReferenceOptions o;
  o.cell_px = 1;
  EXPECT_THAT(BuildDepthReference({Room(20, 0), Room(60, 0)}, o), StatusIs(StatusCode::kInvalidArgument, HasSubstr("cell_px")));
}

TEST(DepthScale, HealthyCameraPassesWithPeopleNoiseAndHoles) {
  const DepthReference r = Reference();
  cv::Mat d = Room(40, 50, 6, 1.0, 7);  // the table elsewhere, 3x the reference's noise
  // A person standing over a third of the floor (nearer by a varying amount), and holes.
  for (int y = 60; y < kH; ++y)
    for (int x = 0; x < 70; ++x) d.at<uint16_t>(y, x) = static_cast<uint16_t>(900 + 5 * x + 3 * y);
  std::mt19937 rng(3);
  std::bernoulli_distribution hole(0.35);
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < kW; ++x)
      if (hole(rng)) d.at<uint16_t>(y, x) = 0;
  const DepthScaleEstimate e = EstimateDepthScale(d, r);
  EXPECT_TRUE(e.ok) << e.reason;
  EXPECT_NEAR(e.scale, 1.0, 0.002);
  EXPECT_GT(e.support, 0.4);
  EXPECT_EQ(e.reason, "");
}

TEST(DepthScale, FindsAScaleErrorOfTwoToFivePercentEitherWay) {
  const DepthReference r = Reference();
  for (double k : {1.02, 1.03, 1.05, 0.98, 0.95}) {
    const DepthScaleEstimate e = EstimateDepthScale(Room(40, 50, 2, k, 11), r);
    EXPECT_TRUE(e.valid) << k << ": " << e.reason;
    EXPECT_FALSE(e.ok) << k;
    EXPECT_NEAR(e.scale, k, 0.002) << k;
    EXPECT_THAT(e.reason, HasSubstr("against the room")) << k;
  }
  EXPECT_THAT(EstimateDepthScale(Room(40, 50, 2, 1.03, 11), r).reason, HasSubstr("depth scale 1.030"));
  // Within the tolerance (1 %): ok.
  EXPECT_TRUE(EstimateDepthScale(Room(40, 50, 2, 1.006, 11), r).ok);
  EXPECT_TRUE(EstimateDepthScale(Room(40, 50, 2, 0.994, 11), r).ok);
}

TEST(DepthScale, TooLittleRoomIsUnverifiedNeverOk) {
  const DepthReference r = Reference();
  // Holes everywhere but a few cells.
  cv::Mat d = Room(40, 50);
  d(cv::Rect(0, 0, kW, kH - 8)).setTo(0);
  DepthScaleEstimate e = EstimateDepthScale(d, r);
  EXPECT_FALSE(e.valid);
  EXPECT_FALSE(e.ok);
  EXPECT_THAT(e.reason, HasSubstr("room cells visible"));
  // The room seen through a wavy sheet: no two cells agree on a scale.
  cv::Mat w = Room(40, 50);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) w.at<uint16_t>(y, x) = static_cast<uint16_t>(w.at<uint16_t>(y, x) * (0.6 + 0.003 * (((x / 8) * 7 + (y / 8) * 13) % 100)));
  e = EstimateDepthScale(w, r);
  EXPECT_FALSE(e.ok);
  EXPECT_THAT(e.reason, HasSubstr("agree on a scale"));
  // Wrong images.
  EXPECT_THAT(EstimateDepthScale(cv::Mat(), r).reason, HasSubstr("empty"));
  EXPECT_THAT(EstimateDepthScale(cv::Mat(60, 80, CV_16UC1, cv::Scalar(1)), r).reason, HasSubstr("80x60"));
}

TEST(DepthScaleMonitor, StartUpFaultAndRecoveryCounts) {
  auto m = DepthScaleMonitor::Create(Reference());
  ASSERT_TRUE(m.ok()) << m.status().message();
  const cv::Mat good = Room(40, 50, 2, 1.0, 5), bad = Room(40, 50, 2, 1.03, 5);
  // Start-up: three good checks.
  EXPECT_THAT(m->OnFrame(good).reason, HasSubstr("not yet verified (1 of 3"));
  EXPECT_FALSE(m->OnFrame(good).healthy);
  EXPECT_TRUE(m->OnFrame(good).healthy);
  // Two bad checks are tolerated, the third is a fault.
  EXPECT_TRUE(m->OnFrame(bad).healthy);
  EXPECT_TRUE(m->OnFrame(bad).healthy);
  DepthScaleVerdict v = m->OnFrame(bad);
  EXPECT_FALSE(v.healthy);
  EXPECT_THAT(v.reason, HasSubstr("depth scale 1.030"));
  // Recovery needs three good checks in a row; one bad one restarts the count.
  EXPECT_THAT(m->OnFrame(good).reason, HasSubstr("recovering: 1 of 3"));
  EXPECT_FALSE(m->OnFrame(bad).healthy);
  EXPECT_FALSE(m->OnFrame(good).healthy);
  EXPECT_FALSE(m->OnFrame(good).healthy);
  EXPECT_TRUE(m->OnFrame(good).healthy);
  // A camera that starts with a scale error never becomes healthy.
  auto m2 = DepthScaleMonitor::Create(Reference());
  ASSERT_TRUE(m2.ok());
  for (int i = 0; i < 10; ++i) EXPECT_FALSE(m2->OnFrame(bad).healthy) << i;
  DepthScaleOptions o;
  o.verify_frames = 0;
  EXPECT_THAT(DepthScaleMonitor::Create(Reference(), o), StatusIs(StatusCode::kInvalidArgument, HasSubstr("verify_frames")));
}

TEST(DepthReference, JsonRoundTripAndErrors) {
  const DepthReference r = Reference();
  const Json j = r.ToJson();
  ASSERT_EQ(j["mm_rows"].size(), 15u);
  auto back = DepthReferenceFromJson(j, "calib.json");
  ASSERT_TRUE(back.ok()) << back.status().message();
  EXPECT_EQ(back->mm, r.mm);
  EXPECT_EQ(back->views, 3);
  Json bad = j;
  bad["mm_rows"][2] = "1 2 three";
  EXPECT_THAT(DepthReferenceFromJson(bad, "calib.json"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"mm_rows\"[2]: 'three'")));
  bad = j;
  bad["mm_rows"][0] = "1 2";
  EXPECT_THAT(DepthReferenceFromJson(bad, "calib.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("has 2 values")));
  bad = j;
  bad["cols"] = 21;
  EXPECT_THAT(DepthReferenceFromJson(bad, "calib.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("do not tile")));
  bad = j;
  bad["static_cells"] = 3;
  EXPECT_THAT(DepthReferenceFromJson(bad, "calib.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("static_cells")));
  bad = j;
  bad.erase("views");
  EXPECT_THAT(DepthReferenceFromJson(bad, "calib.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"views\"")));
  EXPECT_THAT(DepthReferenceFromJson(Json::array(), "calib.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("object")));
}

}  // namespace
}  // namespace gpos::calib
