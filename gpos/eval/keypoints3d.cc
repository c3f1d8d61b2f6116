// gpos/eval/keypoints3d.cc: FreiHAND EvalUtil, align_w_scale and mmpose's similarity transform.
#include "gpos/eval/keypoints3d.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "gpos/eval/check.h"
#include "gpos/eval/numpy_compat.h"

namespace gpos::eval {
namespace {

using Points = Eigen::Matrix<double, Eigen::Dynamic, 3>;  // N x 3, one point per row

Status CheckPointSets(const std::vector<Vec3d>& gt_m, const std::vector<Vec3d>& pred_m) {
  GPOS_RETURN_IF_ERROR(internal::CheckSameSize("pred_m", pred_m.size(), "gt_m", gt_m.size()));
  GPOS_RETURN_IF_ERROR(internal::CheckNotEmpty("gt_m", gt_m.size()));
  for (size_t i = 0; i < gt_m.size(); ++i) {
    if (!gt_m[i].allFinite())
      return InvalidArgumentError("gt_m[" + std::to_string(i) + "] is not finite");
    if (!pred_m[i].allFinite()) {
      return InvalidArgumentError("pred_m[" + std::to_string(i) + "] is not finite");
    }
  }
  return OkStatus();
}

Points ToMatrix(const std::vector<Vec3d>& pts) {
  Points m(static_cast<Eigen::Index>(pts.size()), 3);
  for (size_t i = 0; i < pts.size(); ++i) m.row(static_cast<Eigen::Index>(i)) = pts[i].transpose();
  return m;
}

std::vector<Vec3d> FromMatrix(const Points& m) {
  std::vector<Vec3d> pts(static_cast<size_t>(m.rows()));
  for (Eigen::Index i = 0; i < m.rows(); ++i) pts[static_cast<size_t>(i)] = m.row(i).transpose();
  return pts;
}

// Validated input; FH eval.py align_w_scale.
std::vector<Vec3d> UncheckedAlignFreiHand(const std::vector<Vec3d>& gt_m,
                                          const std::vector<Vec3d>& pred_m) {
  const Points gt = ToMatrix(gt_m);
  const Points pred = ToMatrix(pred_m);
  const Eigen::RowVector3d t1 = gt.colwise().mean();
  const Eigen::RowVector3d t2 = pred.colwise().mean();
  Points a = gt.rowwise() - t1;
  Points b = pred.rowwise() - t2;
  const double s1 = a.norm() + 1e-8;  // Frobenius norm
  a /= s1;
  const double s2 = b.norm() + 1e-8;
  b /= s2;
  // scipy.linalg.orthogonal_procrustes(a, b): u, w, vt = svd(a^T b); R = u vt; scale = sum(w).
  const Eigen::Matrix3d m = a.transpose() * b;
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
  const double scale = svd.singularValues().sum();
  Points aligned = (b * r.transpose()) * scale;
  aligned = (aligned * s1).rowwise() + t1;
  return FromMatrix(aligned);
}

// Validated input; MMP mesh_eval.py compute_similarity_transform(source=pred, target=gt).
StatusOr<std::vector<Vec3d>> UncheckedAlignMmpose(const std::vector<Vec3d>& gt_m,
                                                  const std::vector<Vec3d>& pred_m) {
  // Column-major 3 x N, as the mmpose code transposes.
  const Eigen::Matrix3Xd src = ToMatrix(pred_m).transpose();
  const Eigen::Matrix3Xd dst = ToMatrix(gt_m).transpose();
  const Eigen::Vector3d mu1 = src.rowwise().mean();
  const Eigen::Vector3d mu2 = dst.rowwise().mean();
  const Eigen::Matrix3Xd x1 = src.colwise() - mu1;
  const Eigen::Matrix3Xd x2 = dst.colwise() - mu2;
  const double var1 = x1.squaredNorm();
  if (!(var1 > 0.0)) {
    return FailedPreconditionError(
        "mmpose Procrustes alignment is undefined: pred_m has zero spread (all points equal), so "
        "the scale would divide by 0");
  }
  const Eigen::Matrix3d k = x1 * x2.transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(k, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  Eigen::Matrix3d z = Eigen::Matrix3d::Identity();
  const double det = (u * v.transpose()).determinant();
  z(2, 2) *= det > 0 ? 1.0 : (det < 0 ? -1.0 : 0.0);  // np.sign
  const Eigen::Matrix3d r = v * z * u.transpose();
  const double scale = (r * k).trace() / var1;
  const Eigen::Vector3d t = mu2 - scale * (r * mu1);
  const Eigen::Matrix3Xd hat = (scale * (r * src)).colwise() + t;
  return FromMatrix(hat.transpose());
}

Status CheckOptions(const Keypoints3dOptions& o) {
  if (!(std::isfinite(o.pck_min_m) && std::isfinite(o.pck_max_m) && o.pck_min_m >= 0.0 &&
        o.pck_max_m > o.pck_min_m)) {
    return InvalidArgumentError("PCK range must satisfy 0 <= pck_min_m < pck_max_m, got [" +
                                internal::FormatDouble(o.pck_min_m) + ", " +
                                internal::FormatDouble(o.pck_max_m) + "]");
  }
  if (o.pck_steps < 2) {
    return InvalidArgumentError("pck_steps must be >= 2, got " + std::to_string(o.pck_steps));
  }
  return OkStatus();
}

double SortedMedian(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : (v[n / 2 - 1] + v[n / 2]) / 2.0;
}

const char* AlignmentName(Alignment a) {
  switch (a) {
    case Alignment::kNone:
      return "MPJPE";
    case Alignment::kFreiHand:
      return "PA-MPJPE";
    case Alignment::kMmposeProcrustes:
      return "PA-MPJPE(mmpose)";
  }
  return "MPJPE";
}

}  // namespace

StatusOr<std::vector<Vec3d>> AlignWithScaleFreiHand(const std::vector<Vec3d>& gt_m,
                                                    const std::vector<Vec3d>& pred_m) {
  GPOS_RETURN_IF_ERROR(CheckPointSets(gt_m, pred_m));
  return UncheckedAlignFreiHand(gt_m, pred_m);
}

StatusOr<std::vector<Vec3d>> AlignSimilarityMmpose(const std::vector<Vec3d>& gt_m,
                                                   const std::vector<Vec3d>& pred_m) {
  GPOS_RETURN_IF_ERROR(CheckPointSets(gt_m, pred_m));
  return UncheckedAlignMmpose(gt_m, pred_m);
}

StatusOr<std::vector<Vec3d>> AlignPrediction(const std::vector<Vec3d>& gt_m,
                                             const std::vector<Vec3d>& pred_m,
                                             Alignment alignment) {
  GPOS_RETURN_IF_ERROR(CheckPointSets(gt_m, pred_m));
  switch (alignment) {
    case Alignment::kNone:
      return pred_m;
    case Alignment::kFreiHand:
      return UncheckedAlignFreiHand(gt_m, pred_m);
    case Alignment::kMmposeProcrustes:
      return UncheckedAlignMmpose(gt_m, pred_m);
  }
  return InvalidArgumentError("unknown alignment " + std::to_string(static_cast<int>(alignment)));
}

StatusOr<Keypoints3dMetrics> EvaluateKeypoints3d(const std::vector<Keypoints3dSample>& samples,
                                                 const Keypoints3dOptions& options) {
  GPOS_RETURN_IF_ERROR(CheckOptions(options));
  GPOS_RETURN_IF_ERROR(internal::CheckNotEmpty("samples", samples.size()));
  const size_t num_kp = samples[0].gt_m.size();
  // errors[k] = e_nk over samples n where k is visible (EvalUtil.data).
  std::vector<std::vector<double>> errors(num_kp);
  for (size_t n = 0; n < samples.size(); ++n) {
    const Keypoints3dSample& s = samples[n];
    const std::string where = "samples[" + std::to_string(n) + "]";
    if (s.gt_m.size() != num_kp) {
      std::ostringstream os;
      os << where << ".gt_m has " << s.gt_m.size() << " keypoints but samples[0].gt_m has "
         << num_kp;
      return InvalidArgumentError(os.str());
    }
    if (!s.visible.empty() && s.visible.size() != num_kp) {
      std::ostringstream os;
      os << where << ".visible has " << s.visible.size() << " entries but gt_m has " << num_kp
         << " (leave it empty for all visible)";
      return InvalidArgumentError(os.str());
    }
    auto aligned = AlignPrediction(s.gt_m, s.pred_m, options.alignment);
    if (!aligned.ok()) return aligned.status().WithContext(where);
    for (size_t k = 0; k < num_kp; ++k) {
      if (!s.visible.empty() && !s.visible[k]) continue;
      errors[k].push_back((s.gt_m[k] - (*aligned)[k]).norm());
    }
  }

  Keypoints3dMetrics m;
  m.alignment = options.alignment;
  m.num_samples = static_cast<int>(samples.size());
  m.thresholds_m = internal::Linspace(options.pck_min_m, options.pck_max_m, options.pck_steps);
  const std::vector<double> ones(m.thresholds_m.size(), 1.0);
  const double norm_factor = internal::Trapz(ones, m.thresholds_m);
  m.pck_curve.assign(m.thresholds_m.size(), 0.0);
  m.per_keypoint_mean_m.assign(num_kp, std::nullopt);
  double mean_sum = 0, median_sum = 0, auc_sum = 0, pooled_sum = 0;
  size_t pooled_count = 0;
  for (size_t k = 0; k < num_kp; ++k) {
    const std::vector<double>& e = errors[k];
    if (e.empty()) continue;
    double sum = 0;
    for (double v : e) sum += v;
    const double mean = sum / static_cast<double>(e.size());
    m.per_keypoint_mean_m[k] = mean;
    mean_sum += mean;
    median_sum += SortedMedian(e);
    pooled_sum += sum;
    pooled_count += e.size();
    std::vector<double> pck(m.thresholds_m.size());
    for (size_t t = 0; t < m.thresholds_m.size(); ++t) {
      const auto hits =
          std::count_if(e.begin(), e.end(), [&](double v) { return v <= m.thresholds_m[t]; });
      pck[t] = static_cast<double>(hits) / static_cast<double>(e.size());
      m.pck_curve[t] += pck[t];
    }
    auc_sum += internal::Trapz(pck, m.thresholds_m) / norm_factor;
    ++m.num_keypoints_evaluated;
  }
  if (m.num_keypoints_evaluated == 0) {
    return FailedPreconditionError("no keypoint is visible in any sample; nothing to evaluate");
  }
  const double nk = m.num_keypoints_evaluated;
  m.mpjpe_m = mean_sum / nk;
  m.median_epe_m = median_sum / nk;
  m.auc = auc_sum / nk;
  m.pooled_mpjpe_m = pooled_sum / static_cast<double>(pooled_count);
  for (double& p : m.pck_curve) p /= nk;
  return m;
}

StatusOr<FreiHandResult> EvaluateFreiHand(const std::vector<Keypoints3dSample>& samples) {
  FreiHandResult r;
  GPOS_ASSIGN_OR_RETURN(r.unaligned, EvaluateKeypoints3d(samples));
  Keypoints3dOptions aligned;
  aligned.alignment = Alignment::kFreiHand;
  GPOS_ASSIGN_OR_RETURN(r.aligned, EvaluateKeypoints3d(samples, aligned));
  return r;
}

std::string FormatKeypoints3dReport(const Keypoints3dMetrics& m) {
  char buf[256];
  const double lo_mm = m.thresholds_m.empty() ? 0.0 : m.thresholds_m.front() * 1000.0;
  const double hi_mm = m.thresholds_m.empty() ? 0.0 : m.thresholds_m.back() * 1000.0;
  std::snprintf(buf, sizeof(buf), "%s %.2f mm, median %.2f mm, AUC(%g-%g mm) %.3f, %d samples",
                AlignmentName(m.alignment), m.mpjpe_mm(), m.median_epe_mm(), lo_mm, hi_mm, m.auc,
                m.num_samples);
  return buf;
}

}  // namespace gpos::eval
