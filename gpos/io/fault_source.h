// gpos/io/fault_source.h: a frame source that injects the camera and depth faults of SAFETY.md's
// "Fault matrix to test" into any other source (the twin, a recording, a live camera), so the
// camera health monitor (gpos/workflow/camera_health.h), the depth checks and the confirmation
// machine can be tested against them in the loop.
//
// The spec (ParseFaultSpec), KIND@START[-END][:AMOUNT], times in seconds of SCENARIO TIME = the
// inner frame's capture time minus the first inner frame's (the twin's own time, which starts at
// 0). The fault acts on inner frames with START <= t < END (END open when absent):
//   dropout@2.5[-4]      no frames arrive: the frames are read from the inner source (so its
//                        timeline goes on) and thrown away; the first frame after END arrives at
//                        its own capture time, so the caller sees the gap in the arrival times.
//                        With an open END the stream ENDS at the first dropped frame (Next()
//                        returns end-of-stream without reading further): a run loop on virtual
//                        time must keep ticking (Check / Tick) past the last arrival to see the
//                        silence.
//   freeze@2.5           a frozen driver: the last frame before START (the first frame in the
//                        window when there is none) is delivered again and again with the new
//                        frames' ids and timestamps; its pixels are byte-identical (same
//                        FrameFingerprint).
//   delay@2.5:200ms      frames unchanged, but arrival() = capture + 200 ms ("1s" etc.); after
//                        the window the backlog arrives at once (arrivals never go back).
//   rate@2.5:5fps        only 5 frames per second are delivered (of 30: every 6th, the first at
//                        START), the others thrown away.
//   loss@0:30%           each frame is thrown away with probability 0.3 (seeded: spec.seed).
//   timeback@3[:500ms]   the capture times step back by AMOUNT (default 0.5 s) at START and stay
//                        back until END (a stepped camera clock); arrival() is the true time.
//   timejump@3:2s        the capture times jump forward by AMOUNT from START until END.
//   desync@2:66ms        the depth image comes from the latest inner frame at least 66 ms older
//                        (the oldest buffered one at the start of the stream);
//                        last_depth_capture() returns that frame's capture time.
//   holes@0[:30%]        depth zeroed in discs: random discs of 10-40 px radius (seeded per frame
//                        from spec.seed and the frame id) until AMOUNT (default 30 %) of the
//                        image is covered, plus a disc of kRingHoleRadiusPx around every ring
//                        centre the inner source's truth knows (TruthForLastFrame(): the twin's
//                        "center_px" and each "hands"[i]."ring_center_px", [x, y] pixels).
//   noise@0:5x           the depth noise multiplied by 5: Gaussian noise of std
//                        sqrt(5^2 - 1) * sigma(z) is added (independent of the sensor's own noise
//                        sigma(z), so the total std is 5 sigma(z)), sigma(z) =
//                        kDepthNoiseSigmaAt1mMm * z^2 (z in m; the twin's depth sensor model,
//                        gpos/sim/sensor.h: 1.5 mm at 1 m, 6 mm at 2 m); rounded to mm, seeded
//                        per frame; 0 (no reading) stays 0.
//   bias@0:3%            depth scaled by 1 + 0.03 (rounded to mm; "-2%" scales by 0.98).
//   none                 no fault (a pass-through).
// Frames outside the window pass unchanged. Colour is changed only by freeze; depth by freeze,
// desync, holes, noise and bias. Ids are never changed (dropped frames leave gaps in the ids, as a
// real driver's counter would).
//
// Inputs: the inner source (owned) and a FaultSpec; Next() as any FrameSource.
// Outputs: the faulted frames; arrival() = when the last frame was "delivered", on the same clock
// as the frame timestamps (the true capture time, + AMOUNT for delay): a caller on virtual time
// sets now = arrival(); last_depth_capture() = the capture time of the last frame's depth image
// (the frame's own timestamp unless desync; nullopt without depth).
// Everything else (camera, extrinsics, truth, has_depth) forwards to the inner source; truth is the
// inner source's for the delivered frame's time (also for freeze and desync: the scene, not the
// stale pixels). frame_count() is unknown (nullopt) for the dropping faults. inner() reaches the
// wrapped source (e.g. a sim::SimFrameSource, for SetTable). Faults combine by wrapping twice.
// Failure modes: a bad spec is InvalidArgument from ParseFaultSpec / Create, naming the spec and
// listing the valid forms; the inner source's errors pass through. Not thread-safe.
//
//   GPOS_ASSIGN_OR_RETURN(FaultSpec spec, io::ParseFaultSpec("delay@2.5:200ms"));
//   GPOS_ASSIGN_OR_RETURN(auto src, io::FaultyFrameSource::Create(std::move(inner), spec));
//   while (true) {
//     GPOS_ASSIGN_OR_RETURN(std::optional<Frame> f, src->Next());
//     if (!f) break;
//     Timestamp now = src->arrival();
//     health.OnFrame({f->id, f->timestamp, src->last_depth_capture(), now, FrameFingerprint(*f)});
//   }
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <random>
#include <string>

#include "gpos/io/frame_source.h"

namespace gpos::io {

enum class CameraFault {
  kNone,
  kDropout,
  kFreeze,
  kDelay,
  kRateDrop,
  kFrameLoss,
  kTimeBack,
  kTimeJump,
  kDesync,
  kDepthHoles,
  kDepthNoise,
  kDepthBias
};
// The spec keyword: "none", "dropout", "freeze", "delay", "rate", "loss", "timeback", "timejump",
// "desync", "holes", "noise", "bias".
const char* CameraFaultName(CameraFault k);

constexpr double kFaultOpenEnd = 1e9;           // end_s at or above this: open (no END)
constexpr double kDepthNoiseSigmaAt1mMm = 1.5;  // sensor noise sigma(z) = k z^2 (gpos/sim/sensor.h)
constexpr int kRingHoleRadiusPx = 25;           // holes at the ring (the depth disc is <= 12 px)

struct FaultSpec {
  CameraFault kind = CameraFault::kNone;
  double start_s = 0;            // scenario time, s; >= 0
  double end_s = kFaultOpenEnd;  // > start_s; >= kFaultOpenEnd = open
  // delay / timeback / timejump / desync: seconds; rate: FPS; loss / holes: probability or
  // fraction 0..1; noise: factor >= 1; bias: relative scale (0.03 = +3 %).
  double amount = 0;
  uint64_t seed = 1;  // loss, holes, noise (not part of the string form)
  bool open_end() const { return end_s >= kFaultOpenEnd; }
  Status Validate() const;  // per-kind ranges, message as ParseFaultSpec's
};

// "dropout@2.5", "freeze@2.5-4.0", "delay@2.5:200ms", "delay@2.5:1s", "rate@2.5:5fps",
// "loss@0:30%", "timeback@3", "timeback@3:200ms", "timejump@3:2s", "desync@2:66ms", "holes@0",
// "holes@0:50%", "noise@0:5x", "bias@0:3%", "bias@0:-2%", "none". Times may carry an "s".
StatusOr<FaultSpec> ParseFaultSpec(const std::string& s);
// The canonical string: ParseFaultSpec(FaultSpecToString(x)) == x except for seed (durations
// under 1 s in ms: "delay@2.5:200ms"; fractions in %: "loss@0:30%").
std::string FaultSpecToString(const FaultSpec& spec);
// The valid forms, for help texts and error messages.
std::string FaultSpecForms();

class FaultyFrameSource : public FrameSource {
 public:
  static StatusOr<std::unique_ptr<FaultyFrameSource>> Create(std::unique_ptr<FrameSource> inner,
                                                             const FaultSpec& spec);

  StatusOr<std::optional<Frame>> Next() override;
  const PinholeCamera& camera() const override { return inner_->camera(); }
  std::optional<Isometry3d> T_scanner_from_camera() const override {
    return inner_->T_scanner_from_camera();
  }
  std::string description() const override;  // "<inner> with fault delay@2.5:200ms"
  bool has_depth() const override { return inner_->has_depth(); }
  std::optional<int64_t> frame_count() const override;
  bool has_truth() const override { return inner_->has_truth(); }
  std::optional<Json> TruthForLastFrame() const override { return inner_->TruthForLastFrame(); }

  // When the last delivered frame arrived (same clock as frame timestamps; see the top).
  Timestamp arrival() const { return arrival_; }
  // Capture time of the last delivered frame's depth image; nullopt when it has none.
  std::optional<Timestamp> last_depth_capture() const { return last_depth_capture_; }
  // Whether the fault acted on the last delivered frame (it was in the window).
  bool last_faulted() const { return last_faulted_; }
  // Inner frames thrown away so far (dropout, rate, loss).
  int64_t frames_dropped() const { return dropped_; }
  FrameSource* inner() { return inner_.get(); }
  const FrameSource* inner() const { return inner_.get(); }
  const FaultSpec& spec() const { return spec_; }

 private:
  FaultyFrameSource(std::unique_ptr<FrameSource> inner, const FaultSpec& spec);
  void ApplyHoles(Frame& f) const;
  void ApplyNoise(Frame& f) const;
  void ApplyBias(Frame& f) const;

  std::unique_ptr<FrameSource> inner_;
  FaultSpec spec_;
  int64_t start_us_, end_us_, amount_us_;
  std::optional<Timestamp> first_t_;
  bool ended_ = false;
  Timestamp arrival_;
  bool have_arrival_ = false;
  std::optional<Timestamp> last_depth_capture_;
  bool last_faulted_ = false;
  int64_t dropped_ = 0;
  std::mt19937_64 loss_rng_;
  int64_t last_rate_slot_ = -1;
  Frame good_;                   // freeze: the last frame before the window
  std::optional<Frame> frozen_;  // freeze: the image being repeated
  std::deque<std::pair<Timestamp, cv::Mat>> depth_history_;  // desync
};

}  // namespace gpos::io
