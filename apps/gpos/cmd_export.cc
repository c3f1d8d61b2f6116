// apps/gpos/cmd_export.cc: `gpos export` — a LibTorch checkpoint to an ONNX model for the
// real-time path (gpos/nn/onnx_export.h).
#include <iostream>

#include "apps/gpos/commands.h"
#include "gpos/core/checksum.h"
#include "gpos/nn/checkpoint.h"
#include "gpos/nn/landmark_net.h"
#include "gpos/nn/onnx_export.h"
#include "gpos/nn/pose_net.h"
#include "gpos/stages/detector/hand_detector.h"

#include <opencv2/dnn.hpp>

namespace gpos::cli {

namespace {

// Max |a - b| and max |a| over two float tensors of the same size.
void Compare(const torch::Tensor& a, const cv::Mat& b, double* max_abs, double* max_diff) {
  torch::Tensor c = a.contiguous().to(torch::kFloat);
  const float* pa = c.data_ptr<float>();
  const float* pb = b.ptr<float>();
  for (int64_t i = 0; i < c.numel(); ++i) {
    *max_abs = std::max(*max_abs, std::abs(static_cast<double>(pa[i])));
    *max_diff = std::max(*max_diff, std::abs(static_cast<double>(pa[i]) - pb[i]));
  }
}

cv::Mat Blob(const torch::Tensor& t) {
  torch::Tensor c = t.contiguous();
  std::vector<int> dims(c.sizes().begin(), c.sizes().end());
  cv::Mat m(static_cast<int>(dims.size()), dims.data(), CV_32F);
  std::memcpy(m.ptr<float>(), c.data_ptr<float>(), c.numel() * sizeof(float));
  return m;
}

// The per-hand networks: LibTorch on the checkpoint vs OpenCV DNN on the ONNX file, random input
// (batch 3, so the dynamic batch is exercised).
StatusOr<std::pair<double, double>> VerifyHandNet(const std::string& pt, const std::string& onnx, const std::string& format) {
  torch::manual_seed(7);
  cv::dnn::Net net = cv::dnn::readNetFromONNX(onnx);
  double max_abs = 0, max_diff = 0;
  if (format == nn::kLandmarkFormat) {
    GPOS_ASSIGN_OR_RETURN(nn::LoadedLandmarkNet m, nn::LoadLandmarkCheckpoint(pt));
    const int S = m.net_options.input_size;
    torch::Tensor x = torch::rand({3, 3, S, S}) * 255;
    torch::NoGradGuard g;
    torch::Tensor y = m.net->forward(x);
    net.setInput(Blob(x), "crop");
    Compare(y, net.forward("heatmaps"), &max_abs, &max_diff);
  } else {
    GPOS_ASSIGN_OR_RETURN(nn::LoadedPoseNet m, nn::LoadPoseCheckpoint(pt));
    const int S = m.net_options.input_size;
    torch::Tensor x = torch::rand({3, 3, S, S}) * 255, h = torch::rand({3, m.net_options.heatmap_channels, S / 2, S / 2});
    torch::NoGradGuard g;
    nn::PoseNetOutput y = m.net->forward(x, h);
    net.setInput(Blob(x), "crop");
    net.setInput(Blob(h), "heatmaps");
    std::vector<cv::Mat> outs;
    net.forward(outs, std::vector<cv::String>{"pose_mm", "ok_logit", "hagrid_logits", "cam_t"});
    Compare(y.pose_mm, outs[0], &max_abs, &max_diff);
    Compare(y.ok_logit, outs[1], &max_abs, &max_diff);
    Compare(y.hagrid_logits, outs[2], &max_abs, &max_diff);
    Compare(y.cam_t, outs[3], &max_abs, &max_diff);
  }
  return std::make_pair(max_abs, max_diff);
}

}  // namespace

void AddExportCommand(CLI::App& app) {
  auto* cmd = app.add_subcommand("export", "Export a trained model (.pt) to ONNX (.onnx) for OpenCV DNN");
  static std::string model, out;
  static bool verify = true;
  cmd->add_option("--model", model, "trained checkpoint or shipped weights (.pt)")->required();
  cmd->add_option("--out", out, "ONNX file to write (atomically)")->required();
  cmd->add_flag("--verify,!--no-verify", verify,
                "load the ONNX file in OpenCV DNN and compare its output with LibTorch's on a test image")
      ->capture_default_str();
  cmd->footer(
      "Batch-norm is folded into the convolutions; the input normalisation and upsampling stay in\n"
      "the graph; decoding (peaks, NMS, association, patient rule) runs in C++ after it.\n"
      "MobileOne branches are re-parameterised into single convolutions (pose network).\n"
      "Examples:\n"
      "  gpos export --model models/detector.pt --out models/detector.onnx\n"
      "  gpos export --model models/landmarks.pt --out models/landmarks.onnx\n"
      "  gpos export --model models/pose.pt --out models/pose.onnx");
  cmd->callback([] {
    Status s = nn::ExportModelFile(model, out);
    if (!s.ok()) return Fail(s);
    auto sha = Sha256File(out);
    if (!sha.ok()) return Fail(sha.status());
    std::cout << "wrote " << out << " (sha256 " << *sha << ")\n";
    if (!verify) return;
    auto meta = nn::ReadCheckpointMeta(model, "", 0, "model");
    if (!meta.ok()) return Fail(meta.status());
    const std::string format = meta->meta.value("format", "");
    if (format == nn::kLandmarkFormat || format == nn::kPoseFormat) {
      auto r = VerifyHandNet(model, out, format);
      if (!r.ok()) return Fail(r.status());
      const double rel = r->second / std::max(1e-12, r->first);
      std::cout << "verify: max |LibTorch - OpenCV DNN| = " << r->second << " (" << rel
                << " of the largest output), batch 3\n";
      if (rel > 1e-4)
        return Fail(InternalError("export verification failed: relative difference " + std::to_string(rel) + " > 1e-4"));
      return;
    }
    detector::HandDetectorOptions a, b;
    a.model_path = model;
    b.model_path = out;
    auto ta = detector::HandDetector::Create(a);
    if (!ta.ok()) return Fail(ta.status());
    auto tb = detector::HandDetector::Create(b);
    if (!tb.ok()) return Fail(tb.status());
    cv::Mat img(480, 640, CV_8UC3);
    cv::randu(img, 0, 255);
    auto ra = (*ta)->RawOutput(img);
    auto rb = (*tb)->RawOutput(img);
    if (!ra.ok()) return Fail(ra.status());
    if (!rb.ok()) return Fail(rb.status());
    double max_abs = 0, max_diff = 0;
    for (size_t i = 0; i < ra->size(); ++i) {
      max_abs = std::max(max_abs, std::abs(static_cast<double>((*ra)[i])));
      max_diff = std::max(max_diff, std::abs(static_cast<double>((*ra)[i]) - (*rb)[i]));
    }
    const double rel = max_diff / std::max(1e-12, max_abs);
    std::cout << "verify: max |LibTorch - OpenCV DNN| = " << max_diff << " (" << rel << " of the largest output)\n";
    if (rel > 1e-4) return Fail(InternalError("export verification failed: relative difference " + std::to_string(rel) + " > 1e-4"));
  });
}

}  // namespace gpos::cli
