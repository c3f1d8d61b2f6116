// The camera's pose against the room (room_pose.h) on the digital twin: an unmoved camera reads
// well under the 2 mm at the table; a camera knocked by 3 mm reads about 3 mm and fails.
#include "gpos/calib/room_pose.h"

#include <cstdio>

#include "gpos/sim/sim_source.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::calib {
namespace {

std::vector<Vec3d> TablePoints(const Isometry3d& T_scanner_camera) {
  std::vector<Vec3d> pts;
  for (double x : {-0.25, 0.0, 0.25})
    for (double y : {-0.2, 0.1})
      for (double z : {-2.5, -1.75, -1.0, -0.4}) pts.push_back(T_scanner_camera.inverse() * Vec3d(x, y, z));
  return pts;
}

// The monitor over 60 frames (3 estimates) of the idle room: unmoved, every estimate is far below
// gpos run's 2.5 mm; knocked by 10 mm (up, scanner frame), every one reads 9-12 mm and it is a fault.
TEST(RoomPoseTwinTest, MonitorPassesAnUnmovedCameraAndFailsAKnockedOne) {
  for (const char* spec : {"idle?seed=3", "idle?seed=3&camera_shift_mm=0,10,0"}) {
    const bool moved = std::string(spec).find("shift") != std::string::npos;
    GPOS_ASSERT_OK_AND_ASSIGN(auto src, sim::SimFrameSource::Open(spec, 2));
    GPOS_ASSERT_OK_AND_ASSIGN(DepthReference ref, BuildDepthReference(src->RenderRoomDepthViews(3)));
    CameraMotionOptions o;
    o.max_displacement_mm = 2.5;
    GPOS_ASSERT_OK_AND_ASSIGN(CameraMotionMonitor m,
                              CameraMotionMonitor::Create(ref, src->camera(), TablePoints(*src->T_scanner_from_camera()), o));
    for (int i = 0; i < 60; ++i) {
      GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
      const int before = m.estimates();
      const CameraMotionVerdict v = m.OnFrame(f->depth);
      if (i < o.window_frames - 1) {
        EXPECT_FALSE(v.healthy);
        EXPECT_THAT(v.reason, ::testing::HasSubstr("camera position not yet verified"));
      }
      if (m.estimates() == before) continue;
      std::printf("%s frame %d: %.2f mm (%.3f deg, %d cells)\n", spec, i, v.estimate.displacement_mm, v.estimate.rotation_deg,
                  v.estimate.n_inliers);
      ASSERT_TRUE(v.estimate.valid) << v.estimate.reason;
      EXPECT_GT(v.estimate.n_inliers, 1500);
      if (moved) {
        EXPECT_GT(v.estimate.displacement_mm, 9.0);
        EXPECT_LT(v.estimate.displacement_mm, 12.0);
      } else {
        EXPECT_LT(v.estimate.displacement_mm, 1.5);
      }
    }
    EXPECT_EQ(m.estimates(), 3);  // at frames 29, 44 and 59 (0-based)
    EXPECT_EQ(m.last().healthy, !moved) << m.last().reason;
    if (moved) {
      EXPECT_THAT(m.last().reason, ::testing::HasSubstr("camera moved since calibration"));
    }
  }
}

// The twin's knock is refused when malformed (sim_source.h).
TEST(RoomPoseTwinTest, BadCameraShiftsAreRefused) {
  for (const char* bad : {"idle?seed=3&camera_shift_mm=3,0", "idle?seed=3&camera_shift_mm=200,0,0",
                          "idle?seed=3&camera_shift_at=2", "idle?seed=3&camera_shift_mm=1,0,0&camera_shift_at=-1"}) {
    auto src = sim::SimFrameSource::Open(bad, 1);
    EXPECT_FALSE(src.ok()) << bad;
    if (!src.ok()) {
      EXPECT_THAT(src.status().message(), ::testing::HasSubstr("camera_shift")) << bad;
    }
  }
  GPOS_ASSERT_OK_AND_ASSIGN(auto ok, sim::SimFrameSource::Open("idle?seed=3&camera_shift_mm=1,0,-2&camera_shift_at=1.5", 1));
  EXPECT_THAT(ok->description(), ::testing::HasSubstr("camera_shift_mm=1,0,-2&camera_shift_at=1.5"));
}

}  // namespace
}  // namespace gpos::calib
