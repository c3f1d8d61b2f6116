// The twin's printed panel (the calibration board): image-texture sampling, the choice of table
// states, the panel moving with the table, and the refusals.
#include "gpos/sim/calibration_views.h"

#include <set>

#include "gpos/sim/render.h"
#include "gpos/sim/room_build.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::sim {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

// A 4x2 texel image: texel (c, r) has red = c / 3, green = r.
cv::Mat Ramp() {
  cv::Mat m(2, 4, CV_8UC3);
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 4; ++c) m.at<cv::Vec3b>(r, c) = cv::Vec3b(0, static_cast<uint8_t>(255 * r), static_cast<uint8_t>(85 * c));
  return m;
}

TablePanel Panel() {
  cv::Mat img(200, 300, CV_8UC1, cv::Scalar(255));
  img(cv::Rect(0, 0, 150, 100)).setTo(0);
  auto tex = MakePanelTexture(img, 0.6, 0.4);
  EXPECT_TRUE(tex.ok());
  TablePanel p;
  p.image = *tex;
  Eigen::Matrix3d R;
  R.col(0) = Vec3d(0, 0, -1);
  R.col(1) = Vec3d(1, 0, 0);
  R.col(2) = Vec3d(0, -1, 0);
  p.table_from_panel = MakeIsometry(R, Vec3d(-0.2, 0.003, -0.7));
  return p;
}

TEST(PanelTextureTest, SamplesTexelCentresBilinearly) {
  GPOS_ASSERT_OK_AND_ASSIGN(auto tex, MakePanelTexture(Ramp(), 0.4, 0.2, 0.0, 0.0f, 1.0f));
  Material m;
  m.texture = Texture::kImage;
  m.image = tex;
  m.albedo = Vec3f(0.5f, 0.5f, 0.5f);
  // Texel (c, r) covers local x in [-0.2 + 0.1 c, -0.1 + 0.1 c), y in [-0.1 + 0.1 r, 0.1 r).
  auto at = [&](double x, double y, double nz = -1) { return MaterialAlbedo(m, Vec3d::Zero(), Vec3d(x, y, 0), Vec3d(0, 0, nz)); };
  EXPECT_NEAR(at(-0.15, -0.05).x(), 0.0f, 1e-6);              // texel (0, 0) centre
  EXPECT_NEAR(at(0.15, -0.05).x(), 1.0f, 1e-6);               // texel (3, 0): red 255
  EXPECT_NEAR(at(0.15, 0.05).y(), 1.0f, 1e-6);                // row 1: green 255
  const float mid = at(-0.10, -0.05).x();                      // between texels 0 and 1
  EXPECT_NEAR(mid, 0.5f * std::pow(85.0f / 255.0f, 2.2f), 1e-5);
  EXPECT_NEAR(at(-0.5, -0.5).x(), 0.0f, 1e-6);                 // clamped outside
  EXPECT_EQ(at(0, 0, 0.0), m.albedo);                          // a side face: plain albedo
  m.image.reset();
  EXPECT_EQ(at(0, 0), m.albedo);
  EXPECT_THAT(MakePanelTexture(cv::Mat(), 1, 1).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("CV_8UC1")));
  EXPECT_THAT(MakePanelTexture(Ramp(), 0, 1).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("extent")));
}

TEST(PanelViewsTest, ChoosesSpreadTableStatesWithThePanelInView) {
  PanelViewsOptions o;
  o.seed = 3;
  o.positions = 6;
  GPOS_ASSERT_OK_AND_ASSIGN(PanelViews plan, PlanPanelViews(Panel(), o));
  ASSERT_EQ(plan.tables.size(), 6u);
  std::set<double> z, y;
  for (const TableState& t : plan.tables) {
    EXPECT_GE(t.position_mm, o.position_min_mm);
    EXPECT_LE(t.position_mm, o.position_max_mm);
    EXPECT_GE(t.height_mm, o.height_min_mm);
    EXPECT_LE(t.height_mm, o.height_max_mm);
    z.insert(t.position_mm);
    y.insert(t.height_mm);
  }
  EXPECT_GE(z.size(), 2u);
  EXPECT_GE(y.size(), 2u);
  EXPECT_TRUE(plan.spec.room.empty_table);
  EXPECT_TRUE(plan.spec.technicians.empty());
  // Same seed, same plan; a camera motion changes the camera, not the states.
  PanelViewsOptions moved = o;
  moved.camera_motion.translation() = Vec3d(0.003, 0, 0);
  GPOS_ASSERT_OK_AND_ASSIGN(PanelViews again, PlanPanelViews(Panel(), moved));
  for (size_t i = 0; i < plan.tables.size(); ++i) EXPECT_EQ(again.tables[i].position_mm, plan.tables[i].position_mm);
  EXPECT_NEAR((again.spec.room.T_scanner_from_camera.translation() - plan.spec.room.T_scanner_from_camera.translation() -
               Vec3d(0.003, 0, 0)).norm(), 0, 1e-12);
  o.positions = 0;
  EXPECT_THAT(PlanPanelViews(Panel(), o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--positions")));
  o.positions = 6;
  o.position_max_mm = -990;
  o.position_min_mm = -1000;
  o.height_min_mm = o.height_max_mm = -100;
  EXPECT_THAT(PlanPanelViews(Panel(), o).status(), StatusIs(StatusCode::kFailedPrecondition, HasSubstr("in view")));
}

TEST(PanelViewsTest, ThePanelIsRenderedAndMovesWithTheTable) {
  PanelViewsOptions o;
  o.seed = 3;
  o.width_px = 320;
  o.height_px = 240;
  GPOS_ASSERT_OK_AND_ASSIGN(PanelViews plan, PlanPanelViews(Panel(), o));
  auto centroid = [&](const TableState& t) {
    SceneSpec s = plan.spec;
    s.room.table = t;
    Rng rng(1);
    SimFrame f = RenderSimFrame(s, 0, Timestamp{}, rng, 1);
    double u = 0, v = 0;
    int n = 0;
    for (int y = 0; y < f.instance.rows; ++y)
      for (int x = 0; x < f.instance.cols; ++x)
        if (f.instance.at<uint16_t>(y, x) == kInstancePanel) {
          u += x;
          v += y;
          ++n;
        }
    EXPECT_GT(n, 500);
    EXPECT_TRUE(f.frame.table.has_value());
    return Vec2d(u / n, v / n);
  };
  const Vec2d a = centroid(TableState{-800, -300}), b = centroid(TableState{-500, -300});
  // The table moved 300 mm into the bore: the panel moves along the image x axis (toward the bore).
  EXPECT_GT(b.x() - a.x(), 20.0);
  EXPECT_LT(std::abs(b.y() - a.y()), 0.5 * (b.x() - a.x()));
}

// The live twin (gpos calibrate --table sim): the board where the table was put, frame for frame
// the same as the planned views of the same table states.
TEST(PanelFrameSourceTest, RendersTheBoardWhereverTheTableIs) {
  PanelViewsOptions o;
  o.seed = 3;
  o.width_px = 320;
  o.height_px = 240;
  o.positions = 2;
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<SimFrame> views, RenderPanelViews(Panel(), o));
  GPOS_ASSERT_OK_AND_ASSIGN(PanelViews plan, PlanPanelViews(Panel(), o));
  ManualClock clock(Timestamp{2500000});
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, PanelFrameSource::Create(Panel(), o, &clock));
  EXPECT_EQ(src->table().position_mm, plan.tables[0].position_mm);
  EXPECT_EQ(src->T_scanner_from_camera()->matrix(), plan.spec.room.T_scanner_from_camera.matrix());
  for (int i = 0; i < 2; ++i) {
    src->SetTable(plan.tables[i]);
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    ASSERT_TRUE(f.has_value());
    EXPECT_EQ(f->id, static_cast<FrameId>(i));
    EXPECT_EQ(f->timestamp.us, 2500000);  // the shared clock's time
    EXPECT_EQ(cv::norm(f->color, views[i].frame.color, cv::NORM_INF), 0.0) << "view " << i;
    EXPECT_EQ(cv::norm(f->depth, views[i].frame.depth, cv::NORM_INF), 0.0) << "view " << i;
    ASSERT_TRUE(f->table.has_value());
    EXPECT_EQ(f->table->position_mm, plan.tables[i].position_mm);
    ASSERT_TRUE(src->TruthForLastFrame().has_value());
    EXPECT_TRUE(src->TruthForLastFrame()->contains("T_scanner_panel"));
  }
  EXPECT_NE(plan.tables[0].position_mm, plan.tables[1].position_mm);
}

}  // namespace
}  // namespace gpos::sim
