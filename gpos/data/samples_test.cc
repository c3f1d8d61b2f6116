// gpos/data/samples_test.cc: the shared helpers (weights, affine boxes, angles) and the checked
// JSON accessors every reader uses.
#include "gpos/data/samples.h"

#include <fstream>

#include "gpos/data/json_fields.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::data {
namespace {

using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::HasSubstr;

TEST(SamplesTest, WeightFromVisibility) {
  EXPECT_EQ(WeightFromVisibility(0.0), 0.0);
  EXPECT_EQ(WeightFromVisibility(-1.0), 0.0);
  EXPECT_EQ(WeightFromVisibility(0.31), 0.31);
  EXPECT_EQ(WeightFromVisibility(1.0), 1.0);
  EXPECT_EQ(WeightFromVisibility(2.0), 1.0);
}

TEST(SamplesTest, TransformBoxIsTheHullOfTheMappedCorners) {
  // 90-degree rotation and scale 2: (x, y) -> (2y - 380, -2x + 900).
  cv::Matx23d A(0, 2, -380, -2, 0, 900);
  Box2d b = TransformBox(A, Box2d{400, 200, 440, 240});
  EXPECT_DOUBLE_EQ(b.x0, 20);
  EXPECT_DOUBLE_EQ(b.y0, 20);
  EXPECT_DOUBLE_EQ(b.x1, 100);
  EXPECT_DOUBLE_EQ(b.y1, 100);
  Vec2d p = TransformPoint(A, {405, 225});
  EXPECT_DOUBLE_EQ(p.x(), 70);
  EXPECT_DOUBLE_EQ(p.y(), 90);
}

TEST(SamplesTest, AngleNeedsWristAndMiddleMcp) {
  HandKeypoints2d kp{};
  KeypointWeights w{};
  kp[kWrist] = {10, 20};
  kp[kMiddleMcp] = {10, 10};
  EXPECT_FALSE(AngleFromKeypoints(kp, w).has_value());
  w[kWrist] = 0.4;
  EXPECT_FALSE(AngleFromKeypoints(kp, w).has_value());
  w[kMiddleMcp] = 1.0;
  ASSERT_TRUE(AngleFromKeypoints(kp, w).has_value());
  EXPECT_DOUBLE_EQ(*AngleFromKeypoints(kp, w), 0.0);  // pointing up the image
  kp[kMiddleMcp] = {0, 20};                         // pointing left
  EXPECT_DOUBLE_EQ(*AngleFromKeypoints(kp, w), -90.0);
  kp[kMiddleMcp] = kp[kWrist];                      // no direction
  EXPECT_FALSE(AngleFromKeypoints(kp, w).has_value());
  EXPECT_STREQ(DetCategoryName(kBed), "bed");
}

TEST(JsonFieldsTest, TypedAccessors) {
  Json j = Json::parse(R"({"i": 3, "f": 3.0, "h": 3.5, "s": "x", "b": true, "n": null, "a": [1, 2, "3"]})");
  const std::string w = "f.json: record 1";
  GPOS_ASSERT_OK_AND_ASSIGN(int64_t i, internal::IntField(j, "i", w));
  EXPECT_EQ(i, 3);
  GPOS_ASSERT_OK_AND_ASSIGN(int64_t f, internal::IntField(j, "f", w));
  EXPECT_EQ(f, 3);
  EXPECT_THAT(internal::IntField(j, "h", w).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("f.json: record 1: \"h\" must be an integer, got 3.5")));
  EXPECT_THAT(internal::NumberField(j, "s", w).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"s\" must be a number, got string")));
  EXPECT_THAT(internal::StringField(j, "zz", w).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("f.json: record 1: missing key \"zz\"")));
  EXPECT_THAT(internal::BoolField(j, "n", w).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"n\" must be a boolean, got null")));
  EXPECT_EQ(internal::OptionalField(j, "n"), nullptr);
  EXPECT_EQ(internal::OptionalField(j, "zz"), nullptr);
  EXPECT_NE(internal::OptionalField(j, "b"), nullptr);
  EXPECT_THAT(internal::NumbersField(j, "a", w, 2).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"a\" has 3 values, expected 2")));
  EXPECT_THAT(internal::NumbersField(j, "a", w).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"a\"[2] must be a number, got string")));
  EXPECT_THAT(internal::Field(Json::array(), "k", w).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("expected a JSON object, got array")));
}

TEST(JsonFieldsTest, JsonLinesSkipsBlankLinesAndNumbersLines) {
  TempDir dir;
  std::string path = (dir.path() / "labels.jsonl").string();
  std::ofstream(path) << "{\"a\": 1}\n\n  \n{\"a\": 2}\r\n";
  std::vector<std::pair<int, int>> seen;
  GPOS_ASSERT_OK(internal::ForEachJsonLine(path, [&](int line, const std::string& where, const Json& j) {
    EXPECT_EQ(where, path + " line " + std::to_string(line));
    seen.push_back({line, j["a"].get<int>()});
    return OkStatus();
  }));
  EXPECT_EQ(seen, (std::vector<std::pair<int, int>>{{1, 1}, {4, 2}}));
  // The callback's error stops the walk.
  int calls = 0;
  Status s = internal::ForEachJsonLine(path, [&](int, const std::string& where, const Json&) {
    ++calls;
    return InvalidArgumentError(where + ": bad");
  });
  EXPECT_THAT(s, StatusIs(StatusCode::kInvalidArgument, HasSubstr("labels.jsonl line 1: bad")));
  EXPECT_EQ(calls, 1);
  std::ofstream(path) << "{\"a\": 1}\n{\"a\": \n";
  EXPECT_THAT(internal::ForEachJsonLine(path, [](int, const std::string&, const Json&) { return OkStatus(); }),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("labels.jsonl line 2: not valid JSON")));
  EXPECT_THAT(internal::ForEachJsonLine(path + ".none", [](int, const std::string&, const Json&) { return OkStatus(); }),
              StatusIs(StatusCode::kNotFound, HasSubstr("labels.jsonl.none")));
}

}  // namespace
}  // namespace gpos::data
