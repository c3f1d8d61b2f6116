// gpos/core/hand.h: the 21-keypoint hand and the data contracts around it.
//
// Keypoint order (MediaPipe / COCO-WholeBody / FreiHAND):
//   0 wrist; 1-4 thumb CMC, MCP, IP, tip; 5-8 index MCP, PIP, DIP, tip; 9-12 middle;
//   13-16 ring; 17-20 little finger.
// Hand angle: from the wrist (0) to the middle MCP (9) in the image; 0 deg when that vector points
//   up the image (-y); positive clockwise; range (-180, 180]. Rotating the crop by -angle makes the
//   hand upright.
// Association vector: body-box centre minus hand-box centre, pixels of the input image.
// Patient rule: a body is the patient when area(body ∩ bed) / area(body) > 0.65.
//
//   double a = HandAngleDeg(kp[kWrist], kp[kMiddleMcp]);
//   int body = AssociateHand(hand_box, vec_px, body_boxes);   // -1 when there is no body
//   bool patient = IsPatientBody(body_boxes[body], bed_box);
#pragma once

#include <array>
#include <string>
#include <vector>

#include "gpos/core/geometry.h"

namespace gpos {

inline constexpr int kNumHandKeypoints = 21;

enum HandKeypoint : int {
  kWrist = 0,
  kThumbCmc = 1, kThumbMcp = 2, kThumbIp = 3, kThumbTip = 4,
  kIndexMcp = 5, kIndexPip = 6, kIndexDip = 7, kIndexTip = 8,
  kMiddleMcp = 9, kMiddlePip = 10, kMiddleDip = 11, kMiddleTip = 12,
  kRingMcp = 13, kRingPip = 14, kRingDip = 15, kRingTip = 16,
  kLittleMcp = 17, kLittlePip = 18, kLittleDip = 19, kLittleTip = 20,
};

// "wrist", "thumb_cmc", ... "little_tip".
const std::array<const char*, kNumHandKeypoints>& HandKeypointNames();
// Parent of each keypoint in the skeleton (wrist's parent is -1).
const std::array<int, kNumHandKeypoints>& HandKeypointParents();

using HandKeypoints2d = std::array<Vec2d, kNumHandKeypoints>;
using HandKeypoints3d = std::array<Vec3d, kNumHandKeypoints>;

// Angle convention above, in degrees, from two image points.
double HandAngleDeg(const Vec2d& wrist_px, const Vec2d& middle_mcp_px);
double HandAngleDeg(const HandKeypoints2d& kp);
// Wraps any angle in degrees into (-180, 180].
double WrapAngleDeg(double deg);
// Smallest absolute difference between two angles, degrees in [0, 180].
double AngleDiffDeg(double a, double b);
// Unit image direction (x right, y down) that a hand with this angle points to (wrist -> MCP).
Vec2d AngleToDirection(double angle_deg);
// Rotates image point p about centre c by the angle (clockwise positive in image coordinates,
// the same sense as the hand angle).
Vec2d RotateClockwiseDeg(const Vec2d& p, const Vec2d& c, double deg);

// The association vector: body centre - hand centre.
Vec2d AssociationVector(const Box2d& hand_box, const Box2d& body_box);
// Index of the body whose centre is nearest to hand centre + vector; -1 when bodies is empty.
int AssociateHand(const Box2d& hand_box, const Vec2d& association_px, const std::vector<Box2d>& bodies);

inline constexpr double kPatientOverlapThreshold = 0.65;
// area(body ∩ bed) / area(body); 0 for an empty body box.
double BedOverlapFraction(const Box2d& body_box, const Box2d& bed_box);
bool IsPatientBody(const Box2d& body_box, const Box2d& bed_box,
                   double threshold = kPatientOverlapThreshold);

// The keypoints that outline the "O" of the OK sign: thumb MCP, IP, tip, then index tip, DIP, PIP,
// MCP (a closed loop through the thumb-index web).
const std::array<int, 7>& RingLoopKeypoints();
// Centre of the "O": the mean of the loop keypoints. The same definition serves the simulator's
// ground truth and the runtime, in 2D (pixels) and in 3D.
Vec2d RingCentre(const HandKeypoints2d& kp);
Vec3d RingCentre(const HandKeypoints3d& kp);

// Tight box around the given points (optionally only where visible[i] is true).
Box2d BoundingBox(const std::vector<Vec2d>& pts);

// Scanner-frame helpers: metres <-> millimetres.
inline Vec3d MetresToMm(const Vec3d& m) { return m * 1000.0; }
inline Vec3d MmToMetres(const Vec3d& mm) { return mm * 0.001; }

// The patient table as the table itself reports it.
struct TableState {
  double position_mm = 0;  // longitudinal position, scanner z of the table reference point
  double height_mm = 0;    // table-top height, scanner y of the top surface
};

}  // namespace gpos
