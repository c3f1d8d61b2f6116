// gpos/eval/benchmark_metrics.cc: see the header.
#include "gpos/eval/benchmark_metrics.h"

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/eval/stats.h"

namespace gpos::eval {

namespace {
Json Opt(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }
}  // namespace

Json BenchmarkMetrics::ToJson() const {
  return Json{{"n_frames", n_frames},
              {"n_okay", n_okay},
              {"n_non_okay", n_non_okay},
              {"det_rate", Opt(det_rate)},
              {"tp_rate", Opt(tp_rate)},
              {"tn_rate", Opt(tn_rate)},
              {"rmse_px", Opt(rmse_px)},
              {"n_okay_localized", n_okay_localized},
              {"ring_error_median_px", Opt(ring_error_median_px)},
              {"ring_error_p95_px", Opt(ring_error_p95_px)},
              {"auc", Opt(auc)},
              {"target_error_median_mm", Opt(target_error_median_mm)},
              {"target_error_p95_mm", Opt(target_error_p95_mm)},
              {"target_error_max_mm", Opt(target_error_max_mm)},
              {"n_target_evaluated", n_target_evaluated},
              {"n_no_target", n_no_target},
              {"misses", Json{{"not_detected", miss_not_detected},
                              {"marked_patient", miss_marked_patient},
                              {"gesture", miss_gesture},
                              {"not_estimated", miss_not_estimated}}}};
}

StatusOr<BenchmarkMetrics> ComputeBenchmarkMetrics(const std::vector<BenchmarkRecord>& records, double threshold) {
  if (records.empty()) return InvalidArgumentError("benchmark metrics: no frames");
  if (!(threshold > 0 && threshold < 1))
    return InvalidArgumentError("benchmark metrics: threshold must be in (0, 1), got " + std::to_string(threshold));
  BenchmarkMetrics m;
  int det = 0, tp = 0, tn = 0;
  std::vector<double> sq, err;
  std::vector<int> labels;
  std::vector<double> scores;
  for (size_t i = 0; i < records.size(); ++i) {
    const BenchmarkRecord& r = records[i];
    if (!std::isfinite(r.score) || r.score < 0 || r.score > 1)
      return InvalidArgumentError("benchmark metrics: frame " + std::to_string(i) + " has score " +
                                  std::to_string(r.score) + ", expected a finite value in [0, 1]");
    ++m.n_frames;
    det += r.any_hand_detected;
    labels.push_back(r.okay ? 1 : 0);
    scores.push_back(r.score);
    const bool positive = r.score >= threshold;
    if (r.okay) {
      ++m.n_okay;
      if (!positive) {
        if (!r.truth_hand_detected) {
          ++m.miss_not_detected;
        } else if (r.truth_hand_patient) {
          ++m.miss_marked_patient;
        } else if (!r.truth_hand_estimated) {
          ++m.miss_not_estimated;
        } else {
          ++m.miss_gesture;
        }
        continue;
      }
      ++tp;
      if (r.ring_px && r.truth_px) {
        sq.push_back((*r.ring_px - *r.truth_px).squaredNorm());
      }
      if (r.truth_target_mm) {
        if (r.target_mm) {
          err.push_back((*r.target_mm - *r.truth_target_mm).norm());
        } else {
          ++m.n_no_target;
        }
      }
    } else {
      ++m.n_non_okay;
      tn += !positive;
    }
  }
  m.det_rate = static_cast<double>(det) / m.n_frames;
  if (m.n_okay > 0) m.tp_rate = static_cast<double>(tp) / m.n_okay;
  if (m.n_non_okay > 0) m.tn_rate = static_cast<double>(tn) / m.n_non_okay;
  m.n_okay_localized = static_cast<int>(sq.size());
  if (!sq.empty()) {
    double s = 0;
    for (double v : sq) s += v;
    m.rmse_px = std::sqrt(s / static_cast<double>(sq.size()));
    std::vector<double> e;
    for (double v : sq) e.push_back(std::sqrt(v));
    GPOS_ASSIGN_OR_RETURN(Summary es, Summarize(e));
    m.ring_error_median_px = es.p50;
    m.ring_error_p95_px = es.p95;
  }
  m.n_target_evaluated = static_cast<int>(err.size());
  if (!err.empty()) {
    GPOS_ASSIGN_OR_RETURN(Summary s, Summarize(err));
    m.target_error_median_mm = s.p50;
    m.target_error_p95_mm = s.p95;
    m.target_error_max_mm = s.max;
  }
  if (m.n_okay > 0 && m.n_non_okay > 0) {
    GPOS_ASSIGN_OR_RETURN(RocCurve roc, ComputeRocCurve(labels, scores));
    m.auc = roc.auc;
    m.roc = std::move(roc);
  }
  return m;
}

Status WriteRocPng(const std::string& path, const RocCurve& curve, const std::string& title,
                   std::optional<double> operating_threshold) {
  const int W = 480, H = 480, L = 60, R = 20, T = 40, B = 50;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  auto P = [&](double fpr, double tpr) {
    return cv::Point(L + static_cast<int>(std::lround(fpr * (W - L - R))),
                     H - B - static_cast<int>(std::lround(tpr * (H - T - B))));
  };
  const cv::Scalar grid(225, 225, 225), axis(60, 60, 60), curve_colour(180, 90, 20);
  for (int i = 0; i <= 10; ++i) {
    const double v = i / 10.0;
    cv::line(img, P(v, 0), P(v, 1), grid, 1);
    cv::line(img, P(0, v), P(1, v), grid, 1);
    if (i % 2 == 0) {
      char t[8];
      std::snprintf(t, sizeof(t), "%.1f", v);
      cv::putText(img, t, P(v, 0) + cv::Point(-10, 18), cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
      cv::putText(img, t, P(0, v) + cv::Point(-32, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, axis, 1, cv::LINE_AA);
    }
  }
  cv::rectangle(img, P(0, 1), P(1, 0), axis, 1);
  cv::line(img, P(0, 0), P(1, 1), cv::Scalar(170, 170, 170), 1, cv::LINE_AA);
  for (size_t i = 1; i < curve.fpr.size(); ++i)
    cv::line(img, P(curve.fpr[i - 1], curve.tpr[i - 1]), P(curve.fpr[i], curve.tpr[i]), curve_colour, 2, cv::LINE_AA);
  if (operating_threshold) {
    // The last point whose threshold is still >= the operating threshold.
    size_t k = 0;
    for (size_t i = 0; i < curve.thresholds.size(); ++i)
      if (curve.thresholds[i] >= *operating_threshold) k = i;
    cv::circle(img, P(curve.fpr[k], curve.tpr[k]), 5, cv::Scalar(0, 0, 220), -1, cv::LINE_AA);
    char t[96];
    std::snprintf(t, sizeof(t), "T=%.2f: TPR %.3f, FPR %.3f", *operating_threshold, curve.tpr[k], curve.fpr[k]);
    cv::putText(img, t, P(0.3, 0.1), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 200), 1, cv::LINE_AA);
  }
  char a[64];
  std::snprintf(a, sizeof(a), "AUC %.4f (%lld okay, %lld non-okay)", curve.auc, static_cast<long long>(curve.num_positives),
                static_cast<long long>(curve.num_negatives));
  cv::putText(img, a, P(0.3, 0.18), cv::FONT_HERSHEY_SIMPLEX, 0.45, curve_colour, 1, cv::LINE_AA);
  cv::putText(img, title, cv::Point(L, 26), cv::FONT_HERSHEY_SIMPLEX, 0.55, axis, 1, cv::LINE_AA);
  cv::putText(img, "false positive rate", cv::Point(W / 2 - 60, H - 12), cv::FONT_HERSHEY_SIMPLEX, 0.45, axis, 1, cv::LINE_AA);
  cv::Mat ylabel(20, 160, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(ylabel, "true positive rate", cv::Point(4, 14), cv::FONT_HERSHEY_SIMPLEX, 0.45, axis, 1, cv::LINE_AA);
  cv::rotate(ylabel, ylabel, cv::ROTATE_90_COUNTERCLOCKWISE);
  ylabel.copyTo(img(cv::Rect(6, (H - 160) / 2, 20, 160)));
  try {
    if (!cv::imwrite(path, img)) return UnavailableError("ROC plot: cannot write " + path);
  } catch (const cv::Exception& e) {
    return UnavailableError("ROC plot: cannot write " + path + ": " + e.what());
  }
  return OkStatus();
}

}  // namespace gpos::eval
