// gpos/eval/keypoints2d.cc: mmpose-compatible PCK / AUC / EPE.
#include "gpos/eval/keypoints2d.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>

#include "gpos/eval/check.h"

namespace gpos::eval {
namespace {

std::string At(size_t n) { return "instances[" + std::to_string(n) + "]"; }
std::string At(size_t n, const char* field, size_t k) {
  return At(n) + "." + field + "[" + std::to_string(k) + "]";
}

Status CheckInstances(const std::vector<Keypoints2dInstance>& instances) {
  GPOS_RETURN_IF_ERROR(internal::CheckNotEmpty("instances", instances.size()));
  const size_t k = instances[0].gt_px.size();
  if (k == 0)
    return InvalidArgumentError("instances[0].gt_px is empty; need at least one keypoint");
  for (size_t n = 0; n < instances.size(); ++n) {
    const Keypoints2dInstance& in = instances[n];
    std::ostringstream os;
    if (in.gt_px.size() != k) {
      os << At(n) << ".gt_px has " << in.gt_px.size() << " keypoints but instances[0].gt_px has "
         << k;
      return InvalidArgumentError(os.str());
    }
    if (in.pred_px.size() != k) {
      os << At(n) << ".pred_px has " << in.pred_px.size() << " keypoints but gt_px has " << k;
      return InvalidArgumentError(os.str());
    }
    if (!in.gt_visible.empty() && in.gt_visible.size() != k) {
      os << At(n) << ".gt_visible has " << in.gt_visible.size() << " entries but gt_px has " << k
         << " (leave it empty for all visible)";
      return InvalidArgumentError(os.str());
    }
    for (size_t j = 0; j < k; ++j) {
      if (!in.gt_px[j].allFinite())
        return InvalidArgumentError(At(n, "gt_px", j) + " is not finite");
      if (!in.pred_px[j].allFinite())
        return InvalidArgumentError(At(n, "pred_px", j) + " is not finite");
      if (!in.gt_visible.empty() && !(in.gt_visible[j] >= 0.0 && std::isfinite(in.gt_visible[j]))) {
        return InvalidArgumentError(At(n, "gt_visible", j) + " must be finite and >= 0, got " +
                                    internal::FormatDouble(in.gt_visible[j]));
      }
    }
    const Box2d& b = in.gt_box_px;
    if (!(std::isfinite(b.x0) && std::isfinite(b.y0) && std::isfinite(b.x1) &&
          std::isfinite(b.y1))) {
      return InvalidArgumentError(At(n) + ".gt_box_px is not finite");
    }
    if (!b.valid()) {
      os << At(n) << ".gt_box_px has negative size (" << b.width() << " x " << b.height() << ")";
      return InvalidArgumentError(os.str());
    }
  }
  return OkStatus();
}

bool Visible(const Keypoints2dInstance& in, size_t k) {
  return in.gt_visible.empty() || in.gt_visible[k] > 0.0;
}

// mmpose _calc_distances + _distance_acc + keypoint_pck_accuracy, with one norm per instance
// (a norm <= 0 masks the instance). Inputs are validated.
PckResult PckWithNorms(const std::vector<Keypoints2dInstance>& instances, double thr,
                       const std::vector<double>& norms) {
  const size_t num_kp = instances[0].gt_px.size();
  const float thr32 = static_cast<float>(thr);
  PckResult r;
  r.per_keypoint.assign(num_kp, -1.0);
  double sum = 0;
  for (size_t k = 0; k < num_kp; ++k) {
    int64_t valid = 0, hits = 0;
    for (size_t n = 0; n < instances.size(); ++n) {
      if (norms[n] <= 0.0 || !Visible(instances[n], k)) continue;
      const float d =
          static_cast<float>((instances[n].pred_px[k] - instances[n].gt_px[k]).norm() / norms[n]);
      ++valid;
      if (d < thr32) ++hits;
    }
    if (valid == 0) continue;
    r.per_keypoint[k] = static_cast<double>(hits) / static_cast<double>(valid);
    sum += r.per_keypoint[k];
    ++r.num_valid_keypoints;
  }
  r.mean = r.num_valid_keypoints > 0 ? sum / r.num_valid_keypoints : 0.0;
  return r;
}

Status CheckThreshold(double thr) {
  if (!(std::isfinite(thr) && thr > 0.0)) {
    return InvalidArgumentError("thr must be finite and > 0, got " + internal::FormatDouble(thr));
  }
  return OkStatus();
}

Status CheckNorm(double norm_px) {
  if (!(std::isfinite(norm_px) && norm_px > 0.0)) {
    return InvalidArgumentError("norm_px must be finite and > 0, got " +
                                internal::FormatDouble(norm_px));
  }
  return OkStatus();
}

double UncheckedAuc(const std::vector<Keypoints2dInstance>& instances, double norm_px,
                    int num_thresholds) {
  const std::vector<double> norms(instances.size(), norm_px);
  double auc = 0;
  for (int i = 0; i < num_thresholds; ++i) {
    const double thr = 1.0 * i / num_thresholds;
    auc += 1.0 / num_thresholds * PckWithNorms(instances, thr, norms).mean;
  }
  return auc;
}

}  // namespace

StatusOr<PckResult> PckAccuracy(const std::vector<Keypoints2dInstance>& instances, double thr) {
  GPOS_RETURN_IF_ERROR(CheckInstances(instances));
  GPOS_RETURN_IF_ERROR(CheckThreshold(thr));
  std::vector<double> norms(instances.size());
  for (size_t n = 0; n < instances.size(); ++n) {
    norms[n] = std::max(instances[n].gt_box_px.width(), instances[n].gt_box_px.height());
  }
  return PckWithNorms(instances, thr, norms);
}

StatusOr<PckResult> PckAccuracyFixedNorm(const std::vector<Keypoints2dInstance>& instances,
                                         double thr, double norm_px) {
  GPOS_RETURN_IF_ERROR(CheckInstances(instances));
  GPOS_RETURN_IF_ERROR(CheckThreshold(thr));
  GPOS_RETURN_IF_ERROR(CheckNorm(norm_px));
  return PckWithNorms(instances, thr, std::vector<double>(instances.size(), norm_px));
}

StatusOr<double> PckAuc(const std::vector<Keypoints2dInstance>& instances, double norm_px,
                        int num_thresholds) {
  GPOS_RETURN_IF_ERROR(CheckInstances(instances));
  GPOS_RETURN_IF_ERROR(CheckNorm(norm_px));
  if (num_thresholds < 1) {
    return InvalidArgumentError("num_thresholds must be >= 1, got " +
                                std::to_string(num_thresholds));
  }
  return UncheckedAuc(instances, norm_px, num_thresholds);
}

StatusOr<EpeResult> KeypointEpe(const std::vector<Keypoints2dInstance>& instances) {
  GPOS_RETURN_IF_ERROR(CheckInstances(instances));
  EpeResult r;
  double sum = 0;
  for (const Keypoints2dInstance& in : instances) {
    for (size_t k = 0; k < in.gt_px.size(); ++k) {
      if (!Visible(in, k)) continue;
      sum += (in.pred_px[k] - in.gt_px[k]).norm();
      ++r.num_valid;
    }
  }
  r.mean_px = sum / static_cast<double>(std::max<int64_t>(1, r.num_valid));
  return r;
}

StatusOr<Keypoints2dMetrics> EvaluateKeypoints2d(const std::vector<Keypoints2dInstance>& instances,
                                                 const Keypoints2dOptions& options) {
  Keypoints2dMetrics m;
  GPOS_ASSIGN_OR_RETURN(m.pck, PckAccuracy(instances, options.pck_thr));
  GPOS_ASSIGN_OR_RETURN(m.auc, PckAuc(instances, options.auc_norm_px, options.auc_num_thresholds));
  GPOS_ASSIGN_OR_RETURN(m.epe, KeypointEpe(instances));
  return m;
}

}  // namespace gpos::eval
