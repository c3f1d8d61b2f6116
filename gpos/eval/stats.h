// gpos/eval/stats.h: summary statistics for latencies and errors (mean, median, percentile, RMSE).
//
// Definitions (all match numpy 1.24 on float64 input):
//   Mean(x)          = sum(x) / n                                   (np.mean)
//   Median(x)        = middle value of sorted x, or the mean of the two middle values for even n
//                      (np.median)
//   Percentile(x, p) = numpy's default "linear" method (np.percentile(x, p), method='linear', the
//                      Hyndman & Fan type 7 estimator): sort x, take the virtual index
//                      i = (n - 1) * p / 100, and interpolate linearly between x[floor(i)] and
//                      x[floor(i) + 1]. p = 0 gives the minimum, p = 100 the maximum.
//   Rmse(e)          = sqrt(mean(e^2)) of residuals e; Rmse(pred, target) uses e = pred - target.
// Used for latency summaries (p50/p99 in ms) and error summaries (median/p95 in mm or px).
//
// Every function rejects empty input and non-finite values with kInvalidArgument naming the
// argument, and Percentile rejects p outside [0, 100].
//
//   std::vector<double> latency_ms = {3.1, 2.9, 4.0, 12.5};
//   GPOS_ASSIGN_OR_RETURN(double p99_ms, eval::Percentile(latency_ms, 99.0));
//   GPOS_ASSIGN_OR_RETURN(eval::Summary s, eval::Summarize(latency_ms));  // s.p50, s.p95, s.p99
#pragma once

#include <cstddef>
#include <vector>

#include "gpos/core/status.h"

namespace gpos::eval {

StatusOr<double> Mean(const std::vector<double>& values);
StatusOr<double> Median(const std::vector<double>& values);
// percent in [0, 100]; numpy's default linear interpolation (see the file comment).
StatusOr<double> Percentile(const std::vector<double>& values, double percent);
// Root mean square of residuals.
StatusOr<double> Rmse(const std::vector<double>& residuals);
// Root mean square of (predictions[i] - targets[i]); sizes must match.
StatusOr<double> Rmse(const std::vector<double>& predictions, const std::vector<double>& targets);

// The usual one-line summary of a sample, in the sample's own unit.
struct Summary {
  size_t count = 0;
  double mean = 0;
  double min = 0;
  double p50 = 0;  // == Median
  double p95 = 0;
  double p99 = 0;
  double max = 0;
};
StatusOr<Summary> Summarize(const std::vector<double>& values);

}  // namespace gpos::eval
