// Hand model training and evaluation: tiny runs on a generated twin hands set learn (the loss
// falls), the stages chain (landmarks -> pose -> gesture), the exported ONNX models run through
// the runtime stage, `gpos eval hands` gives every metric, and bad input gives clear errors.
// Kept to seconds: 64 px crops, narrow networks.
#include "gpos/train/hand_trainer.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <numeric>
#include <opencv2/imgcodecs.hpp>

#include "gpos/core/json.h"
#include "gpos/nn/onnx_export.h"
#include "gpos/nn/pose_net.h"
#include "gpos/sim/dataset.h"
#include "gpos/stages/hands/hand_models.h"
#include "gpos/testing/status_matchers.h"
#include "gpos/train/hand_crops.h"
#include "gpos/train/hand_eval.h"

namespace gpos::train {
namespace {

hands::HandModelsOptions ModelPaths(const std::string& landmarks, const std::string& pose) {
  hands::HandModelsOptions o;
  o.landmarks_path = landmarks;
  o.pose_path = pose;
  return o;
}
namespace fs = std::filesystem;
using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

const std::string& Root() {
  static const std::string* dir = [] {
    auto* d = new std::string((fs::temp_directory_path() / ("gpos_hand_train_test_" + std::to_string(::getpid()))).string());
    sim::DatasetOptions o;
    o.task = sim::DatasetTask::kHands;
    o.count = 48;
    o.seed = 11;
    o.out = *d + "/hands";
    o.quiet = true;
    o.overwrite = true;
    o.ok_fraction = 0.3;
    auto s = sim::WriteDataset(o);
    if (!s.ok()) ADD_FAILURE() << s.status().ToString();
    static std::string to_remove;
    to_remove = *d;
    std::atexit([] {
      std::error_code ec;
      fs::remove_all(to_remove, ec);
    });
    return d;
  }();
  return *dir;
}

TrainHandsOptions Tiny(HandModel m, const std::string& out) {
  TrainHandsOptions o;
  o.model = m;
  o.data = {Root() + "/hands"};
  o.out = out;
  o.epochs = 40;
  o.batch = 8;
  o.lr = 3e-3;
  o.threads = 2;
  o.input_size = 64;
  o.width = 8;
  o.feature_dim = 64;
  o.augment = false;
  o.max_steps = 60;
  o.max_train_items = 16;  // overfit a few crops: the loss must fall
  o.quiet = true;
  return o;
}

double Mean(const std::vector<double>& v, size_t from, size_t to) {
  return std::accumulate(v.begin() + from, v.begin() + to, 0.0) / static_cast<double>(to - from);
}

// The three stages, trained once for the tests below.
struct Trained {
  std::string landmarks, pose, gesture;
  TrainHandsResult lm, po, ge;
};

const Trained& Models() {
  static const Trained* t = [] {
    auto* r = new Trained;
    r->landmarks = Root() + "/lm.pt";
    r->pose = Root() + "/pose1.pt";
    r->gesture = Root() + "/pose.pt";
    auto lm = TrainHands(Tiny(HandModel::kLandmarks, r->landmarks));
    if (!lm.ok()) ADD_FAILURE() << lm.status().ToString();
    else r->lm = *lm;
    TrainHandsOptions p = Tiny(HandModel::kPose, r->pose);
    p.landmarks = r->landmarks;
    auto po = TrainHands(p);
    if (!po.ok()) ADD_FAILURE() << po.status().ToString();
    else r->po = *po;
    TrainHandsOptions g = Tiny(HandModel::kGesture, r->gesture);
    g.landmarks = r->landmarks;
    g.pose = r->pose;
    g.val = Root() + "/hands";
    g.max_val_items = 48;
    auto ge = TrainHands(g);
    if (!ge.ok()) ADD_FAILURE() << ge.status().ToString();
    else r->ge = *ge;
    return r;
  }();
  return *t;
}

TEST(HandTrainerTest, LandmarkLossFalls) {
  const auto& l = Models().lm.step_losses;
  ASSERT_GE(l.size(), 40u);
  EXPECT_LT(Mean(l, l.size() - 10, l.size()), 0.7 * Mean(l, 0, 10));
  EXPECT_TRUE(fs::exists(Models().landmarks));
  EXPECT_TRUE(fs::exists(Models().landmarks + ".log.jsonl"));
}

TEST(HandTrainerTest, PoseLossFallsOnPredictedHeatmaps) {
  const auto& l = Models().po.step_losses;
  ASSERT_GE(l.size(), 40u);
  EXPECT_LT(Mean(l, l.size() - 10, l.size()), 0.8 * Mean(l, 0, 10));
}

TEST(HandTrainerTest, GestureStageTrainsOnlyTheHeadsAndReportsItsMetrics) {
  const Trained& t = Models();
  const auto& l = t.ge.step_losses;
  ASSERT_GE(l.size(), 40u);
  EXPECT_LT(Mean(l, l.size() - 10, l.size()), Mean(l, 0, 10));
  ASSERT_TRUE(t.ge.last_val.is_object());
  for (const char* k : {"gesture_auc", "gesture_tp", "gesture_tn"}) EXPECT_TRUE(t.ge.last_val.contains(k)) << k;
  // The trunk is the stage-1 network's, unchanged; the OK head moved.
  GPOS_ASSERT_OK_AND_ASSIGN(nn::LoadedPoseNet before, nn::LoadPoseCheckpoint(t.pose));
  GPOS_ASSERT_OK_AND_ASSIGN(nn::LoadedPoseNet after, nn::LoadPoseCheckpoint(t.gesture));
  auto tb = before.net->TrunkParameters(), ta = after.net->TrunkParameters();
  ASSERT_EQ(tb.size(), ta.size());
  for (size_t i = 0; i < tb.size(); ++i) EXPECT_TRUE(torch::equal(tb[i], ta[i])) << "trunk tensor " << i;
  auto gb = before.net->GestureParameters(), ga = after.net->GestureParameters();
  bool moved = false;
  for (size_t i = 0; i < gb.size(); ++i) moved |= !torch::equal(gb[i], ga[i]);
  EXPECT_TRUE(moved);
}

TEST(HandTrainerTest, GestureWithTrainTrunkMovesTheTrunkAndWatchesThePose) {
  const Trained& t = Models();
  TrainHandsOptions g = Tiny(HandModel::kGesture, Root() + "/pose_tt.pt");
  g.landmarks = t.landmarks;
  g.pose = t.pose;
  g.train_trunk = true;
  g.val = Root() + "/hands";
  g.max_val_items = 48;
  g.max_steps = 30;
  GPOS_ASSERT_OK_AND_ASSIGN(TrainHandsResult r, TrainHands(g));
  const auto& l = r.step_losses;
  ASSERT_GE(l.size(), 20u);
  EXPECT_LT(Mean(l, l.size() - 5, l.size()), Mean(l, 0, 5));
  // The validation reports the 3D pose as well as the gesture: the trunk is no longer frozen.
  for (const char* k : {"gesture_auc", "mpjpe_mm", "pa_mpjpe_mm"}) EXPECT_TRUE(r.last_val.contains(k)) << k;
  GPOS_ASSERT_OK_AND_ASSIGN(nn::LoadedPoseNet before, nn::LoadPoseCheckpoint(t.pose));
  GPOS_ASSERT_OK_AND_ASSIGN(nn::LoadedPoseNet after, nn::LoadPoseCheckpoint(g.out));
  auto tb = before.net->TrunkParameters(), ta = after.net->TrunkParameters();
  ASSERT_EQ(tb.size(), ta.size());
  bool moved = false;
  for (size_t i = 0; i < tb.size(); ++i) moved |= !torch::equal(tb[i], ta[i]);
  EXPECT_TRUE(moved);
  // Only with the paper's MLP on F_l.
  g.gesture_input = "kp2d";
  EXPECT_THAT(TrainHands(g).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--train-trunk")));
}

TEST(HandTrainerTest, AblationClassifierOnTwoDKeypointsTrains) {
  TrainHandsOptions o = Tiny(HandModel::kGesture, Root() + "/kp2d.pt");
  o.landmarks = Models().landmarks;
  o.gesture_input = "kp2d";
  GPOS_ASSERT_OK_AND_ASSIGN(TrainHandsResult r, TrainHands(o));
  EXPECT_LT(Mean(r.step_losses, r.step_losses.size() - 10, r.step_losses.size()), Mean(r.step_losses, 0, 10));
}

TEST(HandTrainerTest, ExportedModelsRunThroughTheRuntimeStageAndEvalGivesEveryMetric) {
  const Trained& t = Models();
  const std::string dir = Root() + "/models";
  fs::create_directories(dir);
  GPOS_ASSERT_OK(nn::ExportModelFile(t.landmarks, dir + "/landmarks.onnx"));
  GPOS_ASSERT_OK(nn::ExportModelFile(t.gesture, dir + "/pose.onnx"));
  EvalHandsOptions e;
  e.data = Root() + "/hands";
  e.models = dir;
  e.quiet = true;
  e.draw = Root() + "/sheet.png";
  GPOS_ASSERT_OK_AND_ASSIGN(Json j, EvaluateHands(e));
  for (const char* k : {"pck_0_1", "pck_0_2", "epe_px", "mpjpe_mm", "pa_mpjpe_mm", "gesture_auc", "gesture_tp",
                        "gesture_tn", "hagrid18_f1"})
    ASSERT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["n_crops"].get<int>(), 48);
  EXPECT_GE(j["pck_0_2"].get<double>(), 0.0);
  EXPECT_LE(j["pck_0_2"].get<double>(), 1.0);
  EXPECT_GE(j["pck_0_2"].get<double>(), j["pck_0_1"].get<double>());
  EXPECT_GT(j["mpjpe_mm"].get<double>(), 0.0);
  EXPECT_LE(j["pa_mpjpe_mm"].get<double>(), j["mpjpe_mm"].get<double>());
  EXPECT_FALSE(cv::imread(e.draw).empty());
  // The runtime stage refuses a crop of the wrong size, naming it.
  GPOS_ASSERT_OK_AND_ASSIGN(auto m, hands::HandModels::Create(ModelPaths(dir + "/landmarks.onnx", dir + "/pose.onnx")));
  EXPECT_EQ(m->input_size(), 64);
  hands::HandCropInput bad{cv::Mat(32, 32, CV_8UC3, cv::Scalar(0)), cv::Matx23d(1, 0, 0, 0, 1, 0)};
  EXPECT_THAT(m->Run({bad}).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("crop 0 is 32x32")));
  // Swapped models: the landmark file is not a pose model.
  EXPECT_THAT(hands::HandModels::Create(ModelPaths(dir + "/landmarks.onnx", dir + "/landmarks.onnx")).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("landmarks.onnx")));
  // A wrong checksum is refused before anything runs.
  hands::HandModelsOptions o = ModelPaths(dir + "/landmarks.onnx", dir + "/pose.onnx");
  o.pose_sha256 = std::string(64, '0');
  EXPECT_THAT(hands::HandModels::Create(o).status(), StatusIs(StatusCode::kDataLoss, HasSubstr("sha256")));
}

TEST(HandTrainerTest, TheLibTorchAndOpenCvBackendsGiveTheSameEstimates) {
  const Trained& t = Models();
  const std::string dir = Root() + "/models_eq";
  fs::create_directories(dir);
  GPOS_ASSERT_OK(nn::ExportModelFile(t.landmarks, dir + "/landmarks.onnx"));
  GPOS_ASSERT_OK(nn::ExportModelFile(t.gesture, dir + "/pose.onnx"));
  GPOS_ASSERT_OK_AND_ASSIGN(auto cv_models, hands::HandModels::Create(ModelPaths(dir + "/landmarks.onnx", dir + "/pose.onnx")));
  GPOS_ASSERT_OK_AND_ASSIGN(auto torch_models, hands::HandModels::Create(ModelPaths(t.landmarks, t.gesture)));
  EXPECT_EQ(cv_models->backend(), "opencv");
  EXPECT_EQ(torch_models->backend(), "torch");
  GPOS_ASSERT_OK_AND_ASSIGN(auto samples, LoadHandSamples(Root() + "/hands"));
  samples.resize(6);
  GPOS_ASSERT_OK_AND_ASSIGN(auto items, PrepareHandItems(samples, 64, 1, "eq", true));
  std::vector<hands::HandCropInput> in;
  for (const auto& it : items) in.push_back({it.image, it.frame_to_crop});
  GPOS_ASSERT_OK_AND_ASSIGN(auto a, cv_models->Run(in));
  GPOS_ASSERT_OK_AND_ASSIGN(auto b, torch_models->Run(in));
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    for (int k = 0; k < kNumHandKeypoints; ++k) {
      EXPECT_NEAR((a[i].keypoints_frame_px[k] - b[i].keypoints_frame_px[k]).norm(), 0.0, 0.01) << i << " " << k;
      EXPECT_NEAR((a[i].pose_camera_mm[k] - b[i].pose_camera_mm[k]).norm(), 0.0, 0.01) << i << " " << k;
    }
    EXPECT_NEAR(a[i].ok_prob, b[i].ok_prob, 1e-4);
    EXPECT_EQ(a[i].hagrid_class, b[i].hagrid_class);
  }
}

TEST(HandTrainerTest, BadOptionsAndDataGiveClearErrors) {
  TrainHandsOptions o = Tiny(HandModel::kPose, Root() + "/x.pt");
  EXPECT_THAT(TrainHands(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--landmarks")));
  o = Tiny(HandModel::kLandmarks, Root() + "/x.pt");
  o.data = {Root() + "/no_such_set"};
  EXPECT_THAT(TrainHands(o).status(), StatusIs(StatusCode::kNotFound, HasSubstr("no_such_set")));
  o = Tiny(HandModel::kGesture, Root() + "/x.pt");
  o.landmarks = "lm.pt";
  o.gesture_input = "pixels";
  EXPECT_THAT(TrainHands(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--gesture-input")));
  o = Tiny(HandModel::kLandmarks, Root() + "/x.pt");
  o.input_size = 50;
  EXPECT_THAT(TrainHands(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--input-size")));
  o = Tiny(HandModel::kLandmarks, Root() + "/x.pt");
  o.augmentation.brightness_min = 2.0;
  EXPECT_THAT(TrainHands(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("brightness")));
}

}  // namespace
}  // namespace gpos::train
