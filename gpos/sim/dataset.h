// gpos/sim/dataset.h: `gpos simulate dataset` — training and benchmark sets from the twin.
//
// Tasks (formats in docs/datasets.md):
//   detect     full frames + COCO-style annotations.json (hand, body, bed boxes; per hand the
//              angle, association vector, owner body, role, 21 keypoints, gesture) + depth + masks
//   hands      aligned hand crops (upright by the true angle) + labels.jsonl with 2D keypoints in
//              crop pixels, 3D keypoints (camera frame and root-relative), gesture, mask crops
//   benchmark  frames labelled okay / non-okay (roughly balanced) + labels.jsonl with the ring
//              centre in pixels and in scanner mm, as the paper's clinical benchmark
// Output goes to DIR.partial and is renamed to DIR only when complete. Frames are generated on
// `threads` threads; the bytes depend only on the seed and options, never on the thread count.
#pragma once

#include <string>
#include <vector>

#include "gpos/sim/twin.h"

namespace gpos::sim {

enum class DatasetTask { kDetect, kHands, kBenchmark };
StatusOr<DatasetTask> ParseDatasetTask(const std::string& s);
const char* DatasetTaskName(DatasetTask t);

struct DatasetOptions {
  DatasetTask task = DatasetTask::kDetect;
  int count = 100;            // frames (detect, benchmark) or crops (hands)
  uint64_t seed = 0;
  std::string out;
  DomainOptions domain;
  int threads = 2;
  bool overwrite = false;
  int crop_size_px = 128;     // hands: side of the square crop
  double crop_scale = 1.4;    // hands: crop side = scale * max(box w, h)
  double ok_fraction = 0.11;  // hands: at most this share of OK crops (paper: ~1 OK to 8 others)
  double okay_fraction = 0.5; // benchmark: share of okay frames
  // hands, benchmark: share of the frames drawn with a technician OK whose hand shows an almost-OK
  // instead, held as the OK would be (SceneIntent::held_almost_ok). 0 keeps the data of earlier
  // seeds byte for byte.
  double held_almost_ok_fraction = 0.0;
  // hands: share of the frames drawn with a technician OK in which a second technician
  // holds an OK too, 20 cm beside the first (SceneIntent::second_ok; the two_ok scenario's scene).
  // 0 keeps the data of earlier seeds byte for byte.
  double second_ok_fraction = 0.0;
  bool quiet = false;         // no progress bar
  Status Validate() const;
};

struct DatasetStats {
  int frames = 0;
  int items = 0;      // images, crops or benchmark frames written
  int hands = 0;
  int ok_items = 0;   // okay frames or OK crops
  double seconds = 0;
  double hand_size_px_median = 0;
};

StatusOr<DatasetStats> WriteDataset(const DatasetOptions& options);

// The PNG encoder settings of the writers (zlib strategy per kind of image, measured fastest).
enum class PngKind { kColor, kDepth, kMask };
std::vector<int> DatasetPngParams(PngKind kind);

// The frame index -> scene intent policy of each task (exposed for tests and benchmarks).
SceneIntent DatasetIntent(DatasetTask task, int index, Rng& rng, double okay_fraction,
                          double held_almost_ok_fraction = 0.0, double second_ok_fraction = 0.0);

// Hand crops use AlignedCropAffine (gpos/core/frame.h), the same alignment as the runtime.

}  // namespace gpos::sim
