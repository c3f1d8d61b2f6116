// The ChArUco calibration maths without the twin: the board's frames and drawing convention, the
// robust solve on projected corners with noise and injected outliers, the refusals (too few views,
// degenerate table states, too few corners), the check, and the board file parser.
#include "gpos/calib/charuco_calibration.h"

#include <opencv2/imgproc.hpp>
#include <random>

#include "gpos/testing/status_matchers.h"

namespace gpos::calib {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::AllOf;
using ::testing::HasSubstr;

// A ceiling camera like the twin's: 2.4 m above the floor, looking down, table along image x.
Isometry3d CeilingCamera() {
  Eigen::Matrix3d base;
  base.col(0) = Vec3d(0, 0, 1);
  base.col(1) = Vec3d(-1, 0, 0);
  base.col(2) = Vec3d(0, -1, 0);
  Eigen::Matrix3d tilt = (Eigen::AngleAxisd(0.05, Vec3d::UnitY()) * Eigen::AngleAxisd(-0.15, Vec3d::UnitX()) *
                          Eigen::AngleAxisd(0.03, Vec3d::UnitZ())).toRotationMatrix();
  return MakeIsometry(tilt * base, Vec3d(0.04, 1.35, -1.75));
}

PinholeCamera Camera() {
  PinholeCamera c = PinholeCamera::FromFov(1280, 960, 80.0);
  c.distortion.k1 = -0.05;
  c.distortion.k2 = 0.01;
  return c;
}

// Projected corners of the board for each table state, with Gaussian pixel noise.
std::vector<BoardView> Synthetic(const BoardSpec& b, const PinholeCamera& cam, const Isometry3d& T_sc,
                                 const std::vector<TableState>& tables, double noise_px, uint64_t seed) {
  std::mt19937_64 gen(seed);
  std::normal_distribution<double> n(0.0, noise_px);
  std::vector<BoardView> views;
  for (size_t i = 0; i < tables.size(); ++i) {
    BoardView v;
    v.table = tables[i];
    v.source = "synthetic view " + std::to_string(i);
    for (int id = 0; id < b.corner_count(); ++id) {
      auto px = cam.Project(T_sc.inverse() * (T_scanner_board(b, v.table) * b.Corner(id)));
      if (!px || !cam.Contains(*px)) continue;
      v.ids.push_back(id);
      v.pixels.push_back(*px + Vec2d(n(gen), n(gen)));
    }
    views.push_back(v);
  }
  return views;
}

std::vector<TableState> Tables() {
  return {{-900, -170}, {-600, -400}, {-300, -120}, {-1000, -550}, {-450, -250}, {-750, -600}, {-200, -350}, {-850, -300}};
}

TEST(BoardTest, FramesFollowTheJig) {
  BoardSpec b;
  GPOS_ASSERT_OK(b.Validate());
  EXPECT_EQ(b.corner_count(), 15);
  // Corner 0 is one square in from the origin along x and y; x runs away from the bore, y across.
  const Vec3d c0 = T_scanner_board(b, TableState{-900, -170}) * b.Corner(0) * 1000.0;
  EXPECT_NEAR(c0.x(), -0.5 * b.height_mm() + b.square_mm, 1e-9);
  EXPECT_NEAR(c0.y(), -170 + b.thickness_mm, 1e-9);
  EXPECT_NEAR(c0.z(), -900 - b.jig_head_gap_mm - b.square_mm, 1e-9);
  const Vec3d c1 = T_scanner_board(b, TableState{-900, -170}) * b.Corner(1) * 1000.0;
  EXPECT_NEAR((c1 - c0).z(), -b.square_mm, 1e-9);  // next corner: further from the bore
  // The printed face looks up: the board's z axis (into the board) points down.
  EXPECT_NEAR((b.T_table_board().linear().col(2) - Vec3d(0, -1, 0)).norm(), 0, 1e-12);
  // The table moves the board rigidly.
  const Vec3d moved = T_scanner_board(b, TableState{-400, -300}) * b.Corner(0) * 1000.0;
  EXPECT_NEAR((moved - c0 - Vec3d(0, -130, 500)).norm(), 0, 1e-9);
}

TEST(BoardTest, DrawingMatchesTheBoardFrame) {
  BoardSpec b;
  const double ppm = 1.0;
  GPOS_ASSERT_OK_AND_ASSIGN(cv::Mat img, DrawBoard(b, ppm));
  EXPECT_EQ(img.cols, 660);
  EXPECT_EQ(img.rows, 440);
  // Square (0, 0) is black and covers columns [0, 110): the board origin is the top-left corner.
  EXPECT_EQ(img.at<uint8_t>(5, 5), 0);
  EXPECT_EQ(img.at<uint8_t>(5, 109), 0);
  EXPECT_EQ(img.at<uint8_t>(5, 110), 255);
  // Detected corners (pixel-centre convention) sit at Corner(id) * ppm - 0.5.
  cv::Mat pad, blurred;
  cv::copyMakeBorder(img, pad, 40, 40, 40, 40, cv::BORDER_CONSTANT, 255);
  cv::GaussianBlur(pad, blurred, cv::Size(0, 0), 1.5);
  PinholeCamera cam = PinholeCamera::FromFov(pad.cols, pad.rows, 60.0);
  GPOS_ASSERT_OK_AND_ASSIGN(BoardView v, DetectBoard(b, blurred, cam));
  EXPECT_EQ(v.ids.size(), 15u);
  EXPECT_EQ(v.markers, 12);
  for (size_t k = 0; k < v.ids.size(); ++k) {
    const Vec3d c = b.Corner(v.ids[k]) * 1000.0 * ppm;
    EXPECT_NEAR(v.pixels[k].x(), c.x() + 40 - 0.5, 0.05) << v.ids[k];
    EXPECT_NEAR(v.pixels[k].y(), c.y() + 40 - 0.5, 0.05) << v.ids[k];
  }
  // No board: zero corners, not an error.
  GPOS_ASSERT_OK_AND_ASSIGN(BoardView none, DetectBoard(b, cv::Mat(480, 640, CV_8UC3, cv::Scalar(90, 90, 90)), cam));
  EXPECT_TRUE(none.ids.empty());
  EXPECT_THAT(DetectBoard(b, cv::Mat(10, 10, CV_16UC1), cam).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("CV_8UC3")));
}

TEST(SolveTest, RecoversTheTransformFromNoisyCornersAndRejectsOutliers) {
  BoardSpec b;
  const PinholeCamera cam = Camera();
  const Isometry3d truth = CeilingCamera();
  std::vector<BoardView> views = Synthetic(b, cam, truth, Tables(), 0.1, 3);
  // Inject outliers: every 7th corner is 8..20 px off (a mis-detection).
  std::mt19937_64 gen(11);
  std::uniform_real_distribution<double> off(8.0, 20.0);
  std::vector<std::vector<bool>> outlier(views.size());
  int n_out = 0, n = 0;
  for (size_t i = 0; i < views.size(); ++i)
    for (size_t k = 0; k < views[i].pixels.size(); ++k, ++n) {
      const bool o = n % 7 == 3;
      outlier[i].push_back(o);
      if (o) {
        views[i].pixels[k] += Vec2d(off(gen), -off(gen));
        ++n_out;
      }
    }
  ASSERT_GT(n_out, 10);
  GPOS_ASSERT_OK_AND_ASSIGN(SolveResult r, SolveTScannerCamera(b, cam, views));
  EXPECT_LT(TranslationDistance(r.T_scanner_camera, truth) * 1000.0, 1.0);
  EXPECT_LT(RotationDistanceDeg(r.T_scanner_camera, truth), 0.1);
  EXPECT_EQ(r.views_used, 8);
  EXPECT_EQ(r.inliers, r.corners_total - n_out);
  ASSERT_EQ(r.inlier.size(), views.size());
  for (size_t i = 0; i < views.size(); ++i)
    for (size_t k = 0; k < views[i].pixels.size(); ++k) EXPECT_EQ(r.inlier[i][k], !outlier[i][k]) << i << "/" << k;
  EXPECT_NEAR(r.residual_px, 0.1 * std::sqrt(2.0), 0.05);  // RMS of 2D noise of 0.1 px per axis
  EXPECT_LT(r.residual_mm, 1.0);
  EXPECT_GT(r.residual_mm, 0.0);
  // The calibration record.
  Calibration cal = MakeCalibration(b, cam, views, r);
  EXPECT_EQ(cal.views, 8);
  EXPECT_EQ(cal.corners, r.inliers);
  EXPECT_EQ(cal.extra["views_used"].size(), 8u);
  EXPECT_EQ(cal.extra["board_spec"]["square_mm"], b.square_mm);
  GPOS_EXPECT_OK(CheckAccepted(cal));
}

TEST(SolveTest, ExactCornersGiveTheExactTransform) {
  BoardSpec b;
  const PinholeCamera cam = Camera();
  const Isometry3d truth = CeilingCamera();
  GPOS_ASSERT_OK_AND_ASSIGN(SolveResult r, SolveTScannerCamera(b, cam, Synthetic(b, cam, truth, Tables(), 0.0, 1)));
  EXPECT_LT(TranslationDistance(r.T_scanner_camera, truth) * 1000.0, 1e-3);
  EXPECT_LT(RotationDistanceDeg(r.T_scanner_camera, truth), 1e-4);
  EXPECT_LT(r.residual_px, 1e-3);
  EXPECT_LT(r.residual_mm, 1e-3);
}

TEST(SolveTest, RefusesDegenerateOrInsufficientInput) {
  BoardSpec b;
  const PinholeCamera cam = Camera();
  const Isometry3d truth = CeilingCamera();
  std::vector<TableState> t = Tables();
  // Two views.
  EXPECT_THAT(SolveTScannerCamera(b, cam, Synthetic(b, cam, truth, {t[0], t[1]}, 0.1, 1)),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("at least 3 views")));
  // Five views, all at the same table position and height.
  EXPECT_THAT(SolveTScannerCamera(b, cam, Synthetic(b, cam, truth, {t[2], t[2], t[2], t[2], t[2]}, 0.1, 1)),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("degenerate"), HasSubstr("-300 mm"))));
  // Views with too few corners are skipped, and then there are too few views.
  std::vector<BoardView> sparse = Synthetic(b, cam, truth, {t[0], t[1], t[2], t[3]}, 0.1, 1);
  for (size_t i = 1; i < sparse.size(); ++i) {
    sparse[i].ids.resize(3);
    sparse[i].pixels.resize(3);
  }
  EXPECT_THAT(SolveTScannerCamera(b, cam, sparse),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("got 1"), HasSubstr("synthetic view 2: 3 corners"))));
  // Too few corners in total.
  SolveOptions o;
  o.min_corners = 100;
  EXPECT_THAT(SolveTScannerCamera(b, cam, Synthetic(b, cam, truth, {t[0], t[1], t[2]}, 0.1, 1), o),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("at least 100 corners, got 45")));
  // No views at all; a corner id that is not on the board; a non-finite table state.
  EXPECT_THAT(SolveTScannerCamera(b, cam, {}), StatusIs(StatusCode::kInvalidArgument, HasSubstr("got 0")));
  std::vector<BoardView> bad = Synthetic(b, cam, truth, {t[0], t[1], t[2]}, 0.1, 1);
  bad[1].ids[0] = 99;
  EXPECT_THAT(SolveTScannerCamera(b, cam, bad), StatusIs(StatusCode::kInvalidArgument, HasSubstr("corner id 99")));
  bad = Synthetic(b, cam, truth, {t[0], t[1], t[2]}, 0.1, 1);
  bad[2].table.height_mm = std::nan("");
  EXPECT_THAT(SolveTScannerCamera(b, cam, bad), StatusIs(StatusCode::kInvalidArgument, HasSubstr("not finite")));
  // The wrong jig in the spec: the corners do not agree with any single camera pose... they do
  // (a jig offset is a rigid shift of every view), so the solve succeeds but is off by the offset.
  BoardSpec shifted = b;
  shifted.jig_head_gap_mm += 10;
  GPOS_ASSERT_OK_AND_ASSIGN(SolveResult r, SolveTScannerCamera(shifted, cam, Synthetic(b, cam, truth, t, 0.0, 1)));
  EXPECT_NEAR(TranslationDistance(r.T_scanner_camera, truth) * 1000.0, 10.0, 0.01);
}

TEST(CheckTest, PassesUnmovedAndMeasuresAMovedCamera) {
  BoardSpec b;
  const PinholeCamera cam = Camera();
  const Isometry3d truth = CeilingCamera();
  Calibration cal;
  cal.camera = cam;
  cal.T_scanner_camera = truth;
  const TableState t{-650, -330};
  std::vector<BoardView> same = Synthetic(b, cam, truth, {t}, 0.05, 5);
  GPOS_ASSERT_OK_AND_ASSIGN(CheckResult ok, CheckView(cal, b, same[0]));
  EXPECT_TRUE(ok.passed);
  EXPECT_LT(ok.max_displacement_mm, 0.5);
  EXPECT_EQ(ok.corners, 15);
  // The camera moved by 3 mm along scanner x: the board appears 3 mm the other way.
  Isometry3d moved = truth;
  moved.translation() += Vec3d(0.003, 0, 0);
  std::vector<BoardView> v = Synthetic(b, cam, moved, {t}, 0.0, 5);
  GPOS_ASSERT_OK_AND_ASSIGN(CheckResult bad, CheckView(cal, b, v[0]));
  EXPECT_FALSE(bad.passed);
  EXPECT_NEAR(bad.max_displacement_mm, 3.0, 0.01);
  EXPECT_NEAR(bad.mean_shift_mm.x(), -3.0, 0.01);
  // 1.5 mm passes, 2.5 mm fails.
  moved.translation() = truth.translation() + Vec3d(0, 0.0015, 0);
  GPOS_ASSERT_OK_AND_ASSIGN(CheckResult small, CheckView(cal, b, Synthetic(b, cam, moved, {t}, 0.0, 5)[0]));
  EXPECT_TRUE(small.passed);
  moved.translation() = truth.translation() + Vec3d(0, 0, 0.0025);
  GPOS_ASSERT_OK_AND_ASSIGN(CheckResult big, CheckView(cal, b, Synthetic(b, cam, moved, {t}, 0.0, 5)[0]));
  EXPECT_FALSE(big.passed);
  // Too few corners.
  BoardView few = same[0];
  few.ids.resize(5);
  few.pixels.resize(5);
  EXPECT_THAT(CheckView(cal, b, few), StatusIs(StatusCode::kInvalidArgument, HasSubstr("5 board corners, need 8")));
}

TEST(BoardFileTest, ParsesAndRefusesBadBoards) {
  GPOS_ASSERT_OK_AND_ASSIGN(BoardSpec d, BoardFromJson(Json::object(), "board.json"));
  EXPECT_EQ(d.Describe(), BoardSpec().Describe());
  GPOS_ASSERT_OK_AND_ASSIGN(BoardSpec b, BoardFromJson(BoardToJson(BoardSpec()), "board.json"));
  EXPECT_EQ(b.Describe(), BoardSpec().Describe());
  GPOS_ASSERT_OK_AND_ASSIGN(b, BoardFromJson(Json{{"squares_x", 8}, {"square_mm", 60.0}, {"marker_mm", 45}}, "b.json"));
  EXPECT_EQ(b.squares_x, 8);
  EXPECT_EQ(b.marker_mm, 45);
  EXPECT_THAT(BoardFromJson(Json{{"square", 60}}, "b.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("b.json: unknown key \"square\"")));
  EXPECT_THAT(BoardFromJson(Json{{"squares_x", 6.5}}, "b.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("must be an integer")));
  EXPECT_THAT(BoardFromJson(Json{{"marker_mm", 200.0}}, "b.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("marker_mm < square_mm")));
  EXPECT_THAT(BoardFromJson(Json{{"dictionary", "DICT_9X9"}}, "b.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("unknown dictionary")));
  EXPECT_THAT(BoardFromJson(Json{{"squares_x", 20}, {"squares_y", 20}}, "b.json"),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("DICT_4X4_50 has 50 markers, the board needs 200")));
  EXPECT_THAT(BoardFromJson(Json::array(), "b.json"), StatusIs(StatusCode::kInvalidArgument, HasSubstr("JSON object")));
  EXPECT_THAT(LoadBoardFile("/nonexistent/board.json"), StatusIs(StatusCode::kNotFound, HasSubstr("/nonexistent/board.json")));
}

}  // namespace
}  // namespace gpos::calib
