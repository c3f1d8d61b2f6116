// gpos/eval/classification.cc: confusion matrix, accuracy and F1 (torchmetrics semantics).
#include "gpos/eval/classification.h"

#include <sstream>

#include "gpos/eval/check.h"

namespace gpos::eval {
namespace {

Status CheckClassIndices(const char* name, const std::vector<int>& values, int num_classes) {
  for (size_t i = 0; i < values.size(); ++i) {
    if (values[i] < 0 || values[i] >= num_classes) {
      std::ostringstream os;
      os << name << "[" << i << "] = " << values[i] << " is not a class index in [0, "
         << num_classes << ")";
      return InvalidArgumentError(os.str());
    }
  }
  return OkStatus();
}

double SafeDivide(double num, double den) { return den > 0 ? num / den : 0.0; }

}  // namespace

StatusOr<ConfusionMatrix> ConfusionMatrix::Compute(const std::vector<int>& labels,
                                                   const std::vector<int>& predictions,
                                                   int num_classes) {
  if (num_classes < 1) {
    return InvalidArgumentError("num_classes must be >= 1, got " + std::to_string(num_classes));
  }
  GPOS_RETURN_IF_ERROR(
      internal::CheckSameSize("predictions", predictions.size(), "labels", labels.size()));
  GPOS_RETURN_IF_ERROR(CheckClassIndices("labels", labels, num_classes));
  GPOS_RETURN_IF_ERROR(CheckClassIndices("predictions", predictions, num_classes));
  ConfusionMatrix m(num_classes);
  for (size_t i = 0; i < labels.size(); ++i) {
    ++m.counts_[static_cast<size_t>(labels[i]) * num_classes + predictions[i]];
  }
  return m;
}

int64_t ConfusionMatrix::total() const {
  int64_t sum = 0;
  for (int64_t c : counts_) sum += c;
  return sum;
}

StatusOr<ClassificationMetrics> ComputeClassificationMetrics(const ConfusionMatrix& confusion) {
  const int k = confusion.num_classes();
  ClassificationMetrics out;
  out.num_samples = confusion.total();
  if (out.num_samples == 0) {
    return InvalidArgumentError("confusion matrix holds no samples; need at least one");
  }
  out.per_class.resize(k);
  int64_t tp_sum = 0, fp_sum = 0, fn_sum = 0;
  double macro_sum = 0, weighted_sum = 0;
  int macro_count = 0;
  for (int c = 0; c < k; ++c) {
    ClassScores& s = out.per_class[c];
    int64_t row = 0, col = 0;
    for (int j = 0; j < k; ++j) {
      row += confusion.count(c, j);
      col += confusion.count(j, c);
    }
    s.tp = confusion.count(c, c);
    s.fp = col - s.tp;
    s.fn = row - s.tp;
    s.support = row;
    s.precision = SafeDivide(s.tp, s.tp + s.fp);
    s.recall = SafeDivide(s.tp, s.tp + s.fn);
    s.f1 = SafeDivide(2.0 * s.tp, 2.0 * s.tp + s.fp + s.fn);
    tp_sum += s.tp;
    fp_sum += s.fp;
    fn_sum += s.fn;
    if (s.tp + s.fp + s.fn > 0) {
      macro_sum += s.f1;
      ++macro_count;
    }
    weighted_sum += static_cast<double>(s.support) * s.f1;
  }
  out.accuracy = static_cast<double>(tp_sum) / static_cast<double>(out.num_samples);
  out.macro_f1 = SafeDivide(macro_sum, macro_count);
  out.weighted_f1 = weighted_sum / static_cast<double>(out.num_samples);
  out.micro_f1 = SafeDivide(2.0 * tp_sum, 2.0 * tp_sum + fp_sum + fn_sum);
  return out;
}

StatusOr<ClassificationMetrics> EvaluateClassification(const std::vector<int>& labels,
                                                       const std::vector<int>& predictions,
                                                       int num_classes) {
  GPOS_ASSIGN_OR_RETURN(ConfusionMatrix m,
                        ConfusionMatrix::Compute(labels, predictions, num_classes));
  return ComputeClassificationMetrics(m);
}

}  // namespace gpos::eval
