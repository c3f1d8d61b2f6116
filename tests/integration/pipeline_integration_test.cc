// The runtime pipeline end to end on the shipped models: a short benchmark generated here by the
// digital twin (seed 4251, dim light, the same bytes on every machine) clears metric floors that
// the shipped models clear with margin; the OpenCV DNN and LibTorch backends give the same
// detections and gestures; tracks stay stable through a scenario; and bad input (missing or
// tampered models, corrupt frames, missing depth, a wrong calibration) gives a clear error or a
// flagged no-target, never a crash.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>

#include "gpos/core/hand.h"
#include "gpos/core/json.h"
#include "gpos/data/twin.h"
#include "gpos/io/image_io.h"
#include "gpos/pipeline/benchmark_eval.h"
#include "gpos/pipeline/pipeline.h"
#include "gpos/sim/dataset.h"
#include "gpos/sim/sim_source.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::pipeline {
namespace {

namespace fs = std::filesystem;
using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

std::string ModelsDir() {
  const char* src = std::getenv("GPOS_SOURCE_DIR");
  return (fs::path(src ? src : ".") / "models").string();
}

class PipelineIntegrationTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new gpos::testing::TempDir();
    sim::DatasetOptions o;
    o.task = sim::DatasetTask::kBenchmark;
    o.count = 40;
    o.seed = 4251;
    o.domain.lighting = "dim";
    o.out = bench_dir();
    o.quiet = true;
    auto s = sim::WriteDataset(o);
    ASSERT_TRUE(s.ok()) << s.status().ToString();
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  static std::string bench_dir() { return dir_->str() + "/bench"; }

  static Frame LoadFrame(const data::BenchmarkFrame& bf, FrameId id) {
    Frame f;
    f.id = id;
    f.timestamp = Timestamp::FromSeconds(id / 30.0);
    auto c = io::ReadPng(bf.color_path);
    auto d = io::ReadPng(bf.depth_path);
    EXPECT_TRUE(c.ok() && d.ok());
    if (c.ok()) f.color = *c;
    if (d.ok()) f.depth = *d;
    return f;
  }

  static gpos::testing::TempDir* dir_;
};
gpos::testing::TempDir* PipelineIntegrationTest::dir_ = nullptr;

TEST_F(PipelineIntegrationTest, ShortBenchmarkClearsTheFloors) {
  BenchmarkEvalOptions o;
  o.data = bench_dir();
  o.pipeline.models_dir = ModelsDir();
  o.quiet = true;
  GPOS_ASSERT_OK_AND_ASSIGN(BenchmarkEvalResult r, EvaluateBenchmark(o));
  const Json& j = r.summary;
  SCOPED_TRACE(j.dump(2));
  for (const char* k : {"det_rate", "tp_rate", "tn_rate", "rmse_px", "n_okay_localized", "auc", "fps",
                        "target_error_median_mm", "target_error_p95_mm"})
    ASSERT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["n_frames"].get<int>(), 40);
  // Floors below what the shipped models reach on this set (docs/pipeline.md): det 1.0, AUC .85,
  // TP .63, TN .95, ring error median 1.6 px (RMSE 15 px from one frame where a wrong hand scored
  // highest), target error median 5.7 mm.
  EXPECT_GE(j["det_rate"].get<double>(), 0.95);
  EXPECT_GE(j["auc"].get<double>(), 0.75);
  EXPECT_GE(j["tp_rate"].get<double>(), 0.50);
  EXPECT_GE(j["tn_rate"].get<double>(), 0.85);
  EXPECT_LE(j["ring_error_median_px"].get<double>(), 3.0);
  EXPECT_LE(j["rmse_px"].get<double>(), 30.0);
  EXPECT_GE(j["n_okay_localized"].get<int>(), 8);
  ASSERT_FALSE(j["target_error_median_mm"].is_null());
  EXPECT_LE(j["target_error_median_mm"].get<double>(), 12.0);
  EXPECT_GT(j["fps"].get<double>(), 0.0);
  EXPECT_TRUE(j["by_group"].contains("lighting=dim"));
}

TEST_F(PipelineIntegrationTest, OpenCvAndTorchBackendsAgree) {
  GPOS_ASSERT_OK_AND_ASSIGN(data::BenchmarkSet set, data::ReadTwinBenchmark(bench_dir()));
  PipelineOptions po;
  po.models_dir = ModelsDir();
  po.track = false;
  GPOS_ASSERT_OK_AND_ASSIGN(auto cv_pipe, Pipeline::Create(po));
  po.backend = "torch";
  GPOS_ASSERT_OK_AND_ASSIGN(auto torch_pipe, Pipeline::Create(po));
  int hands = 0;
  for (size_t i = 0; i < 12; ++i) {
    const Frame f = LoadFrame(set.frames[i], static_cast<FrameId>(i));
    GPOS_ASSERT_OK(cv_pipe->SetCalibration(set.camera, set.frames[i].T_scanner_from_camera));
    GPOS_ASSERT_OK(torch_pipe->SetCalibration(set.camera, set.frames[i].T_scanner_from_camera));
    GPOS_ASSERT_OK_AND_ASSIGN(FrameResult a, cv_pipe->Process(f));
    GPOS_ASSERT_OK_AND_ASSIGN(FrameResult b, torch_pipe->Process(f));
    ASSERT_EQ(a.detections.size(), b.detections.size()) << "frame " << i;
    ASSERT_EQ(a.hands.size(), b.hands.size()) << "frame " << i;
    for (size_t k = 0; k < a.hands.size(); ++k) {
      const HandResult& x = a.hands[k];
      const HandResult& y = b.hands[k];
      EXPECT_NEAR(x.det.box.x0, y.det.box.x0, 0.05);
      EXPECT_NEAR(x.det.box.y1, y.det.box.y1, 0.05);
      EXPECT_NEAR(x.det.score, y.det.score, 1e-4);
      EXPECT_EQ(x.technician, y.technician);
      ASSERT_EQ(x.estimated, y.estimated);
      if (!x.estimated) continue;
      ++hands;
      EXPECT_EQ(x.ok, y.ok) << "frame " << i << " hand " << k;
      // Each pipeline crops from its own detector's box (equal within 0.05 px), so the OK scores
      // differ by more than the networks' own 1e-4: 5.0e-4 at most over 200 dim frames
      // (docs/pipeline.md), 3.3e-4 here. The decisions must agree (above).
      EXPECT_NEAR(x.est.ok_prob, y.est.ok_prob, 2e-3);
      EXPECT_NEAR((x.ring_px - y.ring_px).norm(), 0.0, 0.02);
      EXPECT_EQ(x.target_source, y.target_source);
    }
    EXPECT_EQ(a.best_hand, b.best_hand);
  }
  EXPECT_GT(hands, 6);
}

TEST_F(PipelineIntegrationTest, TrackIdIsStableWhileTheOkHandIsHeld) {
  // ok_hold: the technician's OK hand is in view for 4 s; over the hold (1.5-3.5 s) the OK hand
  // keeps one track id on (almost) every frame.
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, sim::SimFrameSource::Open("ok_hold?seed=3", 2));
  PipelineOptions po;
  po.models_dir = ModelsDir();
  GPOS_ASSERT_OK_AND_ASSIGN(auto pipe, Pipeline::Create(po));
  GPOS_ASSERT_OK(pipe->SetCalibration(src->camera(), src->T_scanner_from_camera()));
  std::map<int64_t, int> ok_ids;
  int ok_frames = 0, frames = 0;
  while (true) {
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    if (!f) break;
    const double t = f->timestamp.seconds();
    if (t > 3.5) break;
    if (t < 1.5 || (++frames % 3) != 0) continue;  // every third frame of the hold
    GPOS_ASSERT_OK_AND_ASSIGN(FrameResult r, pipe->Process(*f));
    if (r.best_hand >= 0 && r.hands[r.best_hand].ok) {
      ++ok_frames;
      ++ok_ids[r.hands[r.best_hand].track_id];
    }
  }
  ASSERT_GE(ok_frames, 10);
  int most = 0;
  for (const auto& [id, n] : ok_ids) most = std::max(most, n);
  EXPECT_GE(most, ok_frames * 9 / 10) << ok_ids.size() << " ids";
}

TEST_F(PipelineIntegrationTest, DualCropsKeepTheLowerScoreAndTheHigher) {
  // ok_hold seed 3 before and over its hold, the same frames through three pipelines: the
  // detector's crops, refine_crops and dual_crops. Each dual-crop hand's two scores are the other
  // two pipelines' (the same crops, the same models); its OK score is the lower, ok_score_either
  // the higher. Without dual_crops ok_score_either is the OK score itself. Frames where no hand
  // shows the OK on the detector's crop skip the refined crops. Two more dual-crop pipelines take
  // the keypoints from the detector's crop and from the mean of the two (dual_keypoints): their
  // keypoints are the first pipeline's and the mean of the first two, their scores the third's.
  std::vector<std::unique_ptr<Pipeline>> pipes;
  for (int mode = 0; mode < 5; ++mode) {
    PipelineOptions po;
    po.models_dir = ModelsDir();
    po.dedup_min_iou = 0;  // the same hands in all of them, whatever their keypoints
    po.refine_crops = mode == 1;
    po.dual_crops = mode >= 2;
    if (mode == 3) po.dual_keypoints = PipelineOptions::DualKeypoints::kDetector;
    if (mode == 4) po.dual_keypoints = PipelineOptions::DualKeypoints::kMean;
    GPOS_ASSERT_OK_AND_ASSIGN(auto pipe, Pipeline::Create(po));
    pipes.push_back(std::move(pipe));
  }
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, sim::SimFrameSource::Open("ok_hold?seed=3", 2));
  for (auto& p : pipes) GPOS_ASSERT_OK(p->SetCalibration(src->camera(), src->T_scanner_from_camera()));
  int processed = 0, dual_hands = 0, differ = 0, skipped = 0, keypoints_differ = 0;
  // 1.05-1.25 s: the technician's hand on its way in (scored 0.05-0.17, no OK yet), then the hold.
  while (processed < 20) {
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    ASSERT_TRUE(f.has_value());
    const double t = f->timestamp.seconds();
    if (!((t >= 1.05 && t < 1.25) || t >= 2.0)) continue;
    std::vector<FrameResult> r;
    for (auto& p : pipes) {
      GPOS_ASSERT_OK_AND_ASSIGN(FrameResult x, p->Process(*f));
      r.push_back(std::move(x));
    }
    ASSERT_EQ(r[0].hands.size(), r[2].hands.size());
    ASSERT_EQ(r[1].hands.size(), r[2].hands.size());
    ASSERT_EQ(r[3].hands.size(), r[2].hands.size());
    ASSERT_EQ(r[4].hands.size(), r[2].hands.size());
    // The refined crops are cut exactly in the frames where a technician hand shows the OK on its
    // detector's crop (no track is held here).
    bool any_ok = false;
    for (const HandResult& h : r[0].hands) any_ok = any_ok || (h.technician && h.est.ok_prob >= pipes[0]->ok_threshold());
    EXPECT_EQ(r[2].refined_pass_skipped, !any_ok) << "frame " << f->id;
    skipped += r[2].refined_pass_skipped;
    for (size_t i = 0; i < r[2].hands.size(); ++i) {
      const HandResult &plain = r[0].hands[i], &refined = r[1].hands[i], &dual = r[2].hands[i];
      ASSERT_EQ(plain.estimated, dual.estimated);
      if (!dual.estimated) continue;
      EXPECT_DOUBLE_EQ(plain.ok_score_either(), plain.est.ok_prob);
      EXPECT_DOUBLE_EQ(refined.ok_score_either(), refined.est.ok_prob);
      EXPECT_FALSE(std::isfinite(plain.ok_score_detector_crop));
      ASSERT_TRUE(std::isfinite(dual.ok_score_detector_crop)) << "frame " << f->id;
      EXPECT_NEAR(dual.ok_score_detector_crop, plain.est.ok_prob, 1e-6) << "frame " << f->id;
      EXPECT_EQ(dual.crop_refined, refined.crop_refined && !r[2].refined_pass_skipped);
      if (!dual.crop_refined) {
        EXPECT_NEAR(dual.est.ok_prob, plain.est.ok_prob, 1e-6);
        EXPECT_DOUBLE_EQ(dual.ok_score_either(), dual.est.ok_prob);
        continue;
      }
      ++dual_hands;
      EXPECT_NEAR(dual.ok_score_refined_crop, refined.est.ok_prob, 1e-6) << "frame " << f->id;
      EXPECT_DOUBLE_EQ(dual.est.ok_prob, std::min(dual.ok_score_detector_crop, dual.ok_score_refined_crop));
      EXPECT_DOUBLE_EQ(dual.ok_score_either(), std::max(dual.ok_score_detector_crop, dual.ok_score_refined_crop));
      EXPECT_EQ(dual.ok, dual.est.ok_prob >= pipes[2]->ok_threshold());
      differ += std::abs(dual.ok_score_detector_crop - dual.ok_score_refined_crop) > 1e-3;
      // The keypoints: the refined crop's, the detector crop's, or their mean; the scores the same.
      const HandResult &from_detector = r[3].hands[i], &from_mean = r[4].hands[i];
      EXPECT_EQ(dual.keypoints_crop, "refined");
      EXPECT_EQ(from_detector.keypoints_crop, "detector");
      EXPECT_EQ(from_mean.keypoints_crop, "mean");
      for (const HandResult* x : {&from_detector, &from_mean}) {
        EXPECT_DOUBLE_EQ(x->est.ok_prob, dual.est.ok_prob);
        EXPECT_DOUBLE_EQ(x->ok_score_either(), dual.ok_score_either());
        EXPECT_EQ(x->crop_box.x0, dual.crop_box.x0);
        EXPECT_EQ(x->crop_box.y1, dual.crop_box.y1);
      }
      double most = 0;
      for (int k = 0; k < kNumHandKeypoints; ++k) {
        const Vec2d& a = plain.est.keypoints_frame_px[k];
        const Vec2d& b = refined.est.keypoints_frame_px[k];
        EXPECT_LT((dual.est.keypoints_frame_px[k] - b).norm(), 1e-3) << "keypoint " << k;
        EXPECT_LT((from_detector.est.keypoints_frame_px[k] - a).norm(), 1e-3) << "keypoint " << k;
        EXPECT_LT((from_mean.est.keypoints_frame_px[k] - 0.5 * (a + b)).norm(), 1e-3) << "keypoint " << k;
        most = std::max(most, (a - b).norm());
      }
      keypoints_differ += most > 0.5;
      EXPECT_LT((from_mean.ring_px - RingCentre(from_mean.est.keypoints_frame_px)).norm(), 1e-9);
      EXPECT_LT((from_detector.ring_px - plain.ring_px).norm(), 1e-3);
    }
    // The image-level score is the operator's: the lower of each hand's two.
    EXPECT_LE(r[2].max_ok_score, std::max(r[0].max_ok_score, r[1].max_ok_score) + 1e-9);
    ++processed;
  }
  EXPECT_GE(dual_hands, 10) << "of 20 frames, 12 or more with the OK hand";
  EXPECT_GE(skipped, 1) << "no frame without an OK: the skip is not tested";
  EXPECT_LE(skipped, 10);
  EXPECT_GE(differ, 1) << "the two crops never scored apart: the test would not see a swap";
  EXPECT_GE(keypoints_differ, 1) << "the two crops' keypoints never half a pixel apart: a swap would pass";
}

TEST_F(PipelineIntegrationTest, CropsFromKeypointsRefineAndFollowTheHand) {
  // ok_hold seed 3 over its hold: with refine_crops every estimated hand is cut again from its own
  // keypoints; with track_crops a hand of the previous processed frame is cut from its keypoints
  // there, except after a skipped frame or a Reset. The OK hand stays OK either way.
  for (int mode = 0; mode < 2; ++mode) {
    SCOPED_TRACE(mode == 0 ? "refine_crops" : "track_crops");
    GPOS_ASSERT_OK_AND_ASSIGN(auto src, sim::SimFrameSource::Open("ok_hold?seed=3", 2));
    PipelineOptions po;
    po.models_dir = ModelsDir();
    po.dual_crops = false;  // one crop per hand: the refined one, or the tracked one
    po.refine_crops = mode == 0;
    po.track_crops = mode == 1;
    if (mode == 1) {  // with one hand, one result and track continuation: their invariants below
      po.dedup_min_iou = 0.5;
      po.continue_threshold = 0.15f;
    }
    GPOS_ASSERT_OK_AND_ASSIGN(auto pipe, Pipeline::Create(po));
    std::map<int64_t, int> hits;  // per track id, frames seen before this one
    GPOS_ASSERT_OK(pipe->SetCalibration(src->camera(), src->T_scanner_from_camera()));
    int processed = 0, ok_frames = 0, tracked = 0, refined = 0;
    while (true) {
      GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
      if (!f) break;
      const double t = f->timestamp.seconds();
      if (t < 2.0) continue;
      if (processed == 12) {
        pipe->Skip(*f);  // the duty cycle skips one: the next crops come from the detector
        ++processed;
        continue;
      }
      if (processed == 20) pipe->Reset();
      GPOS_ASSERT_OK_AND_ASSIGN(FrameResult r, pipe->Process(*f));
      for (const HandResult& h : r.hands) {
        if (!h.estimated) continue;
        EXPECT_GE(IoU(h.crop_box, h.det.box), po.refine_min_iou) << "frame " << f->id;
        const bool first = processed == 0 || processed == 13 || processed == 20;
        if (mode == 1 && first) {
          EXPECT_FALSE(h.crop_tracked) << "frame " << f->id;
        }
        if (mode == 0) {
          EXPECT_FALSE(h.crop_tracked);
        }
        tracked += h.crop_tracked;
        refined += h.crop_refined;
      }
      std::vector<HandKeypoints2d> kps;
      for (const HandResult& h : r.hands) {
        if (h.det.weak) {  // only ever continuing an established technician track
          EXPECT_EQ(mode, 1);
          EXPECT_TRUE(h.technician);
          EXPECT_GE(hits[h.track_id], po.tracker.established_hits) << "frame " << f->id;
        }
        if (h.estimated) kps.push_back(h.est.keypoints_frame_px);
      }
      if (mode == 1) {
        for (bool dup : DuplicateHands(kps, po.dedup_min_iou)) EXPECT_FALSE(dup) << "frame " << f->id;
      }
      for (const HandResult& h : r.hands) ++hits[h.track_id];
      ok_frames += r.best_hand >= 0 && r.hands[r.best_hand].ok;
      if (++processed == 26) break;
    }
    EXPECT_GE(ok_frames, 20) << "of 25 processed frames";
    if (mode == 0) {
      EXPECT_GE(refined, 25);
    } else {
      EXPECT_GE(tracked, 20);
    }
  }
  PipelineOptions bad;
  bad.models_dir = ModelsDir();
  bad.refine_min_iou = 1.5;
  EXPECT_THAT(Pipeline::Create(bad).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("refine min IoU")));
}

TEST_F(PipelineIntegrationTest, HeldCropsCarryTheHeldHandThroughDetectorMissesAndEndWithItsOk) {
  // ok_hold seed 3: the OK is held from 1.8 s for 4 s, then withdrawn. The OK hand's track is held
  // (as the run loop does in a hold-to-run motion) from 2.5 s. A frame in which the detector cannot
  // see that hand (everything outside the hand's crop painted over with the frame's mean colour)
  // still estimates it, from its keypoints in the frame before, with its track; a frame the
  // detector sees it in does not add a second one; once the OK has gone no held crop is OK and the
  // held crops end.
  GPOS_ASSERT_OK_AND_ASSIGN(auto src, sim::SimFrameSource::Open("ok_hold?seed=3", 2));
  PipelineOptions po;
  po.models_dir = ModelsDir();
  ASSERT_TRUE(po.held_crops);  // the default
  // The hand alone in a painted frame still scores 0.36-0.42 with the detector, on the hold 0.5-0.7:
  // a threshold between the two makes the painted frames the detector's misses.
  po.detector_threshold = 0.45f;
  GPOS_ASSERT_OK_AND_ASSIGN(auto pipe, Pipeline::Create(po));
  GPOS_ASSERT_OK(pipe->SetCalibration(src->camera(), src->T_scanner_from_camera()));
  std::map<int64_t, int> ok_ids;
  std::optional<int64_t> held;
  std::optional<Box2d> last_box;  // the held hand's keypoint box in the last frame
  int held_crops = 0, painted = 0, painted_held = 0, painted_ok = 0, late_held = 0, late_frames = 0, last_ok_frame = -1;
  bool ok_gone = false;
  while (true) {
    GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
    if (!f) break;
    const double t = f->timestamp.seconds();
    if (t < 2.0) continue;
    if (t > 7.5) break;
    bool truth_ok = false;
    if (auto tr = src->TruthForLastFrame())
      for (const Json& h : (*tr)["hands"]) truth_ok = truth_ok || h.value("is_ok", false);
    if (truth_ok) last_ok_frame = static_cast<int>(f->id);
    ok_gone = !truth_ok && last_ok_frame >= 0 && f->id > last_ok_frame + 15;  // 0.5 s after the OK
    if (!held && t >= 2.5) {
      int most = 0;
      for (const auto& [id, n] : ok_ids)
        if (n > most) most = n, held = id;
      ASSERT_TRUE(held) << "no OK hand in 2.0-2.5 s";
      pipe->SetHeldTrack(held);
      ASSERT_EQ(pipe->held_track(), held);
    }
    const bool paint = held && last_box && t >= 3.0 && t < 3.5 && (f->id % 3) == 0;
    if (paint) {  // the detector's view: only the held hand's crop is left
      const cv::Scalar mean = cv::mean(f->color);
      cv::Mat painted_color(f->color.size(), f->color.type(), mean);
      const Box2d b = *last_box;
      const double pad = 0.25 * std::max(b.width(), b.height());
      const cv::Rect roi = cv::Rect(cv::Point(int(b.x0 - pad), int(b.y0 - pad)), cv::Point(int(b.x1 + pad), int(b.y1 + pad))) &
                           cv::Rect(0, 0, f->color.cols, f->color.rows);
      f->color(roi).copyTo(painted_color(roi));
      f->color = painted_color;
      ++painted;
    }
    GPOS_ASSERT_OK_AND_ASSIGN(FrameResult r, pipe->Process(*f));
    std::map<int64_t, int> per_track;
    bool seen_held = false;
    for (const HandResult& h : r.hands) {
      ++per_track[h.track_id];
      if (h.held_crop) {
        ++held_crops;
        EXPECT_TRUE(held) << "frame " << f->id;
        EXPECT_EQ(h.track_id, held.value_or(-1)) << "frame " << f->id;
        EXPECT_TRUE(h.technician && h.estimated && h.det.weak) << "frame " << f->id;
        EXPECT_EQ(h.det.score, 0.f);
        if (ok_gone) {
          EXPECT_FALSE(h.ok) << "frame " << f->id << ": a held crop OK after the OK had gone";
          ++late_held;
        }
        painted_held += paint;
        painted_ok += paint && h.ok;
      }
      if (held && h.track_id == *held && h.estimated) {
        seen_held = true;
        last_box = BoundingBox(std::vector<Vec2d>(h.est.keypoints_frame_px.begin(), h.est.keypoints_frame_px.end()));
      }
    }
    for (const auto& [id, n] : per_track) EXPECT_EQ(n, 1) << "track " << id << " twice in frame " << f->id;
    if (!held && r.best_hand >= 0 && r.hands[r.best_hand].ok) ++ok_ids[r.hands[r.best_hand].track_id];
    if (!seen_held) last_box.reset();
    late_frames += ok_gone;
  }
  ASSERT_GE(painted, 4);
  EXPECT_GE(painted_held, painted * 3 / 4) << "of " << painted << " frames without the hand's surroundings";
  EXPECT_GE(painted_ok, painted_held * 3 / 4) << "held crops of the held OK that were OK";
  ASSERT_GE(late_frames, 15);
  EXPECT_LE(late_held, 2) << "held crops after the OK had gone";
  pipe->SetHeldTrack(std::nullopt);
  EXPECT_FALSE(pipe->held_track());
  PipelineOptions bad;
  bad.models_dir = ModelsDir();
  bad.held_max_drift = 0;
  EXPECT_THAT(Pipeline::Create(bad).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("held max drift")));
  bad.held_max_drift = 0.5;
  bad.held_min_ok = 1.5;
  EXPECT_THAT(Pipeline::Create(bad).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("held min OK")));
}

TEST_F(PipelineIntegrationTest, PatientMarkedHandsAreEstimatedWhenATechnicianShowsTheOk) {
  // two_ok seed 100137 (a scene of the seed-113 negative batch that moved before this rule): two
  // technicians hold the OK at once; the association marks the second one's hand, held over the
  // patient, the patient's. In a frame where a technician hand shows the OK, the patient-marked
  // hands go through the hand models too (max_patient_hands), and the mislabelled one shows its OK
  // raised off the body, which the workflow counts as a second operator (confirmation_test). In a
  // frame without a technician OK they are not estimated (no cost), and never are the best hand.
  for (int patient_hands : {4, 0}) {
    SCOPED_TRACE("max_patient_hands " + std::to_string(patient_hands));
    GPOS_ASSERT_OK_AND_ASSIGN(auto src, sim::SimFrameSource::Open("two_ok?seed=100137", 2));
    PipelineOptions po;
    po.models_dir = ModelsDir();
    po.max_patient_hands = patient_hands;
    GPOS_ASSERT_OK_AND_ASSIGN(auto pipe, Pipeline::Create(po));
    GPOS_ASSERT_OK(pipe->SetCalibration(src->camera(), src->T_scanner_from_camera()));
    int frames = 0, ok_frames = 0, raised_patient_ok = 0, idle_frames = 0;
    while (true) {
      GPOS_ASSERT_OK_AND_ASSIGN(std::optional<Frame> f, src->Next());
      if (!f) break;
      const double t = f->timestamp.seconds();
      if (t > 4.5) break;
      if ((++frames % 3) != 0 || (t > 1.0 && t < 2.5)) continue;  // before the OK, and in the hold
      GPOS_ASSERT_OK_AND_ASSIGN(FrameResult r, pipe->Process(*f));
      bool technician_ok = false;
      int patient_estimated = 0;
      for (const HandResult& h : r.hands) {
        if (h.technician) technician_ok = technician_ok || (h.estimated && h.ok);
        if (h.technician || !h.estimated) continue;
        ++patient_estimated;
        EXPECT_FALSE(h.held_crop);
        if (h.ok && h.hand_height_mm && *h.hand_height_mm >= 30.0) ++raised_patient_ok;
      }
      if (r.best_hand >= 0) { EXPECT_TRUE(r.hands[r.best_hand].technician) << "frame " << f->id; }
      if (!technician_ok || patient_hands == 0) {
        EXPECT_EQ(patient_estimated, 0) << "frame " << f->id;
      } else {
        EXPECT_EQ(patient_estimated, std::min(r.n_patient, patient_hands)) << "frame " << f->id;
      }
      ok_frames += technician_ok;
      idle_frames += t <= 1.0 && !technician_ok;
    }
    EXPECT_GE(idle_frames, 8) << "frames before the OK";
    ASSERT_GE(ok_frames, 15) << "frames 2.5-4.5 s with a technician's OK";
    if (patient_hands > 0) {
      EXPECT_GE(raised_patient_ok, ok_frames / 3) << "the second technician's OK, marked the patient's";
    } else {
      EXPECT_EQ(raised_patient_ok, 0);
    }
  }
  PipelineOptions bad;
  bad.models_dir = ModelsDir();
  bad.max_patient_hands = -1;
  EXPECT_THAT(Pipeline::Create(bad).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("max patient hands")));
}

TEST_F(PipelineIntegrationTest, MissingDepthOrCalibrationGivesAFlaggedNoTarget) {
  GPOS_ASSERT_OK_AND_ASSIGN(data::BenchmarkSet set, data::ReadTwinBenchmark(bench_dir()));
  PipelineOptions po;
  po.models_dir = ModelsDir();
  po.track = false;
  GPOS_ASSERT_OK_AND_ASSIGN(auto pipe, Pipeline::Create(po));
  size_t i = 0;
  while (i < set.frames.size() && !set.frames[i].okay) ++i;
  ASSERT_LT(i, set.frames.size());
  Frame f = LoadFrame(set.frames[i], 1);
  f.depth = cv::Mat();  // an RGB-only source
  GPOS_ASSERT_OK(pipe->SetCalibration(set.camera, set.frames[i].T_scanner_from_camera));
  GPOS_ASSERT_OK_AND_ASSIGN(FrameResult r, pipe->Process(f));
  int estimated = 0;
  for (const HandResult& h : r.hands) {
    if (!h.estimated) continue;
    ++estimated;
    EXPECT_FALSE(h.target_scanner_mm.has_value());
    EXPECT_EQ(h.target_source, "none");
    EXPECT_THAT(h.no_target_reason, HasSubstr("depth"));
  }
  EXPECT_GT(estimated, 0);
  // Depth all holes: the same.
  Frame g = LoadFrame(set.frames[i], 2);
  g.depth.setTo(0);
  GPOS_ASSERT_OK_AND_ASSIGN(FrameResult r2, pipe->Process(g));
  for (const HandResult& h : r2.hands)
    if (h.estimated) {
      EXPECT_FALSE(h.target_scanner_mm.has_value());
    }
  // No calibration: hands found, no target, says why.
  GPOS_ASSERT_OK(pipe->SetCalibration(set.camera, std::nullopt));
  GPOS_ASSERT_OK_AND_ASSIGN(FrameResult r3, pipe->Process(LoadFrame(set.frames[i], 3)));
  for (const HandResult& h : r3.hands)
    if (h.estimated) {
      EXPECT_THAT(h.no_target_reason, HasSubstr("calibration"));
    }
}

TEST_F(PipelineIntegrationTest, BadInputGivesClearErrors) {
  PipelineOptions po;
  po.models_dir = dir_->str() + "/no_such_models";
  EXPECT_THAT(Pipeline::Create(po).status(), StatusIs(StatusCode::kNotFound, HasSubstr("no_such_models")));

  // A models folder without a manifest: checksums cannot be checked.
  const fs::path bare = fs::path(dir_->str()) / "bare_models";
  fs::create_directories(bare);
  for (const char* f : {"detector.onnx", "landmarks.onnx", "pose.onnx"})
    fs::copy_file(fs::path(ModelsDir()) / f, bare / f, fs::copy_options::overwrite_existing);
  po.models_dir = bare.string();
  EXPECT_THAT(Pipeline::Create(po).status(), StatusIs(StatusCode::kNotFound, HasSubstr("manifest.json")));

  // A manifest whose checksum does not match the file.
  GPOS_ASSERT_OK_AND_ASSIGN(Json manifest, ReadJsonFile(ModelsDir() + "/manifest.json"));
  for (Json& e : manifest["models"])
    if (e["name"] == "landmarks") e["files"]["onnx"]["sha256"] = std::string(64, '0');
  GPOS_ASSERT_OK(WriteJsonFile((bare / "manifest.json").string(), manifest));
  EXPECT_THAT(Pipeline::Create(po).status(), StatusIs(StatusCode::kDataLoss, HasSubstr("landmarks.onnx")));

  po.models_dir = ModelsDir();
  GPOS_ASSERT_OK_AND_ASSIGN(auto pipe, Pipeline::Create(po));
  GPOS_ASSERT_OK_AND_ASSIGN(data::BenchmarkSet set, data::ReadTwinBenchmark(bench_dir()));
  GPOS_ASSERT_OK(pipe->SetCalibration(set.camera, set.frames[0].T_scanner_from_camera));
  Frame f = LoadFrame(set.frames[0], 7);
  Frame gray = f;
  cv::cvtColor(f.color, gray.color, cv::COLOR_BGR2GRAY);
  EXPECT_THAT(pipe->Process(gray).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("frame 7")));
  Frame empty = f;
  empty.color = cv::Mat();
  EXPECT_THAT(pipe->Process(empty).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("no colour")));
  Frame small = f;
  cv::resize(f.color, small.color, cv::Size(320, 240));
  cv::resize(f.depth, small.depth, cv::Size(320, 240), 0, 0, cv::INTER_NEAREST);
  EXPECT_THAT(pipe->Process(small).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("calibrated camera")));
  Frame bad_depth = f;
  f.depth.convertTo(bad_depth.depth, CV_32F);
  EXPECT_THAT(pipe->Process(bad_depth).status(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("CV_32FC1")));
  // A calibration that is not a rigid transform.
  Isometry3d T = set.frames[0].T_scanner_from_camera;
  T.matrix()(0, 0) = 2.0;
  EXPECT_THAT(pipe->SetCalibration(set.camera, T), StatusIs(StatusCode::kInvalidArgument, HasSubstr("orthonormal")));
}

}  // namespace
}  // namespace gpos::pipeline
