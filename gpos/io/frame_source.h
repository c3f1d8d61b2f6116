// gpos/io/frame_source.h: a stream of RGB-D frames from anywhere (a recording, a public dataset,
// the simulator, a live camera), chosen at run time by a spec string.
//
//   "recording:DIR"     a gpos recording (docs/recording-format.md); a bare DIR holding
//                       recording.json means the same
//   "tum:DIR"           a TUM RGB-D benchmark sequence (gpos/io/tum.h)
//   "openni2:[URI]"     a live OpenNI2 RGB-D camera, any or the given one (gpos/io/openni2_source.h)
//   "v4l2:DEV[?...]"    a live V4L2 camera, /dev/videoN or N; RGB only (gpos/io/video_source.h)
//   "video:FILE[?...]"  a video file OpenCV can read; RGB only (gpos/io/video_source.h)
//   "sim:..."           registered by gpos_sim (io does not depend on sim)
//
//   GPOS_ASSIGN_OR_RETURN(std::unique_ptr<io::FrameSource> src, io::OpenFrameSource("tum:/data/fr1_xyz"));
//   while (true) {
//     GPOS_ASSIGN_OR_RETURN(std::optional<Frame> frame, src->Next());
//     if (!frame) break;  // end of stream
//     ...
//   }
//
// Frames come with strictly increasing ids and timestamps; colour CV_8UC3 BGR of camera() size,
// depth CV_16UC1 mm (0 = no reading) or empty (see gpos/core/frame.h).
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/frame.h"
#include "gpos/core/geometry.h"
#include "gpos/core/json.h"
#include "gpos/io/recording.h"

namespace gpos::io {

class FrameSource {
 public:
  virtual ~FrameSource();
  // The next frame; std::nullopt at the end of the stream (then again on every later call).
  virtual StatusOr<std::optional<Frame>> Next() = 0;
  // Intrinsics of the colour image (depth is registered to it).
  virtual const PinholeCamera& camera() const = 0;
  // Extrinsics when the source knows them (recordings, the simulator); nullopt otherwise (TUM).
  virtual std::optional<Isometry3d> T_scanner_from_camera() const = 0;
  // One line for logs and recording.json "source": "tum:/data/fr1_xyz (792 frames)".
  virtual std::string description() const = 0;
  virtual bool has_depth() const = 0;

  // Optional extras, with defaults, so that simple sources implement only the above.
  // Number of frames Next() will deliver in total, when known in advance.
  virtual std::optional<int64_t> frame_count() const { return std::nullopt; }
  // Whether TruthForLastFrame() returns ground truth (simulator, recordings with truth.jsonl).
  virtual bool has_truth() const { return false; }
  // Ground truth (opaque JSON object) for the frame the last Next() returned.
  virtual std::optional<Json> TruthForLastFrame() const { return std::nullopt; }
};

// Builds a source from the spec with the "scheme:" prefix removed.
using FrameSourceFactory = std::function<StatusOr<std::unique_ptr<FrameSource>>(const std::string& rest)>;

// Adds (or replaces) a scheme. "openni2", "recording", "tum", "v4l2" and "video" are built in.
// Thread safe.
void RegisterFrameSourceScheme(const std::string& scheme, FrameSourceFactory factory);
// Registered schemes, sorted: {"openni2", "recording", "tum", "v4l2", "video", ...}.
std::vector<std::string> FrameSourceSchemes();
// "scheme:rest", or a bare path to a folder holding recording.json. An unknown scheme gives
// InvalidArgument listing the known ones.
StatusOr<std::unique_ptr<FrameSource>> OpenFrameSource(const std::string& spec);

// The options of a spec, "TARGET?key=value&key=value" (what follows "scheme:"), for the schemes that
// take any ("v4l2:0?width=640&height=480"). The TARGET itself cannot hold a '?'.
struct SourceQuery {
  std::string target;                          // before the '?'
  std::map<std::string, std::string> options;  // key -> value, keys unique

  // The option as a finite number, `fallback` when it is absent.
  StatusOr<double> Number(const std::string& key, double fallback) const;
};
// Splits `rest`; a key not in `allowed`, a repeated or empty key, or a pair without '=' is
// InvalidArgument naming `rest` and listing the allowed keys.
StatusOr<SourceQuery> ParseSourceQuery(const std::string& rest, const std::vector<std::string>& allowed);

// A gpos recording as a FrameSource (scheme "recording").
class RecordingSource : public FrameSource {
 public:
  static StatusOr<std::unique_ptr<RecordingSource>> Open(const std::string& dir);

  StatusOr<std::optional<Frame>> Next() override;
  const PinholeCamera& camera() const override { return reader_->info().camera; }
  std::optional<Isometry3d> T_scanner_from_camera() const override { return reader_->info().T_scanner_from_camera; }
  std::string description() const override;
  bool has_depth() const override { return reader_->has_depth(); }
  std::optional<int64_t> frame_count() const override { return static_cast<int64_t>(reader_->size()); }
  bool has_truth() const override { return reader_->info().has_truth; }
  std::optional<Json> TruthForLastFrame() const override { return last_truth_; }

  const RecordingReader& reader() const { return *reader_; }

 private:
  explicit RecordingSource(std::unique_ptr<RecordingReader> reader) : reader_(std::move(reader)) {}
  std::unique_ptr<RecordingReader> reader_;
  size_t next_ = 0;
  std::optional<Json> last_truth_;
};

}  // namespace gpos::io
