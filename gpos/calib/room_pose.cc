// gpos/calib/room_pose.cc
#include "gpos/calib/room_pose.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include <Eigen/Dense>

namespace gpos::calib {
namespace {

std::string F(double v, int digits) {
  char b[32];
  std::snprintf(b, sizeof(b), "%.*f", digits, v);
  return b;
}

// The pixel a cell's samples are centred on (every sample_step-th pixel from the cell's corner).
Vec2d CellPixel(const DepthReference& ref, int cx, int cy) {
  const int n = (ref.cell_px + ref.sample_step - 1) / ref.sample_step;
  const double off = ref.sample_step * (n - 1) * 0.5;
  return Vec2d(cx * ref.cell_px + off, cy * ref.cell_px + off);
}

// A small rotation vector -> rotation matrix.
Eigen::Matrix3d Exp(const Vec3d& w) {
  const double a = w.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

}  // namespace

Status CameraMotionOptions::Validate() const {
  if (!(min_valid_fraction > 0 && min_valid_fraction <= 1))
    return InvalidArgumentError("camera motion: min_valid_fraction must be in (0, 1]");
  if (min_cells < 6) return InvalidArgumentError("camera motion: min_cells must be >= 6");
  if (!(outlier_mm > 0) || !(huber_mm > 0) || !(coarse_outlier_mm > 0))
    return InvalidArgumentError("camera motion: outlier_mm, coarse_outlier_mm and huber_mm must be > 0");
  if (coarse_iterations < 0 || coarse_iterations >= iterations)
    return InvalidArgumentError("camera motion: coarse_iterations must be in [0, iterations)");
  if (!(min_inlier_fraction >= 0 && min_inlier_fraction <= 1))
    return InvalidArgumentError("camera motion: min_inlier_fraction must be in [0, 1]");
  if (iterations < 1 || iterations > 100) return InvalidArgumentError("camera motion: iterations must be in [1, 100]");
  if (!(min_information >= 0)) return InvalidArgumentError("camera motion: min_information must be >= 0");
  if (!(max_displacement_mm > 0)) return InvalidArgumentError("camera motion: max_displacement_mm must be > 0");
  if (window_frames < 1 || window_frames > 300 || estimate_every < 1)
    return InvalidArgumentError("camera motion: window_frames must be in [1, 300] and estimate_every >= 1");
  if (fault_estimates < 1 || verify_estimates < 1)
    return InvalidArgumentError("camera motion: fault_estimates and verify_estimates must be >= 1");
  return OkStatus();
}

Json CameraMotionEstimate::ToJson() const {
  return Json{{"valid", valid},           {"ok", ok},
              {"displacement_mm", displacement_mm}, {"translation_mm", translation_mm},
              {"rotation_deg", rotation_deg}, {"n_cells", n_cells},
              {"n_inliers", n_inliers},   {"rms_mm", rms_mm}, {"mismatch", mismatch},
              {"reason", reason}};
}

RoomPlanes BuildRoomPlanes(const DepthReference& ref, const PinholeCamera& cam) {
  RoomPlanes rp;
  auto ref_mm = [&](int cx, int cy) -> double {
    if (cx < 0 || cy < 0 || cx >= ref.cols || cy >= ref.rows) return 0;
    return ref.mm[static_cast<size_t>(cy) * ref.cols + cx];
  };
  auto back = [&](int cx, int cy, double z_mm) { return Vec3d(cam.BackProject(CellPixel(ref, cx, cy), z_mm * 1e-3) * 1e3); };
  for (int cy = 0; cy < ref.rows; ++cy)
    for (int cx = 0; cx < ref.cols; ++cx) {
      const double z = ref_mm(cx, cy);
      if (z <= 0) continue;
      const double zl = ref_mm(cx - 1, cy), zr = ref_mm(cx + 1, cy), zu = ref_mm(cx, cy - 1), zd = ref_mm(cx, cy + 1);
      // On a plane the inverse depth is affine in the image, so its second difference vanishes: a
      // cell is planar when z (1/zl + 1/zr) and z (1/zu + 1/zd) are within 1 % of 2 (edges and
      // corners are not), with neighbours within 25 % of its depth.
      if (zl <= 0 || zr <= 0 || zu <= 0 || zd <= 0) continue;
      if (std::fabs(z * (1 / zl + 1 / zr) - 2) > 0.01 || std::fabs(z * (1 / zu + 1 / zd) - 2) > 0.01) continue;
      if (std::fabs(zl - z) > 0.25 * z || std::fabs(zr - z) > 0.25 * z || std::fabs(zu - z) > 0.25 * z ||
          std::fabs(zd - z) > 0.25 * z)
        continue;
      const Vec3d n = (back(cx + 1, cy, zr) - back(cx - 1, cy, zl)).cross(back(cx, cy + 1, zd) - back(cx, cy - 1, zu));
      if (n.norm() < 1e-9) continue;
      Vec3d nn = n.normalized();
      const Vec3d p = back(cx, cy, z);
      if (nn.dot(p) > 0) nn = -nn;  // facing the camera
      rp.cx.push_back(cx);
      rp.cy.push_back(cy);
      rp.ray.push_back(back(cx, cy, 1.0));  // the point at 1 mm depth: the point at z mm is z * ray
      rp.p.push_back(p);
      rp.n.push_back(nn);
    }
  return rp;
}

void SampleRoomPlanes(const cv::Mat& d, const DepthReference& ref, const RoomPlanes& rp, double min_valid_fraction,
                      std::vector<uint16_t>* out) {
  out->assign(rp.p.size(), 0);
  std::vector<uint16_t> buf;
  for (size_t i = 0; i < rp.p.size(); ++i) (*out)[i] = RoomCellDepth(d, ref, rp.cx[i], rp.cy[i], min_valid_fraction, buf);
}

namespace {

std::string CheckInputs(const cv::Mat& d, const DepthReference& ref, const PinholeCamera& cam,
                        const std::vector<Vec3d>& check_points) {
  const std::string un = "camera position unverified: ";
  if (d.empty() || d.type() != CV_16UC1) return un + "the depth image must be CV_16UC1 (mm)";
  if (d.cols != ref.width_px || d.rows != ref.height_px || cam.width_px != ref.width_px || cam.height_px != ref.height_px)
    return un + "the depth image (" + std::to_string(d.cols) + "x" + std::to_string(d.rows) + "), the camera (" +
           std::to_string(cam.width_px) + "x" + std::to_string(cam.height_px) + ") and the room reference (" +
           std::to_string(ref.width_px) + "x" + std::to_string(ref.height_px) + ") differ in size";
  if (check_points.empty()) return un + "no check points at the table";
  return "";
}

}  // namespace

CameraMotionEstimate SolveCameraMotion(const RoomPlanes& rp, const std::vector<uint16_t>& now_mm,
                                       const std::vector<Vec3d>& check_points, const CameraMotionOptions& o) {
  CameraMotionEstimate e;
  const std::string un = "camera position unverified: ";
  if (Status s = o.Validate(); !s.ok()) {
    e.reason = s.message();
    return e;
  }
  std::vector<size_t> idx;
  for (size_t i = 0; i < rp.p.size() && i < now_mm.size(); ++i)
    if (now_mm[i]) idx.push_back(i);
  e.n_cells = static_cast<int>(idx.size());
  if (e.n_cells < o.min_cells) {
    e.reason = un + std::to_string(e.n_cells) + " planar room cells visible < " + std::to_string(o.min_cells);
    return e;
  }
  // Gauss-Newton on A (current -> reference camera): A C = R C + t.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Vec3d t = Vec3d::Zero();
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  int inliers = 0;
  double sum_r2 = 0;
  for (int it = 0; it < o.iterations; ++it) {
    H.setZero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    inliers = 0;
    sum_r2 = 0;
    // Coarse to fine: a wide outlier margin first (a knock of centimetres still converges), then
    // the fine one (partly covered cells and the edges of people are left out).
    const double margin = it < o.coarse_iterations ? std::max(o.coarse_outlier_mm, o.outlier_mm) : o.outlier_mm;
    for (size_t i : idx) {
      const Vec3d c = R * (rp.ray[i] * static_cast<double>(now_mm[i])) + t;
      const double r = rp.n[i].dot(c - rp.p[i]);
      if (std::fabs(r) > margin) continue;
      const double w = std::fabs(r) <= o.huber_mm ? 1.0 : o.huber_mm / std::fabs(r);
      Eigen::Matrix<double, 6, 1> J;
      J.head<3>() = c.cross(rp.n[i]) * 1e-3;  // rotation in milliradians
      J.tail<3>() = rp.n[i];
      H += w * J * J.transpose();
      g += w * J * r;
      ++inliers;
      sum_r2 += r * r;
    }
    if (inliers < o.min_cells) break;
    const Eigen::Matrix<double, 6, 1> dx = H.ldlt().solve(-g);
    if (!dx.allFinite()) break;
    const Vec3d dw = dx.head<3>() * 1e-3, dt = dx.tail<3>();
    const Eigen::Matrix3d dR = Exp(dw);
    R = dR * R;
    t = dR * t + dt;
    if (it >= o.coarse_iterations && dw.norm() < 1e-8 && dt.norm() < 1e-4) break;
  }
  e.n_inliers = inliers;
  e.rms_mm = inliers ? std::sqrt(sum_r2 / inliers) : 0;
  if (inliers < o.min_cells || inliers < o.min_inlier_fraction * e.n_cells) {
    // The room is in view but does not match its reference: the camera moved too far to follow,
    // or the room changed. Either way the calibration cannot be trusted: a fault, not a hold.
    e.mismatch = true;
    e.reason = "camera position lost: only " + std::to_string(inliers) + " of " + std::to_string(e.n_cells) +
               " room cells lie on the room's surfaces now: the camera moved, or the room changed; recalibrate";
    return e;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(H / inliers);
  if (eig.eigenvalues()(0) < o.min_information) {
    e.reason = un + "the visible room does not fix the camera's pose (information " + F(eig.eigenvalues()(0), 5) + " < " +
               F(o.min_information, 5) + ")";
    return e;
  }
  Isometry3d A = Isometry3d::Identity();
  A.linear() = R;
  A.translation() = t * 1e-3;
  e.motion = A.inverse();
  e.translation_mm = e.motion.translation().norm() * 1e3;
  e.rotation_deg = Eigen::AngleAxisd(e.motion.rotation()).angle() * 180.0 / M_PI;
  for (const Vec3d& p : check_points) e.displacement_mm = std::max(e.displacement_mm, (A * p - p).norm() * 1e3);
  e.valid = true;
  if (e.displacement_mm > o.max_displacement_mm) {
    e.reason = "camera moved since calibration: " + F(e.displacement_mm, 1) + " mm at the table > " +
               F(o.max_displacement_mm, 1) + " mm (" + F(e.translation_mm, 1) + " mm, " + F(e.rotation_deg, 3) +
               " deg against " + std::to_string(inliers) + " room cells): recalibrate";
    return e;
  }
  e.ok = true;
  return e;
}

CameraMotionEstimate EstimateCameraMotion(const cv::Mat& d, const DepthReference& ref, const PinholeCamera& cam,
                                          const std::vector<Vec3d>& check_points, const CameraMotionOptions& o) {
  CameraMotionEstimate e;
  if (Status s = o.Validate(); !s.ok()) {
    e.reason = s.message();
    return e;
  }
  e.reason = CheckInputs(d, ref, cam, check_points);
  if (!e.reason.empty()) return e;
  const RoomPlanes rp = BuildRoomPlanes(ref, cam);
  std::vector<uint16_t> now;
  SampleRoomPlanes(d, ref, rp, o.min_valid_fraction, &now);
  return SolveCameraMotion(rp, now, check_points, o);
}

StatusOr<CameraMotionMonitor> CameraMotionMonitor::Create(DepthReference ref, PinholeCamera camera,
                                                          std::vector<Vec3d> check_points, const CameraMotionOptions& o) {
  GPOS_RETURN_IF_ERROR(o.Validate());
  if (ref.static_cells() == 0 || ref.mm.size() != static_cast<size_t>(ref.cols) * ref.rows)
    return InvalidArgumentError("camera motion monitor: the room reference has no static cells");
  if (check_points.empty()) return InvalidArgumentError("camera motion monitor: no check points at the table");
  if (camera.width_px != ref.width_px || camera.height_px != ref.height_px)
    return InvalidArgumentError("camera motion monitor: the camera and the room reference differ in size");
  CameraMotionMonitor m(std::move(ref), std::move(camera), std::move(check_points), o);
  m.planes_ = BuildRoomPlanes(m.ref_, m.camera_);
  return m;
}

CameraMotionVerdict CameraMotionMonitor::OnFrame(const cv::Mat& depth_mm) {
  CameraMotionVerdict v = last_;
  const std::string bad = CheckInputs(depth_mm, ref_, camera_, pts_);
  std::optional<CameraMotionEstimate> fresh;
  if (!bad.empty()) {
    CameraMotionEstimate e;
    e.reason = bad;
    fresh = e;
  } else {
    std::vector<uint16_t> s;
    SampleRoomPlanes(depth_mm, ref_, planes_, o_.min_valid_fraction, &s);
    if (window_.size() < static_cast<size_t>(o_.window_frames)) window_.push_back(std::move(s));
    else window_[next_slot_] = std::move(s);
    next_slot_ = (next_slot_ + 1) % o_.window_frames;
    ++frames_since_estimate_;
    if (window_.size() == static_cast<size_t>(o_.window_frames) && frames_since_estimate_ >= o_.estimate_every) {
      frames_since_estimate_ = 0;
      // Per cell, the median of the window's valid readings (a cell needs half the window valid).
      std::vector<uint16_t> med(planes_.p.size(), 0), buf;
      for (size_t i = 0; i < med.size(); ++i) {
        buf.clear();
        for (const auto& w : window_)
          if (w[i]) buf.push_back(w[i]);
        if (buf.size() * 2 < window_.size()) continue;
        auto mid = buf.begin() + static_cast<std::ptrdiff_t>(buf.size() / 2);
        std::nth_element(buf.begin(), mid, buf.end());
        med[i] = *mid;
      }
      fresh = SolveCameraMotion(planes_, med, pts_, o_);
    }
  }
  if (fresh) {
    v.estimate = *fresh;
    ++estimates_;
    if (!fresh->valid && !fresh->mismatch && check_.verified_once() && check_.healthy() && bad.empty()) {
      // Too little room in view now (the table moved in front of it, people): the last verdict
      // holds; only a valid estimate over the limit is a fault.
      ++unverified_;
    } else if (fresh->ok) {
      check_.Good();
    } else {
      check_.Bad(fresh->reason);
    }
  }
  v.healthy = check_.healthy();
  v.reason.clear();
  if (!v.healthy) {
    if (check_.bad_run() > 0) v.reason = check_.last_bad_reason();
    else if (!check_.verified_once())
      v.reason = "camera position not yet verified (" +
                 (window_.size() < static_cast<size_t>(o_.window_frames)
                      ? std::to_string(window_.size()) + " of " + std::to_string(o_.window_frames) + " frames"
                      : std::to_string(check_.good_run()) + " of " + std::to_string(o_.verify_estimates) +
                            " estimates") +
                 ")";
    else
      v.reason = check_.Recovering("good estimates");
  }
  last_ = v;
  return v;
}

}  // namespace gpos::calib
