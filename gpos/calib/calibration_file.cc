// gpos/calib/calibration_file.cc
#include "gpos/calib/calibration_file.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "gpos/core/checksum.h"

namespace gpos::calib {
namespace {

const std::set<std::string>& KnownKeys() {
  static const std::set<std::string> k = {"format", "version", "date",  "board",   "camera", "T_scanner_camera",
                                          "residual_mm", "residual_px", "views", "corners", "extra", "depth_reference",
                                          "sha256"};
  return k;
}

Status Bad(const std::string& what, const std::string& problem) { return InvalidArgumentError(what + ": " + problem); }

StatusOr<const Json*> Key(const Json& j, const char* key, const std::string& what) {
  if (!j.contains(key)) return Bad(what, std::string("missing key \"") + key + "\"");
  return &j[key];
}

StatusOr<double> FiniteNumber(const Json& j, const char* key, const std::string& what) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Key(j, key, what));
  if (!v->is_number()) return Bad(what, std::string("\"") + key + "\" must be a number, got " + v->type_name());
  const double x = v->get<double>();
  if (!std::isfinite(x)) return Bad(what, std::string("\"") + key + "\" is not a finite number");
  return x;
}

StatusOr<int> NonNegativeInt(const Json& j, const char* key, const std::string& what) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Key(j, key, what));
  if (!v->is_number_integer())
    return Bad(what, std::string("\"") + key + "\" must be an integer, got " +
                         (v->is_number() ? std::string("a fraction") : std::string(v->type_name())));
  const int64_t x = v->get<int64_t>();
  if (x < 0 || x > 1000000000) return Bad(what, std::string("\"") + key + "\" must be in [0, 1e9], got " + std::to_string(x));
  return static_cast<int>(x);
}

StatusOr<std::string> String(const Json& j, const char* key, const std::string& what) {
  GPOS_ASSIGN_OR_RETURN(const Json* v, Key(j, key, what));
  if (!v->is_string()) return Bad(what, std::string("\"") + key + "\" must be a string, got " + v->type_name());
  return v->get<std::string>();
}

StatusOr<PinholeCamera> ParseCamera(const Json& j, const std::string& what) {
  const std::string w = what + ": \"camera\"";
  if (!j.is_object()) return Bad(w, std::string("must be an object, got ") + j.type_name());
  for (const char* k : {"width", "height"}) {
    if (!j.contains(k)) return Bad(w, std::string("missing key \"") + k + "\"");
    if (!j[k].is_number_integer()) return Bad(w, std::string("\"") + k + "\" must be an integer");
  }
  for (const char* k : {"fx", "fy", "cx", "cy"}) GPOS_RETURN_IF_ERROR(FiniteNumber(j, k, w).status());
  if (!j.contains("distortion")) return Bad(w, "missing key \"distortion\"");
  const Json& d = j["distortion"];
  if (!d.is_array() || d.size() != 5) return Bad(w, "\"distortion\" must be [k1, k2, p1, p2, k3]");
  for (const Json& v : d)
    if (!v.is_number() || !std::isfinite(v.get<double>()))
      return Bad(w, "\"distortion\" entries must be finite numbers");
  return CameraFromJson(j, w);
}

StatusOr<Isometry3d> ParseTransform(const Json& j, const std::string& what) {
  const std::string w = what + ": \"T_scanner_camera\"";
  if (!j.is_array() || j.size() != 4) return Bad(w, "must be a 4x4 nested list (rows), translation in mm");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    if (!j[r].is_array() || j[r].size() != 4) return Bad(w, "row " + std::to_string(r) + " must have 4 numbers");
    for (int c = 0; c < 4; ++c) {
      const Json& v = j[r][c];
      if (!v.is_number())
        return Bad(w, "entry [" + std::to_string(r) + "][" + std::to_string(c) + "] must be a number, got " +
                          v.type_name());
      m(r, c) = v.get<double>();
      if (!std::isfinite(m(r, c)))
        return Bad(w, "entry [" + std::to_string(r) + "][" + std::to_string(c) + "] is not finite");
    }
  }
  for (int r = 0; r < 3; ++r) m(r, 3) /= 1000.0;  // mm -> m
  Status s = ValidateRigid(m, 1e-6);
  if (!s.ok()) return Bad(w, "not a rigid transform: " + s.message());
  Isometry3d T;
  T.matrix() = m;
  return T;
}

// A millimetre value y with y / 1000 == x exactly, when one is within a few ulps of x * 1000.
double MetresToMmExact(double x) {
  const double y0 = x * 1000.0;
  double up = y0, down = y0;
  for (int i = 0; i < 4; ++i) {
    if (up / 1000.0 == x) return up;
    if (down / 1000.0 == x) return down;
    up = std::nextafter(up, HUGE_VAL);
    down = std::nextafter(down, -HUGE_VAL);
  }
  return y0;
}

}  // namespace

std::string CanonicalSha256(const Json& j) {
  Json c = j;
  if (c.is_object()) c.erase("sha256");
  return Sha256Hex(c.dump());
}

Json CalibrationToJson(const Calibration& c) {
  Json T = Json::array();
  const Eigen::Matrix4d m = c.T_scanner_camera.matrix();
  for (int r = 0; r < 4; ++r) {
    Json row = Json::array();
    for (int k = 0; k < 4; ++k) row.push_back((k == 3 && r < 3) ? MetresToMmExact(m(r, k)) : m(r, k));
    T.push_back(row);
  }
  Json j = Json::object();
  j["format"] = kCalibrationFormat;
  j["version"] = kCalibrationVersion;
  j["date"] = c.date;
  j["board"] = c.board;
  j["camera"] = CameraToJson(c.camera);
  j["T_scanner_camera"] = T;
  j["residual_mm"] = c.residual_mm;
  j["residual_px"] = c.residual_px;
  j["views"] = c.views;
  j["corners"] = c.corners;
  j["extra"] = c.extra.is_null() ? Json::object() : c.extra;
  if (c.depth_reference) j["depth_reference"] = c.depth_reference->ToJson();
  j["sha256"] = CanonicalSha256(j);
  return j;
}

StatusOr<Calibration> CalibrationFromJson(const Json& j, const std::string& what) {
  if (!j.is_object()) return Bad(what, std::string("a calibration file must be a JSON object, got ") + j.type_name());
  for (auto it = j.begin(); it != j.end(); ++it)
    if (!KnownKeys().count(it.key())) return Bad(what, "unknown key \"" + it.key() + "\"");
  GPOS_ASSIGN_OR_RETURN(std::string format, String(j, "format", what));
  if (format != kCalibrationFormat)
    return Bad(what, "\"format\" must be \"" + std::string(kCalibrationFormat) + "\", got \"" + format + "\"");
  GPOS_ASSIGN_OR_RETURN(int version, NonNegativeInt(j, "version", what));
  if (version != kCalibrationVersion)
    return Bad(what, "unsupported \"version\" " + std::to_string(version) + " (this build reads " +
                         std::to_string(kCalibrationVersion) + ")");
  Calibration c;
  GPOS_ASSIGN_OR_RETURN(c.date, String(j, "date", what));
  GPOS_ASSIGN_OR_RETURN(c.board, String(j, "board", what));
  GPOS_ASSIGN_OR_RETURN(const Json* cam, Key(j, "camera", what));
  GPOS_ASSIGN_OR_RETURN(c.camera, ParseCamera(*cam, what));
  GPOS_ASSIGN_OR_RETURN(const Json* T, Key(j, "T_scanner_camera", what));
  GPOS_ASSIGN_OR_RETURN(c.T_scanner_camera, ParseTransform(*T, what));
  GPOS_ASSIGN_OR_RETURN(c.residual_mm, FiniteNumber(j, "residual_mm", what));
  GPOS_ASSIGN_OR_RETURN(c.residual_px, FiniteNumber(j, "residual_px", what));
  if (c.residual_mm < 0 || c.residual_px < 0) return Bad(what, "\"residual_mm\" and \"residual_px\" must be >= 0");
  GPOS_ASSIGN_OR_RETURN(c.views, NonNegativeInt(j, "views", what));
  GPOS_ASSIGN_OR_RETURN(c.corners, NonNegativeInt(j, "corners", what));
  GPOS_ASSIGN_OR_RETURN(const Json* extra, Key(j, "extra", what));
  if (!extra->is_object()) return Bad(what, std::string("\"extra\" must be an object, got ") + extra->type_name());
  c.extra = *extra;
  if (j.contains("depth_reference")) {
    GPOS_ASSIGN_OR_RETURN(DepthReference ref, DepthReferenceFromJson(j["depth_reference"], what));
    if (ref.width_px != c.camera.width_px || ref.height_px != c.camera.height_px)
      return Bad(what, "\"depth_reference\" is for a " + std::to_string(ref.width_px) + "x" + std::to_string(ref.height_px) +
                           " image, the camera is " + std::to_string(c.camera.width_px) + "x" +
                           std::to_string(c.camera.height_px));
    c.depth_reference = std::move(ref);
  }
  GPOS_ASSIGN_OR_RETURN(std::string sha, String(j, "sha256", what));
  const std::string expected = CanonicalSha256(j);
  if (sha != expected)
    return DataLossError(what + ": checksum mismatch: \"sha256\" is " + sha + " but the content hashes to " +
                         expected + " (the file was edited or corrupted; recalibrate)");
  return c;
}

StatusOr<Calibration> ParseCalibration(const std::string& text, const std::string& what) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const std::exception& e) {
    return Bad(what, std::string("not valid JSON (") + e.what() + ")");
  }
  return CalibrationFromJson(j, what);
}

Status SaveCalibration(const std::string& path, const Calibration& c) {
  Status cs = c.camera.Validate();
  if (!cs.ok()) return Bad(path, "camera: " + cs.message());
  Status rs = ValidateRigid(c.T_scanner_camera.matrix(), 1e-6);
  if (!rs.ok()) return Bad(path, "T_scanner_camera: " + rs.message());
  if (!std::isfinite(c.residual_mm) || !std::isfinite(c.residual_px) || c.residual_mm < 0 || c.residual_px < 0)
    return Bad(path, "residuals must be finite and >= 0");
  if (c.views < 0 || c.corners < 0) return Bad(path, "views and corners must be >= 0");
  if (!c.extra.is_null() && !c.extra.is_object()) return Bad(path, "extra must be a JSON object");
  const Json j = CalibrationToJson(c);
  // Check what we are about to write reads back (the same parser as LoadCalibration).
  GPOS_RETURN_IF_ERROR(CalibrationFromJson(j, path).status());
  return WriteJsonFile(path, j, 2);
}

StatusOr<Calibration> LoadCalibration(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError(path + ": calibration file missing or unreadable");
  std::stringstream ss;
  ss << in.rdbuf();
  if (in.bad()) return NotFoundError(path + ": cannot read the calibration file");
  return ParseCalibration(ss.str(), path);
}

Status CheckAccepted(const Calibration& c, double max_residual_mm) {
  std::ostringstream os;
  if (!std::isfinite(c.residual_mm) || !std::isfinite(c.residual_px)) {
    os << "calibration not accepted: the residual is not finite (" << c.residual_mm << " mm, " << c.residual_px
       << " px)";
    return FailedPreconditionError(os.str());
  }
  if (c.residual_mm > max_residual_mm) {
    os << "calibration not accepted (SAFETY 9): residual " << c.residual_mm << " mm RMS (" << c.residual_px
       << " px) exceeds " << max_residual_mm << " mm; recalibrate";
    return FailedPreconditionError(os.str());
  }
  return OkStatus();
}

}  // namespace gpos::calib
