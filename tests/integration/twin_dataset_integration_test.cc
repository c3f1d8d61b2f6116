// The twin's writers against the readers that training will use: a tiny data set of each task is
// generated, read back with gpos::data, and checked against the writer's own truth.
#include <filesystem>
#include <fstream>

#include "gpos/data/twin.h"
#include "gpos/io/frame_source.h"
#include "gpos/io/recording.h"
#include "gpos/sim/dataset.h"
#include "gpos/sim/scenario.h"
#include "gpos/sim/sim_source.h"
#include "gpos/testing/status_matchers.h"

namespace gpos {
namespace {
namespace fs = std::filesystem;
using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

std::string ReadAll(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

TEST(TwinDatasetTest, DetectSetReadsBackWithOwnersAndAngles) {
  TempDir dir;
  sim::DatasetOptions o;
  o.task = sim::DatasetTask::kDetect;
  o.count = 3;
  o.seed = 21;
  o.out = dir.str() + "/detect";
  o.quiet = true;
  GPOS_ASSERT_OK_AND_ASSIGN(sim::DatasetStats stats, sim::WriteDataset(o));
  EXPECT_EQ(stats.items, 3);
  EXPECT_FALSE(fs::exists(o.out + ".partial"));
  GPOS_ASSERT_OK_AND_ASSIGN(auto images, data::LoadTwinDetect(o.out));
  ASSERT_EQ(images.size(), 3u);
  int hands = 0;
  for (const auto& img : images) {
    EXPECT_TRUE(fs::exists(img.image_path)) << img.image_path;
    for (const auto& obj : img.objects) {
      if (obj.category != data::kHand) continue;
      ++hands;
      ASSERT_GE(obj.body_index, 0);
      const auto& body = img.objects[obj.body_index];
      EXPECT_EQ(body.category, data::kBody);
      EXPECT_NEAR((obj.box.center() + obj.assoc_px - body.box.center()).norm(), 0.0, 1e-6);
      ASSERT_TRUE(obj.angle_deg.has_value());
      ASSERT_TRUE(obj.keypoints.has_value());
    }
  }
  EXPECT_EQ(hands, stats.hands);
}

TEST(TwinDatasetTest, SameBytesForAnyThreadCount) {
  TempDir dir;
  sim::DatasetOptions o;
  o.task = sim::DatasetTask::kBenchmark;
  o.count = 4;
  o.seed = 5;
  o.quiet = true;
  o.threads = 1;
  o.out = dir.str() + "/a";
  GPOS_ASSERT_OK(sim::WriteDataset(o).status());
  o.threads = 2;
  o.out = dir.str() + "/b";
  GPOS_ASSERT_OK(sim::WriteDataset(o).status());
  EXPECT_EQ(ReadAll(dir.path() / "a/labels.jsonl"), ReadAll(dir.path() / "b/labels.jsonl"));
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    EXPECT_EQ(ReadAll(dir.path() / "a/color" / name), ReadAll(dir.path() / "b/color" / name)) << name;
    EXPECT_EQ(ReadAll(dir.path() / "a/depth" / name), ReadAll(dir.path() / "b/depth" / name)) << name;
  }
  GPOS_ASSERT_OK_AND_ASSIGN(auto bench, data::ReadTwinBenchmark(dir.str() + "/a"));
  ASSERT_EQ(bench.frames.size(), 4u);
  for (const auto& f : bench.frames) EXPECT_EQ(f.okay, f.center_px.has_value());
}

TEST(TwinDatasetTest, HandCropsAreUprightWithKeypointsInTheCrop) {
  TempDir dir;
  sim::DatasetOptions o;
  o.task = sim::DatasetTask::kHands;
  o.count = 24;
  o.seed = 8;
  o.quiet = true;
  o.out = dir.str() + "/hands";
  GPOS_ASSERT_OK_AND_ASSIGN(sim::DatasetStats stats, sim::WriteDataset(o));
  EXPECT_EQ(stats.items, 24);
  EXPECT_LE(stats.ok_items, static_cast<int>(0.11 * 24) + 1);
  GPOS_ASSERT_OK_AND_ASSIGN(auto crops, data::LoadTwinHands(o.out));
  ASSERT_EQ(crops.size(), 24u);
  for (const auto& c : crops) {
    const auto& s = c;
    // Upright: the wrist -> middle MCP direction points up the crop.
    EXPECT_NEAR(HandAngleDeg(s.keypoints_px[kWrist], s.keypoints_px[kMiddleMcp]), 0.0, 1e-6);
    ASSERT_TRUE(s.keypoints_cam_m.has_value());
  }
}

TEST(TwinDatasetTest, ScenarioRecordingAndLiveSourceAgree) {
  TempDir dir;
  GPOS_ASSERT_OK_AND_ASSIGN(sim::ScenarioPlayer player, sim::ScenarioPlayer::Create("ok_short", 4, {}));
  io::RecordingInfo info;
  info.camera = player.base_spec().room.camera;
  info.T_scanner_from_camera = player.base_spec().room.T_scanner_from_camera;
  info.source = "sim:ok_short?seed=4";
  info.has_truth = true;
  GPOS_ASSERT_OK_AND_ASSIGN(auto writer, io::RecordingWriter::Create(dir.str() + "/rec", info, false));
  const int n = 6;
  for (int i = 0; i < n; ++i) {
    sim::SimFrame f = player.Render(i * 10, player.initial_table());
    Json truth = f.truth.ToJson();
    GPOS_ASSERT_OK(writer->Append(f.frame, &truth));
  }
  GPOS_ASSERT_OK(writer->Finish());
  sim::RegisterSimFrameSource();
  GPOS_ASSERT_OK_AND_ASSIGN(auto live, io::OpenFrameSource("sim:ok_short?seed=4"));
  GPOS_ASSERT_OK_AND_ASSIGN(auto rec, io::RecordingReader::Open(dir.str() + "/rec"));
  GPOS_ASSERT_OK_AND_ASSIGN(auto first, live->Next());
  ASSERT_TRUE(first.has_value());
  GPOS_ASSERT_OK_AND_ASSIGN(Frame r0, rec->Read(0));
  EXPECT_EQ(cv::norm(first->color, r0.color, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(first->depth, r0.depth, cv::NORM_INF), 0.0);
  EXPECT_EQ(live->frame_count(), player.frame_count());
  EXPECT_THAT(io::OpenFrameSource("sim:no_such_scenario").status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("no_such_scenario")));
  EXPECT_THAT(io::OpenFrameSource("sim:ok_hold?seed=x").status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("seed")));
  // hold= lengthens a technician's OK hold; scenarios without one refuse it by name.
  sim::ScenarioOptions longer;
  longer.hold_s = 6.0;
  EXPECT_THAT(sim::ScenarioPlayer::Create("photo_ok", 5, {}, longer).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr("photo_ok"), HasSubstr("hold=6"))));
  EXPECT_THAT(sim::ScenarioPlayer::Create("coil_adjust", 1, {}, longer).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("coil_adjust")));
}

TEST(TwinDatasetTest, UnplayableSeedIsSkippedForTheNextOne) {
  // photo_ok seed 100006 samples an OK hand the camera does not see: there is no photo to take.
  EXPECT_THAT(sim::ScenarioPlayer::Create("photo_ok", 100006, {}).status(),
              StatusIs(StatusCode::kFailedPrecondition, HasSubstr("not in view")));
  std::vector<sim::SkippedSeed> skipped;
  GPOS_ASSERT_OK_AND_ASSIGN(sim::ScenarioPlayer p,
                            sim::CreateFirstPlayable("photo_ok", 100006, {}, {}, 5, 1000000, &skipped));
  ASSERT_FALSE(skipped.empty());
  EXPECT_EQ(skipped[0].seed, 100006u);
  EXPECT_THAT(skipped[0].reason, HasSubstr("not in view"));
  EXPECT_EQ(p.seed(), 100006u + skipped.size() * 1000000u);
  EXPECT_EQ(p.info().name, "photo_ok");
  // One try only: the scene's reason comes back, naming the scenario and the seed.
  skipped.clear();
  EXPECT_THAT(sim::CreateFirstPlayable("photo_ok", 100006, {}, {}, 1, 1000000, &skipped).status(),
              StatusIs(StatusCode::kFailedPrecondition, AllOf(HasSubstr("photo_ok"), HasSubstr("100006"))));
  EXPECT_EQ(skipped.size(), 1u);
  // Other errors are not retried.
  skipped.clear();
  EXPECT_THAT(sim::CreateFirstPlayable("no_such_scenario", 1, {}, {}, 5, 1000000, &skipped).status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("no_such_scenario")));
  EXPECT_TRUE(skipped.empty());
  // A playable seed plays at once.
  GPOS_ASSERT_OK_AND_ASSIGN(sim::ScenarioPlayer q, sim::CreateFirstPlayable("ok_hold", 3, {}, {}, 5, 1000000, &skipped));
  EXPECT_EQ(q.seed(), 3u);
  EXPECT_TRUE(skipped.empty());
}

}  // namespace
}  // namespace gpos
