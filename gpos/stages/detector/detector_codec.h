// gpos/stages/detector/detector_codec.h: the detector's dense target layout, shared by training
// (Encode) and the runtime (Decode). One object owns the input size, the output stride and the
// scales, as MMPose's codecs do, so the two sides cannot drift apart.
//
// The network is anchor-free, CenterNet style, at output stride `stride` (default 4). For an input
// of W x H px it outputs a grid of (W/stride) x (H/stride) cells and kNumDetectorChannels channels:
//
//   channel  0..2    class heat logits (hand, body, bed), sigmoid -> peak score
//            3..6    hand box:  dx, dy (centre offset from the cell centre, cells:
//                    cx = (ix + 0.5 + dx) * stride), log(w / stride), log(h / stride)
//            7..10   body box, the same four
//            11..14  bed box, the same four
//            15, 16  sin(angle), cos(angle)  (hand angle, core/hand.h convention)
//            17, 18  association vector / assoc_scale_px (body centre - hand centre)
//
// Each class has its own box channels because their centres coincide in this scene: the patient's
// body centre lies on the bed's, and the technician's OK hand is held over the patient's middle.
// With shared channels (plain CenterNet) the smaller object would take the cells and the larger
// one's box would decode wrong.
//
// Class index c = category - 1 (data::kHand = 1, kBody = 2, kBed = 3). Bed is a detected class:
// the patient rule needs the bed box in the image, and detecting it keeps the detector usable
// without a table calibration (docs/detector.md).
//
// Encode: per class an elliptical Gaussian at the box centre (sigma = sigma_alpha * size / 6 in
// cells, at least min_sigma_cells); box, angle and vector targets in the (2 r + 1)^2 cells around
// the centre cell (r = reg_radius_cells); a cell claimed by two objects goes to the smaller box
// of the same class (FCOS). Decode: 3x3 local maxima of the heat above a score threshold, top-k, in input pixels.
//
//   DetectorCodec codec(DetectorCodecOptions{});
//   DetectorTargets t = codec.Encode(objects);          // objects in input px
//   std::vector<RawDetection> d = codec.Decode(out.data(), 0.3f, 100);  // out: C x H x W floats
#pragma once

#include <optional>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"

namespace gpos::detector {

inline constexpr int kNumDetectorClasses = 3;  // hand, body, bed
inline constexpr int kNumDetectorChannels = 19;
inline constexpr int kNumRegChannels = 16;  // channels 3..18 (indices below are into reg)
inline constexpr int kRegBox = 0;      // + 4 * class: dx, dy, log w, log h
inline constexpr int kRegAngle = 12;   // sin, cos
inline constexpr int kRegAssoc = 14;   // x, y

struct DetectorCodecOptions {
  int input_width_px = 320;   // network input, px (multiple of 16)
  int input_height_px = 240;  // network input, px (multiple of 16)
  int stride = 4;             // output stride, px per cell
  double assoc_scale_px = 64.0;  // association vector unit inside the net, input px
  double sigma_alpha = 0.54;     // Gaussian sigma = alpha * size / 6 (TTFNet)
  double min_sigma_cells = 0.7;
  int reg_radius_cells = 1;   // regression targets in (2r+1)^2 cells around the centre
  Status Validate() const;
  int grid_width() const { return input_width_px / stride; }
  int grid_height() const { return input_height_px / stride; }
};

// One training object, in network-input pixels.
struct CodecObject {
  int class_index = 0;  // 0 hand, 1 body, 2 bed
  Box2d box;
  std::optional<double> angle_deg;   // hands: supervised when set
  std::optional<Vec2d> assoc_px;     // hands: supervised when set (owner body known)
};

// Dense targets, row-major per channel (channel, y, x).
struct DetectorTargets {
  int grid_w = 0, grid_h = 0;
  std::vector<float> heat;        // kNumDetectorClasses x H x W, Gaussian peaks in [0, 1]
  std::vector<float> reg;         // kNumRegChannels x H x W (channels 3..18 of the layout)
  std::vector<float> box_mask;    // kNumDetectorClasses x H x W: 1 where that class's box is supervised
  std::vector<float> angle_mask;  // H x W: 1 where sin/cos are supervised
  std::vector<float> assoc_mask;  // H x W: 1 where the vector is supervised
  int num_objects = 0;
};

// A decoded object, network-input pixels.
struct RawDetection {
  int class_index = 0;
  float score = 0;
  Box2d box;
  double angle_deg = 0;    // meaningful for hands
  Vec2d assoc_px = Vec2d::Zero();
};

class DetectorCodec {
 public:
  explicit DetectorCodec(DetectorCodecOptions options);
  const DetectorCodecOptions& options() const { return options_; }
  DetectorTargets Encode(const std::vector<CodecObject>& objects) const;
  // out: the network output of one image, kNumDetectorChannels x grid_h x grid_w, heat as logits
  // (apply_sigmoid) or probabilities. Returns up to top_k peaks with score >= score_threshold,
  // best first (no NMS: see nms.h).
  std::vector<RawDetection> Decode(const float* out, float score_threshold, int top_k,
                                   bool apply_sigmoid = true) const;

 private:
  DetectorCodecOptions options_;
};

}  // namespace gpos::detector
