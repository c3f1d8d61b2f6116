// apps/gpos/cmd_export.cc: `gpos export` — a LibTorch checkpoint to an ONNX model for the
// real-time path (gpos/nn/onnx_export.h).
#include <iostream>

#include "apps/gpos/commands.h"
#include "gpos/core/checksum.h"
#include "gpos/nn/onnx_export.h"
#include "gpos/stages/detector/hand_detector.h"

namespace gpos::cli {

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
      "Example:\n"
      "  gpos export --model models/detector.pt --out models/detector.onnx");
  cmd->callback([] {
    Status s = nn::ExportModelFile(model, out);
    if (!s.ok()) return Fail(s);
    auto sha = Sha256File(out);
    if (!sha.ok()) return Fail(sha.status());
    std::cout << "wrote " << out << " (sha256 " << *sha << ")\n";
    if (!verify) return;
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
