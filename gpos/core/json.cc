// gpos/core/json.cc
#include "gpos/core/json.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace gpos {
namespace {
StatusOr<double> Number(const Json& j, const char* key, const std::string& what) {
  if (!j.contains(key)) return InvalidArgumentError(what + ": missing key \"" + key + "\"");
  if (!j[key].is_number()) return InvalidArgumentError(what + ": \"" + key + "\" must be a number");
  double v = j[key].get<double>();
  if (!std::isfinite(v)) return InvalidArgumentError(what + ": \"" + key + "\" is not finite");
  return v;
}
}  // namespace

Json CameraToJson(const PinholeCamera& c) {
  return Json{{"width", c.width_px},
              {"height", c.height_px},
              {"fx", c.fx},
              {"fy", c.fy},
              {"cx", c.cx},
              {"cy", c.cy},
              {"distortion",
               {c.distortion.k1, c.distortion.k2, c.distortion.p1, c.distortion.p2, c.distortion.k3}}};
}

StatusOr<PinholeCamera> CameraFromJson(const Json& j, const std::string& what) {
  if (!j.is_object()) return InvalidArgumentError(what + ": camera must be a JSON object");
  PinholeCamera c;
  GPOS_ASSIGN_OR_RETURN(double w, Number(j, "width", what));
  GPOS_ASSIGN_OR_RETURN(double h, Number(j, "height", what));
  c.width_px = static_cast<int>(w);
  c.height_px = static_cast<int>(h);
  GPOS_ASSIGN_OR_RETURN(c.fx, Number(j, "fx", what));
  GPOS_ASSIGN_OR_RETURN(c.fy, Number(j, "fy", what));
  GPOS_ASSIGN_OR_RETURN(c.cx, Number(j, "cx", what));
  GPOS_ASSIGN_OR_RETURN(c.cy, Number(j, "cy", what));
  if (j.contains("distortion")) {
    const Json& d = j["distortion"];
    if (!d.is_array() || d.size() != 5)
      return InvalidArgumentError(what + ": \"distortion\" must be [k1, k2, p1, p2, k3]");
    for (const auto& v : d)
      if (!v.is_number()) return InvalidArgumentError(what + ": distortion entries must be numbers");
    c.distortion = {d[0].get<double>(), d[1].get<double>(), d[2].get<double>(), d[3].get<double>(),
                    d[4].get<double>()};
  }
  Status s = c.Validate();
  if (!s.ok()) return s.WithContext(what);
  return c;
}

Json TransformToJsonMm(const Isometry3d& T) {
  Json rows = Json::array();
  Eigen::Matrix4d m = T.matrix();
  for (int r = 0; r < 4; ++r) {
    Json row = Json::array();
    for (int c = 0; c < 4; ++c) row.push_back((c == 3 && r < 3) ? m(r, c) * 1000.0 : m(r, c));
    rows.push_back(row);
  }
  return rows;
}

StatusOr<Isometry3d> TransformFromJsonMm(const Json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 4)
    return InvalidArgumentError(what + ": transform must be a 4x4 nested list");
  Eigen::Matrix4d m;
  for (int r = 0; r < 4; ++r) {
    if (!j[r].is_array() || j[r].size() != 4)
      return InvalidArgumentError(what + ": transform row " + std::to_string(r) + " must have 4 numbers");
    for (int c = 0; c < 4; ++c) {
      if (!j[r][c].is_number())
        return InvalidArgumentError(what + ": transform entry is not a number");
      m(r, c) = j[r][c].get<double>();
    }
  }
  for (int r = 0; r < 3; ++r) m(r, 3) *= 0.001;
  Status s = ValidateRigid(m, 1e-5);
  if (!s.ok()) return s.WithContext(what);
  Isometry3d T;
  T.matrix() = m;
  return T;
}

Json BoxToJson(const Box2d& b) { return Json{b.x0, b.y0, b.x1, b.y1}; }

StatusOr<Box2d> BoxFromJson(const Json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 4) return InvalidArgumentError(what + ": box must be [x0, y0, x1, y1]");
  for (const auto& v : j)
    if (!v.is_number()) return InvalidArgumentError(what + ": box entries must be numbers");
  Box2d b{j[0].get<double>(), j[1].get<double>(), j[2].get<double>(), j[3].get<double>()};
  if (!b.valid()) return InvalidArgumentError(what + ": box has x1 < x0 or y1 < y0");
  return b;
}

StatusOr<Json> ReadJsonFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) return NotFoundError(path + ": cannot open file");
  try {
    return Json::parse(in);
  } catch (const std::exception& e) {
    return InvalidArgumentError(path + ": not valid JSON (" + e.what() + ")");
  }
}

Status WriteTextFileAtomic(const std::string& path, const std::string& text) {
  std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return UnavailableError(path + ": cannot open for writing");
    out << text;
    out.flush();
    if (!out) return DataLossError(path + ": write failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) return DataLossError(path + ": rename failed");
  return OkStatus();
}

Status WriteJsonFile(const std::string& path, const Json& j, int indent) {
  return WriteTextFileAtomic(path, j.dump(indent) + "\n");
}

}  // namespace gpos
