// gpos/pipeline/benchmark_eval.cc: see the header.
#include "gpos/pipeline/benchmark_eval.h"

#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/core/progress.h"
#include "gpos/data/twin.h"
#include "gpos/eval/stats.h"
#include "gpos/io/image_io.h"
#include "gpos/pipeline/draw.h"

namespace gpos::pipeline {

StatusOr<BenchmarkEvalResult> EvaluateBenchmark(const BenchmarkEvalOptions& a) {
  GPOS_ASSIGN_OR_RETURN(data::BenchmarkSet set, data::ReadTwinBenchmark(a.data));
  if (set.frames.empty())
    return InvalidArgumentError("eval benchmark: " + a.data + " has no frames");
  if (a.limit >= 0 && static_cast<int>(set.frames.size()) > a.limit) set.frames.resize(a.limit);
  PipelineOptions po = a.pipeline;
  po.track = false;
  GPOS_ASSIGN_OR_RETURN(std::unique_ptr<Pipeline> pipe, Pipeline::Create(po));
  std::vector<eval::BenchmarkRecord> recs;
  std::map<std::string, std::vector<eval::BenchmarkRecord>> groups;
  std::map<std::string, std::vector<double>> stage_ms;
  std::ofstream results;
  if (!a.results.empty()) {
    results.open(a.results);
    if (!results) return UnavailableError("eval benchmark: cannot write " + a.results);
  }
  double process_ms = 0;
  int drawn = 0;
  std::unique_ptr<ProgressBar> bar;
  if (!a.quiet)
    bar = std::make_unique<ProgressBar>("benchmark", static_cast<int64_t>(set.frames.size()),
                                        "frames");
  for (size_t i = 0; i < set.frames.size(); ++i) {
    const data::BenchmarkFrame& bf = set.frames[i];
    Frame f;
    f.id = static_cast<FrameId>(i);
    f.timestamp = Timestamp::FromSeconds(i / 30.0);
    GPOS_ASSIGN_OR_RETURN(f.color, io::ReadPng(bf.color_path));
    if (f.color.type() != CV_8UC3)
      return InvalidArgumentError("eval benchmark: " + bf.color_path + " is " +
                                  MatTypeName(f.color.type()) + ", expected an 8-bit colour PNG");
    if (!bf.depth_path.empty()) {
      GPOS_ASSIGN_OR_RETURN(f.depth, io::ReadPng(bf.depth_path));
    }
    GPOS_RETURN_IF_ERROR(pipe->SetCalibration(set.camera, bf.T_scanner_from_camera));
    GPOS_ASSIGN_OR_RETURN(FrameResult r, pipe->Process(f));
    process_ms += r.stage_ms["total"];
    for (const auto& [k, v] : r.stage_ms) stage_ms[k].push_back(v);
    eval::BenchmarkRecord rec;
    rec.okay = bf.okay;
    rec.any_hand_detected = !r.hands.empty();
    rec.score = r.max_ok_score;
    rec.truth_px = bf.center_px;
    if (bf.surface_scanner_m) rec.truth_target_mm = MetresToMm(*bf.surface_scanner_m);
    if (bf.center_px) {
      // The hand detection at the truth ring centre, best score first: why a miss was missed.
      const HandResult* at = nullptr;
      for (const HandResult& h : r.hands)
        if (h.det.box.Contains(*bf.center_px, 3.0) && (!at || h.det.score > at->det.score)) at = &h;
      rec.truth_hand_detected = at != nullptr;
      rec.truth_hand_patient = at && at->det.is_patient;
      rec.truth_hand_estimated = at && at->estimated;
    }
    if (r.best_hand >= 0) {
      const HandResult& h = r.hands[r.best_hand];
      rec.ring_px = h.ring_px;
      if (h.target_source == "depth") rec.target_mm = h.target_scanner_mm;
    }
    recs.push_back(rec);
    groups["lighting=" + bf.lighting].push_back(rec);
    groups["gloves=" + bf.gloves].push_back(rec);
    if (results) {
      Json j = r.ToJson();
      j["image"] = bf.color_path;
      j["label"] = bf.okay ? "okay" : "non-okay";
      results << j.dump() << "\n";
    }
    if (!a.draw_dir.empty() && drawn < a.draw) {
      std::filesystem::create_directories(a.draw_dir);
      cv::Mat img = f.color.clone();
      DrawFrameResult(r, &img, pipe->ok_threshold());
      if (bf.center_px)
        cv::drawMarker(img, cv::Point2d(bf.center_px->x(), bf.center_px->y()),
                       cv::Scalar(255, 0, 255), cv::MARKER_CROSS, 10, 1, cv::LINE_AA);
      char name[32];
      std::snprintf(name, sizeof(name), "/%06zu.png", i);
      if (!cv::imwrite(a.draw_dir + name, img))
        return UnavailableError("eval benchmark: cannot write " + a.draw_dir + name);
      ++drawn;
    }
    if (bar) bar->Tick();
  }
  if (bar) bar->Done();
  GPOS_ASSIGN_OR_RETURN(eval::BenchmarkMetrics m,
                        eval::ComputeBenchmarkMetrics(recs, pipe->ok_threshold()));
  Json out = m.ToJson();
  out["fps"] = process_ms > 0 ? 1000.0 * static_cast<double>(recs.size()) / process_ms : 0.0;
  out["data"] = a.data;
  out["threshold"] = pipe->ok_threshold();
  out["pipeline"] = pipe->Describe();
  Json stages = Json::object();
  for (const auto& [k, v] : stage_ms) {
    GPOS_ASSIGN_OR_RETURN(eval::Summary s, eval::Summarize(v));
    stages[k] = Json{{"mean_ms", s.mean}, {"p50_ms", s.p50}, {"p99_ms", s.p99}};
  }
  out["stages"] = stages;
  Json by = Json::object();
  for (const auto& [g, rs] : groups) {
    GPOS_ASSIGN_OR_RETURN(eval::BenchmarkMetrics gm,
                          eval::ComputeBenchmarkMetrics(rs, pipe->ok_threshold()));
    by[g] = gm.ToJson();
  }
  out["by_group"] = by;
  BenchmarkEvalResult res;
  res.metrics = std::move(m);
  res.summary = std::move(out);
  return res;
}

}  // namespace gpos::pipeline
