// Tests of the digital twin: determinism and ground-truth consistency.
#include "gpos/sim/twin.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <opencv2/core.hpp>

#include "gpos/sim/dataset.h"
#include "gpos/sim/room_build.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::sim {
namespace {
using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

SimFrame MakeFrame(uint64_t seed, SceneIntent intent, DomainOptions d = {}) {
  Rng rng(seed);
  SceneSpec s = SampleScene(d, intent, rng);
  Rng sensor = rng.Fork(1);
  return RenderSimFrame(s, 0, Timestamp{}, sensor, 1);
}

bool SameBytes(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(TwinTest, SameSeedSameBytesDifferentSeedDifferentBytes) {
  SimFrame a = MakeFrame(11, SceneIntent::OkFrame());
  SimFrame b = MakeFrame(11, SceneIntent::OkFrame());
  SimFrame c = MakeFrame(12, SceneIntent::OkFrame());
  EXPECT_TRUE(SameBytes(a.frame.color, b.frame.color));
  EXPECT_TRUE(SameBytes(a.frame.depth, b.frame.depth));
  EXPECT_EQ(a.truth.ToJson().dump(), b.truth.ToJson().dump());
  EXPECT_FALSE(SameBytes(a.frame.color, c.frame.color));
}

TEST(TwinTest, RenderIsIdenticalForAnyThreadCount) {
  Rng rng(5);
  SceneSpec s = SampleScene({}, SceneIntent::OkFrame(), rng);
  Rng s1(9), s2(9);
  SimFrame a = RenderSimFrame(s, 0, Timestamp{}, s1, 1);
  SimFrame b = RenderSimFrame(s, 0, Timestamp{}, s2, 2);
  EXPECT_TRUE(SameBytes(a.frame.color, b.frame.color));
  EXPECT_TRUE(SameBytes(a.frame.depth, b.frame.depth));
}

TEST(TwinTest, FrameTypesAndSizesFollowTheContract) {
  DomainOptions d;
  d.width_px = 320;
  d.height_px = 240;
  SimFrame f = MakeFrame(3, SceneIntent::OkFrame(), d);
  EXPECT_EQ(f.frame.color.type(), CV_8UC3);
  EXPECT_EQ(f.frame.depth.type(), CV_16UC1);
  EXPECT_EQ(f.frame.color.cols, 320);
  EXPECT_EQ(f.frame.depth.rows, 240);
  GPOS_EXPECT_OK(ValidateFrame(f.frame, "sim frame"));
}

class TruthTest : public ::testing::TestWithParam<int> {};

TEST_P(TruthTest, TruthIsConsistent) {
  const int seed = GetParam();
  Rng rng(1000 + seed);
  SceneIntent intent;
  intent.technician_ok = seed % 2 == 0;
  intent.patient_ok = seed % 3 == 0;
  SceneSpec spec = SampleScene({}, intent, rng);
  Rng sensor(seed);
  SimFrame f = RenderSimFrame(spec, 0, Timestamp{}, sensor, 1);
  const PinholeCamera& cam = spec.room.camera;
  const Isometry3d T_cam_world = spec.room.T_scanner_from_camera.inverse();
  const double sigma1m = spec.room.depth_sensor.noise_sigma_at_1m_mm;
  int checked_depth = 0;
  for (const HandTruth& h : f.truth.hands) {
    for (int k = 0; k < kNumHandKeypoints; ++k) {
      // Projected 3D landmarks equal the 2D ones.
      auto px = cam.Project(h.keypoints_cam_m[k]);
      ASSERT_TRUE(px.has_value());
      EXPECT_NEAR((*px - h.keypoints_px[k]).norm(), 0.0, 1e-6);
      // Boxes contain the visible landmarks.
      if (h.keypoint_visible[k]) {
        EXPECT_TRUE(h.box.Contains(h.keypoints_px[k], 1e-6)) << "keypoint " << k;
      }
      // Unoccluded depth at a visible landmark: the exact depth there is the finger's own surface
      // (between the joint centre and one finger radius + 8 mm in front of it), and away from
      // depth edges the sensor reads it within its noise model.
      int x = static_cast<int>(std::lround(h.keypoints_px[k].x())), y = static_cast<int>(std::lround(h.keypoints_px[k].y()));
      if (!h.keypoint_visible[k]) continue;
      double z_mm = h.keypoints_cam_m[k].z() * 1000.0;
      double true_mm = f.depth_true_m.at<float>(y, x) * 1000.0;
      // Tip keypoints lie on the fingertip surface, so their ray may pass just beside the tip.
      const bool tip = k == kThumbTip || k == kIndexTip || k == kMiddleTip || k == kRingTip || k == kLittleTip;
      if (!tip) {
        EXPECT_LE(true_mm, z_mm + 0.5) << "keypoint " << k;
      }
      EXPECT_GE(true_mm, z_mm - 30.0) << "keypoint " << k;
      if (x < 1 || y < 1 || x + 1 >= f.depth_true_m.cols || y + 1 >= f.depth_true_m.rows) continue;
      double lo, hi;
      cv::minMaxLoc(f.depth_true_m(cv::Rect(x - 1, y - 1, 3, 3)), &lo, &hi);
      uint16_t d = f.frame.depth.at<uint16_t>(y, x);
      if (hi - lo > 0.01 || d == 0) continue;  // depth edge (flying pixels) or a hole
      double sigma = sigma1m * (true_mm / 1000.0) * (true_mm / 1000.0);
      EXPECT_NEAR(d, true_mm, 4 * sigma + 1.0) << "keypoint " << k << " of hand " << h.instance;
      ++checked_depth;
    }
    // The angle follows the wrist -> middle MCP convention.
    EXPECT_NEAR(h.angle_deg, HandAngleDeg(h.keypoints_px[kWrist], h.keypoints_px[kMiddleMcp]), 1e-9);
    // The association vector points at the owner's body-box centre.
    ASSERT_GE(h.body, 0);
    const BodyTruth& b = f.truth.bodies[h.body];
    EXPECT_NEAR((h.box.center() + h.assoc_px - b.box.center()).norm(), 0.0, 1e-9);
    EXPECT_EQ(h.role, b.role);
    // The ring centre lies between thumb and index.
    if (h.ring_center_px && h.is_ok) {
      Vec3d ring = *h.ring_center_scanner_mm * 1e-3;
      Vec3d ring_cam = T_cam_world * ring;
      Vec3d thumb = h.keypoints_cam_m[kThumbTip], index = h.keypoints_cam_m[kIndexTip];
      EXPECT_LT((ring_cam - thumb).norm(), 0.05);
      EXPECT_LT((ring_cam - index).norm(), 0.05);
      std::vector<Vec2d> loop;
      for (int k : RingLoopKeypoints()) loop.push_back(h.keypoints_px[k]);
      EXPECT_TRUE(BoundingBox(loop).Contains(*h.ring_center_px, 1e-6));
      EXPECT_LE(h.tip_gap_mm, 3.0);
    }
  }
  // Patients are bodies on the bed by the rule, in the truth.
  for (const BodyTruth& b : f.truth.bodies)
    if (b.role == Role::kPatient) {
      EXPECT_TRUE(b.rule_patient) << "patient overlap " << b.bed_overlap;
    }
  if (intent.technician_ok) {
    EXPECT_TRUE(f.truth.okay);
    ASSERT_TRUE(f.truth.center_px.has_value());
  }
  if (!f.truth.hands.empty()) {
    EXPECT_GT(checked_depth, 0);
  }
}

INSTANTIATE_TEST_SUITE_P(Seeds, TruthTest, ::testing::Range(0, 8));

TEST(TwinTest, HandsAreAboutThePapersSize) {
  std::vector<double> sizes;
  for (int s = 0; s < 6; ++s) {
    SimFrame f = MakeFrame(200 + s, SceneIntent::OkFrame());
    for (const HandTruth& h : f.truth.hands)
      if (h.visible_fraction > 0.8) sizes.push_back(h.hand_size_px);
  }
  ASSERT_FALSE(sizes.empty());
  std::sort(sizes.begin(), sizes.end());
  double median = sizes[sizes.size() / 2];
  EXPECT_GT(median, 25.0);
  EXPECT_LT(median, 70.0);
}

// The held almost-OK is the OK's scene with the ring left open: same placement (ring over the coil,
// toward the camera), no okay label.
TEST(TwinTest, HeldAlmostOkIsPlacedLikeTheOkButIsNotOkay) {
  int checked = 0;
  for (int seed = 300; seed < 308; ++seed) {
    SceneIntent in = SceneIntent::OkFrame();
    in.held_almost_ok = true;
    SimFrame a = MakeFrame(seed, in);
    SimFrame ok = MakeFrame(seed, SceneIntent::OkFrame());
    EXPECT_FALSE(a.truth.okay) << "seed " << seed;
    for (const HandTruth& h : a.truth.hands) EXPECT_FALSE(h.is_ok) << "seed " << seed;
    if (!ok.truth.okay) continue;  // the OK's ring out of view in this room
    // The same room and technician; the held hand's ring over the coil where the OK's ring is
    // (across and along the table; the height above the coil is drawn anew), the ring open.
    const HandTruth* held = nullptr;
    double best = 1e9;
    for (const HandTruth& h : a.truth.hands) {
      if (h.role != Role::kTechnician || h.gesture != Gesture::kAlmostOk || !h.ring_center_scanner_mm) continue;
      const Vec3d d = *h.ring_center_scanner_mm - *ok.truth.center_scanner_mm;
      if (std::hypot(d.x(), d.z()) < best) best = std::hypot(d.x(), d.z()), held = &h;
    }
    ASSERT_NE(held, nullptr) << "seed " << seed;
    EXPECT_LT(best, 40.0) << "seed " << seed;
    EXPECT_GE(held->tip_gap_mm, 8.0) << "seed " << seed;
    EXPECT_LE(held->tip_gap_mm, 25.0) << "seed " << seed;
    EXPECT_GT(held->visible_fraction, 0.5) << "seed " << seed;
    ++checked;
  }
  EXPECT_GE(checked, 4);
}

// The dataset options that add scenes (held almost-OKs, second OKs) draw nothing at 0: the intent
// stream, and the generator after it, are the ones earlier datasets were made with.
void ExpectTheEarlierIntentStreamAtZero(uint64_t seed) {
  Rng a(seed), b(seed);
  for (int i = 0; i < 50; ++i) {
    SceneIntent x = DatasetIntent(DatasetTask::kHands, i, a, 0.5);
    SceneIntent y = DatasetIntent(DatasetTask::kHands, i, b, 0.5, 0.0, 0.0);
    EXPECT_EQ(x.technician_ok, y.technician_ok);
    EXPECT_EQ(x.technicians, y.technicians);
    EXPECT_FALSE(y.held_almost_ok);
    EXPECT_FALSE(y.second_ok);
  }
  EXPECT_EQ(a.Uniform(), b.Uniform());
}

TEST(TwinTest, HeldAlmostOkFractionDrawsOnlyWhenAsked) {
  ExpectTheEarlierIntentStreamAtZero(5);
  Rng c(6);
  int ok = 0, held = 0;
  for (int i = 0; i < 400; ++i) {
    SceneIntent x = DatasetIntent(DatasetTask::kBenchmark, i, c, 0.5, 0.5);
    ok += x.technician_ok;
    held += x.held_almost_ok;
    if (x.held_almost_ok) { EXPECT_TRUE(x.technician_ok); }
  }
  EXPECT_NEAR(static_cast<double>(held) / ok, 0.5, 0.1);
  DatasetOptions o;
  o.out = "x";
  o.held_almost_ok_fraction = 1.5;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--held-almost-ok-fraction")));
  o.held_almost_ok_fraction = 0.3;
  o.task = DatasetTask::kDetect;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("not detect")));
}

// --second-ok-fraction: the two_ok scene in the hands data. Nothing extra is drawn at 0; at 1 every
// OK-holding frame has a second technician whose hand is an OK too, labelled OK.
TEST(TwinTest, SecondOkFractionAddsASecondTechniciansOk) {
  ExpectTheEarlierIntentStreamAtZero(7);
  Rng c(8);
  int ok = 0, second = 0;
  for (int i = 0; i < 200; ++i) {
    SceneIntent x = DatasetIntent(DatasetTask::kHands, i, c, 0.5, 0.0, 1.0);
    ok += x.technician_ok;
    second += x.second_ok;
    EXPECT_EQ(x.second_ok, x.technician_ok);
    if (x.second_ok) { EXPECT_GE(x.technicians, 2); }
  }
  EXPECT_GT(ok, 50);
  EXPECT_EQ(second, ok);
  int checked = 0;
  for (int seed = 310; seed < 316; ++seed) {
    SceneIntent in = SceneIntent::OkFrame();
    in.second_ok = true;
    SimFrame f = MakeFrame(seed, in);
    std::set<int> ok_bodies;
    for (const HandTruth& h : f.truth.hands)
      if (h.is_ok) {
        EXPECT_EQ(h.role, Role::kTechnician) << "seed " << seed;
        ok_bodies.insert(h.body);
      }
    if (ok_bodies.size() == 2) ++checked;  // both rings in view in this room
  }
  EXPECT_GE(checked, 3);
  DatasetOptions o;
  o.out = "x";
  o.task = DatasetTask::kHands;
  o.second_ok_fraction = -0.1;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--second-ok-fraction")));
  o.second_ok_fraction = 0.5;
  EXPECT_TRUE(o.Validate().ok());
  o.task = DatasetTask::kBenchmark;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("hands only")));
}

TEST(TwinTest, DomainValidationNamesTheOption) {
  DomainOptions d;
  d.lighting = "twilight";
  EXPECT_THAT(d.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--lighting")));
  d = {};
  d.gloves = "red";
  EXPECT_THAT(d.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--gloves")));
  d = {};
  d.camera_height_m = 5;
  EXPECT_THAT(d.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--camera-height")));
  EXPECT_THAT(ParseResolution("640-480"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("640x480")));
}

}  // namespace
}  // namespace gpos::sim
