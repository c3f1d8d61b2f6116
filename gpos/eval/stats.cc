// gpos/eval/stats.cc: numpy-compatible mean / median / percentile / RMSE.
#include "gpos/eval/stats.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "gpos/eval/check.h"

namespace gpos::eval {
namespace {

Status CheckSample(const char* name, const std::vector<double>& values) {
  GPOS_RETURN_IF_ERROR(internal::CheckNotEmpty(name, values.size()));
  return internal::CheckAllFinite(name, values);
}

// numpy's _lerp: a + (b - a) * t, computed from the upper end when t >= 0.5 so that the result
// is exact at t == 1 and monotone.
double Lerp(double a, double b, double t) {
  const double diff = b - a;
  return t >= 0.5 ? b - diff * (1.0 - t) : a + diff * t;
}

// Percentile on already sorted, validated data.
double SortedPercentile(const std::vector<double>& sorted, double percent) {
  const size_t n = sorted.size();
  const double virtual_index = static_cast<double>(n - 1) * (percent / 100.0);
  const double previous = std::floor(virtual_index);
  const size_t lo = std::min(static_cast<size_t>(previous), n - 1);
  const size_t hi = std::min(lo + 1, n - 1);
  const double gamma = virtual_index - previous;
  return Lerp(sorted[lo], sorted[hi], gamma);
}

double SortedMedian(const std::vector<double>& sorted) {
  const size_t n = sorted.size();
  if (n % 2 == 1) return sorted[n / 2];
  return (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0;
}

double UncheckedMean(const std::vector<double>& values) {
  double sum = 0;
  for (double v : values) sum += v;
  return sum / static_cast<double>(values.size());
}

}  // namespace

StatusOr<double> Mean(const std::vector<double>& values) {
  GPOS_RETURN_IF_ERROR(CheckSample("values", values));
  return UncheckedMean(values);
}

StatusOr<double> Median(const std::vector<double>& values) {
  GPOS_RETURN_IF_ERROR(CheckSample("values", values));
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  return SortedMedian(sorted);
}

StatusOr<double> Percentile(const std::vector<double>& values, double percent) {
  GPOS_RETURN_IF_ERROR(CheckSample("values", values));
  if (!(percent >= 0.0 && percent <= 100.0)) {
    return InvalidArgumentError("percent must be in [0, 100], got " +
                                internal::FormatDouble(percent));
  }
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  return SortedPercentile(sorted, percent);
}

StatusOr<double> Rmse(const std::vector<double>& residuals) {
  GPOS_RETURN_IF_ERROR(CheckSample("residuals", residuals));
  double sum_sq = 0;
  for (double e : residuals) sum_sq += e * e;
  return std::sqrt(sum_sq / static_cast<double>(residuals.size()));
}

StatusOr<double> Rmse(const std::vector<double>& predictions, const std::vector<double>& targets) {
  GPOS_RETURN_IF_ERROR(
      internal::CheckSameSize("predictions", predictions.size(), "targets", targets.size()));
  GPOS_RETURN_IF_ERROR(CheckSample("predictions", predictions));
  GPOS_RETURN_IF_ERROR(CheckSample("targets", targets));
  double sum_sq = 0;
  for (size_t i = 0; i < predictions.size(); ++i) {
    const double e = predictions[i] - targets[i];
    sum_sq += e * e;
  }
  return std::sqrt(sum_sq / static_cast<double>(predictions.size()));
}

StatusOr<Summary> Summarize(const std::vector<double>& values) {
  GPOS_RETURN_IF_ERROR(CheckSample("values", values));
  std::vector<double> sorted = values;
  std::sort(sorted.begin(), sorted.end());
  Summary s;
  s.count = values.size();
  s.mean = UncheckedMean(values);
  s.min = sorted.front();
  s.max = sorted.back();
  s.p50 = SortedMedian(sorted);
  s.p95 = SortedPercentile(sorted, 95.0);
  s.p99 = SortedPercentile(sorted, 99.0);
  return s;
}

}  // namespace gpos::eval
