// gpos/io/tum.h: reader for the TUM RGB-D benchmark layout (https://cvg.cit.tum.de/data/datasets/rgbd-dataset),
// as a FrameSource ("tum:DIR").
//
//   DIR/rgb.txt, DIR/depth.txt   "# comment" lines, then "timestamp filename" (seconds, decimal)
//   DIR/rgb/*.png                8-bit colour (loaded as BGR)
//   DIR/depth/*.png              16-bit, 5000 units per metre, 0 = no reading
//
// Mapping to gpos frames (docs/recording-format.md, "TUM mapping"):
//   - every rgb frame is paired with a depth frame as TUM's associate.py does: all pairs with
//     |t_rgb - t_depth| < max_difference_s, taken greedily by smallest difference, each timestamp
//     used once; unpaired frames are dropped; the result is sorted by rgb time;
//   - depth_mm = round(v * 1000 / depth_units_per_m) (v / 5 for TUM), 0 stays 0;
//   - timestamp = rgb time minus the first paired rgb time, microseconds (exact decimal parse);
//   - ids 0..N-1; camera from the options (TUM's ROS default intrinsics unless given);
//     T_scanner_from_camera unknown (nullopt); no table state.
//
//   GPOS_ASSIGN_OR_RETURN(auto tum, io::TumSource::Open("/data/rgbd_dataset_freiburg1_xyz", {}));
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "gpos/io/frame_source.h"

namespace gpos::io {

struct TumOptions {
  // Default: TUM's "ROS default" intrinsics (fx = fy = 525, cx = 319.5, cy = 239.5, 640x480, no
  // distortion), which TUM recommends for its pre-registered depth; pass the per-sensor
  // calibration (freiburg1/2/3) for better accuracy.
  PinholeCamera camera = DefaultCamera();
  double max_difference_s = 0.02;     // associate.py --max_difference
  double depth_units_per_m = 5000.0;  // TUM depth PNG scale

  static PinholeCamera DefaultCamera();
  Status Validate() const;
};

// One "timestamp filename" line of rgb.txt / depth.txt.
struct TumListEntry {
  double t_s = 0;       // as a double, for association (same arithmetic as associate.py)
  int64_t t_us = 0;     // exact decimal parse, microseconds (rounded half up at the 7th digit)
  std::string file;     // relative to DIR
  int line = 0;         // 1-based line in the list file
};

// Parses a TUM list file; errors name the file and line. Timestamps must strictly increase.
StatusOr<std::vector<TumListEntry>> ReadTumList(const std::string& path);

// associate.py: indices (i into a, j into b) of the greedy smallest-difference matching with
// |a[i] - b[j]| < max_difference_s, sorted by i. a and b must be sorted ascending.
std::vector<std::pair<size_t, size_t>> AssociateTimestamps(const std::vector<double>& a,
                                                           const std::vector<double>& b,
                                                           double max_difference_s);

class TumSource : public FrameSource {
 public:
  // Reads both lists, associates, and checks that every paired image file exists.
  static StatusOr<std::unique_ptr<TumSource>> Open(const std::string& dir, const TumOptions& options);

  StatusOr<std::optional<Frame>> Next() override;
  const PinholeCamera& camera() const override { return options_.camera; }
  std::optional<Isometry3d> T_scanner_from_camera() const override { return std::nullopt; }
  std::string description() const override;
  bool has_depth() const override { return true; }
  std::optional<int64_t> frame_count() const override { return static_cast<int64_t>(pairs_.size()); }

  // The frame at index i (0..frame_count()-1), independent of Next().
  StatusOr<Frame> Read(size_t i) const;

 private:
  struct Pair {
    std::string color_path, depth_path;  // full paths
    int64_t t_us = 0;                    // absolute rgb time
  };
  TumSource() = default;

  std::string dir_;
  TumOptions options_;
  std::vector<Pair> pairs_;
  size_t rgb_count_ = 0, depth_count_ = 0;
  std::vector<uint16_t> depth_lut_mm_;  // 65536 entries: TUM units -> mm
  size_t next_ = 0;
};

}  // namespace gpos::io
