// End-to-end tests of the calibration on the digital twin (docs/calibration.md "Measured"): the
// twin renders the ChArUco board lying in its jig on the table at 8 table positions and heights;
// detection + the robust solve recover the true T_scanner_camera within 1 mm and 0.1 degrees; the
// check (`gpos calibrate --check`) passes on the unmoved camera and fails when the true camera has
// moved by 3 mm. 1280x960 views (at 640x480 the markers are ~11 px and some views lose them: the
// figures for both are in the doc).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>

#include "gpos/calib/charuco_calibration.h"
#include "gpos/sim/calibration_views.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::calib {
namespace {

sim::TablePanel BoardPanel(const BoardSpec& b) {
  const double ppm = 2.0;  // texels per mm
  auto img = DrawBoard(b, ppm);
  EXPECT_TRUE(img.ok()) << img.status().ToString();
  // Pre-filtered to about half the pixel footprint (3 mm): the renderer point-samples textures.
  auto tex = sim::MakePanelTexture(*img, b.width_mm() * 1e-3, b.height_mm() * 1e-3, /*blur_sigma_texels=*/6.0);
  EXPECT_TRUE(tex.ok()) << tex.status().ToString();
  sim::TablePanel p;
  p.image = *tex;
  p.table_from_panel = b.T_table_board();
  p.thickness_m = b.thickness_mm * 1e-3;
  return p;
}

sim::PanelViewsOptions Options(uint64_t seed) {
  sim::PanelViewsOptions o;
  o.seed = seed;
  o.positions = 8;
  o.width_px = 1280;
  o.height_px = 960;
  o.threads = 2;
  return o;
}

std::vector<BoardView> Detect(const BoardSpec& b, const std::vector<sim::SimFrame>& frames, const PinholeCamera& cam) {
  std::vector<BoardView> views;
  for (size_t i = 0; i < frames.size(); ++i) {
    if (const char* d = std::getenv("GPOS_CALIB_DEBUG_DIR"))
      cv::imwrite(std::string(d) + "/view" + std::to_string(i) + ".png", frames[i].frame.color);
    auto v = DetectBoard(b, frames[i].frame.color, cam);
    EXPECT_TRUE(v.ok()) << v.status().ToString();
    if (!v.ok()) continue;
    v->table = *frames[i].frame.table;
    v->source = "twin view " + std::to_string(i);
    views.push_back(*v);
  }
  return views;
}

TEST(CalibrationTwinTest, RecoversTheTrueTransformWithin1mmAnd0p1Degree) {
  BoardSpec b;
  const sim::TablePanel panel = BoardPanel(b);
  for (uint64_t seed : {1u, 2u, 3u}) {
    sim::PanelViews plan;
    GPOS_ASSERT_OK_AND_ASSIGN(auto frames, sim::RenderPanelViews(panel, Options(seed), &plan));
    const PinholeCamera& cam = plan.spec.room.camera;
    const Isometry3d& truth = plan.spec.room.T_scanner_from_camera;
    std::vector<BoardView> views = Detect(b, frames, cam);
    double sq = 0;
    int n = 0;
    for (const BoardView& v : views) {
      EXPECT_EQ(v.ids.size(), static_cast<size_t>(b.corner_count())) << v.source << " seed " << seed;
      for (size_t k = 0; k < v.ids.size(); ++k) {
        auto px = cam.Project(truth.inverse() * (T_scanner_board(b, v.table) * b.Corner(v.ids[k])));
        ASSERT_TRUE(px.has_value());
        sq += (v.pixels[k] - *px).squaredNorm();
        ++n;
      }
    }
    GPOS_ASSERT_OK_AND_ASSIGN(SolveResult r, SolveTScannerCamera(b, cam, views));
    const double dt_mm = TranslationDistance(r.T_scanner_camera, truth) * 1000.0;
    const double dr_deg = RotationDistanceDeg(r.T_scanner_camera, truth);
    std::printf("seed %d: %d views, %d/%d inliers, corner detection error %.3f px RMS; residual %.3f mm %.3f px; "
                "error vs truth %.3f mm %.4f deg\n",
                static_cast<int>(seed), r.views_used, r.inliers, r.corners_total, std::sqrt(sq / std::max(n, 1)),
                r.residual_mm, r.residual_px, dt_mm, dr_deg);
    EXPECT_EQ(r.views_used, 8);
    EXPECT_LT(dt_mm, 1.0) << "seed " << seed;
    EXPECT_LT(dr_deg, 0.1) << "seed " << seed;
    GPOS_EXPECT_OK(CheckAccepted(MakeCalibration(b, cam, views, r)));
  }
}

TEST(CalibrationTwinTest, CheckPassesUnmovedAndFailsWhenTheCameraMoved3mm) {
  BoardSpec b;
  const sim::TablePanel panel = BoardPanel(b);
  sim::PanelViewsOptions o = Options(4);
  sim::PanelViews plan;
  GPOS_ASSERT_OK_AND_ASSIGN(auto frames, sim::RenderPanelViews(panel, o, &plan));
  const PinholeCamera& cam = plan.spec.room.camera;
  std::vector<BoardView> views = Detect(b, frames, cam);
  GPOS_ASSERT_OK_AND_ASSIGN(SolveResult r, SolveTScannerCamera(b, cam, views));
  const Calibration cal = MakeCalibration(b, cam, views, r);

  // A new view, at a table state not used in the solve, with fresh sensor noise.
  sim::PanelViewsOptions check = o;
  check.tables = {TableState{std::round(0.5 * (plan.tables[0].position_mm + plan.tables[1].position_mm)),
                             std::round(0.5 * (plan.tables[0].height_mm + plan.tables[1].height_mm))}};
  check.sensor_key = 5000;
  GPOS_ASSERT_OK_AND_ASSIGN(auto f0, sim::RenderPanelViews(panel, check));
  std::vector<BoardView> v0 = Detect(b, f0, cam);
  ASSERT_EQ(v0.size(), 1u);
  GPOS_ASSERT_OK_AND_ASSIGN(CheckResult ok, CheckView(cal, b, v0[0]));
  std::printf("unmoved: max %.3f mm, mean %.3f mm, %.3f px over %d corners\n", ok.max_displacement_mm,
              ok.mean_displacement_mm, ok.reprojection_px, ok.corners);
  EXPECT_TRUE(ok.passed);
  EXPECT_LT(ok.max_displacement_mm, 1.5);

  // The camera knocked by 3 mm: across the table (scanner x), then along its optical axis.
  const Isometry3d& T = plan.spec.room.T_scanner_from_camera;
  for (const Vec3d& shift : {Vec3d(0.003, 0, 0), Vec3d(T.linear().col(2) * 0.003)}) {
    sim::PanelViewsOptions moved = check;
    moved.camera_motion = Isometry3d::Identity();
    moved.camera_motion.translation() = shift;
    GPOS_ASSERT_OK_AND_ASSIGN(auto f1, sim::RenderPanelViews(panel, moved));
    std::vector<BoardView> v1 = Detect(b, f1, cam);
    ASSERT_EQ(v1.size(), 1u);
    GPOS_ASSERT_OK_AND_ASSIGN(CheckResult bad, CheckView(cal, b, v1[0]));
    std::printf("moved 3 mm along (%.2f, %.2f, %.2f): max %.3f mm, mean %.3f mm, shift (%.2f, %.2f, %.2f) mm, %.3f px\n",
                shift.x() / 0.003, shift.y() / 0.003, shift.z() / 0.003, bad.max_displacement_mm,
                bad.mean_displacement_mm, bad.mean_shift_mm.x(), bad.mean_shift_mm.y(), bad.mean_shift_mm.z(),
                bad.reprojection_px);
    EXPECT_FALSE(bad.passed);
    EXPECT_GT(bad.max_displacement_mm, 2.0);
  }
}

}  // namespace
}  // namespace gpos::calib
