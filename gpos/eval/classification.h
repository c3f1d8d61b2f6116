// gpos/eval/classification.h: single-label multiclass confusion matrix, accuracy and F1 variants.
//
// Definitions (DATASETS.md §5.5, as torchmetrics computes them for HaGRID):
//   Confusion matrix C[t][p] = number of samples with true class t predicted as p.
//   Per class c: TP = C[c][c], FP = column sum - TP, FN = row sum - TP, support = row sum.
//   precision_c = TP/(TP+FP), recall_c = TP/(TP+FN), F1_c = 2TP/(2TP+FP+FN); any 0/0 is 0
//     (zero_division = 0, the torchmetrics behaviour).
//   macro F1    = mean of F1_c over the classes that occur at all (TP+FP+FN > 0). A class that
//                 never appears in labels or predictions is left out, as torchmetrics 0.8 does
//                 (sklearn would count it as 0).
//   weighted F1 = sum_c support_c * F1_c / sum_c support_c. HaGRID v1's "F1 Gestures"
//                 (torchmetrics 0.8 f1_score(average='weighted')).
//   micro F1    = 2*sum TP / (2*sum TP + sum FP + sum FN). For single-label multiclass this equals
//                 accuracy; HaGRID v2's F1Score default (average='micro').
//   accuracy    = trace(C) / N.
// Sources: HG1 classifier/metrics.py, HG2M custom_utils/utils.py, torchmetrics F1Score docs.
// Metrics are dataset-level (one pass over all samples), not a mean of per-batch values.
//
//   std::vector<int> labels = {0, 1, 2, 2}, predicted = {0, 2, 2, 2};
//   GPOS_ASSIGN_OR_RETURN(eval::ClassificationMetrics m,
//                         eval::EvaluateClassification(labels, predicted, /*num_classes=*/3));
//   // m.accuracy == 0.75, m.per_class[1].f1 == 0, m.weighted_f1 == ...
#pragma once

#include <cstdint>
#include <vector>

#include "gpos/core/status.h"

namespace gpos::eval {

class ConfusionMatrix {
 public:
  // Counts labels[i] (true class) against predictions[i]. Both must have the same size and hold
  // class indices in [0, num_classes); num_classes >= 1.
  static StatusOr<ConfusionMatrix> Compute(const std::vector<int>& labels,
                                           const std::vector<int>& predictions, int num_classes);

  int num_classes() const { return num_classes_; }
  // Samples of true class `true_class` predicted as `predicted_class`.
  int64_t count(int true_class, int predicted_class) const {
    return counts_[static_cast<size_t>(true_class) * num_classes_ + predicted_class];
  }
  int64_t total() const;
  // Row-major num_classes x num_classes counts (row = true class).
  const std::vector<int64_t>& counts() const { return counts_; }

 private:
  explicit ConfusionMatrix(int num_classes)
      : num_classes_(num_classes), counts_(num_classes * num_classes, 0) {}
  int num_classes_;
  std::vector<int64_t> counts_;
};

struct ClassScores {
  int64_t tp = 0, fp = 0, fn = 0;
  int64_t support = 0;  // number of samples whose true class is this one (TP + FN)
  double precision = 0;
  double recall = 0;
  double f1 = 0;
};

struct ClassificationMetrics {
  std::vector<ClassScores> per_class;  // indexed by class
  double accuracy = 0;
  double macro_f1 = 0;     // over classes with TP+FP+FN > 0
  double weighted_f1 = 0;  // by support (HaGRID v1)
  double micro_f1 = 0;     // == accuracy for single-label data (HaGRID v2)
  int64_t num_samples = 0;
};

// Metrics from a confusion matrix. kInvalidArgument if the matrix holds no samples.
StatusOr<ClassificationMetrics> ComputeClassificationMetrics(const ConfusionMatrix& confusion);

// ConfusionMatrix::Compute followed by ComputeClassificationMetrics.
StatusOr<ClassificationMetrics> EvaluateClassification(const std::vector<int>& labels,
                                                       const std::vector<int>& predictions,
                                                       int num_classes);

}  // namespace gpos::eval
