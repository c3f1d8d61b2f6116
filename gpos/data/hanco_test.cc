// gpos/data/hanco_test.cc: the HanCo reader on a hand-written fixture in the HanCo layout
// (DATASETS.md §2): sequence 0001 with two frames, calibration for 8 cameras of which two are
// used (cam0 = identity extrinsics, cam1 rotated 90 deg about z and shifted), meta.json, checked
// against the §2.4 projection computed by hand.
#include "gpos/data/hanco.h"

#include <cmath>
#include <filesystem>
#include <fstream>

#include "gpos/core/json.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::data {
namespace {

namespace fs = std::filesystem;
using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr double kTolPx = 1e-9;
constexpr double kTolM = 1e-12;

// World-frame keypoints of frame 0, metres (a right hand about half a metre from cam0).
constexpr char kXyzFrame0[] = R"([
  [0.010, 0.020, 0.500],
  [0.025, 0.012, 0.495], [0.035, 0.002, 0.490], [0.042, -0.008, 0.486], [0.048, -0.016, 0.482],
  [0.022, -0.028, 0.484], [0.024, -0.045, 0.480], [0.025, -0.056, 0.478], [0.026, -0.065, 0.476],
  [0.010, -0.030, 0.480], [0.010, -0.049, 0.477], [0.010, -0.061, 0.475], [0.010, -0.071, 0.473],
  [-0.002, -0.027, 0.482], [-0.004, -0.044, 0.479], [-0.005, -0.055, 0.477], [-0.006, -0.064, 0.475],
  [-0.013, -0.022, 0.485], [-0.017, -0.035, 0.483], [-0.019, -0.043, 0.481], [-0.021, -0.050, 0.480]
])";

// cam0: f 480, c 112, identity extrinsics. cam1: fx 500, fy 510, c (110, 115);
// X_cam = Rz(90) X_world + (0, 0, 0.1), i.e. (-y, x, z + 0.1). cam2..7 repeat cam0.
std::string CalibJson() {
  std::string k0 = "[[480, 0, 112], [0, 480, 112], [0, 0, 1]]";
  std::string m0 = "[[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]";
  std::string k1 = "[[500, 0, 110], [0, 510, 115], [0, 0, 1]]";
  std::string m1 = "[[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0.1], [0, 0, 0, 1]]";
  std::string ks = k0 + ", " + k1, ms = m0 + ", " + m1;
  for (int c = 2; c < 8; ++c) {
    ks += ", " + k0;
    ms += ", " + m0;
  }
  return "{\"K\": [" + ks + "], \"M\": [" + ms + "]}";
}

constexpr char kMetaJson[] = R"({"is_train": [[true], [false, true]], "subject_id": [[3], [7, 7]],
  "is_valid": [[true], [true, false]], "object_id": [[null], [12, 12]], "has_fit": [[true], [true, true]]})";

void WriteText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// Frame 1 is frame 0 moved 1 cm along world x.
std::string ShiftedXyz() {
  Json j = Json::parse(kXyzFrame0);
  for (auto& row : j) row[0] = row[0].get<double>() + 0.01;
  return j.dump();
}

class HancoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = (dir_.path() / "HanCo").string();
    WriteText(fs::path(root_) / "xyz/0001/00000000.json", kXyzFrame0);
    WriteText(fs::path(root_) / "xyz/0001/00000001.json", ShiftedXyz());
    WriteText(fs::path(root_) / "calib/0001/00000000.json", CalibJson());
    WriteText(fs::path(root_) / "calib/0001/00000001.json", CalibJson());
    WriteText(fs::path(root_) / "meta.json", kMetaJson);
    fs::create_directories(fs::path(root_) / "mask_hand/0001/cam0");
  }
  HancoOptions Options() const {
    HancoOptions o;
    o.root = root_;
    o.cameras = {0, 1};
    return o;
  }
  TempDir dir_;
  std::string root_;
};

TEST_F(HancoTest, ProjectsWorldPointsIntoEachCamera) {
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HandSample> hands, LoadHanco(Options()));
  ASSERT_EQ(hands.size(), 4u);  // 1 sequence x 2 frames x 2 cameras, frame-major
  EXPECT_EQ(hands[0].sample_id, "0001/cam0/00000000");
  EXPECT_EQ(hands[1].sample_id, "0001/cam1/00000000");
  EXPECT_EQ(hands[2].sample_id, "0001/cam0/00000001");
  EXPECT_EQ(hands[0].image_path, root_ + "/rgb/0001/cam0/00000000.jpg");
  EXPECT_EQ(hands[3].image_path, root_ + "/rgb/0001/cam1/00000001.jpg");
  EXPECT_EQ(hands[0].image_width_px, 224);
  EXPECT_EQ(hands[0].image_height_px, 224);
  EXPECT_EQ(hands[0].mask_path, root_ + "/mask_hand/0001/cam0/00000000.jpg");

  // DATASETS.md §2.4 check by hand: (0.01, 0.02, 0.50) in cam0 -> (121.6, 131.2).
  const HandSample& c0 = hands[0];
  EXPECT_NEAR(c0.keypoints_px[0].x(), 121.6, kTolPx);
  EXPECT_NEAR(c0.keypoints_px[0].y(), 131.2, kTolPx);
  // Middle MCP (0.01, -0.03, 0.48) -> (480 * 0.01 / 0.48 + 112, 480 * -0.03 / 0.48 + 112) = (122, 82).
  EXPECT_NEAR(c0.keypoints_px[9].x(), 122.0, kTolPx);
  EXPECT_NEAR(c0.keypoints_px[9].y(), 82.0, kTolPx);
  ASSERT_TRUE(c0.keypoints_cam_m.has_value());
  EXPECT_NEAR((*c0.keypoints_cam_m)[0].z(), 0.5, kTolM);
  ASSERT_TRUE(c0.angle_deg.has_value());
  EXPECT_NEAR(*c0.angle_deg, std::atan2(122.0 - 121.6, -(82.0 - 131.2)) * 180 / M_PI, 1e-9);

  // cam1: X_cam = (-y, x, z + 0.1). Wrist -> (-0.02, 0.01, 0.6): u = 500 * -0.02 / 0.6 + 110,
  // v = 510 * 0.01 / 0.6 + 115 = 123.5.
  const HandSample& c1 = hands[1];
  ASSERT_TRUE(c1.keypoints_cam_m.has_value());
  EXPECT_NEAR((*c1.keypoints_cam_m)[0].x(), -0.02, kTolM);
  EXPECT_NEAR((*c1.keypoints_cam_m)[0].y(), 0.01, kTolM);
  EXPECT_NEAR((*c1.keypoints_cam_m)[0].z(), 0.60, kTolM);
  EXPECT_NEAR(c1.keypoints_px[0].x(), 110.0 - 50.0 / 3.0, kTolPx);
  EXPECT_NEAR(c1.keypoints_px[0].y(), 123.5, kTolPx);
  // The hand points right in cam1 (rotated 90 deg about the optical axis).
  ASSERT_TRUE(c1.angle_deg.has_value());
  EXPECT_NEAR(*c1.angle_deg, 90.0, 1.0);
  ASSERT_TRUE(c1.camera.has_value());
  EXPECT_DOUBLE_EQ(c1.camera->fx, 500);
  EXPECT_DOUBLE_EQ(c1.camera->fy, 510);
  EXPECT_DOUBLE_EQ(c1.camera->cx, 110);
  EXPECT_DOUBLE_EQ(c1.camera->cy, 115);
  EXPECT_EQ(c1.camera->width_px, 224);
  EXPECT_EQ(c1.side, "right");
  EXPECT_EQ(c1.gesture, "");
  EXPECT_FALSE(c1.is_ok.has_value());
  EXPECT_EQ(c1.mask_path, root_ + "/mask_hand/0001/cam1/00000000.jpg");

  // Every point, both cameras, both frames, against the formula written out per camera; the box is
  // the tight box of the projections, all weights 1.
  Json xyz0 = Json::parse(kXyzFrame0);
  for (int s = 0; s < 4; ++s) {
    const HandSample& h = hands[s];
    const bool cam1 = s % 2 == 1;
    const double dx = s >= 2 ? 0.01 : 0.0;
    double x0 = 1e9, y0 = 1e9, x1 = -1e9, y1 = -1e9;
    for (int i = 0; i < 21; ++i) {
      double X = xyz0[i][0].get<double>() + dx, Y = xyz0[i][1].get<double>(), Z = xyz0[i][2].get<double>();
      double u, v;
      if (cam1) {
        u = 500 * (-Y) / (Z + 0.1) + 110;
        v = 510 * X / (Z + 0.1) + 115;
      } else {
        u = 480 * X / Z + 112;
        v = 480 * Y / Z + 112;
      }
      EXPECT_NEAR(h.keypoints_px[i].x(), u, kTolPx) << h.sample_id << " kp " << i;
      EXPECT_NEAR(h.keypoints_px[i].y(), v, kTolPx) << h.sample_id << " kp " << i;
      EXPECT_DOUBLE_EQ(h.keypoint_weight[i], 1.0);
      // Projecting the camera-frame points with the sample's camera gives the same pixels.
      std::optional<Vec2d> p = h.camera->Project((*h.keypoints_cam_m)[i]);
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(p->x(), u, 1e-6);
      x0 = std::min(x0, u), y0 = std::min(y0, v), x1 = std::max(x1, u), y1 = std::max(y1, v);
    }
    EXPECT_NEAR(h.box.x0, x0, kTolPx);
    EXPECT_NEAR(h.box.y0, y0, kTolPx);
    EXPECT_NEAR(h.box.x1, x1, kTolPx);
    EXPECT_NEAR(h.box.y1, y1, kTolPx);
  }
}

TEST_F(HancoTest, AugmentedVariantOnlyForGreenScreenFrames) {
  HancoOptions o = Options();
  o.cameras = {1};
  o.rgb_variant = "rgb_merged";
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HandSample> hands, LoadHanco(o));
  ASSERT_EQ(hands.size(), 2u);
  // meta.json: sequence 1 frame 0 is not green-screen -> rgb/; frame 1 is -> rgb_merged/.
  EXPECT_EQ(hands[0].image_path, root_ + "/rgb/0001/cam1/00000000.jpg");
  EXPECT_EQ(hands[1].image_path, root_ + "/rgb_merged/0001/cam1/00000001.jpg");
  o.non_train_frames_use_rgb = false;
  GPOS_ASSERT_OK_AND_ASSIGN(hands, LoadHanco(o));
  EXPECT_EQ(hands[0].image_path, root_ + "/rgb_merged/0001/cam1/00000000.jpg");
  o.with_masks = false;
  GPOS_ASSERT_OK_AND_ASSIGN(hands, LoadHanco(o));
  EXPECT_EQ(hands[0].mask_path, "");
}

TEST_F(HancoTest, ListsSequencesAndFrames) {
  fs::create_directories(fs::path(root_) / "xyz/0003");
  fs::create_directories(fs::path(root_) / "xyz/notes");
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<int> seqs, ListHancoSequences(root_));
  EXPECT_EQ(seqs, (std::vector<int>{1, 3}));
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<int> frames, ListHancoFrames(root_, 1));
  EXPECT_EQ(frames, (std::vector<int>{0, 1}));
  HancoOptions o = Options();
  o.sequences = {};  // all: 0001 (2 frames) and 0003 (empty)
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HandSample> hands, LoadHanco(o));
  EXPECT_EQ(hands.size(), 4u);
}

TEST(HancoProjectTest, PointBehindTheCameraHasNoPixel) {
  HandKeypoints3d world{};
  for (auto& p : world) p = Vec3d(0, 0, 1);
  world[5] = Vec3d(0, 0, -0.2);
  Eigen::Matrix3d K;
  K << 100, 0, 50, 0, 100, 50, 0, 0, 1;
  HancoView v = ProjectHanco(world, K, Eigen::Matrix4d::Identity());
  EXPECT_TRUE(v.in_front[0]);
  EXPECT_FALSE(v.in_front[5]);
  EXPECT_DOUBLE_EQ(v.keypoints_px[0].x(), 50);
  EXPECT_DOUBLE_EQ(v.keypoints_px[5].x(), 0);
}

TEST_F(HancoTest, Errors) {
  HancoOptions o = Options();
  o.cameras = {8};
  EXPECT_THAT(LoadHanco(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("camera 8 out of range")));

  o = Options();
  o.root = root_ + "/missing";
  EXPECT_THAT(LoadHanco(o).status(), StatusIs(StatusCode::kNotFound, HasSubstr("missing")));

  o = Options();
  o.sequences = {2};
  EXPECT_THAT(LoadHanco(o).status(), StatusIs(StatusCode::kNotFound, HasSubstr("xyz/0002")));

  // Missing calibration file for frame 1.
  fs::remove(fs::path(root_) / "calib/0001/00000001.json");
  EXPECT_THAT(LoadHanco(Options()).status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("calib/0001/00000001.json")));
  WriteText(fs::path(root_) / "calib/0001/00000001.json", CalibJson());

  // xyz with 20 rows.
  Json xyz = Json::parse(kXyzFrame0);
  xyz.erase(xyz.size() - 1);
  WriteText(fs::path(root_) / "xyz/0001/00000001.json", xyz.dump());
  EXPECT_THAT(LoadHanco(Options()).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("xyz/0001/00000001.json: \"xyz\" has 20 rows, expected 21x3")));
  // A row with a string.
  xyz = Json::parse(kXyzFrame0);
  xyz[3][1] = "0.1";
  WriteText(fs::path(root_) / "xyz/0001/00000001.json", xyz.dump());
  EXPECT_THAT(LoadHanco(Options()).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("00000001.json: \"xyz[3]\"[1] must be a number, got string")));
  // Not JSON.
  WriteText(fs::path(root_) / "xyz/0001/00000001.json", "[[0.1, 0.2");
  EXPECT_THAT(LoadHanco(Options()).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("00000001.json"), HasSubstr("not valid JSON"))));
  WriteText(fs::path(root_) / "xyz/0001/00000001.json", ShiftedXyz());

  // Calibration for one camera only, camera 1 requested.
  WriteText(fs::path(root_) / "calib/0001/00000000.json",
            R"({"K": [[[480, 0, 112], [0, 480, 112], [0, 0, 1]]], "M": [[[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]]})");
  EXPECT_THAT(LoadHanco(Options()).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("calib/0001/00000000.json: \"K\" has 1 cameras, camera 1 requested")));
  // K of the wrong type, M with a short row.
  WriteText(fs::path(root_) / "calib/0001/00000000.json", R"({"K": "none", "M": []})");
  EXPECT_THAT(LoadHanco(Options()).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("calib/0001/00000000.json: \"K\" must be an array, got string")));
  WriteText(fs::path(root_) / "calib/0001/00000000.json",
            R"({"K": [[[480, 0, 112], [0, 480, 112], [0, 0, 1]]], "M": [[[1,0,0,0],[0,1,0],[0,0,1,0],[0,0,0,1]]]})");
  EXPECT_THAT(LoadHanco(Options()).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"M[0][1]\" has 3 values, expected 4")));
  WriteText(fs::path(root_) / "calib/0001/00000000.json", R"({"M": []})");
  EXPECT_THAT(LoadHanco(Options()).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("calib/0001/00000000.json: missing key \"K\"")));
  WriteText(fs::path(root_) / "calib/0001/00000000.json", CalibJson());

  // meta.json without the sequence.
  WriteText(fs::path(root_) / "meta.json", R"({"is_train": [[true]]})");
  o = Options();
  o.rgb_variant = "rgb_homo";
  EXPECT_THAT(LoadHanco(o).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("meta.json: \"is_train\" has no entry for sequence 1 frame 0")));
  fs::remove(fs::path(root_) / "meta.json");
  EXPECT_THAT(LoadHanco(o).status(), StatusIs(StatusCode::kNotFound, HasSubstr("meta.json")));
}

}  // namespace
}  // namespace gpos::data
