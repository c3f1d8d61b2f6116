// The calibration file: bit-exact round trips, the checksum, every kind of broken file (each error
// names the file and the problem), and the SAFETY 9 acceptance boundary.
#include "gpos/calib/calibration_file.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <sstream>

#include "gpos/testing/status_matchers.h"

namespace gpos::calib {
namespace {

using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

Calibration Example() {
  Calibration c;
  c.camera = PinholeCamera::FromFov(640, 480, 80.0);
  c.camera.cx = 321.123456789;
  c.camera.distortion.k1 = -0.0612345;
  c.camera.distortion.k2 = 0.0123;
  Eigen::Matrix3d R;
  R = Eigen::AngleAxisd(0.1, Vec3d::UnitY()) * Eigen::AngleAxisd(-0.2, Vec3d::UnitX()) *
      Eigen::AngleAxisd(0.05, Vec3d::UnitZ());
  Eigen::Matrix3d base;
  base.col(0) = Vec3d(0, 0, 1);
  base.col(1) = Vec3d(-1, 0, 0);
  base.col(2) = Vec3d(0, -1, 0);
  c.T_scanner_camera = MakeIsometry(R * base, Vec3d(0.0123, 1.4567, -1.8901));
  c.residual_mm = 0.3141592653589793;
  c.residual_px = 0.11;
  c.views = 8;
  c.corners = 120;
  c.date = "2026-12-17T04:00:00Z";
  c.board = "charuco 6x4 squares 110 mm, markers 70 mm, DICT_4X4_50";
  c.extra = Json{{"tables", Json::array({Json::array({-900.0, -170.0}), Json::array({-500.0, -300.0})})}};
  return c;
}

std::string WriteText(const TempDir& d, const std::string& name, const std::string& text) {
  const std::string p = d.str() + "/" + name;
  std::ofstream(p, std::ios::binary) << text;
  return p;
}

// A file with the checksum recomputed after `edit`: a well-formed but wrong file, so that the
// parser's type checks (not the checksum) must catch it.
std::string Resealed(Json j) {
  j["sha256"] = CanonicalSha256(j);
  return j.dump(2);
}

bool BitEqual(double a, double b) { return std::memcmp(&a, &b, sizeof(double)) == 0; }

TEST(CalibrationFileTest, RoundTripIsBitExact) {
  TempDir d;
  const Calibration c = Example();
  const std::string p = d.str() + "/calib.json";
  GPOS_ASSERT_OK(SaveCalibration(p, c));
  EXPECT_FALSE(std::filesystem::exists(p + ".tmp"));
  GPOS_ASSERT_OK_AND_ASSIGN(Calibration back, LoadCalibration(p));
  EXPECT_TRUE(BitEqual(back.camera.fx, c.camera.fx));
  EXPECT_TRUE(BitEqual(back.camera.cx, c.camera.cx));
  EXPECT_TRUE(BitEqual(back.camera.distortion.k1, c.camera.distortion.k1));
  EXPECT_EQ(back.camera.width_px, 640);
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k)
      EXPECT_TRUE(BitEqual(back.T_scanner_camera.matrix()(r, k), c.T_scanner_camera.matrix()(r, k)))
          << r << "," << k << ": " << back.T_scanner_camera.matrix()(r, k) << " vs " << c.T_scanner_camera.matrix()(r, k);
  EXPECT_TRUE(BitEqual(back.residual_mm, c.residual_mm));
  EXPECT_TRUE(BitEqual(back.residual_px, c.residual_px));
  EXPECT_EQ(back.views, 8);
  EXPECT_EQ(back.corners, 120);
  EXPECT_EQ(back.date, c.date);
  EXPECT_EQ(back.board, c.board);
  EXPECT_EQ(back.extra, c.extra);
  // Saving what was loaded writes the same bytes.
  const std::string p2 = d.str() + "/again.json";
  GPOS_ASSERT_OK(SaveCalibration(p2, back));
  std::ifstream a(p), b(p2);
  std::stringstream sa, sb;
  sa << a.rdbuf();
  sb << b.rdbuf();
  EXPECT_EQ(sa.str(), sb.str());
}

TEST(CalibrationFileTest, TranslationsRoundTripWithinOneUlpAndMostlyExactly) {
  std::mt19937_64 gen(7);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  int exact = 0;
  const int n = 2000;
  for (int i = 0; i < n; ++i) {
    Calibration c = Example();
    c.T_scanner_camera.translation() = Vec3d(u(gen), u(gen), u(gen));
    GPOS_ASSERT_OK_AND_ASSIGN(Calibration back, CalibrationFromJson(CalibrationToJson(c), "mem"));
    bool all = true;
    for (int k = 0; k < 3; ++k) {
      const double a = back.T_scanner_camera.translation()(k), b = c.T_scanner_camera.translation()(k);
      EXPECT_LE(std::abs(a - b), std::abs(std::nextafter(b, 10.0 * b) - b) + 1e-300);
      all &= BitEqual(a, b);
    }
    exact += all;
  }
  EXPECT_GT(exact, n * 8 / 10);  // |x| in [0.512, 1), [1.024, 2), ...: some metre values have no exact mm twin
}

TEST(CalibrationFileTest, FileIsHumanReadableWithMillimetres) {
  TempDir d;
  const std::string p = d.str() + "/calib.json";
  GPOS_ASSERT_OK(SaveCalibration(p, Example()));
  GPOS_ASSERT_OK_AND_ASSIGN(Json j, ReadJsonFile(p));
  EXPECT_EQ(j["format"], "gpos-calibration");
  EXPECT_EQ(j["version"], 1);
  EXPECT_NEAR(j["T_scanner_camera"][1][3].get<double>(), 1456.7, 1e-9);  // mm on file
  EXPECT_EQ(j["sha256"].get<std::string>().size(), 64u);
  // Reformatting (indentation, key order) keeps the checksum valid.
  std::ofstream(p) << j.dump();
  GPOS_EXPECT_OK(LoadCalibration(p).status());
}

TEST(CalibrationFileTest, TamperingIsDetected) {
  TempDir d;
  const std::string p = d.str() + "/calib.json";
  GPOS_ASSERT_OK(SaveCalibration(p, Example()));
  GPOS_ASSERT_OK_AND_ASSIGN(Json j, ReadJsonFile(p));
  Json moved = j;
  moved["T_scanner_camera"][0][3] = moved["T_scanner_camera"][0][3].get<double>() + 1.0;  // 1 mm
  EXPECT_THAT(ParseCalibration(moved.dump(2), p),
              StatusIs(StatusCode::kDataLoss, AllOf(HasSubstr(p), HasSubstr("checksum mismatch"))));
  Json better = j;
  better["residual_mm"] = 0.01;
  EXPECT_THAT(ParseCalibration(better.dump(2), p), StatusIs(StatusCode::kDataLoss, HasSubstr("checksum")));
  Json sha = j;
  sha["sha256"] = std::string(64, '0');
  EXPECT_THAT(ParseCalibration(sha.dump(2), p), StatusIs(StatusCode::kDataLoss, HasSubstr("sha256")));
  Json extra = j;
  extra["extra"]["note"] = "edited";
  EXPECT_THAT(ParseCalibration(extra.dump(2), p), StatusIs(StatusCode::kDataLoss, HasSubstr("checksum")));
}

struct BrokenCase {
  std::string name;
  std::string text;
  StatusCode code;
  std::string problem;
};

std::vector<BrokenCase> Corpus() {
  const Json good = CalibrationToJson(Example());
  const std::string text = good.dump(2);
  std::vector<BrokenCase> v;
  v.push_back({"empty", "", StatusCode::kInvalidArgument, "not valid JSON"});
  v.push_back({"truncated_half", text.substr(0, text.size() / 2), StatusCode::kInvalidArgument, "not valid JSON"});
  v.push_back({"truncated_last_brace", text.substr(0, text.rfind('}')), StatusCode::kInvalidArgument, "not valid JSON"});
  v.push_back({"binary", std::string("\x89PNG\r\n\x1a\n\0\0", 10), StatusCode::kInvalidArgument, "not valid JSON"});
  v.push_back({"array", "[1, 2, 3]", StatusCode::kInvalidArgument, "must be a JSON object"});
  v.push_back({"nan_literal", Resealed(good).replace(Resealed(good).find("\"residual_mm\": ") + 15, 1, "NaN"),
               StatusCode::kInvalidArgument, "not valid JSON"});
  {
    std::string t = Resealed(good);
    const size_t at = t.find("\"residual_px\": ") + 15;
    t.replace(at, t.find(',', at) - at, "1e999");
    // nlohmann::json refuses to parse an overflowing number (it would be infinite).
    v.push_back({"infinite_number", t, StatusCode::kInvalidArgument, "number overflow parsing '1e999'"});
  }
  {
    std::string t = Resealed(good);
    const size_t at = t.find("\"T_scanner_camera\"");
    const size_t num = t.find_first_of("-0123456789", t.find("[", t.find("[", at) + 1));
    t.replace(num, t.find_first_of(",]", num) - num, "-1e400");
    v.push_back({"infinite_matrix_entry", t, StatusCode::kInvalidArgument, "number overflow parsing '-1e400'"});
  }
  for (const char* key : {"format", "version", "date", "board", "camera", "T_scanner_camera", "residual_mm",
                          "residual_px", "views", "corners", "extra", "sha256"}) {
    Json j = good;
    j.erase(key);
    v.push_back({std::string("missing_") + key, std::string(key) == "sha256" ? j.dump(2) : Resealed(j),
                 StatusCode::kInvalidArgument,
                 std::string("missing key \"") + key + "\""});
  }
  auto edit = [&](const std::string& name, auto f, const std::string& problem) {
    Json j = good;
    f(j);
    v.push_back({name, Resealed(j), StatusCode::kInvalidArgument, problem});
  };
  edit("format_wrong", [](Json& j) { j["format"] = "gpos-recording"; }, "\"format\" must be \"gpos-calibration\"");
  edit("version_2", [](Json& j) { j["version"] = 2; }, "unsupported \"version\" 2");
  edit("version_string", [](Json& j) { j["version"] = "1"; }, "\"version\" must be an integer");
  edit("residual_string", [](Json& j) { j["residual_mm"] = "0.3"; }, "\"residual_mm\" must be a number, got string");
  edit("residual_negative", [](Json& j) { j["residual_mm"] = -1.0; }, "must be >= 0");
  edit("views_fraction", [](Json& j) { j["views"] = 2.5; }, "\"views\" must be an integer, got a fraction");
  edit("corners_negative", [](Json& j) { j["corners"] = -3; }, "\"corners\" must be in [0, 1e9]");
  edit("date_number", [](Json& j) { j["date"] = 20261217; }, "\"date\" must be a string, got number");
  edit("board_null", [](Json& j) { j["board"] = nullptr; }, "\"board\" must be a string, got null");
  edit("extra_array", [](Json& j) { j["extra"] = Json::array(); }, "\"extra\" must be an object, got array");
  {
    Json j = good;
    j["sha256"] = 5;
    v.push_back({"sha_number", j.dump(2), StatusCode::kInvalidArgument, "\"sha256\" must be a string, got number"});
  }
  edit("unknown_key", [](Json& j) { j["T_camera_scanner"] = 1; }, "unknown key \"T_camera_scanner\"");
  edit("camera_string", [](Json& j) { j["camera"] = "kinect"; }, "\"camera\": must be an object, got string");
  edit("camera_no_fx", [](Json& j) { j["camera"].erase("fx"); }, "\"camera\": missing key \"fx\"");
  edit("camera_width_fraction", [](Json& j) { j["camera"]["width"] = 640.5; }, "\"width\" must be an integer");
  edit("camera_negative_fx", [](Json& j) { j["camera"]["fx"] = -5.0; }, "focal lengths must be positive");
  edit("camera_distortion_short", [](Json& j) { j["camera"]["distortion"] = Json::array({0.1, 0.0}); },
       "\"distortion\" must be [k1, k2, p1, p2, k3]");
  edit("camera_distortion_string", [](Json& j) { j["camera"]["distortion"][0] = "x"; },
       "\"distortion\" entries must be finite numbers");
  edit("transform_3x4", [](Json& j) { j["T_scanner_camera"].erase(3); }, "must be a 4x4 nested list");
  edit("transform_short_row", [](Json& j) { j["T_scanner_camera"][1].erase(0); }, "row 1 must have 4 numbers");
  edit("transform_string_entry", [](Json& j) { j["T_scanner_camera"][2][1] = "0"; },
       "entry [2][1] must be a number, got string");
  edit("transform_scaled", [](Json& j) {
         for (int r = 0; r < 3; ++r)
           for (int c = 0; c < 3; ++c) j["T_scanner_camera"][r][c] = j["T_scanner_camera"][r][c].get<double>() * 1.01;
       },
       "not a rigid transform: rotation part is not orthonormal");
  edit("transform_reflection", [](Json& j) {
         for (int c = 0; c < 4; ++c) j["T_scanner_camera"][0][c] = -j["T_scanner_camera"][0][c].get<double>();
       },
       "determinant -1");
  edit("transform_last_row", [](Json& j) { j["T_scanner_camera"][3][3] = 2.0; }, "last row of the transform");
  {
    Json j = good;
    j["residual_mm"] = 0.5;  // not resealed: a bad checksum
    v.push_back({"bad_checksum", j.dump(2), StatusCode::kDataLoss, "checksum mismatch"});
  }
  return v;
}

TEST(CalibrationFileTest, EveryBrokenFileGivesAClearErrorNamingTheFileAndTheProblem) {
  TempDir d;
  for (const BrokenCase& c : Corpus()) {
    const std::string p = WriteText(d, c.name + ".json", c.text);
    EXPECT_THAT(LoadCalibration(p), StatusIs(c.code, AllOf(HasSubstr(p), HasSubstr(c.problem)))) << c.name;
  }
}

TEST(CalibrationFileTest, NonFiniteNumbersInMemoryAreRefused) {
  // JSON text cannot hold them (NaN is not JSON, 1e999 overflows: the corpus above), but a Json
  // built in memory can.
  Json j = CalibrationToJson(Example());
  j["residual_px"] = std::numeric_limits<double>::infinity();
  EXPECT_THAT(CalibrationFromJson(j, "mem.json"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("mem.json: \"residual_px\" is not a finite number")));
  j = CalibrationToJson(Example());
  j["T_scanner_camera"][0][3] = std::nan("");
  EXPECT_THAT(CalibrationFromJson(j, "mem.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("is not finite")));
}

TEST(CalibrationFileTest, MissingFileIsNotFound) {
  TempDir d;
  const std::string p = d.str() + "/nope.json";
  EXPECT_THAT(LoadCalibration(p), StatusIs(StatusCode::kNotFound, AllOf(HasSubstr(p), HasSubstr("missing"))));
  EXPECT_THAT(LoadCalibration(d.str()), StatusIs(StatusCode::kInvalidArgument, HasSubstr(d.str())));
}

TEST(CalibrationFileTest, SaveRefusesBadValuesAndWritesNothing) {
  TempDir d;
  const std::string p = d.str() + "/calib.json";
  Calibration c = Example();
  c.residual_mm = std::nan("");
  EXPECT_THAT(SaveCalibration(p, c), StatusIs(StatusCode::kInvalidArgument, HasSubstr("finite")));
  c = Example();
  c.T_scanner_camera.matrix()(0, 0) = 2.0;
  EXPECT_THAT(SaveCalibration(p, c), StatusIs(StatusCode::kInvalidArgument, HasSubstr("T_scanner_camera")));
  c = Example();
  c.camera.fx = 0;
  EXPECT_THAT(SaveCalibration(p, c), StatusIs(StatusCode::kInvalidArgument, HasSubstr("camera")));
  EXPECT_FALSE(std::filesystem::exists(p));
  EXPECT_FALSE(std::filesystem::exists(p + ".tmp"));
}

TEST(CalibrationFileTest, CheckAcceptedBoundary) {
  Calibration c = Example();
  c.residual_mm = 2.0;
  GPOS_EXPECT_OK(CheckAccepted(c));
  c.residual_mm = 0.0;
  GPOS_EXPECT_OK(CheckAccepted(c));
  c.residual_mm = 2.01;
  c.residual_px = 0.7;
  EXPECT_THAT(CheckAccepted(c), StatusIs(StatusCode::kFailedPrecondition,
                                         AllOf(HasSubstr("2.01 mm"), HasSubstr("0.7 px"), HasSubstr("exceeds 2 mm"))));
  c.residual_mm = std::nan("");
  EXPECT_THAT(CheckAccepted(c), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("not finite")));
  c.residual_mm = 1.0;
  EXPECT_THAT(CheckAccepted(c, 0.5), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("exceeds 0.5 mm")));
}

}  // namespace
}  // namespace gpos::calib
