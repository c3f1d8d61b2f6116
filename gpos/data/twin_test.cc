// gpos/data/twin_test.cc: the twin dataset readers on hand-written detect / hands / benchmark
// fixtures in the formats `gpos simulate dataset` writes (gpos/sim/dataset.h).
#include "gpos/data/twin.h"

#include <filesystem>
#include <fstream>
#include <functional>

#include "gpos/core/json.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::data {
namespace {

namespace fs = std::filesystem;
using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr double kTol = 1e-9;

void WriteText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

// 21 visible keypoints on a small grid at (x, y).
std::string GridKeypoints(int x, int y) {
  std::string s = "[";
  for (int i = 0; i < 21; ++i)
    s += std::string(i ? ", " : "") + "[" + std::to_string(x + (i % 5) * 3) + ", " + std::to_string(y + (i / 5) * 4) +
         ", 2]";
  return s + "]";
}

constexpr char kCamera[] =
    R"({"width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240, "distortion": [0, 0, 0, 0, 0]})";
// Camera looking down: scanner y up = -camera y, scanner z = -camera z; translation in mm.
constexpr char kTScannerCamera[] = "[[1, 0, 0, 100], [0, -1, 0, 2500], [0, 0, -1, -400], [0, 0, 0, 1]]";

// ------------------------------------------------------------------------------------ detect

std::string DetectJson() {
  return std::string(R"({
 "info": {"description": "gpos digital twin detection set", "version": "1", "seed": 7},
 "categories": [{"id": 1, "name": "hand"}, {"id": 2, "name": "body"}, {"id": 3, "name": "bed"}],
 "keypoint_names": ["wrist"],
 "images": [
  {"id": 1, "file_name": "images/000000.png", "width": 640, "height": 480,
   "depth_file": "depth/000000.png", "mask_file": "masks/000000.png", "lighting": "dim", "gloves": "blue",
   "coil": "head", "camera_height_m": 2.6, "table": {"position_mm": 1200.0, "height_mm": 900.0},
   "camera": {"camera": )") + kCamera + R"(, "T_scanner_camera": )" + kTScannerCamera + R"(}},
  {"id": 2, "file_name": "images/000001.png", "width": 640, "height": 480}],
 "annotations": [
  {"id": 1, "image_id": 1, "category_id": 2, "bbox": [100, 150, 300, 120], "area": 36000, "iscrowd": 0,
   "role": "patient", "is_patient": true, "rule_patient": true, "instance_id": 3},
  {"id": 2, "image_id": 1, "category_id": 2, "bbox": [420, 40, 120, 400], "area": 48000, "iscrowd": 0,
   "role": "technician", "is_patient": false, "rule_patient": false, "instance_id": 4},
  {"id": 3, "image_id": 1, "category_id": 3, "bbox": [80, 140, 360, 160], "area": 57600, "iscrowd": 0,
   "instance_id": 1},
  {"id": 4, "image_id": 1, "category_id": 1, "bbox": [468, 198, 36, 30], "area": 1080, "iscrowd": 0,
   "angle_deg": 90.0, "assoc_px": [-6.0, 27.0], "body_id": 2, "role": "technician", "is_patient": false,
   "side": "right", "gesture": "ok", "is_ok": true,
   "keypoints": [[470, 213, 2], [475, 220, 2], [480, 224, 2], [485, 226, 1], [490, 227, 1], [490, 218, 2],
                 [495, 219, 2], [499, 220, 2], [502, 221, 2], [490, 213, 2], [496, 213, 2], [500, 213, 2],
                 [503, 213, 2], [489, 208, 2], [495, 207, 2], [499, 206, 2], [502, 206, 2], [487, 203, 2],
                 [492, 201, 2], [495, 200, 0], [497, 199, 0]],
   "num_keypoints": 19, "visible_fraction": 0.9, "instance_id": 11},
  {"id": 5, "image_id": 1, "category_id": 1, "bbox": [250, 180, 24, 24], "area": 576, "iscrowd": 0,
   "angle_deg": null, "assoc_px": [-12.0, 18.0], "body_id": 1, "role": "patient", "is_patient": true,
   "side": "left", "gesture": "relaxed", "is_ok": false, "keypoints": )" + GridKeypoints(250, 180) + R"(,
   "num_keypoints": 21, "visible_fraction": 1.0, "instance_id": 12},
  {"id": 6, "image_id": 2, "category_id": 1, "bbox": [300, 100, 20, 20], "area": 400, "iscrowd": 0,
   "angle_deg": -135.0, "assoc_px": [10.0, 90.0], "body_id": 7, "role": "technician", "is_patient": false,
   "side": "left", "gesture": "almost_ok", "is_ok": false, "keypoints": )" + GridKeypoints(300, 100) + R"(},
  {"id": 7, "image_id": 2, "category_id": 2, "bbox": [260, 150, 120, 220], "area": 26400, "iscrowd": 0,
   "role": "technician", "is_patient": false, "rule_patient": false}]
})";
}

class TwinDetectTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (tmp_.path() / "detect").string();
    WriteText(fs::path(dir_) / "annotations.json", DetectJson());
  }
  std::string Mutated(const std::function<void(Json&)>& mutate) {
    Json j = Json::parse(DetectJson());
    mutate(j);
    WriteText(fs::path(dir_) / "annotations.json", j.dump());
    return dir_;
  }
  TempDir tmp_;
  std::string dir_;
};

TEST_F(TwinDetectTest, ReadsObjectsAndResolvesOwners) {
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<TwinDetectImage> images, ReadTwinDetect(dir_));
  ASSERT_EQ(images.size(), 2u);
  const TwinDetectImage& t = images[0];
  const std::string abs_dir = fs::absolute(dir_).lexically_normal().string();
  EXPECT_EQ(t.sample.image_path, abs_dir + "/images/000000.png");
  EXPECT_EQ(t.sample.depth_path, abs_dir + "/depth/000000.png");
  EXPECT_EQ(t.sample.mask_path, abs_dir + "/masks/000000.png");
  EXPECT_TRUE(fs::path(t.sample.image_path).is_absolute());
  EXPECT_EQ(t.sample.width, 640);
  EXPECT_EQ(t.sample.height, 480);
  EXPECT_EQ(t.lighting, "dim");
  EXPECT_EQ(t.gloves, "blue");
  EXPECT_EQ(t.coil, "head");
  EXPECT_DOUBLE_EQ(t.camera_height_m, 2.6);
  ASSERT_TRUE(t.table.has_value());
  EXPECT_DOUBLE_EQ(t.table->position_mm, 1200.0);
  EXPECT_DOUBLE_EQ(t.table->height_mm, 900.0);
  ASSERT_TRUE(t.camera.has_value());
  EXPECT_DOUBLE_EQ(t.camera->fx, 500);
  ASSERT_TRUE(t.T_scanner_from_camera.has_value());
  EXPECT_NEAR(t.T_scanner_from_camera->translation().y(), 2.5, kTol);  // mm in the file, metres here

  const std::vector<DetObject>& objs = t.sample.objects;
  ASSERT_EQ(objs.size(), 5u);
  EXPECT_EQ(objs[0].category, kBody);
  EXPECT_TRUE(objs[0].is_patient);
  EXPECT_DOUBLE_EQ(objs[0].box.x1, 400);
  EXPECT_DOUBLE_EQ(objs[0].box.y1, 270);
  EXPECT_EQ(objs[1].category, kBody);
  EXPECT_FALSE(objs[1].is_patient);
  EXPECT_EQ(objs[2].category, kBed);
  EXPECT_DOUBLE_EQ(objs[2].box.x0, 80);
  EXPECT_DOUBLE_EQ(objs[2].box.y1, 300);

  const DetObject& ok = objs[3];
  EXPECT_EQ(ok.category, kHand);
  EXPECT_EQ(ok.annotation_id, 4);
  EXPECT_EQ(ok.body_index, 1);  // body_id 2 -> objects[1]
  EXPECT_DOUBLE_EQ(ok.box.x0, 468);
  EXPECT_DOUBLE_EQ(ok.box.y0, 198);
  EXPECT_DOUBLE_EQ(ok.box.x1, 504);
  EXPECT_DOUBLE_EQ(ok.box.y1, 228);
  ASSERT_TRUE(ok.angle_deg.has_value());
  EXPECT_DOUBLE_EQ(*ok.angle_deg, 90.0);
  EXPECT_DOUBLE_EQ(ok.assoc_px.x(), -6.0);
  EXPECT_DOUBLE_EQ(ok.assoc_px.y(), 27.0);
  // The stored vector agrees with the core definition (owner centre - hand centre).
  Vec2d recomputed = AssociationVector(ok.box, objs[ok.body_index].box);
  EXPECT_NEAR(recomputed.x(), ok.assoc_px.x(), kTol);
  EXPECT_NEAR(recomputed.y(), ok.assoc_px.y(), kTol);
  EXPECT_FALSE(ok.is_patient);
  EXPECT_EQ(ok.side, "right");
  EXPECT_EQ(ok.gesture, "ok");
  ASSERT_TRUE(ok.is_ok.has_value());
  EXPECT_TRUE(*ok.is_ok);
  ASSERT_TRUE(ok.keypoints.has_value());
  EXPECT_DOUBLE_EQ((*ok.keypoints)[9].x(), 490);
  EXPECT_DOUBLE_EQ((*ok.keypoints)[9].y(), 213);
  EXPECT_DOUBLE_EQ(ok.keypoint_weight[0], 1.0);   // v 2
  EXPECT_DOUBLE_EQ(ok.keypoint_weight[3], 1.0);   // v 1: in the image, occluded
  EXPECT_DOUBLE_EQ(ok.keypoint_weight[19], 0.0);  // v 0: outside the image
  EXPECT_DOUBLE_EQ((*ok.keypoints)[20].x(), 497);  // still the true position

  const DetObject& patient = objs[4];
  EXPECT_EQ(patient.body_index, 0);
  EXPECT_TRUE(patient.is_patient);
  EXPECT_FALSE(patient.angle_deg.has_value());  // null in the file
  EXPECT_FALSE(*patient.is_ok);
  EXPECT_EQ(patient.side, "left");

  // Image 2: the hand comes before its body in the file; no optional metadata.
  const TwinDetectImage& t2 = images[1];
  ASSERT_EQ(t2.sample.objects.size(), 2u);
  EXPECT_EQ(t2.sample.objects[0].body_index, 1);
  EXPECT_DOUBLE_EQ(*t2.sample.objects[0].angle_deg, -135.0);
  EXPECT_EQ(t2.sample.depth_path, "");
  EXPECT_FALSE(t2.camera.has_value());
  EXPECT_FALSE(t2.table.has_value());

  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<DetectionSample> samples, LoadTwinDetect(dir_));
  ASSERT_EQ(samples.size(), 2u);
  EXPECT_EQ(samples[0].objects.size(), 5u);
}

TEST_F(TwinDetectTest, Errors) {
  EXPECT_THAT(ReadTwinDetect(dir_ + "/nope").status(), StatusIs(StatusCode::kNotFound, HasSubstr("nope")));
  WriteText(fs::path(dir_) / "annotations.json", "{\"images\": [");
  EXPECT_THAT(ReadTwinDetect(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("annotations.json"), HasSubstr("not valid JSON"))));
  fs::remove(fs::path(dir_) / "annotations.json");
  EXPECT_THAT(ReadTwinDetect(dir_).status(), StatusIs(StatusCode::kNotFound, HasSubstr("annotations.json")));

  auto expect = [&](const std::function<void(Json&)>& mutate, const std::string& substr) {
    EXPECT_THAT(ReadTwinDetect(Mutated(mutate)).status(),
                StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("annotations.json: "), HasSubstr(substr))))
        << substr;
  };
  expect([](Json& j) { j["annotations"][3]["body_id"] = 3; },
         "annotation 4: body_id 3 is not a body annotation of the same image");
  expect([](Json& j) { j["annotations"][5]["body_id"] = 2; },
         "annotation 6: body_id 2 is not a body annotation of the same image");
  expect([](Json& j) { j["annotations"][3]["keypoints"].erase(20); },
         "annotation 4: \"keypoints\" has 20 rows, expected 21x3");
  expect([](Json& j) { j["annotations"][3]["keypoints"][2][2] = 3; },
         "annotation 4: \"keypoints[2]\" visibility must be 0, 1 or 2");
  expect([](Json& j) { j["annotations"][3].erase("assoc_px"); }, "annotation 4: missing key \"assoc_px\"");
  expect([](Json& j) { j["annotations"][3]["is_ok"] = "yes"; }, "annotation 4: \"is_ok\" must be a boolean, got string");
  expect([](Json& j) { j["annotations"][3]["side"] = "both"; }, "annotation 4: \"side\" must be \"left\" or \"right\"");
  expect([](Json& j) { j["annotations"][0]["category_id"] = 9; }, "annotation 1: category_id 9 is not in \"categories\"");
  expect([](Json& j) { j["annotations"][0]["image_id"] = 9; }, "annotation 1: image_id 9 is not in \"images\"");
  expect([](Json& j) { j["categories"][2]["name"] = "table"; }, "unknown category \"table\"");
  expect([](Json& j) { j["images"][0]["camera"]["camera"].erase("fx"); }, "image 1: camera.camera");
  expect([](Json& j) { j["images"][1]["width"] = "640"; }, "image 2: \"width\" must be an integer, got string");
  expect([](Json& j) { j["annotations"] = Json::object(); }, "\"annotations\" must be an array, got object");
}

// ------------------------------------------------------------------------------------- hands

// Line 1: a technician's OK hand pointing right (angle 90) in the source frame; the affine
// (x, y) -> (2y - 380, -2x + 900) makes it upright in the crop. Camera f 500, c (320, 240); all
// points at z = 0.5 m, so u = 1000 x + 320, v = 1000 y + 240.
constexpr char kHandsLine1[] =
    R"({"crop": "crops/000000.png", "mask": "masks/000000.png", "frame": 3, "gesture": "ok", "hagrid_class": 6, )"
    R"("is_ok": true, "role": "technician", "side": "right", "angle_deg": 90.0, "box": [400, 200, 440, 240], )"
    R"("affine": [[0, 2, -380], [-2, 0, 900]], )"
    R"("keypoints_crop_px": [[70, 90, 2], [84, 80, 2], [92, 70, 2], [96, 60, 2], [98, 50, 1], [80, 50, 2], [82, 40, 2], )"
    R"([84, 32, 2], [86, 26, 2], [70, 50, 2], [70, 38, 2], [70, 30, 2], [70, 24, 2], [60, 52, 2], [58, 40, 2], )"
    R"([56, 32, 2], [56, 26, 2], [50, 56, 2], [46, 46, 2], [44, 40, 2], [42, 36, 0]], )"
    R"("keypoints_cam_m": [[0.085, -0.015, 0.5], [0.09, -0.008, 0.5], [0.095, -0.004, 0.5], [0.1, -0.002, 0.5], )"
    R"([0.105, -0.001, 0.5], [0.105, -0.01, 0.5], [0.11, -0.009, 0.5], [0.114, -0.008, 0.5], [0.117, -0.007, 0.5], )"
    R"([0.105, -0.015, 0.5], [0.111, -0.015, 0.5], [0.115, -0.015, 0.5], [0.118, -0.015, 0.5], [0.104, -0.02, 0.5], )"
    R"([0.11, -0.021, 0.5], [0.114, -0.022, 0.5], [0.117, -0.022, 0.5], [0.102, -0.025, 0.5], [0.107, -0.027, 0.5], )"
    R"([0.11, -0.028, 0.5], [0.112, -0.029, 0.5]], )"
    R"("root_relative_mm": [[0, 0, 0], [5, 7, 0], [10, 11, 0], [15, 13, 0], [20, 14, 0], [20, 5, 0], [25, 6, 0], )"
    R"([29, 7, 0], [32, 8, 0], [20, 0, 0], [26, 0, 0], [30, 0, 0], [33, 0, 0], [19, -5, 0], [25, -6, 0], [29, -7, 0], )"
    R"([32, -7, 0], [17, -10, 0], [22, -12, 0], [25, -13, 0], [27, -14, 0]], )"
    R"("cam_translation_m": [0.085, -0.015, 0.5], )"
    R"("camera": {"width": 640, "height": 480, "fx": 500, "fy": 500, "cx": 320, "cy": 240, "distortion": [0, 0, 0, 0, 0]}, )"
    R"("tip_gap_mm": 1.5, "visible_fraction": 0.95, "hand_size_px": 40.0, "lighting": "normal", "gloves": "none"})";

// Line 2: a near-miss gesture outside HaGRID, no angle, only the required keys.
std::string HandsLine2() {
  Json j = {{"crop", "crops/000001.png"}, {"gesture", "almost_ok"}, {"hagrid_class", -1}, {"is_ok", false},
            {"side", "left"}, {"angle_deg", nullptr}, {"box", {10, 20, 50, 60}},
            {"affine", {{1, 0, -10}, {0, 1, -20}}}, {"camera", Json::parse(kCamera)}};
  Json kp = Json::array(), k3 = Json::array();
  for (int i = 0; i < 21; ++i) {
    kp.push_back({i, 2 * i, 2});
    k3.push_back({0.01 * i, 0.0, 1.0});
  }
  j["keypoints_crop_px"] = kp;
  j["keypoints_cam_m"] = k3;
  return j.dump();
}

class TwinHandsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (tmp_.path() / "hands").string();
    WriteLines({kHandsLine1, HandsLine2(), ""});
    WriteText(fs::path(dir_) / "dataset.json", R"({"format": "gpos-sim-dataset", "task": "hands", "crop_size_px": 128})");
  }
  void WriteLines(const std::vector<std::string>& lines) {
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    WriteText(fs::path(dir_) / "labels.jsonl", text);
  }
  // Line 1 with one change.
  void WriteMutatedLine1(const std::function<void(Json&)>& mutate) {
    Json j = Json::parse(kHandsLine1);
    mutate(j);
    WriteLines({HandsLine2(), j.dump()});  // the bad line is line 2
  }
  TempDir tmp_;
  std::string dir_;
};

TEST_F(TwinHandsTest, CropsWithAffineCameraAnd3d) {
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<TwinHandCrop> crops, ReadTwinHands(dir_));
  ASSERT_EQ(crops.size(), 2u);
  const TwinHandCrop& c = crops[0];
  const HandSample& h = c.sample;
  const std::string abs_dir = fs::absolute(dir_).lexically_normal().string();
  EXPECT_EQ(c.line, 1);
  EXPECT_EQ(c.frame, 3);
  EXPECT_EQ(c.role, "technician");
  EXPECT_DOUBLE_EQ(c.tip_gap_mm, 1.5);
  EXPECT_DOUBLE_EQ(c.visible_fraction, 0.95);
  EXPECT_DOUBLE_EQ(c.hand_size_px, 40.0);
  EXPECT_EQ(c.lighting, "normal");
  EXPECT_EQ(c.gloves, "none");
  EXPECT_EQ(h.image_path, abs_dir + "/crops/000000.png");
  EXPECT_EQ(h.mask_path, abs_dir + "/masks/000000.png");
  EXPECT_EQ(h.sample_id, "crops/000000.png");
  EXPECT_EQ(h.image_width_px, 128);
  EXPECT_EQ(h.gesture, "ok");
  EXPECT_EQ(h.gesture_class, 6);
  EXPECT_TRUE(*h.is_ok);
  EXPECT_EQ(h.side, "right");
  EXPECT_DOUBLE_EQ(*h.angle_deg, 90.0);
  // Source box (400, 200)-(440, 240) mapped through the affine: corners (20..100, 20..100).
  ASSERT_TRUE(h.source_box.has_value());
  EXPECT_DOUBLE_EQ(h.source_box->x1, 440);
  EXPECT_NEAR(h.box.x0, 20, kTol);
  EXPECT_NEAR(h.box.y0, 20, kTol);
  EXPECT_NEAR(h.box.x1, 100, kTol);
  EXPECT_NEAR(h.box.y1, 100, kTol);
  ASSERT_TRUE(h.crop_affine.has_value());
  EXPECT_DOUBLE_EQ((*h.crop_affine)(0, 1), 2);
  EXPECT_DOUBLE_EQ((*h.crop_affine)(1, 2), 900);
  // keypoints_px are the crop keypoints.
  EXPECT_DOUBLE_EQ(h.keypoints_px[0].x(), 70);
  EXPECT_DOUBLE_EQ(h.keypoints_px[0].y(), 90);
  EXPECT_DOUBLE_EQ(h.keypoints_px[9].y(), 50);
  EXPECT_DOUBLE_EQ(h.keypoint_weight[4], 1.0);
  EXPECT_DOUBLE_EQ(h.keypoint_weight[20], 0.0);
  // Upright in the crop: wrist (70, 90) -> middle MCP (70, 50).
  EXPECT_NEAR(HandAngleDeg(h.keypoints_px), 0.0, kTol);
  ASSERT_TRUE(h.keypoints_cam_m.has_value());
  EXPECT_DOUBLE_EQ((*h.keypoints_cam_m)[9].x(), 0.105);
  EXPECT_DOUBLE_EQ((*h.keypoints_cam_m)[9].z(), 0.5);
  ASSERT_TRUE(c.root_relative_mm.has_value());
  EXPECT_DOUBLE_EQ((*c.root_relative_mm)[9].x(), 20);
  ASSERT_TRUE(h.camera.has_value());
  EXPECT_EQ(h.camera->width_px, 640);
  // The documented relation: keypoints_px = crop_affine * camera.Project(keypoints_cam_m).
  for (int i = 0; i < 21; ++i) {
    std::optional<Vec2d> px = h.camera->Project((*h.keypoints_cam_m)[i]);
    ASSERT_TRUE(px.has_value());
    Vec2d crop = TransformPoint(*h.crop_affine, *px);
    EXPECT_NEAR(crop.x(), h.keypoints_px[i].x(), 1e-9) << i;
    EXPECT_NEAR(crop.y(), h.keypoints_px[i].y(), 1e-9) << i;
    Vec3d rel = ((*h.keypoints_cam_m)[i] - (*h.keypoints_cam_m)[0]) * 1000.0;
    EXPECT_NEAR(rel.x(), (*c.root_relative_mm)[i].x(), 1e-9) << i;
    EXPECT_NEAR(rel.y(), (*c.root_relative_mm)[i].y(), 1e-9) << i;
  }

  const HandSample& h2 = crops[1].sample;
  EXPECT_EQ(h2.gesture, "almost_ok");
  EXPECT_EQ(h2.gesture_class, -1);
  EXPECT_FALSE(*h2.is_ok);
  EXPECT_FALSE(h2.angle_deg.has_value());
  EXPECT_EQ(h2.mask_path, "");
  EXPECT_EQ(crops[1].frame, -1);
  EXPECT_FALSE(crops[1].root_relative_mm.has_value());
  EXPECT_NEAR(h2.box.x0, 0, kTol);
  EXPECT_NEAR(h2.box.y1, 40, kTol);

  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HandSample> samples, LoadTwinHands(dir_));
  EXPECT_EQ(samples.size(), 2u);
}

TEST_F(TwinHandsTest, LineErrorsNameFileLineAndKey) {
  const std::string file = (fs::path(dir_) / "labels.jsonl").string();
  auto expect = [&](const std::function<void(Json&)>& mutate, const std::string& substr) {
    WriteMutatedLine1(mutate);
    EXPECT_THAT(ReadTwinHands(dir_).status(),
                StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr(file + " line 2: "), HasSubstr(substr))))
        << substr;
  };
  expect([](Json& j) { j.erase("affine"); }, "missing key \"affine\"");
  expect([](Json& j) { j["affine"] = {{1, 0, 0}}; }, "\"affine\" has 1 rows, expected 2x3");
  expect([](Json& j) { j["affine"] = {{0, 0, 1}, {0, 0, 2}}; }, "\"affine\" is singular");
  expect([](Json& j) { j["keypoints_crop_px"].erase(0); }, "\"keypoints_crop_px\" has 20 rows, expected 21x3");
  expect([](Json& j) { j["keypoints_cam_m"][5] = {0.1, 0.2}; }, "\"keypoints_cam_m[5]\" has 2 values, expected 3");
  expect([](Json& j) { j["is_ok"] = "yes"; }, "\"is_ok\" must be a boolean, got string");
  expect([](Json& j) { j["hagrid_class"] = 7; }, "\"hagrid_class\" 7 does not match gesture \"ok\" (expected 6)");
  expect([](Json& j) { j["hagrid_class"] = 18; }, "\"hagrid_class\" must be -1..17, got 18");
  expect([](Json& j) { j["camera"].erase("fx"); }, "\"camera\": missing key \"fx\"");
  expect([](Json& j) { j["box"] = {400, 200, 440}; }, "\"box\": box must be [x0, y0, x1, y1]");
  expect([](Json& j) { j["crop"] = 5; }, "\"crop\" must be a string, got number");
  expect([](Json& j) { j["tip_gap_mm"] = "small"; }, "\"tip_gap_mm\" must be a number, got string");

  WriteLines({kHandsLine1, "{\"crop\": "});
  EXPECT_THAT(ReadTwinHands(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr(file + " line 2: not valid JSON")));
  fs::remove(file);
  EXPECT_THAT(ReadTwinHands(dir_).status(), StatusIs(StatusCode::kNotFound, HasSubstr("labels.jsonl")));
}

// --------------------------------------------------------------------------------- benchmark

std::string BenchLine1() {
  return std::string(R"({"image": "color/000000.png", "depth": "depth/000000.png", "mask": "masks/000000.png", )"
                     R"("label": "okay", "center_px": [412.5, 230.25], "center_scanner_mm": [10.0, 150.0, -320.0], )"
                     R"("surface_scanner_mm": [12.0, 120.0, -318.0], "T_scanner_camera": )") +
         kTScannerCamera +
         R"(, "lighting": "dark", "gloves": "purple", "coil": "knee", "camera_height_m": 2.4, )"
         R"("table": {"position_mm": 800.0, "height_mm": 880.0}, "n_hands": 3, "truth": {"hands": []}})";
}

std::string BenchLine2() {
  return std::string(R"({"image": "color/000001.png", "depth": "depth/000001.png", "label": "non-okay", )"
                     R"("center_px": null, "center_scanner_mm": null, "T_scanner_camera": )") +
         kTScannerCamera + "}";
}

class TwinBenchmarkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = (tmp_.path() / "bench").string();
    WriteText(fs::path(dir_) / "camera.json", std::string("{\"camera\": ") + kCamera +
                                                  R"(, "T_scanner_camera": "per frame in labels.jsonl", "depth_unit": "mm"})");
    WriteLines({BenchLine1(), BenchLine2()});
  }
  void WriteLines(const std::vector<std::string>& lines) {
    std::string text;
    for (const std::string& l : lines) text += l + "\n";
    WriteText(fs::path(dir_) / "labels.jsonl", text);
  }
  TempDir tmp_;
  std::string dir_;
};

TEST_F(TwinBenchmarkTest, FramesWithCentresInMetres) {
  GPOS_ASSERT_OK_AND_ASSIGN(BenchmarkSet set, ReadTwinBenchmark(dir_));
  EXPECT_DOUBLE_EQ(set.camera.fx, 500);
  EXPECT_EQ(set.camera.width_px, 640);
  EXPECT_EQ(set.depth_unit, "mm");
  ASSERT_EQ(set.frames.size(), 2u);
  const BenchmarkFrame& f = set.frames[0];
  const std::string abs_dir = fs::absolute(dir_).lexically_normal().string();
  EXPECT_EQ(f.line, 1);
  EXPECT_EQ(f.color_path, abs_dir + "/color/000000.png");
  EXPECT_EQ(f.depth_path, abs_dir + "/depth/000000.png");
  EXPECT_EQ(f.mask_path, abs_dir + "/masks/000000.png");
  EXPECT_TRUE(f.okay);
  ASSERT_TRUE(f.center_px.has_value());
  EXPECT_DOUBLE_EQ(f.center_px->x(), 412.5);
  EXPECT_DOUBLE_EQ(f.center_px->y(), 230.25);
  ASSERT_TRUE(f.center_scanner_m.has_value());
  EXPECT_NEAR(f.center_scanner_m->x(), 0.010, kTol);
  EXPECT_NEAR(f.center_scanner_m->y(), 0.150, kTol);
  EXPECT_NEAR(f.center_scanner_m->z(), -0.320, kTol);
  ASSERT_TRUE(f.surface_scanner_m.has_value());
  EXPECT_NEAR(f.surface_scanner_m->y(), 0.120, kTol);
  EXPECT_NEAR(f.T_scanner_from_camera.translation().x(), 0.1, kTol);
  EXPECT_NEAR(f.T_scanner_from_camera.translation().y(), 2.5, kTol);
  EXPECT_NEAR(f.T_scanner_from_camera.translation().z(), -0.4, kTol);
  EXPECT_NEAR(f.T_scanner_from_camera.linear()(1, 1), -1.0, kTol);
  EXPECT_EQ(f.lighting, "dark");
  EXPECT_EQ(f.gloves, "purple");
  EXPECT_EQ(f.coil, "knee");
  EXPECT_DOUBLE_EQ(f.camera_height_m, 2.4);
  ASSERT_TRUE(f.table.has_value());
  EXPECT_DOUBLE_EQ(f.table->position_mm, 800.0);
  EXPECT_EQ(f.n_hands, 3);

  const BenchmarkFrame& g = set.frames[1];
  EXPECT_FALSE(g.okay);
  EXPECT_FALSE(g.center_px.has_value());
  EXPECT_FALSE(g.center_scanner_m.has_value());
  EXPECT_FALSE(g.surface_scanner_m.has_value());
  EXPECT_EQ(g.mask_path, "");
  EXPECT_EQ(g.n_hands, -1);
}

TEST_F(TwinBenchmarkTest, FixedExtrinsicFromCameraJson) {
  WriteText(fs::path(dir_) / "camera.json",
            std::string("{\"camera\": ") + kCamera + ", \"T_scanner_camera\": " + kTScannerCamera + "}");
  Json line = Json::parse(BenchLine2());
  line.erase("T_scanner_camera");
  WriteLines({line.dump()});
  GPOS_ASSERT_OK_AND_ASSIGN(BenchmarkSet set, ReadTwinBenchmark(dir_));
  ASSERT_EQ(set.frames.size(), 1u);
  EXPECT_NEAR(set.frames[0].T_scanner_from_camera.translation().y(), 2.5, kTol);
}

TEST_F(TwinBenchmarkTest, Errors) {
  const std::string file = (fs::path(dir_) / "labels.jsonl").string();
  auto expect = [&](const std::function<void(Json&)>& mutate, const std::string& substr) {
    Json j = Json::parse(BenchLine1());
    mutate(j);
    WriteLines({BenchLine2(), "", j.dump()});  // blank line 2 is skipped; the bad line is 3
    EXPECT_THAT(ReadTwinBenchmark(dir_).status(),
                StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr(file + " line 3: "), HasSubstr(substr))))
        << substr;
  };
  expect([](Json& j) { j["label"] = "maybe"; }, "\"label\" must be \"okay\" or \"non-okay\", got \"maybe\"");
  expect([](Json& j) { j["center_px"] = {1, 2, 3}; }, "\"center_px\" has 3 values, expected 2");
  expect([](Json& j) { j.erase("center_scanner_mm"); }, "missing key \"center_scanner_mm\"");
  expect([](Json& j) { j["center_scanner_mm"] = "here"; }, "\"center_scanner_mm\" must be an array, got string");
  expect([](Json& j) { j["T_scanner_camera"][0][0] = 2; }, "\"T_scanner_camera\"");
  expect([](Json& j) { j.erase("T_scanner_camera"); }, "missing key \"T_scanner_camera\"");
  expect([](Json& j) { j.erase("depth"); }, "missing key \"depth\"");
  expect([](Json& j) { j["n_hands"] = 2.5; }, "\"n_hands\" must be an integer");

  WriteText(fs::path(dir_) / "camera.json", R"({"camera": {"width": 640}})");
  EXPECT_THAT(ReadTwinBenchmark(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("camera.json: \"camera\": missing key \"height\"")));
  WriteText(fs::path(dir_) / "camera.json", std::string("{\"camera\": ") + kCamera + ", \"depth_unit\": \"m\"}");
  EXPECT_THAT(ReadTwinBenchmark(dir_).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"depth_unit\" must be \"mm\"")));
  fs::remove(fs::path(dir_) / "camera.json");
  EXPECT_THAT(ReadTwinBenchmark(dir_).status(), StatusIs(StatusCode::kNotFound, HasSubstr("camera.json")));
}

}  // namespace
}  // namespace gpos::data
