// gpos/data/hagrid_test.cc: the HaGRID reader on hand-written v1, 2.0 and v2-1M annotation files
// (DATASETS.md §3.3): an idle "no_gesture" hand with empty landmarks beside an "ok" hand, a box
// past the image edge, a 2.0 record without landmarks, v2-1M united_bbox as a list, as null, as a
// list with null elements and missing, meta with nulls; image sizes from an injected table and,
// in one test, from real JPEG headers.
#include "gpos/data/hagrid.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <opencv2/imgcodecs.hpp>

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

constexpr char kKey1[] = "6f1c2e0a-0000-4000-8000-000000000001";
constexpr char kKey2[] = "6f1c2e0a-0000-4000-8000-000000000002";

// 21 normalised MediaPipe points of an OK hand.
constexpr char kOkLandmarks[] = R"([[0.680, 0.430], [0.672, 0.418], [0.666, 0.405], [0.664, 0.392],
  [0.668, 0.382], [0.680, 0.395], [0.676, 0.383], [0.672, 0.378], [0.669, 0.381], [0.690, 0.400],
  [0.692, 0.385], [0.693, 0.374], [0.694, 0.364], [0.697, 0.402], [0.700, 0.389], [0.702, 0.379],
  [0.703, 0.370], [0.703, 0.407], [0.707, 0.397], [0.709, 0.390], [0.711, 0.383]])";

// v1 (2022): landmarks, leading_hand, leading_conf.
std::string OkJsonV1() {
  return std::string(R"({
 "6f1c2e0a-0000-4000-8000-000000000001": {
   "bboxes": [[0.40, 0.70, 0.08, 0.09], [0.65, 0.35, 0.06, 0.09]],
   "labels": ["no_gesture", "ok"],
   "landmarks": [[], )") + kOkLandmarks + R"(],
   "leading_hand": "right", "leading_conf": 1.0, "user_id": "a1b2c3"},
 "6f1c2e0a-0000-4000-8000-000000000002": {
   "bboxes": [[0.95, 0.10, 0.10, 0.20]],
   "labels": ["ok"],
   "landmarks": [[]],
   "leading_hand": "left", "leading_conf": 0.87, "user_id": "a1b2c3"}
})";
}

// 2.0 (2023): bboxes, labels, user_id only.
constexpr char kPeaceJson20[] = R"({
 "7a7a7a7a-0000-4000-8000-000000000003": {
   "bboxes": [[0.25, 0.50, 0.10, 0.20]], "labels": ["peace"], "user_id": "ffee02"}
})";

// v2-1M (2024): hand_landmarks, united_bbox / united_label in every observed shape, meta.
std::string HandHeartJsonV2() {
  return std::string(R"({
 "0a0b0c0d-0000-4000-8000-000000000002": {
   "bboxes": [[0.07, 0.31, 0.27, 0.26], [0.60, 0.29, 0.26, 0.28]],
   "labels": ["hand_heart", "hand_heart"],
   "united_bbox": [[0.07, 0.29, 0.79, 0.29]], "united_label": ["hand_heart"],
   "user_id": "ffee01",
   "hand_landmarks": [)") + kOkLandmarks + R"(, []],
   "meta": {"age": [30.5], "gender": ["male"], "race": ["White"]}},
 "0a0b0c0d-0000-4000-8000-000000000003": {
   "bboxes": [[0.10, 0.10, 0.20, 0.20]], "labels": ["no_gesture"],
   "united_bbox": null, "united_label": null, "user_id": "ffee01",
   "hand_landmarks": [[]], "meta": {"age": [null], "gender": [null], "race": ["Black"]}},
 "0a0b0c0d-0000-4000-8000-000000000004": {
   "bboxes": [[0.10, 0.20, 0.20, 0.40], [0.40, 0.20, 0.20, 0.40]], "labels": ["hand_heart", "hand_heart"],
   "united_bbox": [null, [0.10, 0.20, 0.50, 0.40]], "united_label": [null, "hand_heart"],
   "user_id": "ffee03", "hand_landmarks": [[], []]},
 "0a0b0c0d-0000-4000-8000-000000000005": {
   "bboxes": [[0.30, 0.30, 0.10, 0.10]], "labels": ["grabbing"], "user_id": "ffee04",
   "hand_landmarks": [[]]}
})";
}

void WriteText(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

class HagridTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ann_ = dir_.path() / "annotations" / "train";
    img_ = dir_.path() / "hagrid_dataset";
    WriteText(ann_ / "ok.json", OkJsonV1());
    WriteText(ann_ / "peace.json", kPeaceJson20);
    WriteText(ann_ / "hand_heart.json", HandHeartJsonV2());
    sizes_[Img("ok", kKey1)] = cv::Size(1920, 1080);
    sizes_[Img("ok", kKey2)] = cv::Size(1080, 1920);  // portrait
    sizes_[Img("peace", "7a7a7a7a-0000-4000-8000-000000000003")] = cv::Size(640, 480);
    for (const char* k : {"0a0b0c0d-0000-4000-8000-000000000002", "0a0b0c0d-0000-4000-8000-000000000003",
                          "0a0b0c0d-0000-4000-8000-000000000004", "0a0b0c0d-0000-4000-8000-000000000005"})
      sizes_[Img("hand_heart", k)] = cv::Size(1000, 500);
  }
  std::string Img(const std::string& gesture, const std::string& key) const {
    return (img_ / gesture / (key + ".jpg")).string();
  }
  HagridOptions Options() const {
    HagridOptions o;
    o.annotations_dir = ann_.string();
    o.images_dir = img_.string();
    std::map<std::string, cv::Size> sizes = sizes_;
    o.image_size = [sizes](const std::string& path) -> StatusOr<cv::Size> {
      auto it = sizes.find(path);
      if (it == sizes.end()) return NotFoundError(path + ": cannot open image");
      return it->second;
    };
    return o;
  }
  TempDir dir_;
  fs::path ann_, img_;
  std::map<std::string, cv::Size> sizes_;
};

TEST_F(HagridTest, ClassListIsTheProjectOrder) {
  const auto& names = HagridClassNames();
  EXPECT_STREQ(names[0], "call");
  EXPECT_STREQ(names[6], "ok");
  EXPECT_STREQ(names[10], "peace_inverted");
  EXPECT_STREQ(names[15], "three2");
  EXPECT_STREQ(names[17], "two_up_inverted");
  EXPECT_EQ(HagridClassIndex("ok"), 6);
  EXPECT_EQ(HagridClassIndex("two_up"), 16);
  EXPECT_EQ(HagridClassIndex(kHagridNoGesture), -1);
  EXPECT_EQ(HagridClassIndex("grabbing"), -1);
}

TEST_F(HagridTest, V1RecordsWithEmptyLandmarksAndNoGesture) {
  HagridOptions o = Options();
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HagridRecord> recs, ReadHagridFile((ann_ / "ok.json").string(), o));
  ASSERT_EQ(recs.size(), 2u);
  const HagridRecord& r = recs[0];
  EXPECT_EQ(r.key, kKey1);
  EXPECT_EQ(r.gesture, "ok");
  EXPECT_EQ(r.image_path, Img("ok", kKey1));
  EXPECT_EQ(r.width_px, 1920);
  EXPECT_EQ(r.height_px, 1080);
  EXPECT_EQ(r.leading_hand, "right");
  ASSERT_TRUE(r.leading_conf.has_value());
  EXPECT_DOUBLE_EQ(*r.leading_conf, 1.0);
  EXPECT_EQ(r.user_id, "a1b2c3");
  ASSERT_EQ(r.hands.size(), 2u);
  EXPECT_EQ(r.hands[0].label, "no_gesture");
  EXPECT_FALSE(r.hands[0].landmarks_px.has_value());
  EXPECT_DOUBLE_EQ(r.hands[0].bbox_norm[0], 0.40);
  ASSERT_TRUE(r.hands[1].landmarks_px.has_value());

  std::vector<HandSample> hands = HagridToHands(recs);
  ASSERT_EQ(hands.size(), 3u);
  // The idle hand: class -1, not OK, no keypoints.
  const HandSample& idle = hands[0];
  EXPECT_EQ(idle.sample_id, std::string("ok/") + kKey1 + "#0");
  EXPECT_EQ(idle.gesture, "no_gesture");
  EXPECT_EQ(idle.gesture_class, -1);
  ASSERT_TRUE(idle.is_ok.has_value());
  EXPECT_FALSE(*idle.is_ok);
  EXPECT_NEAR(idle.box.x0, 0.40 * 1920, kTolPx);
  EXPECT_NEAR(idle.box.y0, 0.70 * 1080, kTolPx);
  EXPECT_NEAR(idle.box.x1, 0.48 * 1920, kTolPx);
  EXPECT_NEAR(idle.box.y1, 0.79 * 1080, kTolPx);
  for (double w : idle.keypoint_weight) EXPECT_EQ(w, 0.0);
  EXPECT_FALSE(idle.angle_deg.has_value());

  // The OK hand: class 6, landmarks scaled by the real image size, angle wrist -> middle MCP.
  const HandSample& ok = hands[1];
  EXPECT_EQ(ok.gesture, "ok");
  EXPECT_EQ(ok.gesture_class, 6);
  EXPECT_TRUE(*ok.is_ok);
  EXPECT_EQ(ok.image_width_px, 1920);
  EXPECT_NEAR(ok.box.x0, 1248.0, kTolPx);
  EXPECT_NEAR(ok.box.y0, 378.0, kTolPx);
  EXPECT_NEAR(ok.box.x1, 0.71 * 1920, kTolPx);
  EXPECT_NEAR(ok.box.y1, 0.44 * 1080, kTolPx);
  EXPECT_NEAR(ok.keypoints_px[0].x(), 0.68 * 1920, kTolPx);  // 1305.6
  EXPECT_NEAR(ok.keypoints_px[0].y(), 0.43 * 1080, kTolPx);  // 464.4
  EXPECT_NEAR(ok.keypoints_px[9].x(), 0.69 * 1920, kTolPx);  // 1324.8
  EXPECT_NEAR(ok.keypoints_px[9].y(), 0.40 * 1080, kTolPx);  // 432.0
  for (double w : ok.keypoint_weight) EXPECT_EQ(w, 1.0);
  ASSERT_TRUE(ok.angle_deg.has_value());
  EXPECT_NEAR(*ok.angle_deg, std::atan2(19.2, 32.4) * 180 / M_PI, 1e-9);  // 30.65 deg
  EXPECT_FALSE(ok.keypoints_cam_m.has_value());

  // Portrait image; the box runs past the right edge (0.95 + 0.10) and is clamped.
  const HandSample& edge = hands[2];
  EXPECT_EQ(edge.image_width_px, 1080);
  EXPECT_EQ(edge.image_height_px, 1920);
  EXPECT_NEAR(edge.box.x0, 0.95 * 1080, kTolPx);
  EXPECT_NEAR(edge.box.x1, 1080.0, kTolPx);
  EXPECT_NEAR(edge.box.y0, 0.10 * 1920, kTolPx);
  EXPECT_NEAR(edge.box.y1, 0.30 * 1920, kTolPx);
  EXPECT_EQ(recs[1].leading_hand, "left");
  EXPECT_DOUBLE_EQ(*recs[1].leading_conf, 0.87);

  o.clamp_boxes = false;
  GPOS_ASSERT_OK_AND_ASSIGN(recs, ReadHagridFile((ann_ / "ok.json").string(), o));
  EXPECT_NEAR(recs[1].hands[0].box_px.x1, 1.05 * 1080, kTolPx);
}

TEST_F(HagridTest, V20RecordWithoutLandmarks) {
  HagridOptions o = Options();
  o.gestures = {"peace"};
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HagridRecord> recs, ReadHagrid(o));
  ASSERT_EQ(recs.size(), 1u);
  std::vector<HandSample> hands = HagridToHands(recs);
  ASSERT_EQ(hands.size(), 1u);
  EXPECT_EQ(hands[0].gesture_class, 9);
  EXPECT_FALSE(*hands[0].is_ok);
  EXPECT_NEAR(hands[0].box.x0, 160.0, kTolPx);
  EXPECT_NEAR(hands[0].box.y0, 240.0, kTolPx);
  EXPECT_NEAR(hands[0].box.x1, 224.0, kTolPx);
  EXPECT_NEAR(hands[0].box.y1, 336.0, kTolPx);
  for (double w : hands[0].keypoint_weight) EXPECT_EQ(w, 0.0);
  EXPECT_EQ(recs[0].leading_hand, "");
  EXPECT_FALSE(recs[0].leading_conf.has_value());
}

TEST_F(HagridTest, V2UnitedBoxesInEveryShapeAndMeta) {
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HagridRecord> recs,
                            ReadHagridFile((ann_ / "hand_heart.json").string(), Options()));
  ASSERT_EQ(recs.size(), 4u);
  // A list with one united box.
  const HagridRecord& a = recs[0];
  ASSERT_EQ(a.united_boxes_px.size(), 1u);
  ASSERT_TRUE(a.united_boxes_px[0].has_value());
  EXPECT_NEAR(a.united_boxes_px[0]->x0, 70.0, kTolPx);
  EXPECT_NEAR(a.united_boxes_px[0]->y0, 145.0, kTolPx);
  EXPECT_NEAR(a.united_boxes_px[0]->x1, 860.0, kTolPx);
  EXPECT_NEAR(a.united_boxes_px[0]->y1, 290.0, kTolPx);
  EXPECT_EQ(a.united_labels, std::vector<std::string>{"hand_heart"});
  ASSERT_TRUE(a.hands[0].landmarks_px.has_value());
  EXPECT_NEAR((*a.hands[0].landmarks_px)[0].x(), 680.0, kTolPx);  // hand_landmarks, 1000 x 500
  EXPECT_NEAR((*a.hands[0].landmarks_px)[0].y(), 215.0, kTolPx);
  EXPECT_FALSE(a.hands[1].landmarks_px.has_value());
  ASSERT_EQ(a.age_years.size(), 1u);
  EXPECT_DOUBLE_EQ(*a.age_years[0], 30.5);
  EXPECT_EQ(a.gender, std::vector<std::string>{"male"});
  EXPECT_EQ(a.race, std::vector<std::string>{"White"});
  // null.
  const HagridRecord& b = recs[1];
  EXPECT_TRUE(b.united_boxes_px.empty());
  EXPECT_TRUE(b.united_labels.empty());
  ASSERT_EQ(b.age_years.size(), 1u);
  EXPECT_FALSE(b.age_years[0].has_value());
  EXPECT_EQ(b.gender, std::vector<std::string>{""});
  // A list with a null element.
  const HagridRecord& c = recs[2];
  ASSERT_EQ(c.united_boxes_px.size(), 2u);
  EXPECT_FALSE(c.united_boxes_px[0].has_value());
  ASSERT_TRUE(c.united_boxes_px[1].has_value());
  EXPECT_NEAR(c.united_boxes_px[1]->x1, 600.0, kTolPx);
  EXPECT_EQ(c.united_labels, (std::vector<std::string>{"", "hand_heart"}));
  // Missing keys; a v2-1M label outside the 18.
  const HagridRecord& d = recs[3];
  EXPECT_TRUE(d.united_boxes_px.empty());
  std::vector<HandSample> hands = HagridToHands(recs);
  ASSERT_EQ(hands.size(), 6u);
  EXPECT_EQ(hands[0].gesture, "hand_heart");
  EXPECT_EQ(hands[0].gesture_class, -1);
  EXPECT_FALSE(*hands[0].is_ok);
  EXPECT_EQ(hands[5].gesture, "grabbing");
  EXPECT_EQ(hands[5].gesture_class, -1);

  std::vector<DetectionSample> det = HagridToDetection(recs);
  ASSERT_EQ(det.size(), 4u);
  EXPECT_EQ(det[0].width, 1000);
  EXPECT_EQ(det[0].height, 500);
  ASSERT_EQ(det[0].objects.size(), 2u);
  const DetObject& o = det[0].objects[0];
  EXPECT_EQ(o.category, kHand);
  EXPECT_EQ(o.body_index, -1);
  EXPECT_EQ(o.gesture, "hand_heart");
  EXPECT_NEAR(o.box.x0, 70.0, kTolPx);
  EXPECT_NEAR(o.box.y0, 155.0, kTolPx);
  ASSERT_TRUE(o.keypoints.has_value());
  ASSERT_TRUE(o.angle_deg.has_value());
  EXPECT_NEAR(*o.angle_deg, std::atan2(10.0, 15.0) * 180 / M_PI, 1e-9);  // (680,215) -> (690,200)
  EXPECT_FALSE(det[0].objects[1].keypoints.has_value());
  EXPECT_FALSE(det[0].objects[1].angle_deg.has_value());
}

TEST_F(HagridTest, ReadsEveryFileSortedByName) {
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HagridRecord> recs, ReadHagrid(Options()));
  ASSERT_EQ(recs.size(), 7u);
  EXPECT_EQ(recs[0].gesture, "hand_heart");
  EXPECT_EQ(recs[4].gesture, "ok");
  EXPECT_EQ(recs[6].gesture, "peace");
}

TEST_F(HagridTest, SizesFromRealImageHeaders) {
  // 64 x 48 landscape and 48 x 64 portrait JPEGs; no size callback.
  fs::create_directories(img_ / "ok");
  ASSERT_TRUE(cv::imwrite(Img("ok", kKey1), cv::Mat(48, 64, CV_8UC3, cv::Scalar(10, 20, 30))));
  ASSERT_TRUE(cv::imwrite(Img("ok", kKey2), cv::Mat(64, 48, CV_8UC3, cv::Scalar(10, 20, 30))));
  HagridOptions o = Options();
  o.image_size = nullptr;
  o.gestures = {"ok"};
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HagridRecord> recs, ReadHagrid(o));
  ASSERT_EQ(recs.size(), 2u);
  EXPECT_EQ(recs[0].width_px, 64);
  EXPECT_EQ(recs[0].height_px, 48);
  EXPECT_NEAR(recs[0].hands[1].box_px.x0, 0.65 * 64, kTolPx);
  EXPECT_EQ(recs[1].width_px, 48);
  EXPECT_EQ(recs[1].height_px, 64);

  // A partial download: skip records whose image is missing, when asked to.
  fs::remove(Img("ok", kKey2));
  EXPECT_THAT(ReadHagrid(o).status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr(std::string("record ") + kKey2), HasSubstr(".jpg"))));
  o.skip_missing_images = true;
  int skipped = 0;
  GPOS_ASSERT_OK_AND_ASSIGN(recs, ReadHagrid(o, &skipped));
  EXPECT_EQ(recs.size(), 1u);
  EXPECT_EQ(skipped, 1);
}

TEST(ImageSizeTest, PngJpegProgressiveJpegAndFallback) {
  TempDir dir;
  cv::Mat img(37, 53, CV_8UC3, cv::Scalar(1, 2, 3));
  std::string png = (dir.path() / "a.png").string(), jpg = (dir.path() / "a.jpg").string(),
              pjpg = (dir.path() / "p.jpg").string(), bmp = (dir.path() / "a.bmp").string(),
              txt = (dir.path() / "a.txt").string();
  ASSERT_TRUE(cv::imwrite(png, img));
  ASSERT_TRUE(cv::imwrite(jpg, img));
  ASSERT_TRUE(cv::imwrite(pjpg, img, {cv::IMWRITE_JPEG_PROGRESSIVE, 1}));
  ASSERT_TRUE(cv::imwrite(bmp, img));
  std::ofstream(txt) << "not an image";
  for (const std::string& p : {png, jpg, pjpg, bmp}) {
    GPOS_ASSERT_OK_AND_ASSIGN(cv::Size s, ReadImageSize(p));
    EXPECT_EQ(s, cv::Size(53, 37)) << p;
  }
  EXPECT_THAT(ReadImageSize(txt).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("a.txt")));
  EXPECT_THAT(ReadImageSize((dir.path() / "none.jpg").string()).status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("none.jpg")));
}

TEST_F(HagridTest, Errors) {
  HagridOptions o = Options();
  o.gestures = {"fist"};
  EXPECT_THAT(ReadHagrid(o).status(), StatusIs(StatusCode::kNotFound, HasSubstr("fist.json")));
  o.annotations_dir = (dir_.path() / "nothing").string();
  EXPECT_THAT(ReadHagrid(o).status(), StatusIs(StatusCode::kNotFound, HasSubstr("nothing")));

  const std::string path = (ann_ / "ok.json").string();
  auto expect_error = [&](const std::function<void(Json&)>& mutate, const std::string& substr) {
    Json j = Json::parse(OkJsonV1());
    mutate(j);
    WriteText(path, j.dump());
    EXPECT_THAT(ReadHagridFile(path, Options()).status(),
                StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("ok.json: record "), HasSubstr(substr))))
        << substr;
  };
  expect_error([](Json& j) { j[kKey1]["labels"].erase(1); }, "\"labels\" has 1 entries, \"bboxes\" has 2");
  expect_error([](Json& j) { j[kKey1]["bboxes"][0].erase(3); }, "\"bboxes[0]\" has 3 values, expected 4");
  expect_error([](Json& j) { j[kKey1]["landmarks"][1].erase(20); }, "\"landmarks[1]\" has 20 points, expected 21 or 0");
  expect_error([](Json& j) { j[kKey1]["landmarks"][1][4] = {0.5}; }, "\"landmarks[1][4]\" must be [x, y]");
  expect_error([](Json& j) { j[kKey1]["landmarks"].erase(0); }, "\"landmarks\" has 1 entries, \"bboxes\" has 2");
  expect_error([](Json& j) { j[kKey1]["labels"] = "ok"; }, "\"labels\" must be an array, got string");
  expect_error([](Json& j) { j[kKey1]["labels"][0] = 6; }, "\"labels[0]\" must be a string, got number");
  expect_error([](Json& j) { j[kKey1]["bboxes"][1][2] = "0.06"; }, "\"bboxes[1]\"[2] must be a number, got string");
  expect_error([](Json& j) { j[kKey1].erase("bboxes"); }, "missing key \"bboxes\"");
  expect_error([](Json& j) { j[kKey1]["united_bbox"] = "none"; }, "\"united_bbox\" must be an array or null");
  expect_error([](Json& j) { j[kKey1]["leading_hand"] = "up"; }, "\"leading_hand\" must be \"left\" or \"right\"");
  expect_error([](Json& j) { j[kKey2]["leading_conf"] = "high"; }, "\"leading_conf\" must be a number, got string");
  expect_error([](Json& j) { j[kKey2] = Json::array(); }, "record must be an object, got array");

  WriteText(path, "[1, 2]");
  EXPECT_THAT(ReadHagridFile(path, Options()).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("top level must be an object")));
  WriteText(path, "{\"6f1c\": {\"bboxes\": [");
  EXPECT_THAT(ReadHagridFile(path, Options()).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("ok.json"), HasSubstr("not valid JSON"))));
}

}  // namespace
}  // namespace gpos::data
