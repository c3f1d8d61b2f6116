// gpos/io/recording.h: the gpos recording format (a folder of lossless PNGs plus JSON indexes)
// and its writer and reader. docs/recording-format.md is the specification; this is the code.
//
//   DIR/recording.json   format, version, camera, T_scanner_camera (4x4, mm), frame_count, ...
//   DIR/frames.jsonl     one line per frame: id, t_us, color, depth|null, table|null
//   DIR/color/%06d.png   CV_8UC3 BGR          (file number = frame index in the recording)
//   DIR/depth/%06d.png   CV_16UC1 millimetres, 0 = no reading
//   DIR/truth.jsonl      optional, one opaque JSON object per frame, each with "id" == frame id
//
// Writing is crash safe: everything goes to DIR.partial/ and Finish() renames it to DIR, so a
// folder named DIR is always complete. Reading validates all the indexes up front (Open) and the
// images lazily (Read); every error names the full path of the file and the problem. Reading what
// the writer wrote gives the same colour/depth bytes, ids, timestamps and table states.
//
//   RecordingInfo info{camera, T_scanner_from_camera, "sim:ok_hold seed 3", /*has_truth=*/false};
//   GPOS_ASSIGN_OR_RETURN(auto writer, io::RecordingWriter::Create("runs/rec1", info, false));
//   for (const Frame& f : frames) GPOS_RETURN_IF_ERROR(writer->Append(f));
//   GPOS_RETURN_IF_ERROR(writer->Finish());
//
//   GPOS_ASSIGN_OR_RETURN(auto reader, io::RecordingReader::Open("runs/rec1"));
//   for (size_t i = 0; i < reader->size(); ++i) { GPOS_ASSIGN_OR_RETURN(Frame f, reader->Read(i)); }
#pragma once

#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/frame.h"
#include "gpos/core/geometry.h"
#include "gpos/core/json.h"

namespace gpos::io {

inline constexpr const char* kRecordingFormat = "gpos-recording";
inline constexpr int kRecordingVersion = 1;

// What a recording says about itself (recording.json), apart from the per-frame data.
struct RecordingInfo {
  PinholeCamera camera;  // intrinsics of the colour image; depth is registered to it
  Isometry3d T_scanner_from_camera = Isometry3d::Identity();  // metres in memory, mm in the file
  std::string source;      // free text: where the frames came from ("tum:/data/fr1_xyz", ...)
  bool has_truth = false;  // truth.jsonl present, one line per frame
};

// Writes one recording. Not thread safe; one writer per folder.
//
// Destroying a writer without a successful Finish() removes DIR.partial (and leaves an existing
// DIR untouched), so an error path leaves nothing behind. Only a crash or kill leaves DIR.partial;
// the next Create() for the same DIR deletes it.
class RecordingWriter {
 public:
  // Checks the info, creates DIR.partial/{color,depth}/ (and missing parent folders).
  // AlreadyExists when DIR exists and !overwrite. With overwrite, DIR is replaced only at Finish(),
  // and only when it is a gpos recording (holds recording.json) or empty: never an arbitrary folder.
  static StatusOr<std::unique_ptr<RecordingWriter>> Create(const std::string& dir,
                                                           const RecordingInfo& info,
                                                           bool overwrite);
  ~RecordingWriter();
  RecordingWriter(const RecordingWriter&) = delete;
  RecordingWriter& operator=(const RecordingWriter&) = delete;

  // Validates and writes one frame. InvalidArgument (nothing written) when the images have the
  // wrong type or size (ValidateFrame + camera size), the id or timestamp is not strictly greater
  // than the previous frame's, or truth is given/missing against info.has_truth or is not an
  // object or carries an "id" other than the frame id (a missing "id" is added). After an I/O
  // error the writer is broken and every later call fails with FailedPrecondition.
  Status Append(const Frame& frame, const Json* truth = nullptr);

  // Writes recording.json, then renames DIR.partial to DIR. Call once.
  Status Finish();

  // The final folder, and the folder being written until Finish().
  const std::string& dir() const { return dir_; }
  const std::string& partial_dir() const { return partial_dir_; }
  size_t frame_count() const { return frame_count_; }

 private:
  RecordingWriter(std::string dir, RecordingInfo info, bool overwrite);
  Status Broken(Status s);

  std::string dir_;
  std::string partial_dir_;
  RecordingInfo info_;
  bool overwrite_ = false;
  std::string created_utc_;
  std::ofstream frames_out_;
  std::ofstream truth_out_;
  size_t frame_count_ = 0;
  bool has_depth_ = false;
  std::optional<FrameId> last_id_;
  std::optional<Timestamp> last_t_;
  bool finished_ = false;
  bool broken_ = false;
};

// Reads a recording. Open() validates recording.json, frames.jsonl (and truth.jsonl) completely and
// checks that every referenced image file exists; Read() decodes and checks the images.
class RecordingReader {
 public:
  static StatusOr<std::unique_ptr<RecordingReader>> Open(const std::string& dir);

  size_t size() const { return entries_.size(); }
  const RecordingInfo& info() const { return info_; }
  bool has_depth() const { return has_depth_; }
  const std::string& created_utc() const { return created_utc_; }
  const std::string& dir() const { return dir_; }

  // Frame i (0-based index, not the frame id). OutOfRange past the end; NotFound for a missing
  // image; DataLoss for an undecodable PNG; InvalidArgument for a wrong image type or size.
  StatusOr<Frame> Read(size_t i) const;
  // Line i of truth.jsonl. FailedPrecondition when the recording has no truth.
  StatusOr<Json> ReadTruth(size_t i) const;

 private:
  struct Entry {
    FrameId id = 0;
    Timestamp t;
    std::string color_path;  // full paths
    std::string depth_path;  // empty when the frame has no depth
    std::optional<TableState> table;
  };
  RecordingReader() = default;
  Status LoadFrames();
  Status LoadTruth();

  std::string dir_;
  RecordingInfo info_;
  bool has_depth_ = false;
  std::string created_utc_;
  std::vector<Entry> entries_;
  std::vector<Json> truth_;
};

}  // namespace gpos::io
