// Every shipped model (models/manifest.json) loads, has the sha256 its card records, stays under
// 20 MB, and gives the recorded outputs on a fixed input on both backends. The fixed input is
// frame 0 of a twin detect set made here (seed 4242, the same bytes on every machine); the
// recorded outputs are models/<name>.golden.json.
//
// After retraining a model, record its outputs once with
//   GPOS_UPDATE_MODEL_GOLDENS=1 build/tests/shipped_models_test
// and commit the golden file with the model and its card.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/core/checksum.h"
#include "gpos/core/json.h"
#include "gpos/sim/dataset.h"
#include "gpos/stages/detector/hand_detector.h"
#include "gpos/stages/hands/hand_models.h"
#include "gpos/train/hand_eval.h"
#include "gpos/testing/status_matchers.h"

namespace gpos {
namespace {
namespace fs = std::filesystem;

fs::path ModelsDir() {
  const char* src = std::getenv("GPOS_SOURCE_DIR");
  return fs::path(src ? src : ".") / "models";
}

Json Manifest() {
  auto j = ReadJsonFile((ModelsDir() / "manifest.json").string());
  EXPECT_TRUE(j.ok()) << j.status().ToString();
  return j.ok() ? *j : Json();
}

cv::Mat FixedFrame(const std::string& dir) {
  sim::DatasetOptions o;
  o.task = sim::DatasetTask::kDetect;
  o.count = 1;
  o.seed = 4242;
  o.out = dir + "/fixed";
  o.quiet = true;
  auto s = sim::WriteDataset(o);
  EXPECT_TRUE(s.ok()) << s.status().ToString();
  return cv::imread(o.out + "/images/000000.png", cv::IMREAD_COLOR);
}

Json DetectionsJson(const std::vector<detector::Detection>& dets) {
  Json a = Json::array();
  for (const auto& d : dets)
    a.push_back({{"category", d.category}, {"score", d.score},
                 {"box", {d.box.x0, d.box.y0, d.box.x1, d.box.y1}}, {"angle_deg", d.angle_deg},
                 {"body_index", d.body_index}, {"is_patient", d.is_patient}});
  return a;
}

TEST(ShippedModelsTest, ManifestListsTheDetector) {
  Json m = Manifest();
  ASSERT_TRUE(m.contains("models"));
  bool detector = false;
  for (const auto& e : m["models"]) detector |= e.value("task", "") == "detector";
  EXPECT_TRUE(detector);
}

TEST(ShippedModelsTest, FilesMatchTheirChecksumsAndSizeLimit) {
  const Json manifest = Manifest();  // (a temporary's ["models"] would dangle in the loop)
  int files = 0;
  for (const auto& e : manifest["models"]) {
    for (const auto& [kind, f] : e["files"].items()) {
      ++files;
      const fs::path p = ModelsDir() / f["path"].get<std::string>();
      SCOPED_TRACE(p.string());
      ASSERT_TRUE(fs::exists(p));
      EXPECT_LT(fs::file_size(p), 20u * 1024 * 1024);
      GPOS_ASSERT_OK_AND_ASSIGN(std::string sha, Sha256File(p.string()));
      EXPECT_EQ(sha, f["sha256"].get<std::string>());
    }
    EXPECT_TRUE(fs::exists(ModelsDir() / e["card"].get<std::string>()));
  }
  EXPECT_GE(files, 2);
}

TEST(ShippedModelsTest, DetectorGivesTheRecordedOutputsOnBothBackends) {
  ::gpos::testing::TempDir tmp;
  const cv::Mat frame = FixedFrame(tmp.str());
  ASSERT_FALSE(frame.empty());
  const bool update = std::getenv("GPOS_UPDATE_MODEL_GOLDENS") != nullptr;
  const Json manifest = Manifest();
  int checked = 0;
  for (const auto& e : manifest["models"]) {
    if (e.value("task", "") != "detector") continue;
    ++checked;
    const fs::path golden_path = ModelsDir() / e["golden"].get<std::string>();
    Json golden;
    for (const char* kind : {"onnx", "pt"}) {
      SCOPED_TRACE(kind);
      const Json& f = e["files"][kind];
      detector::HandDetectorOptions o;
      o.model_path = (ModelsDir() / f["path"].get<std::string>()).string();
      o.expected_sha256 = f["sha256"].get<std::string>();
      o.score_threshold = 0.3f;
      GPOS_ASSERT_OK_AND_ASSIGN(auto det, detector::HandDetector::Create(o));
      GPOS_ASSERT_OK_AND_ASSIGN(auto dets, det->Process(frame));
      Json got = DetectionsJson(dets);
      if (update) {
        if (std::string(kind) == "pt") {
          golden = Json{{"input", "twin detect seed 4242 frame 0 (640x480)"}, {"score_threshold", 0.3},
                        {"detections", got}};
          GPOS_ASSERT_OK(WriteJsonFile(golden_path.string(), golden));
        }
        continue;
      }
      if (golden.is_null()) {
        auto g = ReadJsonFile(golden_path.string());
        GPOS_ASSERT_OK(g.status());
        golden = *g;
      }
      const Json& want = golden["detections"];
      // A detection scored within 1e-3 of the threshold may fall either side on the other backend.
      std::vector<Json> w, h;
      for (const auto& d : want) if (d["score"].get<double>() > 0.301) w.push_back(d);
      for (const auto& d : got) if (d["score"].get<double>() > 0.301) h.push_back(d);
      ASSERT_EQ(h.size(), w.size());
      ASSERT_GT(w.size(), 0u) << "the fixed frame must show something";
      for (size_t k = 0; k < w.size(); ++k) {
        EXPECT_EQ(h[k]["category"], w[k]["category"]);
        EXPECT_NEAR(h[k]["score"].get<double>(), w[k]["score"].get<double>(), 1e-3);
        for (int c = 0; c < 4; ++c)
          EXPECT_NEAR(h[k]["box"][c].get<double>(), w[k]["box"][c].get<double>(), 0.5);
      }
    }
  }
  EXPECT_EQ(checked, 1);
}

// The hand models (landmarks -> pose + gesture) on crops of a twin hands set made here (seed 4243,
// a seed no model was trained on): the recorded outputs on the first crops, and accuracy floors the
// shipped models clear with margin (their held-out figures are in models/hands.md).
TEST(ShippedModelsTest, HandModelsGiveTheRecordedOutputsAndClearTheirFloors) {
  const Json manifest = Manifest();
  const Json* lm = nullptr;
  const Json* pose = nullptr;
  for (const auto& e : manifest["models"]) {
    if (e.value("task", "") == "landmarks") lm = &e;
    if (e.value("task", "") == "pose") pose = &e;
  }
  ASSERT_TRUE(lm && pose) << "manifest.json must list the landmarks and pose models";
  ::gpos::testing::TempDir tmp;
  sim::DatasetOptions d;
  d.task = sim::DatasetTask::kHands;
  d.count = 240;
  d.seed = 4243;
  d.out = tmp.str() + "/hands";
  d.quiet = true;
  d.ok_fraction = 0.3;
  GPOS_ASSERT_OK(sim::WriteDataset(d).status());

  // Accuracy floors through the whole evaluation path (manifest checksums included).
  train::EvalHandsOptions eo;
  eo.data = d.out;
  eo.models = ModelsDir().string();
  eo.quiet = true;
  GPOS_ASSERT_OK_AND_ASSIGN(Json m, train::EvaluateHands(eo));
  EXPECT_EQ(m["n_crops"].get<int>(), 240);
  EXPECT_GE(m["pck_0_2"].get<double>(), 0.80) << m.dump();
  EXPECT_GE(m["pck_0_1"].get<double>(), 0.60) << m.dump();
  EXPECT_LE(m["pa_mpjpe_mm"].get<double>(), 16.0) << m.dump();
  EXPECT_GE(m["gesture_auc"].get<double>(), 0.95) << m.dump();

  // Recorded outputs of the first crops.
  hands::HandModelsOptions o;
  o.landmarks_path = (ModelsDir() / (*lm)["files"]["onnx"]["path"].get<std::string>()).string();
  o.landmarks_sha256 = (*lm)["files"]["onnx"]["sha256"].get<std::string>();
  o.pose_path = (ModelsDir() / (*pose)["files"]["onnx"]["path"].get<std::string>()).string();
  o.pose_sha256 = (*pose)["files"]["onnx"]["sha256"].get<std::string>();
  GPOS_ASSERT_OK_AND_ASSIGN(auto models, hands::HandModels::Create(o));
  std::vector<hands::HandCropInput> in;
  for (int i = 0; i < 4; ++i) {
    char name[64];
    std::snprintf(name, sizeof(name), "/crops/%06d.png", i);
    cv::Mat c = cv::imread(d.out + name, cv::IMREAD_COLOR);
    ASSERT_FALSE(c.empty());
    cv::Mat r;
    cv::resize(c, r, cv::Size(models->input_size(), models->input_size()), 0, 0, cv::INTER_AREA);
    in.push_back({r, cv::Matx23d(1, 0, 0, 0, 1, 0)});
  }
  GPOS_ASSERT_OK_AND_ASSIGN(auto est, models->Run(in));
  Json got = Json::array();
  for (const auto& e : est) {
    Json kp = Json::array();
    for (const auto& p : e.keypoints_crop_px) kp.push_back({p.x(), p.y()});
    got.push_back({{"keypoints_crop_px", kp}, {"ok_prob", e.ok_prob}, {"middle_tip_mm", {e.pose_aligned_mm[12].x(), e.pose_aligned_mm[12].y(), e.pose_aligned_mm[12].z()}}});
  }
  const fs::path golden_path = ModelsDir() / (*lm)["golden"].get<std::string>();
  if (std::getenv("GPOS_UPDATE_MODEL_GOLDENS")) {
    GPOS_ASSERT_OK(WriteJsonFile(golden_path.string(), Json{{"input", "twin hands seed 4243 crops 0-3, INTER_AREA to the input size"}, {"hands", got}}));
    return;
  }
  GPOS_ASSERT_OK_AND_ASSIGN(Json golden, ReadJsonFile(golden_path.string()));
  ASSERT_EQ(golden["hands"].size(), got.size());
  for (size_t i = 0; i < got.size(); ++i) {
    const Json& w = golden["hands"][i];
    for (int k = 0; k < kNumHandKeypoints; ++k)
      for (int c = 0; c < 2; ++c)
        EXPECT_NEAR(got[i]["keypoints_crop_px"][k][c].get<double>(), w["keypoints_crop_px"][k][c].get<double>(), 0.05);
    EXPECT_NEAR(got[i]["ok_prob"].get<double>(), w["ok_prob"].get<double>(), 1e-3);
    for (int c = 0; c < 3; ++c)
      EXPECT_NEAR(got[i]["middle_tip_mm"][c].get<double>(), w["middle_tip_mm"][c].get<double>(), 0.05);
  }
}

}  // namespace
}  // namespace gpos
