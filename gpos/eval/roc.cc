// gpos/eval/roc.cc: ROC curve by sorting once and sweeping distinct thresholds.
#include "gpos/eval/roc.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <numeric>
#include <sstream>

#include "gpos/eval/check.h"

namespace gpos::eval {
namespace {

Status CheckBinaryInput(const std::vector<int>& labels, const std::vector<double>& scores) {
  GPOS_RETURN_IF_ERROR(internal::CheckSameSize("scores", scores.size(), "labels", labels.size()));
  GPOS_RETURN_IF_ERROR(internal::CheckNotEmpty("labels", labels.size()));
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i] != 0 && labels[i] != 1) {
      std::ostringstream os;
      os << "labels[" << i << "] = " << labels[i] << " is not a binary label (0 or 1)";
      return InvalidArgumentError(os.str());
    }
  }
  return internal::CheckAllFinite("scores", scores);
}

// The curve on validated input; the caller has checked there are positives and negatives.
RocCurve UncheckedRocCurve(const std::vector<int>& labels, const std::vector<double>& scores) {
  const size_t n = labels.size();
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), size_t{0});
  std::sort(order.begin(), order.end(), [&](size_t a, size_t b) { return scores[a] > scores[b]; });

  RocCurve c;
  for (int y : labels) (y == 1 ? c.num_positives : c.num_negatives) += 1;
  const double p = static_cast<double>(c.num_positives);
  const double q = static_cast<double>(c.num_negatives);
  c.thresholds.push_back(std::numeric_limits<double>::infinity());
  c.fpr.push_back(0.0);
  c.tpr.push_back(0.0);
  int64_t tp = 0, fp = 0;
  // Twice the area in units of (1/N) x (1/P): sum of dFP * (TP_prev + TP), exact in integers
  // up to 2^63.
  long double twice_area = 0;
  size_t i = 0;
  while (i < n) {
    const double thr = scores[order[i]];
    const int64_t tp_prev = tp, fp_prev = fp;
    for (; i < n && scores[order[i]] == thr; ++i) (labels[order[i]] == 1 ? tp : fp) += 1;
    twice_area += static_cast<long double>(fp - fp_prev) * static_cast<long double>(tp_prev + tp);
    c.thresholds.push_back(thr);
    c.fpr.push_back(static_cast<double>(fp) / q);
    c.tpr.push_back(static_cast<double>(tp) / p);
  }
  c.auc = static_cast<double>(twice_area / (2.0L * static_cast<long double>(p) * q));
  return c;
}

// Shortest text that reads back to the same double ("0.35", "inf").
std::string ShortestRepr(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

}  // namespace

StatusOr<RocCurve> ComputeRocCurve(const std::vector<int>& labels,
                                   const std::vector<double>& scores) {
  GPOS_RETURN_IF_ERROR(CheckBinaryInput(labels, scores));
  const auto num_pos = std::count(labels.begin(), labels.end(), 1);
  const auto num_neg = static_cast<int64_t>(labels.size()) - num_pos;
  if (num_pos == 0) {
    return FailedPreconditionError("ROC is undefined: labels has no positives (all " +
                                   std::to_string(num_neg) + " samples are 0)");
  }
  if (num_neg == 0) {
    return FailedPreconditionError("ROC is undefined: labels has no negatives (all " +
                                   std::to_string(num_pos) + " samples are 1)");
  }
  return UncheckedRocCurve(labels, scores);
}

StatusOr<double> RocAuc(const std::vector<int>& labels, const std::vector<double>& scores) {
  GPOS_ASSIGN_OR_RETURN(RocCurve c, ComputeRocCurve(labels, scores));
  return c.auc;
}

StatusOr<OneVsRestAuc> ComputeOneVsRestAuc(const std::vector<int>& labels,
                                           const std::vector<std::vector<double>>& scores) {
  GPOS_RETURN_IF_ERROR(internal::CheckSameSize("scores", scores.size(), "labels", labels.size()));
  GPOS_RETURN_IF_ERROR(internal::CheckNotEmpty("labels", labels.size()));
  const size_t k = scores[0].size();
  if (k < 2) {
    return InvalidArgumentError("scores rows must have at least 2 class columns, got " +
                                std::to_string(k));
  }
  for (size_t i = 0; i < scores.size(); ++i) {
    if (scores[i].size() != k) {
      std::ostringstream os;
      os << "scores[" << i << "] has " << scores[i].size() << " class columns but scores[0] has "
         << k;
      return InvalidArgumentError(os.str());
    }
    for (size_t j = 0; j < k; ++j) {
      if (!std::isfinite(scores[i][j])) {
        std::ostringstream os;
        os << "scores[" << i << "][" << j << "] is not finite (" << scores[i][j] << ")";
        return InvalidArgumentError(os.str());
      }
    }
    if (labels[i] < 0 || static_cast<size_t>(labels[i]) >= k) {
      std::ostringstream os;
      os << "labels[" << i << "] = " << labels[i] << " is not a class index in [0, " << k << ")";
      return InvalidArgumentError(os.str());
    }
  }

  OneVsRestAuc out;
  out.per_class_auc.assign(k, std::nullopt);
  out.support.assign(k, 0);
  for (int y : labels) ++out.support[y];
  const int64_t n = static_cast<int64_t>(labels.size());
  std::vector<int> binary(labels.size());
  std::vector<double> column(labels.size());
  double macro_sum = 0, weighted_sum = 0;
  int64_t weight_sum = 0;
  for (size_t c = 0; c < k; ++c) {
    if (out.support[c] == 0 || out.support[c] == n) continue;  // AUC undefined: excluded
    for (size_t i = 0; i < labels.size(); ++i) {
      binary[i] = labels[i] == static_cast<int>(c) ? 1 : 0;
      column[i] = scores[i][c];
    }
    const double auc = UncheckedRocCurve(binary, column).auc;
    out.per_class_auc[c] = auc;
    macro_sum += auc;
    weighted_sum += static_cast<double>(out.support[c]) * auc;
    weight_sum += out.support[c];
    ++out.num_included_classes;
  }
  if (out.num_included_classes == 0) {
    return FailedPreconditionError(
        "one-vs-rest AUC is undefined: every class has either no positives or no negatives "
        "(labels hold a single class)");
  }
  out.macro_auc = macro_sum / out.num_included_classes;
  out.weighted_auc = weighted_sum / static_cast<double>(weight_sum);
  return out;
}

StatusOr<BinaryRates> RatesAtThreshold(const std::vector<int>& labels,
                                       const std::vector<double>& scores, double threshold) {
  GPOS_RETURN_IF_ERROR(CheckBinaryInput(labels, scores));
  if (std::isnan(threshold)) return InvalidArgumentError("threshold is NaN");
  BinaryRates r;
  for (size_t i = 0; i < labels.size(); ++i) {
    const bool predicted = scores[i] >= threshold;
    if (labels[i] == 1) {
      (predicted ? r.tp : r.fn) += 1;
    } else {
      (predicted ? r.fp : r.tn) += 1;
    }
  }
  if (r.tp + r.fn > 0) r.tpr = static_cast<double>(r.tp) / static_cast<double>(r.tp + r.fn);
  if (r.tn + r.fp > 0) r.tnr = static_cast<double>(r.tn) / static_cast<double>(r.tn + r.fp);
  return r;
}

Status WriteRocCsv(const std::string& path, const RocCurve& curve) {
  if (curve.fpr.size() != curve.thresholds.size() || curve.tpr.size() != curve.thresholds.size()) {
    std::ostringstream os;
    os << "curve is inconsistent: " << curve.thresholds.size() << " thresholds, "
       << curve.fpr.size() << " fpr and " << curve.tpr.size() << " tpr entries";
    return InvalidArgumentError(os.str());
  }
  std::ofstream out(path, std::ios::trunc);
  if (!out) return UnavailableError(path + ": cannot open for writing");
  out << "threshold,fpr,tpr\n";
  for (size_t i = 0; i < curve.thresholds.size(); ++i) {
    out << ShortestRepr(curve.thresholds[i]) << ',' << ShortestRepr(curve.fpr[i]) << ','
        << ShortestRepr(curve.tpr[i]) << '\n';
  }
  out.flush();
  if (!out) return UnavailableError(path + ": write failed (disk full?)");
  return OkStatus();
}

}  // namespace gpos::eval
