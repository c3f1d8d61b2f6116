// gpos/nn/landmark_net_test.cc: the landmark net's shapes, option validation, checkpoint round trip
// and errors, and its ONNX export against LibTorch (OpenCV DNN on the exported bytes).
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fstream>

#include "gpos/nn/landmark_net.h"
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

constexpr double kOnnxTolAbs = 1e-4;  // on heatmaps of O(1)

// A net with random weights whose heatmaps are O(1) (the trained output scale): the final 1x1 is
// re-drawn larger than its near-zero init.
LandmarkNet RandomNet(const LandmarkNetOptions& o) {
  LandmarkNet net(o);
  nn::testing::RandomizeBatchNorms(*net);
  for (auto& p : net->named_parameters())
    if (p.key() == "out.weight") {
      torch::NoGradGuard no_grad;
      p.value().normal_(0.0, 0.3);
    }
  net->eval();
  return net;
}

TEST(LandmarkNet, OutputShape) {
  LandmarkNetOptions o;
  o.input_size = 64;
  LandmarkNet net(o);
  torch::Tensor y = net->forward(torch::rand({2, 3, 64, 64}) * 255.0);
  EXPECT_EQ(y.sizes(), (std::vector<int64_t>{2, 21, 32, 32}));
  EXPECT_EQ(o.heatmap_size(), 32);
}

TEST(LandmarkNetOptions, RejectsBadValuesAndUnknownKeys) {
  LandmarkNetOptions o;
  o.input_size = 100;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("input_size must be a multiple of 16")));
  o = LandmarkNetOptions{};
  o.width = 7;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("width")));
  Json j = LandmarkNetOptions{}.ToJson();
  j["widht"] = 16;
  EXPECT_THAT(LandmarkNetOptions::FromJson(j).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("unknown key 'widht'")));
  j = LandmarkNetOptions{}.ToJson();
  j["num_modules"] = "two";
  EXPECT_THAT(LandmarkNetOptions::FromJson(j).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("num_modules must be an integer")));
  GPOS_ASSERT_OK_AND_ASSIGN(LandmarkNetOptions back, LandmarkNetOptions::FromJson(LandmarkNetOptions{}.ToJson()));
  EXPECT_EQ(back.ToJson(), LandmarkNetOptions{}.ToJson());
  LandmarkNetOptions bad;
  bad.input_size = 40;
  EXPECT_THROW({ LandmarkNet n(bad); }, std::invalid_argument);
}

TEST(LandmarkCheckpoint, RoundTripKeepsWeightsAndMeta) {
  TempDir dir;
  const std::string path = dir.str() + "/lmk.pt";
  torch::manual_seed(1);
  LandmarkNetOptions o;
  o.width = 8;
  o.num_modules = 1;
  LandmarkNet net = RandomNet(o);
  torch::optim::Adam opt(net->parameters(), torch::optim::AdamOptions(1e-3));
  GPOS_ASSERT_OK(SaveLandmarkCheckpoint(path, net, Json{{"epoch", 3}}, &opt));
  EXPECT_FALSE(std::filesystem::exists(path + ".partial"));
  GPOS_ASSERT_OK_AND_ASSIGN(LoadedLandmarkNet m, LoadLandmarkCheckpoint(path));
  EXPECT_EQ(m.meta["format"], "gpos-landmarks");
  EXPECT_EQ(m.meta["epoch"], 3);
  EXPECT_EQ(m.net_options.ToJson(), o.ToJson());
  EXPECT_EQ(m.sha256.size(), 64u);
  torch::NoGradGuard no_grad;
  torch::Tensor x = torch::rand({1, 3, 96, 96}) * 255.0;
  EXPECT_EQ(nn::testing::MaxAbsDiff(net->forward(x), m.net->forward(x)), 0.0);
  // Resume.
  LandmarkNet net2(o);
  torch::optim::Adam opt2(net2->parameters(), torch::optim::AdamOptions(1e-3));
  GPOS_ASSERT_OK_AND_ASSIGN(Json meta, LoadLandmarkTrainingState(path, net2, opt2));
  EXPECT_EQ(meta["epoch"], 3);
  // Expected sha256.
  EXPECT_THAT(LoadLandmarkCheckpoint(path, std::string(64, '0')).status(),
              StatusIs(StatusCode::kDataLoss, HasSubstr(path)));
}

TEST(LandmarkCheckpoint, BadFilesGiveErrorsNamingTheFile) {
  TempDir dir;
  const std::string missing = dir.str() + "/missing.pt";
  EXPECT_THAT(LoadLandmarkCheckpoint(missing).status(),
              StatusIs(StatusCode::kNotFound, AllOf(HasSubstr(missing), HasSubstr("no such file"))));
  const std::string garbage = dir.str() + "/garbage.pt";
  std::ofstream(garbage) << "this is not a checkpoint";
  EXPECT_THAT(LoadLandmarkCheckpoint(garbage).status(),
              StatusIs(StatusCode::kInvalidArgument, AllOf(HasSubstr(garbage), HasSubstr("not a readable checkpoint"))));
  // A pose checkpoint is not a landmark checkpoint.
  const std::string pose = dir.str() + "/pose.pt";
  PoseNetOptions po;
  po.blocks = {1, 1, 1};
  PoseNet pn(po);
  GPOS_ASSERT_OK(SavePoseCheckpoint(pose, pn, Json::object()));
  EXPECT_THAT(LoadLandmarkCheckpoint(pose).status(),
              StatusIs(StatusCode::kInvalidArgument,
                       AllOf(HasSubstr(pose), HasSubstr("meta.format must be gpos-landmarks, got gpos-pose"))));
}

TEST(LandmarkOnnx, OpenCvDnnMatchesLibTorch) {
  TempDir dir;
  const std::string path = dir.str() + "/lmk.pt";
  torch::manual_seed(5);
  LandmarkNetOptions o;  // the shipped configuration
  LandmarkNet net = RandomNet(o);
  GPOS_ASSERT_OK(SaveLandmarkCheckpoint(path, net, Json::object()));
  GPOS_ASSERT_OK_AND_ASSIGN(LoadedLandmarkNet m, LoadLandmarkCheckpoint(path));
  GPOS_ASSERT_OK_AND_ASSIGN(std::string bytes, ExportLandmarkOnnx(m));
  GPOS_ASSERT_OK_AND_ASSIGN(std::string again, ExportLandmarkOnnx(m));
  EXPECT_TRUE(bytes == again) << "export is not reproducible";
  EXPECT_NE(bytes.find("gpos_source_sha256"), std::string::npos);
  EXPECT_NE(bytes.find(m.sha256), std::string::npos);

  cv::dnn::Net dnn = nn::testing::ReadOnnx(bytes);
  torch::NoGradGuard no_grad;
  torch::Tensor x = torch::rand({2, 3, o.input_size, o.input_size}) * 255.0;  // batch 2: symbolic batch
  torch::Tensor ref = m.net->forward(x);
  ASSERT_GT(ref.abs().max().item<double>(), 0.1);  // O(1) outputs, a meaningful tolerance
  auto outs = nn::testing::RunOnnx(dnn, {{kLandmarkOnnxInput, x}}, {kLandmarkOnnxOutput});
  ASSERT_EQ(outs[0].sizes(), ref.sizes());
  EXPECT_LT(nn::testing::MaxAbsDiff(outs[0], ref), kOnnxTolAbs);

  // ExportModelFile dispatches on the format.
  const std::string onnx_path = dir.str() + "/lmk.onnx";
  GPOS_ASSERT_OK(ExportModelFile(path, onnx_path));
  EXPECT_TRUE(std::filesystem::file_size(onnx_path) == bytes.size());
}

}  // namespace
}  // namespace gpos::nn
