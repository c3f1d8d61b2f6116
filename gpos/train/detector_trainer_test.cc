// Detector training: a tiny run on a generated twin set learns (its loss falls when it overfits a
// few images), is reproducible from its seed, resumes exactly, and writes checkpoints that the
// runtime stage loads. Kept to seconds: 160x128 input, width 8.
#include "gpos/train/detector_trainer.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/nn/detector_net.h"
#include "gpos/sim/dataset.h"
#include "gpos/stages/detector/hand_detector.h"
#include "gpos/testing/status_matchers.h"
#include "gpos/train/train_util.h"

namespace gpos::train {
namespace {
namespace fs = std::filesystem;
using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

// One small detect set shared by the tests of this file.
const std::string& SmallSet() {
  static const std::string* dir = [] {
    auto* d = new std::string((fs::temp_directory_path() / ("gpos_train_test_" + std::to_string(::getpid()))).string());
    sim::DatasetOptions o;
    o.task = sim::DatasetTask::kDetect;
    o.count = 4;
    o.seed = 5;
    o.out = *d + "/det";
    o.quiet = true;
    o.overwrite = true;
    o.domain.width_px = 320;
    o.domain.height_px = 240;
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

TrainDetectorOptions Tiny(const std::string& out) {
  TrainDetectorOptions o;
  o.data_dirs = {SmallSet() + "/det"};
  o.out = out;
  o.epochs = 1;
  o.batch = 2;
  o.lr = 5e-3;
  o.seed = 3;
  o.threads = 1;
  o.input_width_px = 160;
  o.input_height_px = 128;
  o.net_width = 8;
  o.net_stride = 4;
  o.quiet = true;
  return o;
}

std::vector<float> Weights(const std::string& path) {
  auto m = nn::LoadDetectorCheckpoint(path);
  EXPECT_TRUE(m.ok()) << m.status().ToString();
  std::vector<float> w;
  for (const auto& p : m->net->parameters()) {
    auto c = p.contiguous();
    w.insert(w.end(), c.data_ptr<float>(), c.data_ptr<float>() + c.numel());
  }
  return w;
}

TEST(DetectorTrainerTest, LossFallsWhenOverfittingFourImages) {
  ::gpos::testing::TempDir tmp;
  TrainDetectorOptions o = Tiny(tmp.str() + "/det.ckpt");
  o.epochs = 30;
  o.augment = false;
  GPOS_ASSERT_OK_AND_ASSIGN(TrainDetectorResult r, TrainDetector(o));
  ASSERT_EQ(r.step_losses.size(), 60u);
  const double first = (r.step_losses[0] + r.step_losses[1]) / 2;
  const double last = (r.step_losses[58] + r.step_losses[59]) / 2;
  EXPECT_LT(last, 0.5 * first) << "first " << first << " last " << last;
  EXPECT_TRUE(fs::exists(o.out));
  EXPECT_TRUE(fs::exists(o.out + ".weights.pt"));
  EXPECT_FALSE(fs::exists(o.out + ".partial"));
  // The JSON-lines log: a start line, step lines, one epoch line per epoch, an end line.
  std::ifstream log(o.out + ".log.jsonl");
  int epochs = 0, starts = 0, ends = 0;
  for (std::string line; std::getline(log, line);) {
    Json j = Json::parse(line);
    epochs += j["type"] == "epoch";
    starts += j["type"] == "start";
    ends += j["type"] == "end";
  }
  EXPECT_EQ(starts, 1);
  EXPECT_EQ(epochs, 30);
  EXPECT_EQ(ends, 1);
}

TEST(DetectorTrainerTest, GiouBoxLossTrainsAndIsLogged) {
  ::gpos::testing::TempDir tmp;
  TrainDetectorOptions o = Tiny(tmp.str() + "/det.ckpt");
  o.epochs = 30;
  o.augment = false;
  o.giou_weight = 2.0;
  GPOS_ASSERT_OK_AND_ASSIGN(TrainDetectorResult r, TrainDetector(o));
  EXPECT_LT((r.step_losses[58] + r.step_losses[59]) / 2, 0.5 * (r.step_losses[0] + r.step_losses[1]) / 2);
  std::ifstream log(o.out + ".log.jsonl");
  double first_giou = -1, last_giou = -1;
  for (std::string line; std::getline(log, line);) {
    Json j = Json::parse(line);
    if (j["type"] != "step") continue;
    if (first_giou < 0) first_giou = j["giou"];
    last_giou = j["giou"];
  }
  EXPECT_GT(first_giou, 0.0);
  EXPECT_LT(last_giou, first_giou);
  o.giou_weight = -1;
  EXPECT_THAT(TrainDetector(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--giou-weight")));
  o.giou_weight = 0;
  o.assoc_weight = 0;
  EXPECT_THAT(TrainDetector(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--assoc-weight")));
}

TEST(DetectorTrainerTest, SameSeedSameWeightsAndResumeContinuesExactly) {
  ::gpos::testing::TempDir tmp;
  TrainDetectorOptions a = Tiny(tmp.str() + "/a.ckpt");
  a.epochs = 2;
  GPOS_ASSERT_OK(TrainDetector(a).status());
  TrainDetectorOptions b = Tiny(tmp.str() + "/b.ckpt");
  b.epochs = 2;
  GPOS_ASSERT_OK(TrainDetector(b).status());
  EXPECT_EQ(Weights(a.out), Weights(b.out));

  // Stopped after 1, 2 (an epoch boundary) or 3 steps (mid-epoch), then resumed: the same weights
  // as two epochs straight.
  for (int stop_after : {1, 2, 3}) {
    TrainDetectorOptions c = Tiny(tmp.str() + "/c" + std::to_string(stop_after) + ".ckpt");
    c.epochs = 2;
    c.max_steps = stop_after;
    GPOS_ASSERT_OK(TrainDetector(c).status());
    TrainDetectorOptions d = c;
    d.max_steps = -1;
    d.resume = c.out;
    GPOS_ASSERT_OK_AND_ASSIGN(TrainDetectorResult r, TrainDetector(d));
    EXPECT_EQ(r.steps, 4) << "stopped after " << stop_after;
    EXPECT_EQ(Weights(d.out), Weights(a.out)) << "stopped after " << stop_after;
  }
}

TEST(DetectorTrainerTest, ShippedWeightsLoadInTheRuntimeStage) {
  ::gpos::testing::TempDir tmp;
  TrainDetectorOptions o = Tiny(tmp.str() + "/det.ckpt");
  GPOS_ASSERT_OK(TrainDetector(o).status());
  detector::HandDetectorOptions ho;
  ho.model_path = o.out + ".weights.pt";
  GPOS_ASSERT_OK_AND_ASSIGN(auto det, detector::HandDetector::Create(ho));
  EXPECT_EQ(det->codec().input_width_px, 160);
  cv::Mat img(480, 640, CV_8UC3, cv::Scalar(90, 100, 110));
  GPOS_ASSERT_OK(det->Process(img).status());
  // A shipped (weights-only) file cannot be resumed.
  TrainDetectorOptions r = o;
  r.resume = o.out + ".weights.pt";
  r.epochs = 2;
  EXPECT_THAT(TrainDetector(r).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("no optimizer state")));
}

TEST(DetectorTrainerTest, InitStartsFromGivenWeights) {
  ::gpos::testing::TempDir tmp;
  TrainDetectorOptions a = Tiny(tmp.str() + "/a.ckpt");
  GPOS_ASSERT_OK(TrainDetector(a).status());
  TrainDetectorOptions b = Tiny(tmp.str() + "/b.ckpt");
  b.init = a.out + ".weights.pt";
  b.lr = 1e-12;  // (almost) no update: the weights stay those of a
  b.max_steps = 1;
  GPOS_ASSERT_OK(TrainDetector(b).status());
  const auto wa = Weights(a.out), wb = Weights(b.out);
  ASSERT_EQ(wa.size(), wb.size());
  double max_diff = 0;
  for (size_t i = 0; i < wa.size(); ++i) max_diff = std::max(max_diff, double(std::abs(wa[i] - wb[i])));
  EXPECT_LT(max_diff, 1e-6);
  b.resume = a.out;
  EXPECT_THAT(TrainDetector(b).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("exclude")));
  TrainDetectorOptions c = Tiny(tmp.str() + "/c.ckpt");
  c.init = a.out + ".weights.pt";
  c.net_width = 16;
  EXPECT_THAT(TrainDetector(c).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("width 8")));
}

TEST(DetectorTrainerTest, ContextBlocksStartAsTheNetWithoutThem) {
  // A net with two context blocks initialised from one without: every tensor but the blocks'
  // comes across, and the blocks start as the identity (BN scale 0), so the output is the same.
  torch::manual_seed(3);
  nn::DetectorNetOptions plain_o{8};
  nn::DetectorNet plain(plain_o);
  nn::DetectorNetOptions ctx_o = plain_o;
  ctx_o.context = 2;
  nn::DetectorNet ctx(ctx_o);
  {
    torch::NoGradGuard g;
    for (auto& b : plain->named_buffers())
      if (b.key().find("running_var") != std::string::npos) b.value().uniform_(0.5, 2.0);
  }
  const std::vector<std::string> fresh = CopyMatchingWeights(*plain, *ctx);
  EXPECT_EQ(fresh.size(), 12u) << "conv weight, BN scale and shift, 3 BN buffers, per block";
  for (const std::string& name : fresh) EXPECT_EQ(name.rfind("ctx", 0), 0u) << name;
  // Training mode: each BN normalises with its batch's statistics, so every layer carries a signal
  // of unit scale (random weights in eval mode shrink it to nothing by c4) and the blocks, once
  // their scale is 1, change the output by as much as any layer would.
  const torch::Tensor x = torch::rand({2, 3, 64, 96}) * 255;
  torch::NoGradGuard g;
  EXPECT_LT((plain->forward(x) - ctx->forward(x)).abs().max().item<double>(), 1e-5);
  for (auto& p : ctx->named_parameters())
    if (p.key().rfind("ctx", 0) == 0 && p.key().find("bn.weight") != std::string::npos) p.value().fill_(1.0);
  EXPECT_GT((plain->forward(x) - ctx->forward(x)).abs().max().item<double>(), 1e-2) << "the blocks do nothing";
  EXPECT_EQ(ctx->options().ToJson().value("context", 0), 2);
  GPOS_ASSERT_OK_AND_ASSIGN(nn::DetectorNetOptions back, nn::DetectorNetOptions::FromJson(ctx->options().ToJson()));
  EXPECT_EQ(back.context, 2);
  Json bad = ctx->options().ToJson();
  bad["context"] = 3;
  EXPECT_THAT(nn::DetectorNetOptions::FromJson(bad).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("net.context must be 0, 1 or 2")));
}

TEST(DetectorTrainerTest, InitIntoMoreContextBlocksTrainsAndIntoFewerIsRefused) {
  ::gpos::testing::TempDir tmp;
  TrainDetectorOptions a = Tiny(tmp.str() + "/a.ckpt");
  GPOS_ASSERT_OK(TrainDetector(a).status());
  TrainDetectorOptions b = Tiny(tmp.str() + "/b.ckpt");
  b.init = a.out + ".weights.pt";
  b.net_context = 2;
  b.max_steps = 2;
  GPOS_ASSERT_OK(TrainDetector(b).status());
  GPOS_ASSERT_OK_AND_ASSIGN(nn::LoadedDetector m, nn::LoadDetectorCheckpoint(b.out + ".weights.pt"));
  EXPECT_EQ(m.net_options.context, 2);
  TrainDetectorOptions c = Tiny(tmp.str() + "/c.ckpt");
  c.init = b.out + ".weights.pt";
  EXPECT_THAT(TrainDetector(c).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("context 2")));
  c.net_context = 3;
  c.init.clear();
  EXPECT_THAT(TrainDetector(c).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--context must be 0, 1 or 2")));
}

// COCO-WholeBody in its real format (the keys the reader checks, keypoint lists of the real
// lengths): one image, one person with a left hand.
TEST(DetectorTrainerTest, TrainsOnCocoWholeBody) {
  ::gpos::testing::TempDir tmp;
  fs::create_directories(tmp.path() / "val2017");
  cv::Mat img(240, 320, CV_8UC3, cv::Scalar(60, 70, 80));
  cv::rectangle(img, cv::Rect(150, 100, 24, 28), cv::Scalar(150, 170, 210), cv::FILLED);
  ASSERT_TRUE(cv::imwrite((tmp.path() / "val2017" / "000000000001.jpg").string(), img));
  auto zeros = [](int n) {
    std::string s;
    for (int i = 0; i < n; ++i) s += std::string(i ? "," : "") + "0,0,0";
    return s;
  };
  std::string hand;
  for (int k = 0; k < 21; ++k) hand += std::string(k ? "," : "") + std::to_string(160 + k % 5) + "," + std::to_string(125 - k) + ",2";
  const std::string json = R"({"images": [{"file_name": "000000000001.jpg", "height": 240, "width": 320, "id": 1}],
 "categories": [{"id": 1, "name": "person"}],
 "annotations": [{"id": 5, "image_id": 1, "category_id": 1, "iscrowd": 0, "area": 9000.0,
   "bbox": [120, 60, 90, 170], "num_keypoints": 0, "keypoints": [)" + zeros(17) + R"(],
   "foot_kpts": [)" + zeros(6) + R"(], "face_kpts": [)" + zeros(68) + R"(],
   "lefthand_kpts": [)" + hand + R"(], "righthand_kpts": [)" + zeros(21) + R"(],
   "lefthand_box": [150, 100, 24, 28], "righthand_box": [0, 0, 0, 0], "face_box": [0, 0, 0, 0],
   "lefthand_valid": true, "righthand_valid": false, "face_valid": false, "foot_valid": false}]})";
  std::ofstream(tmp.path() / "cwb.json") << json;
  TrainDetectorOptions o = Tiny(tmp.str() + "/det.ckpt");
  o.data_dirs = {"coco-wholebody:" + (tmp.path() / "cwb.json").string() + "@" + (tmp.path() / "val2017").string()};
  o.batch = 1;
  GPOS_ASSERT_OK_AND_ASSIGN(TrainDetectorResult r, TrainDetector(o));
  EXPECT_EQ(r.steps, 1);
  std::ifstream log(o.out + ".log.jsonl");
  std::string first;
  std::getline(log, first);
  EXPECT_EQ(Json::parse(first)["meta"]["train_images"], 1);
  o.data_dirs = {"coco-wholebody:" + (tmp.path() / "cwb.json").string()};
  EXPECT_THAT(TrainDetector(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("IMAGE_ROOT")));
}

TEST(DetectorTrainerTest, BadOptionsAndDataAreNamed) {
  ::gpos::testing::TempDir tmp;
  TrainDetectorOptions o = Tiny(tmp.str() + "/x.ckpt");
  o.data_dirs = {tmp.str() + "/missing"};
  EXPECT_THAT(TrainDetector(o).status(), StatusIs(StatusCode::kNotFound, HasSubstr("missing")));
  o = Tiny(tmp.str() + "/x.ckpt");
  o.input_width_px = 150;
  EXPECT_THAT(TrainDetector(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("150x128")));
  o = Tiny(tmp.str() + "/x.ckpt");
  o.batch = 0;
  EXPECT_THAT(TrainDetector(o).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("--batch")));
}

TEST(DetectorCheckpointTest, MissingWrongAndTamperedFilesAreRefused) {
  ::gpos::testing::TempDir tmp;
  EXPECT_THAT(nn::LoadDetectorCheckpoint(tmp.str() + "/none.pt").status(), StatusIs(StatusCode::kNotFound, HasSubstr("none.pt")));
  const std::string junk = tmp.str() + "/junk.pt";
  std::ofstream(junk) << "not a checkpoint";
  EXPECT_THAT(nn::LoadDetectorCheckpoint(junk).status(),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("junk.pt")));
  // The problem, not LibTorch's C++ backtrace.
  EXPECT_THAT(nn::LoadDetectorCheckpoint(junk).status().message(), ::testing::Not(HasSubstr("frame #")));
  nn::DetectorNet net(nn::DetectorNetOptions{8});
  const std::string good = tmp.str() + "/good.pt";
  GPOS_ASSERT_OK(nn::SaveDetectorCheckpoint(good, net, Json::object()));
  EXPECT_THAT(nn::LoadDetectorCheckpoint(good, std::string(64, '0')).status(),
              StatusIs(StatusCode::kDataLoss, HasSubstr("sha256")));
}

}  // namespace
}  // namespace gpos::train
