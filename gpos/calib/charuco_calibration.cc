// gpos/calib/charuco_calibration.cc
#include "gpos/calib/charuco_calibration.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <set>
#include <sstream>

#include "gpos/core/time.h"
#include "gpos/io/recording.h"

namespace gpos::calib {
namespace {

const std::map<std::string, int>& Dictionaries() {
  using namespace cv::aruco;
  static const std::map<std::string, int> d = {
      {"DICT_4X4_50", DICT_4X4_50},     {"DICT_4X4_100", DICT_4X4_100},   {"DICT_4X4_250", DICT_4X4_250},
      {"DICT_4X4_1000", DICT_4X4_1000}, {"DICT_5X5_50", DICT_5X5_50},     {"DICT_5X5_100", DICT_5X5_100},
      {"DICT_5X5_250", DICT_5X5_250},   {"DICT_5X5_1000", DICT_5X5_1000}, {"DICT_6X6_50", DICT_6X6_50},
      {"DICT_6X6_100", DICT_6X6_100},   {"DICT_6X6_250", DICT_6X6_250},   {"DICT_6X6_1000", DICT_6X6_1000},
      {"DICT_7X7_50", DICT_7X7_50},     {"DICT_7X7_100", DICT_7X7_100},   {"DICT_7X7_250", DICT_7X7_250},
      {"DICT_7X7_1000", DICT_7X7_1000}, {"DICT_ARUCO_ORIGINAL", DICT_ARUCO_ORIGINAL}};
  return d;
}

cv::Ptr<cv::aruco::CharucoBoard> MakeBoard(const BoardSpec& b) {
  auto dict = cv::aruco::getPredefinedDictionary(Dictionaries().at(b.dictionary));
  return cv::aruco::CharucoBoard::create(b.squares_x, b.squares_y, static_cast<float>(b.square_mm * 1e-3),
                                         static_cast<float>(b.marker_mm * 1e-3), dict);
}

void CameraMats(const PinholeCamera& c, cv::Mat* K, cv::Mat* dist) {
  *K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  *dist = (cv::Mat_<double>(1, 5) << c.distortion.k1, c.distortion.k2, c.distortion.p1, c.distortion.p2,
           c.distortion.k3);
}

Isometry3d FromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  Vec3d t;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) Re(r, c) = R.at<double>(r, c);
    t(r) = tvec.at<double>(r);
  }
  return MakeIsometry(Re, t);
}

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

bool SameTable(const TableState& a, const TableState& b) {
  return std::abs(a.position_mm - b.position_mm) < 1.0 && std::abs(a.height_mm - b.height_mm) < 1.0;
}

}  // namespace

// ---- board -----------------------------------------------------------------------------------

Status BoardSpec::Validate() const {
  auto bad = [](const std::string& m) { return InvalidArgumentError("board: " + m); };
  if (squares_x < 3 || squares_y < 3 || squares_x > 40 || squares_y > 40)
    return bad("squares_x and squares_y must be in [3, 40], got " + std::to_string(squares_x) + "x" +
               std::to_string(squares_y));
  for (double v : {square_mm, marker_mm, jig_head_gap_mm, jig_lateral_mm, thickness_mm})
    if (!std::isfinite(v)) return bad("every length must be finite");
  if (!(square_mm > 0) || !(marker_mm > 0) || marker_mm >= square_mm)
    return bad("need 0 < marker_mm < square_mm, got marker " + Num(marker_mm) + " mm, square " + Num(square_mm) +
               " mm");
  if (thickness_mm < 0 || thickness_mm > 100) return bad("thickness_mm must be in [0, 100], got " + Num(thickness_mm));
  auto it = Dictionaries().find(dictionary);
  if (it == Dictionaries().end()) return bad("unknown dictionary '" + dictionary + "' (use e.g. DICT_4X4_50)");
  auto dict = cv::aruco::getPredefinedDictionary(it->second);
  const int markers = squares_x * squares_y / 2;
  if (markers > dict->bytesList.rows)
    return bad(dictionary + " has " + std::to_string(dict->bytesList.rows) + " markers, the board needs " +
               std::to_string(markers));
  return OkStatus();
}

Vec3d BoardSpec::Corner(int id) const {
  const int n = squares_x - 1;
  return Vec3d((id % n + 1) * square_mm, (id / n + 1) * square_mm, 0.0) * 1e-3;
}

Isometry3d BoardSpec::T_table_board() const {
  Eigen::Matrix3d R;
  R.col(0) = Vec3d(0, 0, -1);  // board x: along scanner -z (away from the bore)
  R.col(1) = Vec3d(1, 0, 0);   // board y: across, scanner +x
  R.col(2) = Vec3d(0, -1, 0);  // board z: into the board, down
  return MakeIsometry(R, Vec3d(-0.5 * height_mm() + jig_lateral_mm, thickness_mm, -jig_head_gap_mm) * 1e-3);
}

std::string BoardSpec::Describe() const {
  std::ostringstream os;
  os << "charuco " << squares_x << "x" << squares_y << " squares " << square_mm << " mm, markers " << marker_mm
     << " mm, " << dictionary << ", jig gap " << jig_head_gap_mm << " mm lateral " << jig_lateral_mm
     << " mm thickness " << thickness_mm << " mm";
  return os.str();
}

Json BoardToJson(const BoardSpec& b) {
  return Json{{"squares_x", b.squares_x},         {"squares_y", b.squares_y},
              {"square_mm", b.square_mm},         {"marker_mm", b.marker_mm},
              {"dictionary", b.dictionary},       {"jig_head_gap_mm", b.jig_head_gap_mm},
              {"jig_lateral_mm", b.jig_lateral_mm}, {"thickness_mm", b.thickness_mm}};
}

StatusOr<BoardSpec> BoardFromJson(const Json& j, const std::string& what) {
  if (!j.is_object()) return InvalidArgumentError(what + ": the board must be a JSON object");
  BoardSpec b;
  static const std::set<std::string> ints = {"squares_x", "squares_y"};
  static const std::set<std::string> nums = {"square_mm", "marker_mm", "jig_head_gap_mm", "jig_lateral_mm",
                                             "thickness_mm"};
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string& k = it.key();
    const Json& v = it.value();
    if (ints.count(k)) {
      if (!v.is_number_integer()) return InvalidArgumentError(what + ": \"" + k + "\" must be an integer");
      (k == "squares_x" ? b.squares_x : b.squares_y) = v.get<int>();
    } else if (nums.count(k)) {
      if (!v.is_number() || !std::isfinite(v.get<double>()))
        return InvalidArgumentError(what + ": \"" + k + "\" must be a finite number");
      const double x = v.get<double>();
      if (k == "square_mm") b.square_mm = x;
      else if (k == "marker_mm") b.marker_mm = x;
      else if (k == "jig_head_gap_mm") b.jig_head_gap_mm = x;
      else if (k == "jig_lateral_mm") b.jig_lateral_mm = x;
      else b.thickness_mm = x;
    } else if (k == "dictionary") {
      if (!v.is_string()) return InvalidArgumentError(what + ": \"dictionary\" must be a string");
      b.dictionary = v.get<std::string>();
    } else {
      return InvalidArgumentError(what + ": unknown key \"" + k + "\"");
    }
  }
  Status s = b.Validate();
  if (!s.ok()) return s.WithContext(what);
  return b;
}

StatusOr<BoardSpec> LoadBoardFile(const std::string& path) {
  GPOS_ASSIGN_OR_RETURN(Json j, ReadJsonFile(path));
  return BoardFromJson(j, path);
}

Isometry3d T_scanner_table(const TableState& t) {
  Isometry3d T = Isometry3d::Identity();
  T.translation() = Vec3d(0.0, t.height_mm, t.position_mm) * 1e-3;
  return T;
}

Isometry3d T_scanner_board(const BoardSpec& b, const TableState& t) { return T_scanner_table(t) * b.T_table_board(); }

StatusOr<cv::Mat> DrawBoard(const BoardSpec& b, double px_per_mm) {
  GPOS_RETURN_IF_ERROR(b.Validate());
  if (!(px_per_mm > 0) || !std::isfinite(px_per_mm)) return InvalidArgumentError("DrawBoard: px_per_mm must be > 0");
  const double w = b.width_mm() * px_per_mm, h = b.height_mm() * px_per_mm;
  const double sq = b.square_mm * px_per_mm;
  if (std::abs(sq - std::round(sq)) > 1e-9 || w * h > 2.5e8)
    return InvalidArgumentError("DrawBoard: square_mm * px_per_mm must be a whole number of pixels (got " + Num(sq) +
                                ") and the image at most 250 Mpx");
  cv::Mat img;
  try {
    // OpenCV draws square x over columns [x * sq, (x + 1) * sq): the board origin is the image's
    // top-left pixel corner, x along columns, y along rows (checked in charuco_calibration_test).
    MakeBoard(b)->draw(cv::Size(static_cast<int>(std::lround(w)), static_cast<int>(std::lround(h))), img, 0, 1);
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kInternal);
  }
  return img;
}

// ---- detection -------------------------------------------------------------------------------

StatusOr<BoardView> DetectBoard(const BoardSpec& b, const cv::Mat& image, const PinholeCamera& camera) {
  GPOS_RETURN_IF_ERROR(b.Validate());
  GPOS_RETURN_IF_ERROR(camera.Validate());
  if (image.empty() || (image.type() != CV_8UC3 && image.type() != CV_8UC1))
    return InvalidArgumentError("DetectBoard: the image must be CV_8UC3 (BGR) or CV_8UC1");
  cv::Mat grey;
  if (image.channels() == 3) cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else grey = image;
  BoardView v;
  try {
    auto board = MakeBoard(b);
    // Markers are small in a ceiling camera's view (~15 px, 2-3 px per bit): finer adaptive
    // thresholds, then the board layout recovers the markers the first pass rejected.
    auto params = cv::aruco::DetectorParameters::create();
    params->adaptiveThreshWinSizeMin = 3;
    params->adaptiveThreshWinSizeMax = 33;
    params->adaptiveThreshWinSizeStep = 4;
    cv::Mat K, dist;
    CameraMats(camera, &K, &dist);
    const int board_markers = static_cast<int>(board->ids.size());
    std::vector<std::vector<cv::Point2f>> mc;
    std::vector<int> mid;
    // Pass 1 at the image's resolution; pass 2 (when markers are missing) on the image upscaled
    // 2x, which decodes markers of 2 px per bit far more reliably; the marker corners are mapped
    // back (pixel-centre convention: x = (x2 + 0.5) / 2 - 0.5). The better pass wins.
    for (int pass = 0; pass < 2 && static_cast<int>(mid.size()) < board_markers; ++pass) {
      const double s = pass == 0 ? 1.0 : 2.0;
      cv::Mat img = grey;
      if (pass == 1) cv::resize(grey, img, cv::Size(), 2.0, 2.0, cv::INTER_CUBIC);
      cv::Mat Ks = K.clone();
      if (pass == 1) {
        Ks.at<double>(0, 0) *= 2;
        Ks.at<double>(1, 1) *= 2;
        Ks.at<double>(0, 2) = (Ks.at<double>(0, 2) + 0.5) * 2 - 0.5;
        Ks.at<double>(1, 2) = (Ks.at<double>(1, 2) + 0.5) * 2 - 0.5;
      }
      std::vector<std::vector<cv::Point2f>> c, rejected;
      std::vector<int> ids;
      cv::aruco::detectMarkers(img, board->dictionary, c, ids, params, rejected);
      if (ids.empty()) continue;
      cv::aruco::refineDetectedMarkers(img, board, c, ids, rejected, Ks, dist, static_cast<float>(10 * s), 3.f, true,
                                       cv::noArray(), params);
      if (ids.size() <= mid.size()) continue;
      for (auto& m : c)
        for (auto& p : m) p = cv::Point2f(static_cast<float>((p.x + 0.5) / s - 0.5), static_cast<float>((p.y + 0.5) / s - 0.5));
      mc = std::move(c);
      mid = std::move(ids);
    }
    if (mid.empty()) return v;
    v.markers = static_cast<int>(mid.size());
    std::vector<cv::Point2f> cc;
    std::vector<int> cid;
    // Pose-based interpolation from all markers; a corner needs one adjacent marker.
    cv::aruco::interpolateCornersCharuco(mc, mid, grey, board, cc, cid, K, dist, 1);
    if (cc.empty()) return v;
    // OpenCV 4.6's interpolateCornersCharuco returned corners about half a pixel off on our test
    // images: refine again with cornerSubPix (unbiased in the pixel-centre convention), in a window
    // that stays inside the white margin between the chessboard corner and the markers' corners
    // (a wider window is pulled toward them, diagonally, by up to 0.7 px).
    std::vector<double> sides;
    for (const auto& m : mc)
      for (int k = 0; k < 4; ++k) sides.push_back(cv::norm(m[k] - m[(k + 1) % 4]));
    std::nth_element(sides.begin(), sides.begin() + sides.size() / 2, sides.end());
    const double square_px = sides[sides.size() / 2] * b.square_mm / b.marker_mm;
    const double margin_px = square_px * 0.5 * (b.square_mm - b.marker_mm) / b.square_mm;
    const int win = std::clamp(static_cast<int>(0.8 * margin_px), 2, 12);
    cv::cornerSubPix(grey, cc, cv::Size(win, win), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-4));
    for (size_t i = 0; i < cc.size(); ++i) {
      if (!std::isfinite(cc[i].x) || !std::isfinite(cc[i].y)) continue;
      v.ids.push_back(cid[i]);
      v.pixels.emplace_back(cc[i].x, cc[i].y);
    }
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kInternal);
  }
  return v;
}

// ---- solve -----------------------------------------------------------------------------------

StatusOr<SolveResult> SolveTScannerCamera(const BoardSpec& b, const PinholeCamera& camera,
                                          const std::vector<BoardView>& views, const SolveOptions& o) {
  GPOS_RETURN_IF_ERROR(b.Validate());
  GPOS_RETURN_IF_ERROR(camera.Validate());
  SolveResult r;
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  std::vector<int> owner;  // used-view index per corner
  for (size_t i = 0; i < views.size(); ++i) {
    const BoardView& v = views[i];
    const std::string name = v.source.empty() ? "view " + std::to_string(i) : v.source;
    if (v.ids.size() != v.pixels.size()) return InvalidArgumentError(name + ": ids and pixels differ in count");
    if (!std::isfinite(v.table.position_mm) || !std::isfinite(v.table.height_mm))
      return InvalidArgumentError(name + ": the table state is not finite");
    if (static_cast<int>(v.ids.size()) < o.min_corners_per_view) {
      r.skipped.push_back(name + ": " + std::to_string(v.ids.size()) + " corners (< " +
                          std::to_string(o.min_corners_per_view) + "), skipped");
      continue;
    }
    const Isometry3d T = T_scanner_board(b, v.table);
    const int used = static_cast<int>(r.used_views.size());
    for (size_t k = 0; k < v.ids.size(); ++k) {
      if (v.ids[k] < 0 || v.ids[k] >= b.corner_count())
        return InvalidArgumentError(name + ": corner id " + std::to_string(v.ids[k]) + " is not on the board");
      if (!v.pixels[k].allFinite()) return InvalidArgumentError(name + ": a corner pixel is not finite");
      const Vec3d P = T * b.Corner(v.ids[k]);
      obj.emplace_back(P.x(), P.y(), P.z());
      img.emplace_back(v.pixels[k].x(), v.pixels[k].y());
      owner.push_back(used);
    }
    r.used_views.push_back(static_cast<int>(i));
  }
  r.views_used = static_cast<int>(r.used_views.size());
  r.corners_total = static_cast<int>(obj.size());
  if (r.views_used < o.min_views) {
    std::string m = "calibration needs at least " + std::to_string(o.min_views) + " views with >= " +
                    std::to_string(o.min_corners_per_view) + " board corners each, got " +
                    std::to_string(r.views_used) + " (of " + std::to_string(views.size()) + " views)";
    for (const std::string& s : r.skipped) m += "; " + s;
    return InvalidArgumentError(m);
  }
  bool varied = false;
  for (int u : r.used_views) varied |= !SameTable(views[u].table, views[r.used_views[0]].table);
  if (!varied)
    return InvalidArgumentError("calibration is degenerate: every view has the table at the same position (" +
                                Num(views[r.used_views[0]].table.position_mm) + " mm) and height (" +
                                Num(views[r.used_views[0]].table.height_mm) +
                                " mm); move the table (position and height) between views");
  if (r.corners_total < o.min_corners)
    return InvalidArgumentError("calibration needs at least " + std::to_string(o.min_corners) + " corners, got " +
                                std::to_string(r.corners_total));

  cv::Mat K, dist;
  CameraMats(camera, &K, &dist);
  cv::Mat rvec, tvec;
  std::vector<int> inl;
  std::vector<double> err(obj.size());
  std::vector<bool> is_in(obj.size(), false);
  try {
    bool ok = cv::solvePnPRansac(obj, img, K, dist, rvec, tvec, false, o.ransac_iterations,
                                 static_cast<float>(o.ransac_px), 0.999, inl, cv::SOLVEPNP_ITERATIVE);
    if (!ok || static_cast<int>(inl.size()) < 6)
      return FailedPreconditionError("calibration: the robust PnP found no consistent solution (" +
                                     std::to_string(inl.size()) + " inliers of " + std::to_string(obj.size()) +
                                     " corners); check the board spec, the jig and the table positions");
    for (int k : inl) is_in[k] = true;
    // Refine on the inliers, re-select with the final threshold, refine again.
    for (int round = 0; round < 3; ++round) {
      std::vector<cv::Point3d> oi;
      std::vector<cv::Point2d> ii;
      for (size_t k = 0; k < obj.size(); ++k)
        if (is_in[k]) {
          oi.push_back(obj[k]);
          ii.push_back(img[k]);
        }
      if (oi.size() < 6) break;
      cv::solvePnPRefineLM(oi, ii, K, dist, rvec, tvec,
                           cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
      std::vector<cv::Point2d> proj;
      cv::projectPoints(obj, rvec, tvec, K, dist, proj);
      for (size_t k = 0; k < obj.size(); ++k) {
        err[k] = cv::norm(proj[k] - img[k]);
        is_in[k] = err[k] <= o.inlier_px;
      }
    }
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kInternal);
  }
  const Isometry3d T_cs = FromRvecTvec(rvec, tvec);
  r.T_scanner_camera = T_cs.inverse();
  // Residuals over the inliers.
  const Vec3d C = r.T_scanner_camera.translation();
  double s_px = 0, s_mm = 0;
  r.view_inliers.assign(r.views_used, 0);
  r.inlier.assign(r.views_used, {});
  for (size_t k = 0; k < obj.size(); ++k) {
    r.inlier[owner[k]].push_back(is_in[k]);
    if (!is_in[k]) continue;
    ++r.inliers;
    ++r.view_inliers[owner[k]];
    s_px += err[k] * err[k];
    const BoardView& v = views[r.used_views[owner[k]]];
    const Isometry3d Tb = T_scanner_board(b, v.table);
    const Vec3d n = Tb.linear().col(2), O = Tb.translation();
    const Vec3d d = r.T_scanner_camera.linear() * camera.Ray(Vec2d(img[k].x, img[k].y));
    const double t = n.dot(O - C) / n.dot(d);
    const Vec3d Q = C + t * d, P(obj[k].x, obj[k].y, obj[k].z);
    s_mm += (Q - P).squaredNorm() * 1e6;
  }
  if (r.inliers < o.min_corners)
    return FailedPreconditionError("calibration: only " + std::to_string(r.inliers) + " of " +
                                   std::to_string(r.corners_total) + " corners agree within " + Num(o.inlier_px) +
                                   " px (need " + std::to_string(o.min_corners) +
                                   "); check the board spec, the jig and the table positions");
  r.residual_px = std::sqrt(s_px / r.inliers);
  r.residual_mm = std::sqrt(s_mm / r.inliers);
  if (!r.T_scanner_camera.matrix().allFinite() || !std::isfinite(r.residual_mm))
    return InternalError("calibration: the solve gave non-finite numbers");
  return r;
}

Calibration MakeCalibration(const BoardSpec& b, const PinholeCamera& camera, const std::vector<BoardView>& views,
                            const SolveResult& r, const SolveOptions& o) {
  Calibration c;
  c.camera = camera;
  c.T_scanner_camera = r.T_scanner_camera;
  c.residual_mm = r.residual_mm;
  c.residual_px = r.residual_px;
  c.views = r.views_used;
  c.corners = r.inliers;
  c.date = NowUtcIso8601();
  c.board = b.Describe();
  Json vs = Json::array();
  for (size_t u = 0; u < r.used_views.size(); ++u) {
    const BoardView& v = views[r.used_views[u]];
    vs.push_back({{"source", v.source},
                  {"table", {{"position_mm", v.table.position_mm}, {"height_mm", v.table.height_mm}}},
                  {"corners", v.ids.size()},
                  {"inliers", r.view_inliers[u]}});
  }
  c.extra = Json{{"board_spec", BoardToJson(b)},
                 {"views_used", vs},
                 {"views_skipped", r.skipped},
                 {"corners_total", r.corners_total},
                 {"solver",
                  {{"method", "solvePnPRansac (EPnP kernel) + Levenberg-Marquardt on inliers"},
                   {"ransac_px", o.ransac_px},
                   {"inlier_px", o.inlier_px},
                   {"min_views", o.min_views},
                   {"min_corners_per_view", o.min_corners_per_view}}}};
  return c;
}

// ---- check -----------------------------------------------------------------------------------

StatusOr<CheckResult> CheckView(const Calibration& cal, const BoardSpec& b, const BoardView& view, double limit_mm,
                                int min_corners) {
  GPOS_RETURN_IF_ERROR(b.Validate());
  GPOS_RETURN_IF_ERROR(cal.camera.Validate());
  const std::string name = view.source.empty() ? "the view" : view.source;
  if (static_cast<int>(view.ids.size()) < std::max(min_corners, 4))
    return InvalidArgumentError("calibration check: " + name + " shows " + std::to_string(view.ids.size()) +
                                " board corners, need " + std::to_string(std::max(min_corners, 4)) +
                                " (is the board on the table, in its jig, in view?)");
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (size_t k = 0; k < view.ids.size(); ++k) {
    if (view.ids[k] < 0 || view.ids[k] >= b.corner_count())
      return InvalidArgumentError(name + ": corner id " + std::to_string(view.ids[k]) + " is not on the board");
    const Vec3d C = b.Corner(view.ids[k]);
    obj.emplace_back(C.x(), C.y(), C.z());
    img.emplace_back(view.pixels[k].x(), view.pixels[k].y());
  }
  cv::Mat K, dist, rvec, tvec;
  CameraMats(cal.camera, &K, &dist);
  try {
    if (!cv::solvePnP(obj, img, K, dist, rvec, tvec, false, cv::SOLVEPNP_IPPE))
      return FailedPreconditionError("calibration check: cannot solve the board pose in " + name);
    cv::solvePnPRefineLM(obj, img, K, dist, rvec, tvec,
                         cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 200, 1e-12));
  } catch (...) {
    return StatusFromCurrentException(StatusCode::kInternal);
  }
  const Isometry3d T_cam_board = FromRvecTvec(rvec, tvec);
  const Isometry3d measured = cal.T_scanner_camera * T_cam_board;
  const Isometry3d expected = T_scanner_board(b, view.table);
  const Isometry3d T_cam_scanner = cal.T_scanner_camera.inverse();
  CheckResult res;
  res.limit_mm = limit_mm;
  res.corners = static_cast<int>(obj.size());
  double s_px = 0;
  for (size_t k = 0; k < obj.size(); ++k) {
    const Vec3d C(obj[k].x, obj[k].y, obj[k].z);
    const Vec3d d = (measured * C - expected * C) * 1000.0;
    res.max_displacement_mm = std::max(res.max_displacement_mm, d.norm());
    res.mean_displacement_mm += d.norm();
    res.mean_shift_mm += d;
    auto px = cal.camera.Project(T_cam_scanner * (expected * C));
    const double e = px ? (*px - Vec2d(img[k].x, img[k].y)).norm() : 1e9;
    s_px += e * e;
  }
  res.mean_displacement_mm /= obj.size();
  res.mean_shift_mm /= static_cast<double>(obj.size());
  res.reprojection_px = std::sqrt(s_px / obj.size());
  res.passed = std::isfinite(res.max_displacement_mm) && res.max_displacement_mm <= limit_mm;
  return res;
}

// ---- recordings ------------------------------------------------------------------------------

StatusOr<std::vector<BoardView>> DetectViewsInRecording(const std::string& dir, const BoardSpec& b,
                                                        const std::vector<size_t>& frames, PinholeCamera* camera,
                                                        const PinholeCamera* intrinsics) {
  GPOS_ASSIGN_OR_RETURN(auto reader, io::RecordingReader::Open(dir));
  if (camera) *camera = reader->info().camera;
  const PinholeCamera& detect_camera = intrinsics ? *intrinsics : reader->info().camera;
  if (detect_camera.width_px != reader->info().camera.width_px ||
      detect_camera.height_px != reader->info().camera.height_px)
    return InvalidArgumentError(dir + ": its frames are " + std::to_string(reader->info().camera.width_px) + "x" +
                                std::to_string(reader->info().camera.height_px) + " but the intrinsics are for " +
                                std::to_string(detect_camera.width_px) + "x" + std::to_string(detect_camera.height_px));
  std::vector<size_t> idx = frames;
  if (idx.empty())
    for (size_t i = 0; i < reader->size(); ++i) idx.push_back(i);
  std::vector<BoardView> out;
  for (size_t i : idx) {
    if (i >= reader->size())
      return OutOfRangeError(dir + ": frame " + std::to_string(i) + " does not exist (the recording has " +
                             std::to_string(reader->size()) + " frames)");
    GPOS_ASSIGN_OR_RETURN(Frame f, reader->Read(i));
    const std::string name = "frame " + std::to_string(i) + " of " + dir;
    if (!f.table)
      return InvalidArgumentError(name + ": no table state in the recording's index (frames.jsonl \"table\"); "
                                  "calibration needs the table position of every view");
    GPOS_ASSIGN_OR_RETURN(BoardView v, DetectBoard(b, f.color, detect_camera));
    v.table = *f.table;
    v.source = name;
    out.push_back(std::move(v));
  }
  return out;
}

}  // namespace gpos::calib
