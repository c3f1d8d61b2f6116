// gpos/pipeline/bore_zone.h: technician hands in the bore-entry zone (SAFETY.md rule 15: "stop at
// once on ... a hand or arm entering the bore-entry zone").
//
// The zone is the space in front of the gantry's bore where a hand can be caught between the
// moving table (or the patient on it) and the gantry: in the scanner frame (mm; z into the bore,
// y up, origin at the isocentre), the points with
//     face_z_mm - front_mm <= z <= face_z_mm + inside_mm   and   hypot(x, y) <= radius_mm + margin_mm
// (a cylinder around the bore axis, from front_mm in front of the gantry face to inside_mm into
// the bore). The patient's hands are not checked (they go into the bore with the table by design;
// their rim-pinch risk is the patient-arms rule's, not this one's); nor is any hand inside the
// table's load envelope when the table's height is known: from load_below_mm under the table top
// (y = the table's reported height) to load_height_mm above it, within table_half_width_mm of the
// axis (x). What
// lies there rides into the bore with the table, and the detector's patient flag is least sure
// exactly there (the patient's body half inside the bore: the twin's demo showed a patient hand
// taken for a technician's at 88 mm from the face). A technician hand touching the patient there
// is therefore not seen by this check (a documented limit); beside the table or above the load it is.
//
// A hand's point: the detector's box centre at the hand's depth, where the hand's depth is the
// near_percentile-th percentile of the valid depth pixels inside the box (the hand is the nearest
// large thing in its own box; the background behind the fingers is farther), back-projected and
// mapped to the scanner frame. A box with too few valid pixels gives no point: that hand is
// counted as unlocated (hands_unlocated), not as outside.
//
// Inputs: the frame's FrameResult (hands, boxes), its depth (CV_16UC1 mm), the calibration. Outputs:
// the hands inside the zone, with their points. Failure modes are values: a wrong depth image or a
// missing calibration gives no intrusions and `checked = false` with a reason.
//
//   BoreZone z;  z.face_z_mm = gate.limits().bore_face_mm;  z.radius_mm = 350;
//   BoreZoneCheck c = CheckBoreZone(result, frame.depth, camera, T_scanner_camera, z, status.height_mm);
//   if (!c.intrusions.empty()) gate.Stop(now, GateStopCause::kHandInBoreZone, c.Describe());
#pragma once

#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"
#include "gpos/pipeline/pipeline.h"

namespace gpos::pipeline {

struct BoreZone {
  double face_z_mm = -850.0;  // scanner z of the gantry's front face
  double radius_mm = 350.0;   // the bore's radius
  double margin_mm = 150.0;   // added around it (the gantry's rim and cover)
  double front_mm = 250.0;    // the zone starts this far in front of the face
  double inside_mm = 150.0;   // and reaches this far into the bore
  double table_half_width_mm = 300.0;  // the load envelope: |x| <= this ...
  double load_height_mm = 450.0;       // ... and -load_below_mm <= y - table top <= this (body + coil)
  double load_below_mm = 100.0;        // the table top's own thickness and edges
  bool Contains(const Vec3d& p_scanner_mm) const;
  bool InLoadEnvelope(const Vec3d& p_scanner_mm, double table_top_y_mm) const;
  // Mm in front of the face (z direction; negative inside the bore).
  double FrontDistance(const Vec3d& p_scanner_mm) const { return face_z_mm - p_scanner_mm.z(); }
  Status Validate() const;
};

struct BoreZoneOptions {
  double near_percentile = 20.0;  // the hand's depth in its box, percent
  int min_valid_pixels = 20;      // valid depth pixels in the box for a point
};

struct BoreZoneIntrusion {
  int hand = -1;           // index into FrameResult::hands
  int64_t track_id = 0;
  Vec3d point_scanner_mm = Vec3d::Zero();
  double front_mm = 0;     // mm in front of the gantry face
};

struct BoreZoneCheck {
  bool checked = false;     // false: no calibration or no depth; reason says why
  std::string reason;
  int hands_checked = 0;    // technician hands with a point
  int hands_unlocated = 0;  // technician hands without one (too few depth pixels in the box)
  int hands_on_table = 0;   // technician hands in the table's load envelope (not checked)
  std::vector<BoreZoneIntrusion> intrusions;
  // "technician hand (track 12) in the bore-entry zone at (120, 80, -930) mm, 80 mm in front of
  // the bore face" (the first intrusion; "+ 1 more" when there are several).
  std::string Describe() const;
};

BoreZoneCheck CheckBoreZone(const FrameResult& r, const cv::Mat& depth_mm, const PinholeCamera& camera,
                            const std::optional<Isometry3d>& T_scanner_from_camera, const BoreZone& zone,
                            std::optional<double> table_top_y_mm, const BoreZoneOptions& o = {});

}  // namespace gpos::pipeline
