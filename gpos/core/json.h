// gpos/core/json.h: JSON forms of the core types (nlohmann::json), used by every file format.
//
//   camera:    {"width": 640, "height": 480, "fx":..., "fy":..., "cx":..., "cy":...,
//               "distortion": [k1, k2, p1, p2, k3]}
//   transform: 4x4 row-major nested list, translation in millimetres:
//               [[r00, r01, r02, tx_mm], [...], [...], [0, 0, 0, 1]]
//   box:       [x0, y0, x1, y1] pixels
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "gpos/core/geometry.h"
#include "gpos/core/hand.h"

namespace gpos {

using Json = nlohmann::json;

Json CameraToJson(const PinholeCamera& c);
StatusOr<PinholeCamera> CameraFromJson(const Json& j, const std::string& what);
// Translation written in millimetres; in memory metres.
Json TransformToJsonMm(const Isometry3d& T);
StatusOr<Isometry3d> TransformFromJsonMm(const Json& j, const std::string& what);
Json BoxToJson(const Box2d& b);
StatusOr<Box2d> BoxFromJson(const Json& j, const std::string& what);

// Reads and parses a JSON file; errors name the file and the parse position.
StatusOr<Json> ReadJsonFile(const std::string& path);
// Writes atomically: to path + ".tmp", then rename, so a crash never leaves half a file.
Status WriteJsonFile(const std::string& path, const Json& j, int indent = 2);
Status WriteTextFileAtomic(const std::string& path, const std::string& text);

}  // namespace gpos
