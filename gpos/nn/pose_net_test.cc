// gpos/nn/pose_net_test.cc: the pose net's outputs, option validation, parameter groups and trunk
// freezing, checkpoint round trip and errors, and its ONNX export (re-parameterised, BN folded)
// against LibTorch (OpenCV DNN on the exported bytes).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>
#include <set>

#include "gpos/nn/onnx_export.h"
#include "gpos/nn/onnx_test_util.h"
#include "gpos/nn/pose_net.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::nn {
namespace {

using ::gpos::testing::StatusIs;
using ::gpos::testing::TempDir;
using ::testing::AllOf;
using ::testing::HasSubstr;

constexpr double kOnnxTolAbs = 1e-4;  // on O(1) outputs (pose compared in units of pose_scale_mm)

PoseNetOptions SmallOptions() {
  PoseNetOptions o;
  o.input_size = 64;
  o.blocks = {1, 1, 2};
  o.branches = 2;
  o.feature_dim = 64;
  return o;
}

TEST(PoseNet, OutputShapes) {
  PoseNetOptions o = SmallOptions();
  PoseNet net(o);
  PoseNetOutput out = net->forward(torch::rand({3, 3, 64, 64}) * 255.0, torch::rand({3, 21, 32, 32}));
  EXPECT_EQ(out.pose_mm.sizes(), (std::vector<int64_t>{3, 21, 3}));
  EXPECT_EQ(out.ok_logit.sizes(), (std::vector<int64_t>{3}));
  EXPECT_EQ(out.hagrid_logits.sizes(), (std::vector<int64_t>{3, 18}));
  EXPECT_EQ(out.cam_t.sizes(), (std::vector<int64_t>{3, 3}));
  EXPECT_EQ(out.f_local.sizes(), (std::vector<int64_t>{3, 64}));
  EXPECT_EQ(out.f_global.sizes(), (std::vector<int64_t>{3, 64}));
}

TEST(PoseNetOptions, RejectsBadValuesAndUnknownKeys) {
  PoseNetOptions o;
  o.input_size = 80;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("input_size must be a multiple of 32")));
  o = PoseNetOptions{};
  o.branches = 0;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("branches")));
  Json j = PoseNetOptions{}.ToJson();
  j["feature_dims"] = 256;
  EXPECT_THAT(PoseNetOptions::FromJson(j).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("unknown key 'feature_dims'")));
  j = PoseNetOptions{}.ToJson();
  j["blocks"] = {1, 2};
  EXPECT_THAT(PoseNetOptions::FromJson(j).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("blocks must be a list of 3")));
  j = PoseNetOptions{}.ToJson();
  j["fusion_sigmoid"] = 1;
  EXPECT_THAT(PoseNetOptions::FromJson(j).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("fusion_sigmoid must be true or false")));
  PoseNetOptions custom = SmallOptions();
  custom.fusion_sigmoid = true;
  custom.width_multipliers = {0.75, 1.0, 1.0};
  GPOS_ASSERT_OK_AND_ASSIGN(PoseNetOptions back, PoseNetOptions::FromJson(custom.ToJson()));
  EXPECT_EQ(back.ToJson(), custom.ToJson());
  EXPECT_EQ(back.channels(), (std::array<int, 4>{48, 48, 128, 256}));
  PoseNetOptions bad;
  bad.feature_dim = 2;
  EXPECT_THROW({ PoseNet n(bad); }, std::invalid_argument);
}

TEST(PoseNet, ParameterGroupsPartitionTheParametersAndFreezingFixesTheTrunk) {
  PoseNet net(SmallOptions());
  std::set<const void*> trunk, gesture, hagrid;
  for (auto& p : net->TrunkParameters()) trunk.insert(p.unsafeGetTensorImpl());
  for (auto& p : net->GestureParameters()) gesture.insert(p.unsafeGetTensorImpl());
  for (auto& p : net->HagridParameters()) hagrid.insert(p.unsafeGetTensorImpl());
  EXPECT_EQ(gesture.size(), 4u);  // two Linear layers
  EXPECT_EQ(hagrid.size(), 4u);
  EXPECT_EQ(trunk.size() + gesture.size() + hagrid.size(), net->parameters().size());
  for (const void* p : gesture) EXPECT_EQ(trunk.count(p) + hagrid.count(p), 0u);

  net->SetTrunkFrozen(true);
  net->train();
  for (auto& p : net->TrunkParameters()) EXPECT_FALSE(p.requires_grad());
  for (auto& p : net->GestureParameters()) EXPECT_TRUE(p.requires_grad());
  // BN statistics stay fixed in train(): the trunk is in eval mode.
  torch::Tensor mean_before;
  for (auto& b : net->named_buffers())
    if (b.key() == "stage2.0.pw.rbr_conv.0.bn.running_mean") mean_before = b.value().clone();
  ASSERT_TRUE(mean_before.defined());
  torch::optim::Adam opt(net->GestureParameters(), torch::optim::AdamOptions(1e-3));
  PoseNetOutput out = net->forward(torch::rand({4, 3, 64, 64}) * 255.0, torch::rand({4, 21, 32, 32}));
  torch::Tensor loss = torch::binary_cross_entropy_with_logits(out.ok_logit, torch::ones({4}));
  loss.backward();
  opt.step();
  for (auto& b : net->named_buffers())
    if (b.key() == "stage2.0.pw.rbr_conv.0.bn.running_mean") {
      EXPECT_TRUE(torch::equal(b.value(), mean_before));
    }
  for (auto& p : net->TrunkParameters()) EXPECT_FALSE(p.grad().defined());
  net->SetTrunkFrozen(false);
  for (auto& p : net->TrunkParameters()) EXPECT_TRUE(p.requires_grad());
}

TEST(MlpClassifier, TwoLayers) {
  MlpClassifier mlp(42, 96, 1);
  EXPECT_EQ(mlp->forward(torch::rand({5, 42})).sizes(), (std::vector<int64_t>{5, 1}));
  EXPECT_EQ(mlp->parameters().size(), 4u);
}

TEST(PoseCheckpoint, RoundTripAndErrors) {
  TempDir dir;
  const std::string path = dir.str() + "/pose.pt";
  torch::manual_seed(2);
  PoseNetOptions o = SmallOptions();
  PoseNet net(o);
  nn::testing::RandomizeBatchNorms(*net);
  net->eval();
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-4));
  GPOS_ASSERT_OK(SavePoseCheckpoint(path, net, Json{{"stage", 1}}, &opt));
  GPOS_ASSERT_OK_AND_ASSIGN(LoadedPoseNet m, LoadPoseCheckpoint(path));
  EXPECT_EQ(m.meta["format"], "gpos-pose");
  EXPECT_EQ(m.meta["stage"], 1);
  EXPECT_EQ(m.net_options.ToJson(), o.ToJson());
  torch::NoGradGuard no_grad;
  torch::Tensor crop = torch::rand({1, 3, 64, 64}) * 255.0, heat = torch::rand({1, 21, 32, 32});
  EXPECT_EQ(nn::testing::MaxAbsDiff(net->forward(crop, heat).pose_mm, m.net->forward(crop, heat).pose_mm), 0.0);
  PoseNet net2(o);
  torch::optim::Adam opt2(net2->parameters(), torch::optim::AdamOptions(1e-4));
  GPOS_ASSERT_OK(LoadPoseTrainingState(path, net2, opt2).status());
  PoseNet other(PoseNetOptions{});
  torch::optim::Adam opt3(other->parameters(), torch::optim::AdamOptions(1e-4));
  EXPECT_THAT(LoadPoseTrainingState(path, other, opt3).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr(path), HasSubstr("training uses"))));

  const std::string garbage = dir.str() + "/garbage.pt";
  std::ofstream(garbage) << "PK not really";
  EXPECT_THAT(LoadPoseCheckpoint(garbage).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr(garbage)));
  EXPECT_THAT(ExportModelFile(garbage, dir.str() + "/x.onnx"), StatusIs(StatusCode::kInvalidArgument, HasSubstr(garbage)));
  EXPECT_THAT(LoadPoseCheckpoint(dir.str() + "/nope.pt").status(),
              StatusIs(StatusCode::kNotFound, HasSubstr("nope.pt")));
}

void CheckOnnxMatchesLibTorch(const PoseNetOptions& o, int batch) {
  TempDir dir;
  const std::string path = dir.str() + "/pose.pt";
  torch::manual_seed(9);
  PoseNet net(o);
  nn::testing::RandomizeBatchNorms(*net);
  GPOS_ASSERT_OK(SavePoseCheckpoint(path, net, Json::object()));
  GPOS_ASSERT_OK_AND_ASSIGN(LoadedPoseNet m, LoadPoseCheckpoint(path));
  GPOS_ASSERT_OK_AND_ASSIGN(std::string bytes, ExportPoseOnnx(m));
  EXPECT_FALSE(m.net->named_parameters().find("rgb_stem.reparam_conv.weight")) << "export modified the loaded net";

  torch::NoGradGuard no_grad;
  const int S = o.input_size;
  torch::Tensor crop = torch::rand({batch, 3, S, S}) * 255.0, heat = torch::rand({batch, 21, S / 2, S / 2});
  PoseNetOutput ref = m.net->forward(crop, heat);
  cv::dnn::Net dnn = nn::testing::ReadOnnx(bytes);
  auto outs = nn::testing::RunOnnx(dnn, {{kPoseOnnxCrop, crop}, {kPoseOnnxHeatmaps, heat}},
                                   {kPoseOnnxPose, kPoseOnnxOk, kPoseOnnxHagrid, kPoseOnnxCamT});
  ASSERT_EQ(outs.size(), 4u);
  EXPECT_EQ(outs[0].numel(), ref.pose_mm.numel());
  EXPECT_LT(nn::testing::MaxAbsDiff(outs[0].reshape({batch, 21, 3}) / o.pose_scale_mm, ref.pose_mm / o.pose_scale_mm),
            kOnnxTolAbs);
  EXPECT_LT(nn::testing::MaxAbsDiff(outs[1].reshape({batch}), ref.ok_logit), kOnnxTolAbs);
  EXPECT_LT(nn::testing::MaxAbsDiff(outs[2].reshape({batch, 18}), ref.hagrid_logits), kOnnxTolAbs);
  EXPECT_LT(nn::testing::MaxAbsDiff(outs[3].reshape({batch, 3}), ref.cam_t), kOnnxTolAbs);
  EXPECT_GT(ref.f_local.abs().max().item<double>(), 0.01);
}

TEST(PoseOnnx, OpenCvDnnMatchesLibTorchDefaultNet) { CheckOnnxMatchesLibTorch(PoseNetOptions{}, 2); }

TEST(PoseOnnx, OpenCvDnnMatchesLibTorchBranchesAndSigmoidFusion) {
  PoseNetOptions o = SmallOptions();
  o.branches = 3;
  o.fusion_sigmoid = true;
  CheckOnnxMatchesLibTorch(o, 1);
}

TEST(PoseOnnx, ExportModelFileDispatchesOnFormat) {
  TempDir dir;
  PoseNet net(SmallOptions());
  GPOS_ASSERT_OK(SavePoseCheckpoint(dir.str() + "/p.pt", net, Json::object()));
  GPOS_ASSERT_OK(ExportModelFile(dir.str() + "/p.pt", dir.str() + "/p.onnx"));
  std::ifstream f(dir.str() + "/p.onnx", std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  EXPECT_NE(bytes.find("gpos_pose"), std::string::npos);
  cv::dnn::Net dnn = nn::testing::ReadOnnx(bytes);
  EXPECT_FALSE(dnn.empty());
}

}  // namespace
}  // namespace gpos::nn
