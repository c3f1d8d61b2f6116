#include "gpos/core/json.h"

#include <fstream>

#include "gpos/testing/status_matchers.h"

namespace gpos {
namespace {
using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::HasSubstr;

TEST(JsonTest, CameraRoundTrip) {
  PinholeCamera c = PinholeCamera::FromFov(640, 480, 75);
  c.distortion.k1 = -0.1;
  GPOS_ASSERT_OK_AND_ASSIGN(PinholeCamera back, CameraFromJson(CameraToJson(c), "camera"));
  EXPECT_EQ(back.width_px, 640);
  EXPECT_DOUBLE_EQ(back.fx, c.fx);
  EXPECT_DOUBLE_EQ(back.distortion.k1, -0.1);
}

TEST(JsonTest, CameraErrorsNameKey) {
  Json j = CameraToJson(PinholeCamera::FromFov(640, 480, 75));
  j.erase("fy");
  EXPECT_THAT(CameraFromJson(j, "camera.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("\"fy\"")));
  j = CameraToJson(PinholeCamera::FromFov(640, 480, 75));
  j["fx"] = "wide";
  EXPECT_THAT(CameraFromJson(j, "camera.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("camera.json")));
}

TEST(JsonTest, TransformInMillimetres) {
  Isometry3d T = MakeIsometry(Eigen::AngleAxisd(0.3, Vec3d(1, 2, 3).normalized()).toRotationMatrix(),
                              Vec3d(0.1, -2.5, 0.75));
  Json j = TransformToJsonMm(T);
  EXPECT_NEAR(j[1][3].get<double>(), -2500.0, 1e-9);
  GPOS_ASSERT_OK_AND_ASSIGN(Isometry3d back, TransformFromJsonMm(j, "T"));
  EXPECT_NEAR((back.matrix() - T.matrix()).norm(), 0.0, 1e-12);
  j[0][0] = 2.0;
  EXPECT_THAT(TransformFromJsonMm(j, "T_scanner_camera"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("T_scanner_camera")));
}

TEST(JsonTest, FileErrors) {
  TempDir dir;
  EXPECT_THAT(ReadJsonFile(dir.str() + "/nope.json"), StatusIs(StatusCode::kNotFound, HasSubstr("nope.json")));
  std::ofstream(dir.str() + "/bad.json") << "{\"a\": ";
  EXPECT_THAT(ReadJsonFile(dir.str() + "/bad.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("bad.json")));
  GPOS_ASSERT_OK(WriteJsonFile(dir.str() + "/ok.json", Json{{"a", 1}}));
  GPOS_ASSERT_OK_AND_ASSIGN(Json j, ReadJsonFile(dir.str() + "/ok.json"));
  EXPECT_EQ(j["a"], 1);
}

}  // namespace
}  // namespace gpos
