// gpos/core/hand.cc: keypoint tables, the angle convention, association and the patient rule.
#include "gpos/core/hand.h"

#include <cmath>
#include <limits>

namespace gpos {

const std::array<const char*, kNumHandKeypoints>& HandKeypointNames() {
  static const std::array<const char*, kNumHandKeypoints> kNames = {
      "wrist",      "thumb_cmc",  "thumb_mcp",  "thumb_ip",   "thumb_tip",  "index_mcp",
      "index_pip",  "index_dip",  "index_tip",  "middle_mcp", "middle_pip", "middle_dip",
      "middle_tip", "ring_mcp",   "ring_pip",   "ring_dip",   "ring_tip",   "little_mcp",
      "little_pip", "little_dip", "little_tip"};
  return kNames;
}

const std::array<int, kNumHandKeypoints>& HandKeypointParents() {
  static const std::array<int, kNumHandKeypoints> kParents = {
      -1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19};
  return kParents;
}

double WrapAngleDeg(double deg) {
  double a = std::fmod(deg, 360.0);
  if (a <= -180.0) a += 360.0;
  if (a > 180.0) a -= 360.0;
  return a;
}

double AngleDiffDeg(double a, double b) { return std::abs(WrapAngleDeg(a - b)); }

double HandAngleDeg(const Vec2d& wrist, const Vec2d& mcp) {
  Vec2d v = mcp - wrist;
  // Up the image is (0, -1) -> 0 deg; right (1, 0) -> +90 deg (clockwise on screen).
  return WrapAngleDeg(std::atan2(v.x(), -v.y()) * 180.0 / M_PI);
}

double HandAngleDeg(const HandKeypoints2d& kp) { return HandAngleDeg(kp[kWrist], kp[kMiddleMcp]); }

Vec2d AngleToDirection(double angle_deg) {
  double a = angle_deg * M_PI / 180.0;
  return {std::sin(a), -std::cos(a)};
}

Vec2d RotateClockwiseDeg(const Vec2d& p, const Vec2d& c, double deg) {
  // In image coordinates (y down) a clockwise rotation on screen by a is the standard
  // counter-clockwise matrix applied to (x, y).
  double a = deg * M_PI / 180.0;
  double ca = std::cos(a), sa = std::sin(a);
  Vec2d d = p - c;
  return c + Vec2d(ca * d.x() - sa * d.y(), sa * d.x() + ca * d.y());
}

Vec2d AssociationVector(const Box2d& hand_box, const Box2d& body_box) {
  return body_box.center() - hand_box.center();
}

int AssociateHand(const Box2d& hand_box, const Vec2d& association_px, const std::vector<Box2d>& bodies) {
  Vec2d target = hand_box.center() + association_px;
  int best = -1;
  double best_d = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < bodies.size(); ++i) {
    double d = (bodies[i].center() - target).squaredNorm();
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(i);
    }
  }
  return best;
}

double BedOverlapFraction(const Box2d& body_box, const Box2d& bed_box) {
  double a = body_box.area();
  if (a <= 0) return 0.0;
  return IntersectionArea(body_box, bed_box) / a;
}

bool IsPatientBody(const Box2d& body_box, const Box2d& bed_box, double threshold) {
  return BedOverlapFraction(body_box, bed_box) > threshold;
}

const std::array<int, 7>& RingLoopKeypoints() {
  static const std::array<int, 7> kLoop = {kThumbMcp, kThumbIp,  kThumbTip, kIndexTip,
                                           kIndexDip, kIndexPip, kIndexMcp};
  return kLoop;
}

Vec2d RingCentre(const HandKeypoints2d& kp) {
  Vec2d s = Vec2d::Zero();
  for (int i : RingLoopKeypoints()) s += kp[i];
  return s / static_cast<double>(RingLoopKeypoints().size());
}

Vec3d RingCentre(const HandKeypoints3d& kp) {
  Vec3d s = Vec3d::Zero();
  for (int i : RingLoopKeypoints()) s += kp[i];
  return s / static_cast<double>(RingLoopKeypoints().size());
}

Box2d BoundingBox(const std::vector<Vec2d>& pts) {
  if (pts.empty()) return {};
  Box2d b{pts[0].x(), pts[0].y(), pts[0].x(), pts[0].y()};
  for (const Vec2d& p : pts) {
    b.x0 = std::min(b.x0, p.x());
    b.y0 = std::min(b.y0, p.y());
    b.x1 = std::max(b.x1, p.x());
    b.y1 = std::max(b.y1, p.y());
  }
  return b;
}

}  // namespace gpos
