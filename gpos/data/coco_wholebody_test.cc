// gpos/data/coco_wholebody_test.cc: the COCO-WholeBody reader on a hand-written fixture in the
// v1.0 format (DATASETS.md §1): a valid left hand with fractional v whose stored box does not
// contain all its keypoints, an invalid all-zero right hand, a crowd annotation that must be
// skipped, a valid hand with an unlabelled wrist, a "valid" hand whose keypoints are all zero,
// and an image without persons.
#include "gpos/data/coco_wholebody.h"

#include <cmath>
#include <fstream>
#include <functional>

#include "gpos/core/json.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::data {
namespace {

using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr double kTol = 1e-9;

std::string Zeros(int triplets) {
  std::string s;
  for (int i = 0; i < triplets; ++i) s += std::string(i ? "," : "") + "0,0,0";
  return s;
}

// The fixture: real key set, shortened only where the reader does not look (body/face/foot
// keypoints are all-zero triplets of the right lengths).
std::string FixtureJson() {
  std::string body = Zeros(17), foot = Zeros(6), face = Zeros(68), hand0 = Zeros(21);
  return R"({
 "info": {"description": "COCO-WholeBody fixture", "version": "1.0", "year": 2020},
 "licenses": [{"url": "http://example.invalid", "id": 1, "name": "fixture"}],
 "categories": [{"supercategory": "person", "id": 1, "name": "person",
                 "keypoints": ["nose"], "skeleton": [[16, 14]]}],
 "images": [
  {"license": 1, "file_name": "000000000007.jpg", "coco_url": "", "height": 480, "width": 640,
   "date_captured": "", "flickr_url": "", "id": 7},
  {"license": 1, "file_name": "000000000008.jpg", "coco_url": "", "height": 240, "width": 320,
   "date_captured": "", "flickr_url": "", "id": 8}],
 "annotations": [
  {"id": 70, "image_id": 7, "category_id": 1, "iscrowd": 0, "area": 5000.0,
   "segmentation": [[100, 50, 220, 50, 220, 350, 100, 350]],
   "bbox": [100, 50, 120, 300], "num_keypoints": 0,
   "keypoints": [)" + body + R"(], "foot_kpts": [)" + foot + R"(], "face_kpts": [)" + face + R"(],
   "lefthand_kpts": [200.0, 225.0, 0.31,  195.0, 222.0, 0.42,  192.0, 218.0, 0.55,  190.5, 213.0, 0.61,
                     189.0, 209.0, 0.684, 204.0, 214.0, 0.2,   205.0, 208.0, 0.25,  206.0, 204.0, 0.3,
                     207.0, 201.0, 0.35,  210.0, 215.0, 0.5,   211.0, 209.0, 0.45,  212.0, 205.0, 0.4,
                     213.0, 201.5, 0.38,  214.0, 216.0, 0.33,  215.0, 211.0, 0.3,   216.0, 207.0, 0.28,
                     216.5, 203.0, 0.27,  217.0, 218.0, 0.26,  218.0, 214.0, 0.24,  218.5, 211.0, 0.22,
                     219.0, 208.0, 0.21],
   "righthand_kpts": [)" + hand0 + R"(],
   "lefthand_box": [190.0, 200.0, 30.0, 28.0], "righthand_box": [0, 0, 0, 0], "face_box": [0, 0, 0, 0],
   "lefthand_valid": true, "righthand_valid": false, "face_valid": false, "foot_valid": false},
  {"id": 900100000071, "image_id": 7, "category_id": 1, "iscrowd": 1, "area": 9000.0,
   "segmentation": {"counts": [0, 10, 20], "size": [480, 640]},
   "bbox": [400, 300, 100, 90], "num_keypoints": 0,
   "keypoints": [)" + body + R"(], "foot_kpts": [)" + foot + R"(], "face_kpts": [)" + face + R"(],
   "lefthand_kpts": [)" + Zeros(20) + R"(, 450, 350, 2],
   "righthand_kpts": [)" + hand0 + R"(],
   "lefthand_box": [440, 340, 20, 20], "righthand_box": [0, 0, 0, 0], "face_box": [0, 0, 0, 0],
   "lefthand_valid": true, "righthand_valid": false, "face_valid": false, "foot_valid": false},
  {"id": 72, "image_id": 7, "category_id": 1, "iscrowd": 0, "area": 7000.0,
   "segmentation": [[300, 100, 400, 100, 400, 300, 300, 300]],
   "bbox": [300, 100, 100, 200], "num_keypoints": 0,
   "keypoints": [)" + body + R"(], "foot_kpts": [)" + foot + R"(], "face_kpts": [)" + face + R"(],
   "lefthand_kpts": [)" + hand0 + R"(],
   "righthand_kpts": [0, 0, 0,  383, 171, 2,  382, 168, 2,  381, 165, 1,  380.5, 162, 1,
                      386, 160, 2,  387, 156, 2,  388, 153, 2,  389, 151, 2,
                      390, 161, 2,  391, 157, 2,  392, 154, 2,  393, 151, 2,
                      394, 162, 2,  395, 158, 2,  396, 155, 2,  397, 153, 2,
                      398, 164, 2,  399, 161, 2,  399.5, 158, 1,  400, 156, 1],
   "lefthand_box": [350.0, 150.0, 10.0, 10.0], "righthand_box": [380.0, 150.0, 20.0, 24.0],
   "face_box": [0, 0, 0, 0],
   "lefthand_valid": true, "righthand_valid": true, "face_valid": false, "foot_valid": false}]
})";
}

void WriteText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

class CocoWholeBodyTest : public ::testing::Test {
 protected:
  static CocoWholeBodyOptions Options(const std::string& root, bool keep_empty = true) {
    CocoWholeBodyOptions o;
    o.image_root = root;
    o.keep_images_without_persons = keep_empty;
    return o;
  }
  void SetUp() override {
    path_ = (dir_.path() / "coco_wholebody_val_v1.0.json").string();
    WriteText(path_, FixtureJson());
  }
  // Writes the fixture with one change and returns the path.
  std::string WriteMutated(const std::function<void(Json&)>& mutate) {
    Json j = Json::parse(FixtureJson());
    mutate(j);
    std::string p = (dir_.path() / "mutated.json").string();
    WriteText(p, j.dump());
    return p;
  }
  TempDir dir_;
  std::string path_;
};

TEST_F(CocoWholeBodyTest, ReadsPersonsSkipsCrowdAndFlagsHands) {
  GPOS_ASSERT_OK_AND_ASSIGN(CocoWholeBody cwb, ReadCocoWholeBody(path_));
  ASSERT_EQ(cwb.images.size(), 2u);
  EXPECT_EQ(cwb.images[0].file_name, "000000000007.jpg");
  EXPECT_EQ(cwb.images[0].width, 640);
  EXPECT_EQ(cwb.images[0].height, 480);
  ASSERT_EQ(cwb.persons.size(), 2u);  // 70 and 72; the crowd annotation is skipped
  EXPECT_EQ(cwb.crowd_skipped, 1);
  EXPECT_EQ(cwb.persons[0].id, 70);
  EXPECT_EQ(cwb.persons[1].id, 72);
  const CocoWholeBodyPerson& p70 = cwb.persons[0];
  EXPECT_TRUE(p70.left.valid);
  EXPECT_TRUE(p70.left.emitted);
  EXPECT_FALSE(p70.right.valid);
  EXPECT_FALSE(p70.right.emitted);
  EXPECT_DOUBLE_EQ(p70.left.visibility[4], 0.684);
  // Valid flag but every value zero: not emitted (valid && max(flat kpts) > 0).
  EXPECT_TRUE(cwb.persons[1].left.valid);
  EXPECT_FALSE(cwb.persons[1].left.emitted);
  EXPECT_TRUE(cwb.persons[1].right.emitted);
}

TEST_F(CocoWholeBodyTest, DetectionSamplesHaveBodiesHandsAnglesAndAssociation) {
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<DetectionSample> samples,
                            LoadCocoWholeBodyDetection(path_, Options("/data/val2017")));
  ASSERT_EQ(samples.size(), 2u);
  const DetectionSample& s = samples[0];
  EXPECT_EQ(s.image_path, "/data/val2017/000000000007.jpg");
  EXPECT_EQ(s.width, 640);
  EXPECT_EQ(s.height, 480);
  EXPECT_EQ(s.image_id, 7);
  ASSERT_EQ(s.objects.size(), 4u);  // body 70, its left hand, body 72, its right hand

  const DetObject& body70 = s.objects[0];
  EXPECT_EQ(body70.category, kBody);
  EXPECT_EQ(body70.annotation_id, 70);
  EXPECT_DOUBLE_EQ(body70.box.x0, 100);
  EXPECT_DOUBLE_EQ(body70.box.y0, 50);
  EXPECT_DOUBLE_EQ(body70.box.x1, 220);  // x + w, no -1
  EXPECT_DOUBLE_EQ(body70.box.y1, 350);
  EXPECT_FALSE(body70.is_patient);

  const DetObject& left = s.objects[1];
  EXPECT_EQ(left.category, kHand);
  EXPECT_EQ(left.side, "left");
  EXPECT_EQ(left.body_index, 0);
  // The stored box, read as is although keypoint 4 (x = 189) lies left of x0 = 190.
  EXPECT_DOUBLE_EQ(left.box.x0, 190);
  EXPECT_DOUBLE_EQ(left.box.y0, 200);
  EXPECT_DOUBLE_EQ(left.box.x1, 220);
  EXPECT_DOUBLE_EQ(left.box.y1, 228);
  ASSERT_TRUE(left.keypoints.has_value());
  EXPECT_DOUBLE_EQ((*left.keypoints)[4].x(), 189.0);
  EXPECT_FALSE(left.box.Contains((*left.keypoints)[4]));
  // Wrist (200, 225) -> middle MCP (210, 215): up and right at 45 degrees.
  ASSERT_TRUE(left.angle_deg.has_value());
  EXPECT_NEAR(*left.angle_deg, 45.0, kTol);
  // Person centre (160, 200) - hand centre (205, 214).
  EXPECT_NEAR(left.assoc_px.x(), -45.0, kTol);
  EXPECT_NEAR(left.assoc_px.y(), -14.0, kTol);
  // Fractional v are kept as weights.
  EXPECT_DOUBLE_EQ(left.keypoint_weight[0], 0.31);
  EXPECT_DOUBLE_EQ(left.keypoint_weight[4], 0.684);
  EXPECT_DOUBLE_EQ(left.keypoint_weight[20], 0.21);
  EXPECT_EQ(left.gesture, "");
  EXPECT_FALSE(left.is_ok.has_value());

  const DetObject& right = s.objects[3];
  EXPECT_EQ(s.objects[2].category, kBody);
  EXPECT_EQ(s.objects[2].annotation_id, 72);
  EXPECT_EQ(right.category, kHand);
  EXPECT_EQ(right.side, "right");
  EXPECT_EQ(right.body_index, 2);
  EXPECT_DOUBLE_EQ(right.box.x1, 400);
  EXPECT_DOUBLE_EQ(right.box.y1, 174);
  // Wrist unlabelled (v = 0): no angle, weight 0; integer v 1 and 2 both weigh 1.
  EXPECT_FALSE(right.angle_deg.has_value());
  EXPECT_DOUBLE_EQ(right.keypoint_weight[0], 0.0);
  EXPECT_DOUBLE_EQ(right.keypoint_weight[1], 1.0);
  EXPECT_DOUBLE_EQ(right.keypoint_weight[3], 1.0);
  // Person centre (350, 200) - hand centre (390, 162).
  EXPECT_NEAR(right.assoc_px.x(), -40.0, kTol);
  EXPECT_NEAR(right.assoc_px.y(), 38.0, kTol);

  // The image without persons is kept as a negative by default...
  EXPECT_EQ(samples[1].image_path, "/data/val2017/000000000008.jpg");
  EXPECT_TRUE(samples[1].objects.empty());
  // ...and dropped on request.
  GPOS_ASSERT_OK_AND_ASSIGN(
      std::vector<DetectionSample> only_people,
      LoadCocoWholeBodyDetection(path_, Options("", false)));
  ASSERT_EQ(only_people.size(), 1u);
  EXPECT_EQ(only_people[0].image_path, "000000000007.jpg");
}

TEST_F(CocoWholeBodyTest, HandSamplesFollowMmposeSelection) {
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<HandSample> hands,
                            LoadCocoWholeBodyHands(path_, Options("/data/val2017")));
  ASSERT_EQ(hands.size(), 2u);
  const HandSample& h = hands[0];
  EXPECT_EQ(h.sample_id, "ann 70 left");
  EXPECT_EQ(h.image_path, "/data/val2017/000000000007.jpg");
  EXPECT_EQ(h.image_width_px, 640);
  EXPECT_EQ(h.image_height_px, 480);
  EXPECT_DOUBLE_EQ(h.box.x0, 190);
  EXPECT_DOUBLE_EQ(h.box.y1, 228);
  EXPECT_DOUBLE_EQ(h.keypoints_px[9].x(), 210.0);
  EXPECT_DOUBLE_EQ(h.keypoints_px[9].y(), 215.0);
  EXPECT_DOUBLE_EQ(h.keypoint_weight[9], 0.5);
  ASSERT_TRUE(h.angle_deg.has_value());
  EXPECT_NEAR(*h.angle_deg, 45.0, kTol);
  EXPECT_EQ(h.side, "left");
  EXPECT_FALSE(h.keypoints_cam_m.has_value());
  EXPECT_FALSE(h.camera.has_value());
  EXPECT_FALSE(h.crop_affine.has_value());
  EXPECT_FALSE(h.is_ok.has_value());
  EXPECT_EQ(h.gesture_class, -1);
  EXPECT_EQ(hands[1].sample_id, "ann 72 right");
  EXPECT_DOUBLE_EQ(hands[1].keypoints_px[4].x(), 380.5);
  EXPECT_DOUBLE_EQ(hands[1].keypoint_weight[0], 0.0);
}

TEST(TopdownCropAffineTest, SquareAroundTheBoxCentreWithPadding) {
  // 30 x 28 box: side 1.25 * 30 = 37.5 around the centre (205, 214), onto 256 x 256.
  cv::Matx23d A = TopdownCropAffine(Box2d{190, 200, 220, 228}, 256, 256);
  Vec2d c = TransformPoint(A, {205, 214});
  EXPECT_NEAR(c.x(), 128, kTol);
  EXPECT_NEAR(c.y(), 128, kTol);
  Vec2d tl = TransformPoint(A, {205 - 18.75, 214 - 18.75});
  EXPECT_NEAR(tl.x(), 0, kTol);
  EXPECT_NEAR(tl.y(), 0, kTol);
  Vec2d br = TransformPoint(A, {205 + 18.75, 214 + 18.75});
  EXPECT_NEAR(br.x(), 256, kTol);
  EXPECT_NEAR(br.y(), 256, kTol);
  EXPECT_DOUBLE_EQ(A(0, 1), 0.0);
  EXPECT_DOUBLE_EQ(A(1, 0), 0.0);
}

TEST_F(CocoWholeBodyTest, MissingFile) {
  std::string p = (dir_.path() / "nope.json").string();
  EXPECT_THAT(ReadCocoWholeBody(p).status(), StatusIs(StatusCode::kNotFound, HasSubstr("nope.json")));
}

TEST_F(CocoWholeBodyTest, NotJson) {
  std::string p = (dir_.path() / "broken.json").string();
  WriteText(p, "{\"images\": [");
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("broken.json"), HasSubstr("not valid JSON"))));
}

TEST_F(CocoWholeBodyTest, WrongKeypointCountNamesFileAndAnnotation) {
  std::string p = WriteMutated([](Json& j) {
    Json& k = j["annotations"][0]["lefthand_kpts"];
    k.erase(k.end() - 3, k.end());
  });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr("mutated.json"),
                             HasSubstr("annotation 70: \"lefthand_kpts\" has 60 values, expected 63"))));
}

TEST_F(CocoWholeBodyTest, WrongTypes) {
  std::string p = WriteMutated([](Json& j) { j["annotations"][0]["lefthand_valid"] = "yes"; });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr("mutated.json: annotation 70"),
                             HasSubstr("\"lefthand_valid\" must be a boolean, got string"))));
  p = WriteMutated([](Json& j) { j["annotations"][2]["righthand_kpts"][4] = "383"; });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("annotation 72: \"righthand_kpts\"[4] must be a number, got string")));
  p = WriteMutated([](Json& j) { j["annotations"][0]["bbox"] = Json::object(); });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("annotation 70: \"bbox\" must be an array, got object")));
  p = WriteMutated([](Json& j) { j["images"] = 3; });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"images\" must be an array, got number")));
  p = WriteMutated([](Json& j) { j["images"][1]["width"] = 320.5; });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("image 8: \"width\" must be an integer")));
}

TEST_F(CocoWholeBodyTest, MissingKeysAndDanglingReferences) {
  std::string p = WriteMutated([](Json& j) { j["annotations"][0].erase("righthand_box"); });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       HasSubstr("mutated.json: annotation 70: missing key \"righthand_box\"")));
  p = WriteMutated([](Json& j) { j["annotations"][2]["image_id"] = 99; });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("annotation 72: image_id 99 is not in \"images\"")));
  p = WriteMutated([](Json& j) { j.erase("annotations"); });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("missing key \"annotations\"")));
  p = WriteMutated([](Json& j) { j["annotations"][1].erase("id"); });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("annotations[1]: missing key \"id\"")));
  p = WriteMutated([](Json& j) { j["images"][1]["id"] = 7; });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("image 7: duplicate image id")));
  p = WriteMutated([](Json& j) { j["annotations"][0]["lefthand_box"] = {190.0, 200.0, -30.0, 28.0}; });
  EXPECT_THAT(ReadCocoWholeBody(p).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"lefthand_box\" has a negative size")));
}

}  // namespace
}  // namespace gpos::data
