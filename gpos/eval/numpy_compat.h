// gpos/eval/numpy_compat.h: the few numpy routines the reference metric code relies on, computed
// with the same floating-point steps (internal to gpos/eval).
//
//   std::vector<double> t = internal::Linspace(0.0, 0.05, 100);  // == np.linspace(0, 0.05, 100)
//   double area = internal::Trapz(y, t);                          // == np.trapz(y, t)
#pragma once

#include <cstddef>
#include <vector>

namespace gpos::eval::internal {

// np.linspace(start, stop, num) with endpoint=True:
//   y[i] = i * ((stop - start) / (num - 1)) + start, and y[num - 1] = stop exactly.
// The exact doubles matter where thresholds are compared with ratios (pycocotools recall
// thresholds, FreiHAND PCK thresholds).
inline std::vector<double> Linspace(double start, double stop, int num) {
  std::vector<double> y;
  if (num <= 0) return y;
  y.resize(static_cast<size_t>(num));
  if (num == 1) {
    y[0] = start;
    return y;
  }
  const double step = (stop - start) / static_cast<double>(num - 1);
  for (int i = 0; i < num; ++i) y[static_cast<size_t>(i)] = static_cast<double>(i) * step + start;
  y.back() = stop;
  return y;
}

// np.trapz(y, x): sum of (x[i+1] - x[i]) * (y[i+1] + y[i]) / 2 (sequential sum; numpy's pairwise
// summation differs only in the last bits). y and x must have the same size.
inline double Trapz(const std::vector<double>& y, const std::vector<double>& x) {
  double sum = 0;
  for (size_t i = 1; i < y.size() && i < x.size(); ++i) {
    sum += (x[i] - x[i - 1]) * (y[i] + y[i - 1]) / 2.0;
  }
  return sum;
}

}  // namespace gpos::eval::internal
