// FindModelSet: the manifest's files and the pose model's OK operating point.
#include "gpos/pipeline/model_set.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "gpos/testing/status_matchers.h"

namespace gpos::pipeline {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;
namespace fs = std::filesystem;

// A models folder with empty model files and a manifest whose pose entry gets `pose_extra`.
std::string Folder(const std::string& name, const std::string& pose_extra) {
  const fs::path dir = fs::path(::testing::TempDir()) / name;
  fs::create_directories(dir);
  const std::string sha(64, 'a');
  std::string models;
  for (const char* m : {"detector", "landmarks", "pose"}) {
    std::ofstream(dir / (std::string(m) + ".onnx")) << "x";
    if (!models.empty()) models += ",";
    models += std::string("{\"name\": \"") + m + "\", \"files\": {\"onnx\": {\"path\": \"" + m +
              ".onnx\", \"sha256\": \"" + sha + "\"}}" + (std::string(m) == "pose" ? pose_extra : "") + "}";
  }
  std::ofstream(dir / "manifest.json") << "{\"models\": [" << models << "]}";
  return dir.string();
}

TEST(ModelSetTest, ThePoseModelsOperatingPointComesFromTheManifest) {
  auto set = FindModelSet(Folder("with_t", ", \"ok_threshold\": 0.75"), "opencv");
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  EXPECT_DOUBLE_EQ(set->ok_threshold, 0.75);
  EXPECT_DOUBLE_EQ(set->ToJson()["ok_threshold"].get<double>(), 0.75);
  EXPECT_THAT(set->pose.path, HasSubstr("pose.onnx"));
  EXPECT_EQ(set->pose.sha256, std::string(64, 'a'));
  // None recorded: the paper's 0.5.
  set = FindModelSet(Folder("without_t", ""), "opencv");
  ASSERT_TRUE(set.ok()) << set.status().ToString();
  EXPECT_DOUBLE_EQ(set->ok_threshold, 0.5);
}

TEST(ModelSetTest, AnOperatingPointOutsideZeroOneIsRefusedNamingTheManifest) {
  for (const char* bad : {", \"ok_threshold\": 1.5", ", \"ok_threshold\": 0", ", \"ok_threshold\": \"high\""}) {
    const std::string dir = Folder("bad_t", bad);
    EXPECT_THAT(FindModelSet(dir, "opencv").status(),
                StatusIs(StatusCode::kInvalidArgument, HasSubstr("manifest.json: model \"pose\" ok_threshold")))
        << bad;
  }
}

}  // namespace
}  // namespace gpos::pipeline
