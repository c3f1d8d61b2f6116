// gpos/calib/calibration_file.h: the camera-to-scanner calibration file (docs/calibration.md) —
// read, write, checksum, and the acceptance rule of SAFETY.md rule 9.
//
// Frames and units (gpos/core/geometry.h, ARCHITECTURE.md "Data contracts"): T_scanner_camera maps
// points in the camera frame (OpenCV: x right, y down, z forward) to the scanner frame (origin at
// the isocentre, z into the bore, y up). In memory it is an Isometry3d with its translation in
// METRES, exactly as io::RecordingInfo::T_scanner_from_camera, FrameSource::T_scanner_from_camera()
// and sim::RoomSpec::T_scanner_from_camera hold it, so a Calibration can replace a source's own
// transform directly: pipeline->SetCalibration(cal.camera, cal.T_scanner_camera). On file it is a
// 4x4 row-major nested list with the translation in MILLIMETRES (core/json.h TransformToJsonMm).
//
// The file is human-readable JSON (every key: docs/calibration.md "File format"):
//   {"format": "gpos-calibration", "version": 1, "date": "2026-12-17T04:00:00Z",
//    "board": "charuco 7x5 ...", "camera": {...}, "T_scanner_camera": [[...], ...],
//    "residual_mm": 0.31, "residual_px": 0.12, "views": 6, "corners": 140, "extra": {...},
//    "sha256": "<hex>"}
// "sha256" is the sha256 of the canonical content: the object without "sha256", serialised by
// nlohmann::json::dump() (no whitespace, keys sorted, shortest round-trip numbers). Any edit to a
// value changes it (kDataLoss on load); reformatting the file (indentation, key order) does not.
//
//   GPOS_ASSIGN_OR_RETURN(calib::Calibration cal, calib::LoadCalibration("calib.json"));
//   GPOS_RETURN_IF_ERROR(calib::CheckAccepted(cal));   // SAFETY 9: residual <= 2 mm RMS
#pragma once

#include <string>

#include <optional>

#include "gpos/calib/depth_reference.h"
#include "gpos/core/geometry.h"
#include "gpos/core/json.h"
#include "gpos/core/status.h"

namespace gpos::calib {

inline constexpr const char* kCalibrationFormat = "gpos-calibration";
inline constexpr int kCalibrationVersion = 1;
// SAFETY.md rule 9: a calibration is accepted only with residual_mm <= this.
inline constexpr double kMaxAcceptedResidualMm = 2.0;

struct Calibration {
  PinholeCamera camera;  // intrinsics + distortion of the colour image (depth registered to it)
  // camera -> scanner; translation in metres in memory, millimetres on file.
  Isometry3d T_scanner_camera = Isometry3d::Identity();
  double residual_mm = 0;  // RMS distance of the inlier corners' rays to their 3D points, mm
  double residual_px = 0;  // RMS reprojection error of the inlier corners, pixels
  int views = 0;           // views used in the solve
  int corners = 0;         // inlier corners used in the solve
  std::string date;        // ISO-8601 UTC, "2026-12-17T04:00:00Z"
  std::string board;       // board description (BoardSpec::Describe())
  Json extra = Json::object();  // anything else: table positions used, inliers, solver settings
  // The room's depth seen by the healthy camera in the calibration views (depth_reference.h): the
  // runtime checks the depth camera's scale against it. Optional on file ("depth_reference"); a
  // calibration without one leaves the depth scale unverified, and nothing moves.
  std::optional<DepthReference> depth_reference;
};

// The file's JSON (with "sha256") and its parser; exposed for tests and the fuzz target. `what`
// names the source in errors (the file path).
Json CalibrationToJson(const Calibration& c);
StatusOr<Calibration> CalibrationFromJson(const Json& j, const std::string& what);
// Parses the text of a calibration file (what LoadCalibration does after reading the file).
StatusOr<Calibration> ParseCalibration(const std::string& text, const std::string& what);
// sha256 hex of the canonical content of j (j without "sha256", dump()).
std::string CanonicalSha256(const Json& j);

// Writes the human-readable file atomically (path.tmp, then rename). InvalidArgument (nothing
// written) when a number is not finite, the camera is invalid or the transform is not rigid.
Status SaveCalibration(const std::string& path, const Calibration& c);

// Reads and checks a calibration file. Every error names the file and the problem:
//   kNotFound        the file is missing or unreadable
//   kInvalidArgument not JSON, not an object, wrong "format"/"version", a missing or ill-typed
//                    key, a non-finite number, an invalid camera, a non-rigid rotation
//   kDataLoss        "sha256" does not match the content (the file was edited or corrupted)
// Round trip: every value comes back bit for bit, except the translation, which is converted
// mm -> m (x_m = x_mm / 1000; SaveCalibration picks the mm value that gives x_m back exactly when
// one exists, else the nearest: then within 1 ulp).
StatusOr<Calibration> LoadCalibration(const std::string& path);

// SAFETY 9: accepted when residual_mm <= max_residual_mm (and the numbers are finite);
// else kFailedPrecondition with the numbers.
Status CheckAccepted(const Calibration& c, double max_residual_mm = kMaxAcceptedResidualMm);

}  // namespace gpos::calib
