// gpos/eval/roc.h: ROC curves and ROC AUC (binary and one-vs-rest multiclass), rates at a
// threshold.
//
// Definitions (DATASETS.md §5.2; scikit-learn roc_curve / roc_auc_score semantics):
//   A sample is predicted positive when score >= threshold.
//   Curve: one point per distinct score, in decreasing threshold order, plus a first point (0, 0)
//     at threshold +inf. FPR = FP/N, TPR = TP/P. Every distinct threshold is kept (sklearn's
//     drop_intermediate=False), so tied scores form one point and the curve ends at (1, 1).
//   AUC: trapezoid rule over those points. This equals P(s+ > s-) + 1/2 P(s+ = s-) over all
//     (positive, negative) pairs. Computed from integer counts, so it is exact up to one division.
//   One-vs-rest multiclass: the binary AUC of class k uses label == k as positive and score column
//     k. macro = mean over classes, weighted = mean weighted by class support (number of
//     positives); HaGRID v1 reported the weighted one (torchmetrics 0.8
//     auroc(average='weighted'), HG1 classifier/metrics.py).
//     A class with no positives or no negatives has no defined AUC: it is EXCLUDED from both
//     averages (its per-class AUC is nullopt). sklearn raises instead; we exclude so that a test
//     split missing one gesture still reports the others. Error only if no class is left.
// Binary ROC on data with no positives or no negatives is kFailedPrecondition, naming which.
//
//   std::vector<int> labels = {0, 0, 1, 1};
//   std::vector<double> scores = {0.1, 0.4, 0.35, 0.8};
//   GPOS_ASSIGN_OR_RETURN(eval::RocCurve roc, eval::ComputeRocCurve(labels, scores));
//   // roc.auc == 0.75
//   GPOS_RETURN_IF_ERROR(eval::WriteRocCsv("runs/eval/roc.csv", roc));  // plotting lives elsewhere
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/status.h"

namespace gpos::eval {

struct RocCurve {
  // Parallel arrays, one entry per point, in decreasing threshold order. thresholds[0] is +inf
  // (nothing predicted positive, point (0, 0)); the last point is (1, 1).
  std::vector<double> thresholds;
  std::vector<double> fpr;  // false positive rate, FP / num_negatives
  std::vector<double> tpr;  // true positive rate, TP / num_positives
  double auc = 0;
  int64_t num_positives = 0;
  int64_t num_negatives = 0;
};

// labels[i] is 0 (negative) or 1 (positive); scores[i] finite, higher = more positive.
StatusOr<RocCurve> ComputeRocCurve(const std::vector<int>& labels,
                                   const std::vector<double>& scores);
// Just the AUC of ComputeRocCurve.
StatusOr<double> RocAuc(const std::vector<int>& labels, const std::vector<double>& scores);

struct OneVsRestAuc {
  // Per class: the binary AUC, or nullopt when the class has no positives or no negatives
  // (excluded from the averages).
  std::vector<std::optional<double>> per_class_auc;
  std::vector<int64_t> support;  // number of samples whose label is that class
  double macro_auc = 0;          // mean over included classes
  double weighted_auc = 0;       // support-weighted mean over included classes (HaGRID v1)
  int num_included_classes = 0;
};

// labels[i] in [0, K); scores[i] is a row of K finite per-class scores (probabilities or logits;
// rows need not sum to 1). K = scores[0].size() >= 2.
StatusOr<OneVsRestAuc> ComputeOneVsRestAuc(const std::vector<int>& labels,
                                           const std::vector<std::vector<double>>& scores);

// Confusion counts and rates at one operating point (score >= threshold is positive).
struct BinaryRates {
  int64_t tp = 0, fp = 0, tn = 0, fn = 0;
  std::optional<double> tpr;  // TP / (TP + FN), sensitivity; nullopt when there are no positives
  std::optional<double> tnr;  // TN / (TN + FP), specificity; nullopt when there are no negatives
};
// threshold may be +-inf but not NaN.
StatusOr<BinaryRates> RatesAtThreshold(const std::vector<int>& labels,
                                       const std::vector<double>& scores, double threshold);

// Writes "threshold,fpr,tpr" and one line per point (the first threshold is written "inf").
// kUnavailable when the file cannot be written.
Status WriteRocCsv(const std::string& path, const RocCurve& curve);

}  // namespace gpos::eval
