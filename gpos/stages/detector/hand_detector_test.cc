// The detector stage on both backends: an exported ONNX model run by OpenCV DNN gives the same raw
// output (within 1e-4 of the largest value) and the same detections as the LibTorch checkpoint it
// came from; bad model files are refused at start-up with the file and the problem named.
#include "gpos/stages/detector/hand_detector.h"

#include <gtest/gtest.h>

#include <algorithm>

#include <fstream>
#include <onnx/onnx_pb.h>

#include "gpos/nn/detector_net.h"
#include "gpos/nn/onnx_export.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::detector {
namespace {
using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

// A small detector with random weights and non-trivial batch-norm statistics (so that folding
// them into the convolutions is exercised), saved with a 160x128 codec.
std::string MakeCheckpoint(const std::string& dir, int context = 0) {
  torch::manual_seed(11);
  nn::DetectorNetOptions o{8};
  o.context = context;  // context blocks' BN scales are set non-zero below, so they act
  nn::DetectorNet net(o);
  {
    torch::NoGradGuard g;
    for (auto& b : net->named_buffers()) {
      if (b.key().find("running_mean") != std::string::npos) b.value().uniform_(-0.5, 0.5);
      if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
    }
    for (auto& p : net->named_parameters())
      if (p.key().find("bn.weight") != std::string::npos) p.value().uniform_(0.5, 1.5);
    // Make the heat peaks exist: raise the hand logits.
    for (auto& p : net->named_parameters())
      if (p.key() == "heat_out.bias") p.value().fill_(0.5);
  }
  DetectorCodecOptions c;
  c.input_width_px = 160;
  c.input_height_px = 128;
  const std::string path = dir + "/det.pt";
  EXPECT_TRUE(nn::SaveDetectorCheckpoint(path, net, Json{{"codec", CodecOptionsToJson(c)}}).ok());
  return path;
}

cv::Mat TestImage() {
  cv::Mat img(480, 640, CV_8UC3);
  cv::RNG rng(5);
  rng.fill(img, cv::RNG::UNIFORM, 0, 256);
  return img;
}

TEST(HandDetectorTest, OnnxOnOpenCvMatchesLibTorch) {
  for (int context : {0, 2}) {
  SCOPED_TRACE("context blocks: " + std::to_string(context));
  ::gpos::testing::TempDir dir;
  const std::string pt = MakeCheckpoint(dir.str(), context);
  const std::string onnx = dir.str() + "/det.onnx";
  GPOS_ASSERT_OK(nn::ExportModelFile(pt, onnx));
  HandDetectorOptions a, b;
  a.model_path = pt;
  b.model_path = onnx;
  GPOS_ASSERT_OK_AND_ASSIGN(auto torch_det, HandDetector::Create(a));
  GPOS_ASSERT_OK_AND_ASSIGN(auto cv_det, HandDetector::Create(b));
  EXPECT_EQ(torch_det->backend(), "torch");
  EXPECT_EQ(cv_det->backend(), "opencv");
  EXPECT_EQ(cv_det->codec().input_width_px, 160);
  const cv::Mat img = TestImage();
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<float> ra, torch_det->RawOutput(img));
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<float> rb, cv_det->RawOutput(img));
  ASSERT_EQ(ra.size(), rb.size());
  ASSERT_EQ(ra.size(), static_cast<size_t>(kNumDetectorChannels * 40 * 32));
  double max_abs = 0, max_diff = 0;
  for (size_t i = 0; i < ra.size(); ++i) {
    max_abs = std::max(max_abs, std::abs(static_cast<double>(ra[i])));
    max_diff = std::max(max_diff, std::abs(static_cast<double>(ra[i]) - rb[i]));
  }
  EXPECT_GT(max_abs, 0.1);
  EXPECT_LT(max_diff, 1e-4 * max_abs) << "max diff " << max_diff << " of " << max_abs;

  // Same detections, in the same order, from a batch of two on the ONNX side (dynamic batch).
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<Detection> da, torch_det->Process(img));
  GPOS_ASSERT_OK_AND_ASSIGN(auto db, cv_det->ProcessBatch({img, img}));
  ASSERT_EQ(db.size(), 2u);
  ASSERT_FALSE(da.empty());
  for (const auto& d : db) {
    ASSERT_EQ(d.size(), da.size());
    for (size_t k = 0; k < da.size(); ++k) {
      EXPECT_EQ(d[k].category, da[k].category);
      EXPECT_NEAR(d[k].score, da[k].score, 1e-4);
      EXPECT_NEAR(d[k].box.x0, da[k].box.x0, 1e-2);
      EXPECT_NEAR(d[k].box.y1, da[k].box.y1, 1e-2);
      EXPECT_EQ(d[k].body_index, da[k].body_index);
    }
  }
  }
}

TEST(HandDetectorTest, WeakHandsAreAddedAndFlaggedLeavingTheOtherDetectionsAsTheyWere) {
  ::gpos::testing::TempDir dir;
  HandDetectorOptions plain;
  plain.model_path = MakeCheckpoint(dir.str());
  plain.max_detections = 2000;  // every peak of the random net (most are bodies)
  const cv::Mat img = TestImage();
  HandDetectorOptions probe = plain;
  probe.score_threshold = 0.01f;
  GPOS_ASSERT_OK_AND_ASSIGN(auto probe_det, HandDetector::Create(probe));
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<Detection> all, probe_det->Process(img));
  // The random net scores its hands 0.607-0.609 and its bodies 0.620-0.671: the threshold at the
  // bodies' median and the weak one at the hands' median put half the hands and half the bodies
  // between the two (the bodies there must stay out).
  std::vector<float> hand_scores, body_scores;
  for (const Detection& d : all) (d.category == 1 ? hand_scores : body_scores).push_back(d.score);
  ASSERT_GE(hand_scores.size(), 4u);
  ASSERT_GE(body_scores.size(), 4u);
  std::sort(hand_scores.begin(), hand_scores.end());
  std::sort(body_scores.begin(), body_scores.end());
  plain.score_threshold = body_scores[body_scores.size() / 2];
  HandDetectorOptions weak = plain;
  weak.weak_hand_threshold = hand_scores[hand_scores.size() / 2];
  ASSERT_LT(weak.weak_hand_threshold, body_scores[0]);
  GPOS_ASSERT_OK_AND_ASSIGN(auto a, HandDetector::Create(plain));
  GPOS_ASSERT_OK_AND_ASSIGN(auto b, HandDetector::Create(weak));
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<Detection> da, a->Process(img));
  GPOS_ASSERT_OK_AND_ASSIGN(std::vector<Detection> db, b->Process(img));
  std::vector<Detection> strong;
  int n_weak = 0;
  for (const Detection& d : db) {
    if (!d.weak) {
      strong.push_back(d);
      continue;
    }
    ++n_weak;
    EXPECT_EQ(d.category, 1) << "only hands are weak";
    EXPECT_LT(d.score, plain.score_threshold);
    EXPECT_GE(d.score, weak.weak_hand_threshold);
  }
  EXPECT_GT(n_weak, 0);
  ASSERT_EQ(strong.size(), da.size());
  for (size_t k = 0; k < da.size(); ++k) {
    EXPECT_FALSE(da[k].weak);
    EXPECT_EQ(strong[k].category, da[k].category);
    EXPECT_EQ(strong[k].score, da[k].score);
    EXPECT_EQ(strong[k].box.x0, da[k].box.x0);
    EXPECT_EQ(strong[k].is_patient, da[k].is_patient);
  }
  for (const Detection& d : db)
    if (d.category != 1) { EXPECT_GE(d.score, plain.score_threshold) << "bodies and the bed keep the threshold"; }
  weak.weak_hand_threshold = plain.score_threshold + 0.1f;
  EXPECT_THAT(HandDetector::Create(weak).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("weak_hand_threshold")));
}

TEST(HandDetectorTest, ExportedGraphPassesTheCheckerAndCarriesTheMeta) {
  ::gpos::testing::TempDir dir;
  const std::string pt = MakeCheckpoint(dir.str());
  GPOS_ASSERT_OK_AND_ASSIGN(nn::LoadedDetector m, nn::LoadDetectorCheckpoint(pt));
  GPOS_ASSERT_OK_AND_ASSIGN(std::string bytes, nn::ExportDetectorOnnx(m));
  onnx::ModelProto proto;
  ASSERT_TRUE(proto.ParseFromString(bytes));
  EXPECT_EQ(proto.opset_import(0).version(), nn::kOnnxOpset);
  int bn = 0, conv = 0;
  for (const auto& n : proto.graph().node()) {
    bn += n.op_type() == "BatchNormalization";
    conv += n.op_type() == "Conv";
  }
  EXPECT_EQ(bn, 0);  // folded
  EXPECT_EQ(conv, 17);
  EXPECT_EQ(proto.graph().input(0).type().tensor_type().shape().dim(0).dim_param(), "batch");
  bool has_meta = false, has_sha = false;
  for (const auto& p : proto.metadata_props()) {
    has_meta |= p.key() == "gpos_meta" && Json::parse(p.value()).contains("codec");
    has_sha |= p.key() == "gpos_source_sha256" && p.value() == m.sha256;
  }
  EXPECT_TRUE(has_meta);
  EXPECT_TRUE(has_sha);
}

TEST(HandDetectorTest, BadModelFilesAreRefusedAtStartUp) {
  ::gpos::testing::TempDir dir;
  HandDetectorOptions o;
  o.model_path = dir.str() + "/missing.onnx";
  EXPECT_THAT(HandDetector::Create(o).status(), StatusIs(StatusCode::kNotFound, HasSubstr("missing.onnx")));

  o.model_path = dir.str() + "/junk.onnx";
  std::ofstream(o.model_path) << "this is not a protobuf";
  EXPECT_THAT(HandDetector::Create(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("not an ONNX model")));

  // A valid ONNX file with the wrong output.
  const std::string pt = MakeCheckpoint(dir.str());
  GPOS_ASSERT_OK_AND_ASSIGN(nn::LoadedDetector m, nn::LoadDetectorCheckpoint(pt));
  GPOS_ASSERT_OK_AND_ASSIGN(std::string bytes, nn::ExportDetectorOnnx(m));
  onnx::ModelProto proto;
  ASSERT_TRUE(proto.ParseFromString(bytes));
  proto.mutable_graph()->mutable_output(0)->set_name("scores");
  o.model_path = dir.str() + "/renamed.onnx";
  std::ofstream(o.model_path, std::ios::binary) << proto.SerializeAsString();
  EXPECT_THAT(HandDetector::Create(o).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("no output named \"raw\"")));

  // The right model with a checksum other than the card's.
  o.model_path = dir.str() + "/det.onnx";
  GPOS_ASSERT_OK(nn::ExportModelFile(pt, o.model_path));
  o.expected_sha256 = std::string(64, 'a');
  EXPECT_THAT(HandDetector::Create(o).status(), StatusIs(StatusCode::kDataLoss, HasSubstr("model card")));

  // Bad images at run time.
  o.expected_sha256.clear();
  GPOS_ASSERT_OK_AND_ASSIGN(auto det, HandDetector::Create(o));
  EXPECT_THAT(det->Process(cv::Mat()).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("empty")));
  EXPECT_THAT(det->Process(cv::Mat(48, 64, CV_8UC1)).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("CV_8UC3")));
}

}  // namespace
}  // namespace gpos::detector
