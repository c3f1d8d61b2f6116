// gpos/train/detector_augment.h: detection samples at the network's input size and their
// augmentations (scale/translate, horizontal flip, colour jitter, low light, noise, blur).
//
// Geometry: boxes and vectors follow the image exactly. A horizontal flip maps x -> W - x, so a
// hand angle a becomes -a (the wrist->MCP direction mirrors) and an association vector (dx, dy)
// becomes (-dx, dy). Scaling multiplies vectors by the scale; angles are unchanged.
// Randomness comes only from the std::mt19937_64 passed in (deterministic with a seed).
//
//   GPOS_ASSIGN_OR_RETURN(TrainSample s, PrepareTrainSample(sample, 320, 240));
//   TrainSample a = Augment(s, AugmentOptions{}, rng);
#pragma once

#include <opencv2/core.hpp>
#include <random>
#include <vector>

#include "gpos/core/status.h"
#include "gpos/data/samples.h"
#include "gpos/stages/detector/detector_codec.h"

namespace gpos::train {

struct TrainSample {
  cv::Mat image;  // CV_8UC3 BGR at the network input size
  std::vector<detector::CodecObject> objects;  // network-input px
};

// Reads the image, resizes it to width x height (INTER_AREA) and maps the objects (hands keep the
// angle when known and the vector when the owner body is labelled).
StatusOr<TrainSample> PrepareTrainSample(const data::DetectionSample& s, int width, int height);
// The same from an image already in memory (any size).
TrainSample PrepareTrainSampleFromImage(const cv::Mat& bgr, const data::DetectionSample& s, int width,
                                        int height);

struct AugmentOptions {
  double scale_min = 0.75, scale_max = 1.35;  // zoom factor about a random point
  double translate_frac = 0.1;                // random shift, fraction of the image size
  double flip_prob = 0.5;
  double color_prob = 0.8;      // brightness / contrast / per-channel gain
  double low_light_prob = 0.2;  // gamma + gain darkening
  double noise_prob = 0.3;      // Gaussian noise, sigma 2..10 grey levels
  double blur_prob = 0.2;       // Gaussian blur, sigma 0.5..1.2 px
  double min_visible_frac = 0.4;  // objects cut to less than this share of their box are dropped
};

TrainSample Augment(const TrainSample& in, const AugmentOptions& o, std::mt19937_64& rng);

// Geometry only (for tests): scale s about (0, 0), then shift by (tx, ty), then flip when set.
TrainSample TransformGeometry(const TrainSample& in, double s, double tx, double ty, bool flip,
                              double min_visible_frac);

}  // namespace gpos::train
