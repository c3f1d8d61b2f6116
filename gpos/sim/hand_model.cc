// gpos/sim/hand_model.cc: hand forward kinematics, gesture poses (with a thumb/index IK for the
// ring gestures) and the hand's SdfBlob. Frames and units: see hand_model.h.
//
// Proportions (fractions of hand length L, wrist joint centre to middle fingertip) follow the
// hand anthropometry of Buchholz et al. (1992) and Alexander & Viktor (2010), with the distal
// segments including the fingertip pad:
//   MCP joints at 0.415-0.48 L from the wrist; phalanges proximal:middle:distal
//   index 0.235:0.148:0.106 (1 : 0.63 : 0.45), middle 0.255:0.160:0.105, ring 0.240:0.155:0.105,
//   little 0.190:0.115:0.095; thumb metacarpal:proximal:distal 0.245:0.170:0.135 from a CMC joint
//   0.13 L distal of the wrist on the radial side.
#include "gpos/sim/hand_model.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

namespace gpos::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;
using Mat3 = Eigen::Matrix3d;

Mat3 Rx(double a) { return Eigen::AngleAxisd(a, Vec3d::UnitX()).toRotationMatrix(); }
Mat3 Ry(double a) { return Eigen::AngleAxisd(a, Vec3d::UnitY()).toRotationMatrix(); }
Mat3 Rz(double a) { return Eigen::AngleAxisd(a, Vec3d::UnitZ()).toRotationMatrix(); }

// Right-hand finger geometry. mcp: (x in palm widths, y in hand lengths, z in palm widths).
struct FingerGeom {
  double mcp_x_w, mcp_y_l, mcp_z_w;
  double fan_deg;               // base direction turned toward the thumb (+x)
  double plane_tilt_deg;        // flexion plane tilted so flexed fingers converge toward the thenar
  std::array<double, 3> len_l;  // proximal, middle, distal (+ pad) phalanx, hand lengths
  double radius_mult;
  double abd_sign;  // +1: abduction turns toward the thumb
};
constexpr FingerGeom kFingerGeom[4] = {
    {0.265, 0.465, 0.03, 4.0, -2.0, {0.235, 0.148, 0.106}, 0.98, +1},    // index
    {0.000, 0.480, 0.00, 0.0, 3.0, {0.255, 0.160, 0.105}, 1.00, +1},     // middle
    {-0.235, 0.455, 0.03, -4.0, 7.0, {0.240, 0.155, 0.105}, 0.94, -1},   // ring
    {-0.450, 0.415, 0.07, -9.0, 12.0, {0.190, 0.115, 0.095}, 0.84, -1},  // little
};
constexpr std::array<double, 3> kPhalanxTaper = {1.0, 0.90, 0.82};
// Thumb: CMC position (W, L, W), neutral metacarpal direction (azimuth from +y toward +x,
// elevation toward +z), lengths (L), radii (finger radii).
constexpr double kThumbCmcXw = 0.29, kThumbCmcYl = 0.13, kThumbCmcZw = 0.10;
constexpr double kThumbAzimuthDeg = 38.0, kThumbElevationDeg = 20.0;
constexpr std::array<double, 3> kThumbLenL = {0.245, 0.170, 0.135};
constexpr std::array<double, 3> kThumbRadius = {1.25, 1.08, 0.95};
constexpr double kPalmLengthL = 0.48;  // middle MCP

// Everything the blob and the keypoints need, in the RIGHT-hand local frame.
struct Skeleton {
  HandKeypoints3d kp;
  std::array<double, kNumHandKeypoints> radius{};
  Mat3 thumb_mc_frame = Mat3::Identity();  // columns: thumb x, y (along the metacarpal), z (pulp)
  double length_scale = 1.0;               // L * normaliser (see LengthScale)
};

// Scales the anthropometric fractions so wrist -> middle tip is exactly length_m for a straight
// hand whatever finger_scale[2] is (the palm-to-finger ratio varies instead).
double LengthScale(const HandShape& s) {
  const double mid = kFingerGeom[1].len_l[0] + kFingerGeom[1].len_l[1] + kFingerGeom[1].len_l[2];
  return s.length_m / (kPalmLengthL + mid * s.finger_scale[2]);
}

Mat3 ThumbRestFrame() {
  const double az = kThumbAzimuthDeg * kDeg, el = kThumbElevationDeg * kDeg;
  const Vec3d y(std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el));
  Vec3d z = Vec3d(-std::cos(35 * kDeg), 0, std::sin(35 * kDeg));
  z = (z - z.dot(y) * y).normalized();
  Mat3 r;
  r.col(0) = y.cross(z);
  r.col(1) = y;
  r.col(2) = z;
  return r;
}

Skeleton ComputeSkeleton(const HandShape& s, const HandPose& pose) {
  Skeleton sk;
  const double k = LengthScale(s);
  sk.length_scale = k;
  const double w = s.palm_width_m, r0 = s.finger_radius_m;
  sk.kp[kWrist] = Vec3d::Zero();
  sk.radius[kWrist] = 0.2 * w;
  for (int f = 0; f < 4; ++f) {
    const FingerGeom& g = kFingerGeom[f];
    const FingerPose& fp = pose.fingers[f];
    const int base = kIndexMcp + 4 * f;
    const double scale = s.finger_scale[f + 1];
    Vec3d p(g.mcp_x_w * w, g.mcp_y_l * k, g.mcp_z_w * w);
    // Base frame: fan about the palm normal (toward +x = rotation by -angle about z), then the
    // flexion-plane tilt about the finger axis.
    Mat3 r = Rz(-g.fan_deg * kDeg) * Ry(g.plane_tilt_deg * kDeg);
    r = r * Rz(-g.abd_sign * fp.mcp_abd_rad) * Rx(fp.mcp_flex_rad);
    sk.kp[base] = p;
    sk.radius[base] = r0 * g.radius_mult * 1.04;
    const double flex[2] = {fp.pip_flex_rad, fp.dip_flex_rad};
    for (int j = 0; j < 3; ++j) {
      p += r.col(1) * (g.len_l[j] * scale * k);
      sk.kp[base + j + 1] = p;
      sk.radius[base + j + 1] = r0 * g.radius_mult * kPhalanxTaper[j];
      if (j < 2) r = r * Rx(flex[j]);
    }
  }
  // Thumb.
  const Mat3 rest = ThumbRestFrame();
  const Vec3d d0 = rest.col(1);
  const Vec3d a0 = d0.cross(Vec3d::UnitZ()).normalized();
  const ThumbPose& t = pose.thumb;
  Mat3 r = Rz(t.cmc_flex_rad) * Eigen::AngleAxisd(t.cmc_abd_rad, a0).toRotationMatrix() *
           Eigen::AngleAxisd(t.cmc_rot_rad, d0).toRotationMatrix() * rest;
  sk.thumb_mc_frame = r;
  Vec3d p(kThumbCmcXw * w, kThumbCmcYl * k, kThumbCmcZw * w);
  sk.kp[kThumbCmc] = p;
  sk.radius[kThumbCmc] = r0 * kThumbRadius[0];
  const double flex[2] = {t.mcp_flex_rad, t.ip_flex_rad};
  for (int j = 0; j < 3; ++j) {
    p += r.col(1) * (kThumbLenL[j] * s.finger_scale[0] * k);
    sk.kp[kThumbCmc + j + 1] = p;
    sk.radius[kThumbCmc + j + 1] = r0 * kThumbRadius[std::min(j + 1, 2)];
    if (j < 2) r = r * Rx(flex[j]);
  }
  return sk;
}

// The distal capsule of a digit: from its last joint to the tip keypoint pulled back by the tip
// radius, so the cap ends exactly at the tip keypoint.
void DistalCapsule(const Skeleton& sk, int tip, Vec3d* a, Vec3d* b, double* r) {
  *a = sk.kp[tip - 1];
  *r = sk.radius[tip];
  const Vec3d d = sk.kp[tip] - *a;
  const double len = d.norm();
  *b = len > *r ? Vec3d(sk.kp[tip] - d / len * *r) : *a;
}

double SkeletonTipGap(const Skeleton& sk) {
  Vec3d ta, tb, ia, ib;
  double tr, ir;
  DistalCapsule(sk, kThumbTip, &ta, &tb, &tr);
  DistalCapsule(sk, kIndexTip, &ia, &ib, &ir);
  return SegmentDistance(ta, tb, ia, ib) - tr - ir;
}

BlobPart Capsule(const Vec3d& a, const Vec3d& b, double r, int material = -1) {
  BlobPart p;
  p.a = a;
  p.b = b;
  p.radius = r;
  p.material = material;
  return p;
}

BlobPart Ellipsoid(const Vec3d& c, const Mat3& rot, const Vec3d& radii, int material = -1) {
  BlobPart p;
  p.ellipsoid = true;
  p.pose = Isometry3d::Identity();
  p.pose.linear() = rot;
  p.pose.translation() = c;
  p.radii = radii;
  p.a = p.b = c;
  return p;
}

// Orthonormal frame with y along `y` and z as close as possible to `z_hint`.
Mat3 FrameYZ(const Vec3d& y, const Vec3d& z_hint) {
  const Vec3d yy = y.normalized();
  Vec3d z = z_hint - z_hint.dot(yy) * yy;
  if (z.norm() < 1e-9) z = yy.unitOrthogonal();
  z.normalize();
  Mat3 r;
  r.col(0) = yy.cross(z);
  r.col(1) = yy;
  r.col(2) = z;
  return r;
}

// Palm, thenar and digits, right-hand local frame.
void AppendHandParts(const HandShape& s, const Skeleton& sk, std::vector<BlobPart>* parts) {
  const double w = s.palm_width_m, k = sk.length_scale, r0 = s.finger_radius_m;
  const auto& kp = sk.kp;
  // Palm body: a flattened ellipsoid, metacarpal capsules fanning from the carpus to the
  // knuckles (the palm is widest at the knuckles), a knuckle row and the heel of the hand.
  parts->push_back(Ellipsoid(Vec3d(-0.07 * w, 0.25 * k, 0.035 * w), Mat3::Identity(),
                             Vec3d(0.44 * w, 0.21 * k, 0.15 * w)));
  const double base_x[4] = {0.16, -0.01, -0.16, -0.29};
  for (int f = 0; f < 4; ++f) {
    const int mcp = kIndexMcp + 4 * f;
    parts->push_back(
        Capsule(Vec3d(base_x[f] * w, 0.11 * k, 0.02 * w), kp[mcp], 0.92 * sk.radius[mcp]));
  }
  parts->push_back(Capsule(kp[kIndexMcp] + Vec3d(0, 0, 0.025 * w),
                           kp[kLittleMcp] + Vec3d(0.02 * w, 0, 0.02 * w), 0.125 * w));
  parts->push_back(Capsule(Vec3d(0.20 * w, 0.10 * k, 0.06 * w),
                           Vec3d(-0.27 * w, 0.10 * k, 0.06 * w), 0.165 * w));
  // Hypothenar eminence (ulnar heel of the palm).
  parts->push_back(Ellipsoid(Vec3d(-0.32 * w, 0.22 * k, 0.08 * w), Rz(8 * kDeg),
                             Vec3d(0.12 * w, 0.14 * k, 0.12 * w)));
  // Thenar eminence: the muscle between the thumb metacarpal and the palm, following the thumb.
  {
    const Vec3d cmc = kp[kThumbCmc], mcp = kp[kThumbMcp];
    const Vec3d palm_pt(0.05 * w, 0.20 * k, 0.10 * w);
    const Vec3d c = 0.65 * (cmc + 0.45 * (mcp - cmc)) + 0.35 * palm_pt;
    const Mat3 rot = FrameYZ(mcp - cmc, Vec3d::UnitZ());
    parts->push_back(
        Ellipsoid(c, rot, Vec3d(0.17 * w, 0.26 * (mcp - cmc).norm() + 0.04 * k, 0.15 * w)));
  }
  // Digits: capsules per phalanx, tapering, the distal one ending exactly at the tip keypoint.
  for (int d = 0; d < kNumFingers; ++d) {
    const int base = 1 + 4 * d;  // CMC or MCP
    for (int j = 0; j < 2; ++j) {
      parts->push_back(Capsule(kp[base + j], kp[base + j + 1], sk.radius[base + j + 1]));
    }
    Vec3d a, b;
    double r;
    DistalCapsule(sk, base + 3, &a, &b, &r);
    parts->push_back(Capsule(a, b, r));
  }
  (void)r0;
}

Vec3d MirrorX(const Vec3d& p) { return Vec3d(-p.x(), p.y(), p.z()); }

BlobPart TransformPart(const BlobPart& in, const Isometry3d& t, bool mirror) {
  BlobPart p = in;
  const Mat3 m = Vec3d(-1, 1, 1).asDiagonal();
  if (mirror) {
    p.a = MirrorX(p.a);
    p.b = MirrorX(p.b);
    if (p.ellipsoid) {
      Isometry3d e = Isometry3d::Identity();
      e.linear() = m * in.pose.linear() * m;
      e.translation() = MirrorX(in.pose.translation());
      p.pose = e;
    }
  }
  p.a = t * p.a;
  p.b = t * p.b;
  if (p.ellipsoid) p.pose = t * p.pose;
  return p;
}

// Forearm radius at distance s from the wrist joint (round part of the forearm).
double ForearmRadius(const HandShape& shape, double s) {
  const double w = shape.palm_width_m;
  const double u = std::clamp(s / 0.17, 0.0, 1.0);
  const double smooth = u * u * (3 - 2 * u);
  return 0.25 * w + (0.43 * w - 0.25 * w) * smooth;
}

void AppendForearm(const HandShape& shape, const Isometry3d& world_from_wrist,
                   const Isometry3d& world_from_hand, const Vec3d& axis_world,
                   double forearm_length_m, const HandMaterials& m, std::vector<BlobPart>* parts) {
  const double w = shape.palm_width_m;
  const Vec3d origin = world_from_wrist.translation();
  // Wrist: flattened across the radius/ulna, the hand's (glove's) material. It follows the
  // hand's roll (forearm pronation turns the distal forearm with the hand), not its flexion.
  Vec3d flat = world_from_hand.linear().col(2);
  flat -= flat.dot(axis_world) * axis_world;
  if (flat.norm() < 0.3) flat = world_from_wrist.linear().col(2);
  const Mat3 wrist_rot = FrameYZ(-axis_world, flat);
  parts->push_back(
      Ellipsoid(origin + axis_world * 0.012, wrist_rot, Vec3d(0.33 * w, 0.032, 0.22 * w)));
  if (forearm_length_m <= 0.02) return;
  const bool has_sleeve = m.sleeve >= 0 && m.sleeve_start_m < forearm_length_m;
  const double skin_end =
      has_sleeve ? std::min(forearm_length_m, m.sleeve_start_m + 0.02) : forearm_length_m;
  // Skin: short capsules whose radii follow the forearm's taper (a capsule chain approximating a
  // cone).
  const double s0 = 0.02;
  const int n = std::max(1, static_cast<int>(std::ceil((skin_end - s0) / 0.035)));
  for (int i = 0; i < n; ++i) {
    const double sa = s0 + (skin_end - s0) * i / n, sb = s0 + (skin_end - s0) * (i + 1) / n;
    if (sb - sa < 1e-4) continue;
    const double r = ForearmRadius(shape, 0.5 * (sa + sb));
    parts->push_back(
        Capsule(origin + axis_world * sa, origin + axis_world * sb, r, m.forearm_skin));
  }
  if (!has_sleeve) return;
  // Sleeve: a loose tube over the forearm from sleeve_start to the elbow.
  const double a = std::max(m.sleeve_start_m, 0.02);
  const int ns = std::max(1, static_cast<int>(std::ceil((forearm_length_m - a) / 0.06)));
  for (int i = 0; i < ns; ++i) {
    const double sa = a + (forearm_length_m - a) * i / ns;
    const double sb = a + (forearm_length_m - a) * (i + 1) / ns;
    const double r = std::clamp(ForearmRadius(shape, sb) + 0.008, 0.030, 0.047);
    parts->push_back(Capsule(origin + axis_world * (sa + (i == 0 ? r * 0.4 : 0.0)),
                             origin + axis_world * sb, r, m.sleeve));
  }
}

HandBuild Build(const HandShape& shape, const HandPose& pose_in, const Isometry3d& world_from_wrist,
                const Vec3d& forearm_axis_world, double forearm_length_m,
                const HandMaterials& materials, int instance) {
  HandPose pose = pose_in;
  pose.wrist.normalize();
  const Skeleton sk = ComputeSkeleton(shape, pose);
  HandBuild out;
  out.world_from_wrist = world_from_wrist;
  out.world_from_hand = world_from_wrist * Isometry3d(pose.wrist);
  for (int i = 0; i < kNumHandKeypoints; ++i) {
    const Vec3d local = shape.left ? MirrorX(sk.kp[i]) : sk.kp[i];
    out.keypoints_world[i] = out.world_from_hand * local;
    out.keypoint_radius_m[i] = sk.radius[i];
  }
  out.palm_normal_world = out.world_from_hand.linear().col(2);
  out.tip_gap_m = SkeletonTipGap(sk);
  out.ring_normal_world = out.world_from_hand.linear() * RingNormalLocal(shape, pose);
  std::vector<BlobPart> local_parts;
  AppendHandParts(shape, sk, &local_parts);
  out.blob.parts.reserve(local_parts.size() + 12);
  for (const BlobPart& p : local_parts) {
    out.blob.parts.push_back(TransformPart(p, out.world_from_hand, shape.left));
  }
  out.num_hand_parts = static_cast<int>(out.blob.parts.size());
  AppendForearm(shape, world_from_wrist, out.world_from_hand, forearm_axis_world, forearm_length_m,
                materials, &out.blob.parts);
  out.blob.smooth_m = std::clamp(0.6 * shape.finger_radius_m, 0.005, 0.006);
  out.blob.material = materials.skin_or_glove;
  out.blob.instance = instance;
  return out;
}

// ---- Gesture poses --------------------------------------------------------------------------

struct FingerDeg {
  double mcp, abd, pip, dip;
};
struct ThumbDeg {
  double cmc_flex, cmc_abd, cmc_rot, mcp, ip;
};

FingerPose ToFinger(const FingerDeg& d) {
  return {d.mcp * kDeg, d.abd * kDeg, d.pip * kDeg, d.dip * kDeg};
}
ThumbPose ToThumb(const ThumbDeg& d) {
  return {d.cmc_flex * kDeg, d.cmc_abd * kDeg, d.cmc_rot * kDeg, d.mcp * kDeg, d.ip * kDeg};
}

// Natural resting spread (deg) of index..little when "together".
constexpr double kRestAbdDeg[4] = {2, 0, 2, 5};

FingerDeg Extended(int f, double spread_deg = 0) { return {3, kRestAbdDeg[f] + spread_deg, 4, 3}; }
FingerDeg Curled(int f) {
  // Fist: more MCP flexion toward the little finger.
  return {84.0 + 2.0 * f, 0, 102, 60};
}

constexpr ThumbDeg kThumbOut = {-12, 12, 5, 5, 5};
constexpr ThumbDeg kThumbUp = {-20, 10, 0, 0, 3};
constexpr ThumbDeg kThumbAlongside = {24, -8, 8, 6, 6};
constexpr ThumbDeg kThumbFoldedPalm = {45, 12, 30, 50, 45};
constexpr ThumbDeg kThumbOverFingers = {34, 30, 38, 35, 30};
constexpr ThumbDeg kThumbRing = {-10, 15, 50, 25, 30};

HandPose FromDeg(const ThumbDeg& t, const std::array<FingerDeg, 4>& f) {
  HandPose p;
  p.thumb = ToThumb(t);
  for (int i = 0; i < 4; ++i) p.fingers[i] = ToFinger(f[i]);
  return p;
}

// Per-joint noise: flexion sigma 4°, abduction 2.5°, thumb 4°.
void Jitter(HandPose* p, Rng& rng, double jitter) {
  if (jitter <= 0) return;
  const double sf = 4 * kDeg * jitter, sa = 2.5 * kDeg * jitter;
  for (auto& f : p->fingers) {
    f.mcp_flex_rad += rng.Normal(0, sf);
    f.mcp_abd_rad += rng.Normal(0, sa);
    f.pip_flex_rad += rng.Normal(0, sf);
    f.dip_flex_rad += rng.Normal(0, sf * 0.75);
  }
  p->thumb.cmc_flex_rad += rng.Normal(0, sf);
  p->thumb.cmc_abd_rad += rng.Normal(0, sf);
  p->thumb.cmc_rot_rad += rng.Normal(0, sf);
  p->thumb.mcp_flex_rad += rng.Normal(0, sf);
  p->thumb.ip_flex_rad += rng.Normal(0, sf);
}

// Wrist flexion (+: toward the palm) and radial(+)/ulnar deviation, then roll about the hand axis.
Eigen::Quaterniond WristRotation(double flex_rad, double deviation_rad, double roll_rad) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(roll_rad, Vec3d::UnitY()) *
                            Eigen::AngleAxisd(flex_rad, Vec3d::UnitX()) *
                            Eigen::AngleAxisd(-deviation_rad, Vec3d::UnitZ()));
}

// Thumb contact IK: bring the thumb's distal capsule to a given surface gap from a target capsule
// of the same hand (the index tip for the ring gestures, a curled finger for a thumb folded over
// the fingers), moving the thumb's five angles and optionally the index MCP flexion, PIP and DIP.
struct ContactGoal {
  int target_tip = kIndexTip;  // target capsule: the segment ending at this keypoint
  double gap_m = 0;            // target surface gap (negative: pressed)
  double pull_weight = 0.3;    // pulls the thumb tip keypoint toward keypoint pull_kp
  int pull_kp = -1;            // -1: target_tip
  bool move_index = true;
};

constexpr int kContactParams[] = {0, 1, 2, 3, 4, 5, 7, 8};  // indices into HandPoseAngles
// Metres of residual per radian away from the canonical pose: the thumb metacarpal is held
// firmly (it decides where the ring sits), the thumb MCP/IP softly, the index firmly.
constexpr double kContactRegWeight[] = {0.02, 0.012, 0.006, 0.004, 0.004, 0.012, 0.012, 0.012};

void TargetCapsule(const Skeleton& sk, int tip, Vec3d* a, Vec3d* b, double* r) {
  const bool is_tip = tip == kThumbTip || tip == kIndexTip || tip == kMiddleTip ||
                      tip == kRingTip || tip == kLittleTip;
  if (is_tip) {
    DistalCapsule(sk, tip, a, b, r);
  } else {
    *a = sk.kp[tip - 1];
    *b = sk.kp[tip];
    *r = sk.radius[tip];
  }
}

double ContactGap(const Skeleton& sk, const ContactGoal& goal) {
  Vec3d ta, tb, qa, qb;
  double tr, qr;
  DistalCapsule(sk, kThumbTip, &ta, &tb, &tr);
  TargetCapsule(sk, goal.target_tip, &qa, &qb, &qr);
  return SegmentDistance(ta, tb, qa, qb) - tr - qr;
}

void LimitArrays(HandPoseAngles* lo, HandPoseAngles* hi) {
  const HandJointLimits& l = HandLimits();
  const JointRange thumb[5] = {l.thumb_cmc_flex, l.thumb_cmc_abd, l.thumb_cmc_rot, l.thumb_mcp_flex,
                               l.thumb_ip_flex};
  for (int i = 0; i < 5; ++i) {
    (*lo)[i] = thumb[i].min_rad;
    (*hi)[i] = thumb[i].max_rad;
  }
  const JointRange finger[4] = {l.mcp_flex, l.mcp_abd, l.pip_flex, l.dip_flex};
  for (int f = 0; f < 4; ++f) {
    for (int j = 0; j < 4; ++j) {
      (*lo)[5 + 4 * f + j] = finger[j].min_rad;
      (*hi)[5 + 4 * f + j] = finger[j].max_rad;
    }
  }
}

// Residuals (metres): gap error, thumb tip keypoint to the target's end keypoint (weighted), and a
// pull toward the canonical pose x0 (thumb softly, index firmly: the index curl sets the ring
// size).
int ContactResiduals(const HandShape& shape, const HandPose& base, const HandPoseAngles& x,
                     const HandPoseAngles& x0, const ContactGoal& goal, int num_params, double* r) {
  HandPose p = base;
  p.SetAngles(x);
  const Skeleton sk = ComputeSkeleton(shape, p);
  int n = 0;
  r[n++] = ContactGap(sk, goal) - goal.gap_m;
  const int pull = goal.pull_kp >= 0 ? goal.pull_kp : goal.target_tip;
  const Vec3d d = (sk.kp[kThumbTip] - sk.kp[pull]) * goal.pull_weight;
  r[n++] = d.x();
  r[n++] = d.y();
  r[n++] = d.z();
  for (int j = 0; j < num_params; ++j) {
    const int i = kContactParams[j];
    r[n++] = kContactRegWeight[j] * (x[i] - x0[i]);
  }
  return n;
}

double SumSq(const double* r, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += r[i] * r[i];
  return s;
}

// Levenberg-Marquardt on the contact residuals inside the joint limits, then minimum-norm
// Gauss-Newton steps on the gap alone. Returns the final |gap - target|.
double SolveThumbContact(const HandShape& shape, HandPose* pose, const ContactGoal& goal) {
  const int np = goal.move_index ? 8 : 5;
  HandPoseAngles lo, hi;
  LimitArrays(&lo, &hi);
  const HandPoseAngles x0 = pose->Angles();
  HandPoseAngles x = x0;
  constexpr int kMaxRes = 4 + 8;
  double r[kMaxRes], rt[kMaxRes];
  const int m = ContactResiduals(shape, *pose, x, x0, goal, np, r);
  double cost = SumSq(r, m);
  double lambda = 1e-3;
  Eigen::MatrixXd jac(m, np);
  for (int it = 0; it < 60; ++it) {
    for (int j = 0; j < np; ++j) {
      HandPoseAngles xp = x;
      const double h = 1e-6;
      xp[kContactParams[j]] += h;
      ContactResiduals(shape, *pose, xp, x0, goal, np, rt);
      for (int i = 0; i < m; ++i) jac(i, j) = (rt[i] - r[i]) / h;
    }
    const Eigen::Map<Eigen::VectorXd> rv(r, m);
    const Eigen::MatrixXd jtj = jac.transpose() * jac;
    const Eigen::VectorXd g = jac.transpose() * rv;
    bool improved = false;
    for (int tries = 0; tries < 8 && !improved; ++tries) {
      Eigen::MatrixXd a = jtj;
      a.diagonal() += lambda * (jtj.diagonal().array() + 1e-9).matrix();
      const Eigen::VectorXd step = a.ldlt().solve(-g);
      HandPoseAngles xn = x;
      for (int j = 0; j < np; ++j) {
        const int i = kContactParams[j];
        xn[i] = std::clamp(x[i] + step[j], lo[i], hi[i]);
      }
      ContactResiduals(shape, *pose, xn, x0, goal, np, rt);
      const double c = SumSq(rt, m);
      if (c < cost) {
        improved = cost - c > 1e-14;
        x = xn;
        cost = c;
        std::copy(rt, rt + m, r);
        lambda = std::max(lambda * 0.3, 1e-7);
        if (!improved) break;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) break;
  }
  auto gap_at = [&](const HandPoseAngles& xa) {
    HandPose p = *pose;
    p.SetAngles(xa);
    return ContactGap(ComputeSkeleton(shape, p), goal) - goal.gap_m;
  };
  double err = gap_at(x);
  for (int it = 0; it < 20 && std::abs(err) > 2e-5; ++it) {
    double grad[8];
    double g2 = 0;
    for (int j = 0; j < np; ++j) {
      const int i = kContactParams[j];
      HandPoseAngles xp = x;
      xp[i] += 1e-6;
      grad[j] = (gap_at(xp) - err) / 1e-6;
      // Joints pinned at a limit and pushed further into it do not move.
      const double dir = -err * grad[j];
      if ((x[i] <= lo[i] && dir < 0) || (x[i] >= hi[i] && dir > 0)) grad[j] = 0;
      g2 += grad[j] * grad[j];
    }
    if (g2 < 1e-12) break;
    HandPoseAngles xn = x;
    for (int j = 0; j < np; ++j) {
      const int i = kContactParams[j];
      xn[i] = std::clamp(x[i] - err * grad[j] / g2, lo[i], hi[i]);
    }
    const double en = gap_at(xn);
    if (std::abs(en) >= std::abs(err)) break;
    x = xn;
    err = en;
  }
  pose->SetAngles(x);
  return std::abs(err);
}

// Solves from `base`; when the IK misses (rare, extreme shapes) it retries with the index more
// curled and the thumb more opposed, keeping the best.
HandPose SolveWithRetries(const HandShape& shape, const HandPose& base, const ContactGoal& goal) {
  HandPose best = base;
  double best_err = std::numeric_limits<double>::infinity();
  for (int attempt = 0; attempt < 4; ++attempt) {
    HandPose p = base;
    if (goal.move_index) {
      p.fingers[0].mcp_flex_rad += attempt * 8 * kDeg;
      p.fingers[0].pip_flex_rad += attempt * 8 * kDeg;
    }
    p.thumb.cmc_abd_rad += attempt * 6 * kDeg;
    p.thumb.cmc_rot_rad += attempt * 4 * kDeg;
    p.Clamp();
    const double err = SolveThumbContact(shape, &p, goal);
    if (err < best_err) {
      best_err = err;
      best = p;
    }
    if (err < 2e-4) break;
  }
  return best;
}

}  // namespace

// ---- Public ----------------------------------------------------------------------------------

HandShape HandShape::Random(Rng& rng) {
  HandShape s;
  const double z = std::clamp(rng.Normal(0, 1), -1.8, 1.8);
  s.length_m = std::clamp(0.185 + 0.011 * z, 0.165, 0.205);
  const double rel = (s.length_m - 0.185) / 0.02;  // -1..1
  s.palm_width_m = std::clamp(0.085 + 0.004 * rel + rng.Normal(0, 0.0025), 0.075, 0.095);
  s.finger_radius_m =
      std::clamp(0.0087 + 0.0004 * rel + 0.04 * (s.palm_width_m - 0.085) + rng.Normal(0, 0.0003),
                 0.0075, 0.010);
  for (double& f : s.finger_scale) f = std::clamp(rng.Normal(1.0, 0.025), 0.94, 1.06);
  s.left = rng.Bernoulli(0.5);
  return s;
}

const HandJointLimits& HandLimits() {
  static const HandJointLimits kLimits = {
      {-20 * kDeg, 90 * kDeg}, {-20 * kDeg, 20 * kDeg}, {0, 110 * kDeg},
      {0, 80 * kDeg},          {-25 * kDeg, 55 * kDeg}, {-10 * kDeg, 75 * kDeg},
      {-20 * kDeg, 65 * kDeg}, {-10 * kDeg, 65 * kDeg}, {-15 * kDeg, 85 * kDeg}};
  return kLimits;
}

HandPoseAngles HandPose::Angles() const {
  HandPoseAngles a;
  a[0] = thumb.cmc_flex_rad;
  a[1] = thumb.cmc_abd_rad;
  a[2] = thumb.cmc_rot_rad;
  a[3] = thumb.mcp_flex_rad;
  a[4] = thumb.ip_flex_rad;
  for (int f = 0; f < 4; ++f) {
    a[5 + 4 * f] = fingers[f].mcp_flex_rad;
    a[6 + 4 * f] = fingers[f].mcp_abd_rad;
    a[7 + 4 * f] = fingers[f].pip_flex_rad;
    a[8 + 4 * f] = fingers[f].dip_flex_rad;
  }
  return a;
}

void HandPose::SetAngles(const HandPoseAngles& a) {
  thumb = {a[0], a[1], a[2], a[3], a[4]};
  for (int f = 0; f < 4; ++f) {
    fingers[f] = {a[5 + 4 * f], a[6 + 4 * f], a[7 + 4 * f], a[8 + 4 * f]};
  }
}

void HandPose::Clamp() {
  HandPoseAngles lo, hi;
  LimitArrays(&lo, &hi);
  HandPoseAngles a = Angles();
  for (int i = 0; i < kNumHandPoseAngles; ++i) {
    a[i] = std::isfinite(a[i]) ? std::clamp(a[i], lo[i], hi[i]) : 0.0;
  }
  SetAngles(a);
  if (!(wrist.norm() > 1e-12) || !wrist.coeffs().allFinite()) {
    wrist = Eigen::Quaterniond::Identity();
  }
  wrist.normalize();
}

bool HandPose::WithinLimits(double tol_rad) const {
  HandPoseAngles lo, hi;
  LimitArrays(&lo, &hi);
  const HandPoseAngles a = Angles();
  for (int i = 0; i < kNumHandPoseAngles; ++i) {
    if (!(a[i] >= lo[i] - tol_rad && a[i] <= hi[i] + tol_rad)) return false;
  }
  return true;
}

HandPose MakeGesturePose(Gesture g, const HandShape& shape, Rng& rng, double jitter) {
  using G = Gesture;
  if (static_cast<int>(g) < 0 || static_cast<int>(g) >= kNumGestures) g = G::kRelaxed;
  const FingerDeg c0 = Curled(0), c1 = Curled(1), c2 = Curled(2), c3 = Curled(3);
  HandPose p;
  double wrist_flex = rng.Normal(0, 10 * kDeg) * jitter;
  double wrist_dev = rng.Normal(0, 6 * kDeg) * jitter;
  double wrist_roll = 0;
  // The thumb pressed onto a curled finger (its middle phalanx, named by the DIP), or none (-1).
  int thumb_rests_on = -1;
  std::optional<ContactGoal> ring;  // thumb/index goals of the ring gestures, or other thumb goals
  switch (g) {
    case G::kCall:
      p = FromDeg(kThumbOut, {c0, c1, c2, Extended(3, 12)});
      break;
    case G::kDislike:
    case G::kLike:
      p = FromDeg(kThumbUp, {c0, c1, c2, c3});
      if (g == G::kDislike) wrist_roll = M_PI + rng.Normal(0, 10 * kDeg) * jitter;
      break;
    case G::kFist:
      p = FromDeg(kThumbOverFingers, {c0, c1, c2, c3});
      thumb_rests_on = kMiddleDip;
      break;
    case G::kFour:
      p = FromDeg(kThumbFoldedPalm,
                  {Extended(0, 5), Extended(1, 4), Extended(2, 5), Extended(3, 7)});
      // The thumb folded across the palm, its tip at the base of the ring finger.
      ring = ContactGoal{kRingPip, 0.0, 0.3, kRingMcp, false};
      break;
    case G::kMute:
      p = FromDeg(kThumbOverFingers, {Extended(0), c1, c2, c3});
      thumb_rests_on = kMiddleDip;
      wrist_roll = 80 * kDeg + rng.Normal(0, 10 * kDeg) * jitter;
      break;
    case G::kOne:
      p = FromDeg(kThumbOverFingers, {Extended(0), c1, c2, c3});
      thumb_rests_on = kMiddleDip;
      break;
    case G::kPalm:
      p = FromDeg(kThumbOut, {Extended(0, 12), Extended(1, 6), Extended(2, 10), Extended(3, 14)});
      break;
    case G::kPeace:
    case G::kPeaceInverted:
      p = FromDeg(kThumbOverFingers, {Extended(0, 12), Extended(1, -14), c2, c3});
      thumb_rests_on = kRingDip;
      break;
    case G::kRock:
      p = FromDeg(kThumbOverFingers, {Extended(0, 4), c1, c2, Extended(3, 8)});
      thumb_rests_on = rng.Bernoulli(0.5) ? kMiddleDip : kRingDip;
      break;
    case G::kStop:
    case G::kStopInverted:
      p = FromDeg(kThumbAlongside,
                  {Extended(0, -3), Extended(1), Extended(2, -3), Extended(3, -5)});
      break;
    case G::kThree:
      p = FromDeg(kThumbOut, {Extended(0, 8), Extended(1, -6), c2, c3});
      break;
    case G::kThree2:
      p = FromDeg(kThumbOverFingers, {Extended(0, 6), Extended(1), Extended(2, 6), c3});
      thumb_rests_on = kLittleDip;  // the thumb holds the little finger down
      break;
    case G::kTwoUp:
    case G::kTwoUpInverted:
      p = FromDeg(kThumbOverFingers, {Extended(0, -2), Extended(1, 1), c2, c3});
      thumb_rests_on = kRingDip;
      break;
    case G::kRelaxed:
      p = FromDeg({8, 18, 12, 12, 12}, {FingerDeg{15, 4, 22, 12}, FingerDeg{20, 1, 28, 14},
                                        FingerDeg{25, 3, 32, 16}, FingerDeg{30, 6, 35, 18}});
      for (auto& f : p.fingers) {
        const double s = rng.Uniform(0.6, 1.5);
        f.mcp_flex_rad *= s;
        f.pip_flex_rad *= s;
        f.dip_flex_rad *= s;
      }
      break;
    case G::kHolding: {
      // A cylindrical grasp around an object ~25-45 mm thick (coil edge, cable bundle).
      const double s = rng.Uniform(0.0, 1.0);
      std::array<FingerDeg, 4> f;
      for (int i = 0; i < 4; ++i) {
        f[i] = {45 + 15 * s + 3 * i, kRestAbdDeg[i], 55 + 20 * s + 3 * i, 25 + 10 * s};
      }
      p = FromDeg({22 + 10 * s, 48, 45, 15 + 10 * s, 20 + 10 * s}, f);
      // The thumb wraps the object from the other side of the index.
      ring = ContactGoal{kIndexDip, 0.008 + 0.014 * s, 0.0, -1, false};
      break;
    }
    case G::kOk:
    case G::kAlmostOk:
    case G::kPinchCurled:
    case G::kNumGestures: {
      // Index curl sets the ring size; the other three more or less extended (cascading toward
      // the little finger) and spread, or curled for the pinch.
      const double curl = rng.Uniform(0.0, 1.0);
      const FingerDeg index = {22 + 25 * curl, 8, 38 + 30 * curl, 18 + 22 * curl};
      std::array<FingerDeg, 4> f = {index, c1, c2, c3};
      if (g != G::kPinchCurled) {
        const double bend = rng.Uniform(0.0, 1.0), spread = rng.Uniform(0.0, 10.0);
        for (int i = 0; i < 3; ++i) {
          const double b = std::min(1.0, bend * (0.6 + 0.35 * i));
          f[i + 1] = {3 + 30 * b, kRestAbdDeg[i + 1] + spread * (i == 0 ? -0.15 : 0.5 + 0.4 * i),
                      4 + 35 * b, 3 + 20 * b};
        }
      }
      p = FromDeg(kThumbRing, f);
      ContactGoal goal;
      if (g == G::kAlmostOk) {
        goal.gap_m = rng.Uniform(0.0085, 0.0245);
        goal.pull_weight = 0;
      } else {
        goal.gap_m = -0.0005;
      }
      ring = goal;
      break;
    }
  }
  Jitter(&p, rng, jitter);
  p.Clamp();
  if (ring) {
    p = SolveWithRetries(shape, p, *ring);
  } else if (thumb_rests_on >= 0) {
    ContactGoal goal;
    goal.target_tip = thumb_rests_on;
    goal.gap_m = -0.0005;
    goal.move_index = false;
    p = SolveWithRetries(shape, p, goal);
  }
  if (IsInvertedGesture(g)) {
    // Fingers turned away from the forearm's line by a strong wrist flexion with ulnar deviation;
    // with a horizontal forearm and the back of the hand up they point down.
    wrist_flex = 78 * kDeg + rng.Normal(0, 6 * kDeg) * jitter;
    wrist_dev = -15 * kDeg + rng.Normal(0, 6 * kDeg) * jitter;
  }
  p.wrist = WristRotation(wrist_flex, wrist_dev, wrist_roll);
  p.Clamp();
  return p;
}

HandPose BlendPoses(const HandPose& a, const HandPose& b, double t) {
  HandPoseAngles x = a.Angles();
  const HandPoseAngles y = b.Angles();
  for (int i = 0; i < kNumHandPoseAngles; ++i) x[i] += t * (y[i] - x[i]);
  HandPose out;
  out.SetAngles(x);
  out.wrist = a.wrist.normalized().slerp(t, b.wrist.normalized());
  return out;
}

HandBuild BuildHand(const HandShape& shape, const HandPose& pose,
                    const Isometry3d& world_from_wrist, const HandMaterials& materials,
                    int instance) {
  const Vec3d axis = -world_from_wrist.linear().col(1).normalized();
  return Build(shape, pose, world_from_wrist, axis, materials.forearm_length_m, materials,
               instance);
}

HandBuild BuildHandOnArm(const HandShape& shape, const HandPose& pose,
                         const Isometry3d& world_from_wrist, const Vec3d& elbow_world,
                         const HandMaterials& materials, int instance) {
  const Vec3d d = elbow_world - world_from_wrist.translation();
  const double len = d.norm();
  const Vec3d axis = len > 1e-6 ? Vec3d(d / len) : Vec3d(-world_from_wrist.linear().col(1));
  return Build(shape, pose, world_from_wrist, axis, len, materials, instance);
}

HandKeypoints3d HandKeypointsLocal(const HandShape& shape, const HandPose& pose) {
  HandKeypoints3d kp = ComputeSkeleton(shape, pose).kp;
  if (shape.left) {
    for (Vec3d& p : kp) p = MirrorX(p);
  }
  return kp;
}

double TipGap(const HandShape& shape, const HandPose& pose) {
  return SkeletonTipGap(ComputeSkeleton(shape, pose));
}

Vec3d RingNormalLocal(const HandShape& shape, const HandPose& pose) {
  const HandKeypoints3d kp = HandKeypointsLocal(shape, pose);
  const Vec3d c = RingCentre(kp);
  Mat3 cov = Mat3::Zero();
  for (int i : RingLoopKeypoints()) cov += (kp[i] - c) * (kp[i] - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Mat3> eig(cov);
  Vec3d n = eig.eigenvectors().col(0).normalized();
  const double thumb_side = shape.left ? -1.0 : 1.0;
  if (n.x() * thumb_side < 0) n = -n;
  return n;
}

Eigen::Quaterniond HandOrientationShowingRing(const HandShape& shape, const HandPose& pose,
                                              const Vec3d& toward_viewer_world,
                                              const Vec3d& fingers_hint_world) {
  // Orthonormal bases (normal, fingers across it, third) in the hand and in the world.
  auto basis = [](const Vec3d& n_in, const Vec3d& y_in) {
    const Vec3d n = n_in.normalized();
    Vec3d y = y_in - y_in.dot(n) * n;
    if (y.norm() < 1e-9) y = n.unitOrthogonal();
    y.normalize();
    Mat3 b;
    b.col(0) = n;
    b.col(1) = y;
    b.col(2) = n.cross(y);
    return b;
  };
  const Mat3 local = basis(RingNormalLocal(shape, pose), Vec3d::UnitY());
  const Mat3 world = basis(toward_viewer_world, fingers_hint_world);
  return Eigen::Quaterniond(world * local.transpose()).normalized();
}

Isometry3d WristPoseForRingAt(const HandShape& shape, const HandPose& pose,
                              const Vec3d& ring_centre_world,
                              const Eigen::Quaterniond& hand_orientation_world) {
  const Vec3d ring_local = RingCentre(HandKeypointsLocal(shape, pose));
  const Mat3 world_r_hand = hand_orientation_world.normalized().toRotationMatrix();
  Isometry3d out = Isometry3d::Identity();
  out.linear() = world_r_hand * pose.wrist.normalized().toRotationMatrix().transpose();
  out.translation() = ring_centre_world - world_r_hand * ring_local;
  return out;
}

double SegmentDistance(const Vec3d& p0, const Vec3d& p1, const Vec3d& q0, const Vec3d& q1) {
  const Vec3d d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = d1.squaredNorm(), e = d2.squaredNorm(), f = d2.dot(r);
  double s = 0, t = 0;
  constexpr double kEps = 1e-18;
  if (a <= kEps && e <= kEps) return r.norm();
  if (a <= kEps) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = d1.dot(r);
    if (e <= kEps) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = d1.dot(d2), denom = a * e - b * b;
      s = denom > kEps ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
      t = (b * s + f) / e;
      if (t < 0) {
        t = 0;
        s = std::clamp(-c / a, 0.0, 1.0);
      } else if (t > 1) {
        t = 1;
        s = std::clamp((b - c) / a, 0.0, 1.0);
      }
    }
  }
  return ((p0 + d1 * s) - (q0 + d2 * t)).norm();
}

double BlobPartDistance(const BlobPart& part, const Vec3d& p) {
  if (part.ellipsoid) {
    const Vec3d q = part.pose.inverse() * p;
    const Vec3d r = part.radii.cwiseMax(1e-9);
    const double k0 = q.cwiseQuotient(r).norm();
    const double k1 = q.cwiseQuotient(r.cwiseProduct(r)).norm();
    if (k1 < 1e-12) return -r.minCoeff();
    return k0 * (k0 - 1.0) / k1;
  }
  const Vec3d ab = part.b - part.a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - part.a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (part.a + t * ab)).norm() - part.radius;
}

double BlobDistance(const SdfBlob& blob, const Vec3d& p) {
  double d = std::numeric_limits<double>::infinity();
  const double k = blob.smooth_m;
  for (const BlobPart& part : blob.parts) {
    const double b = BlobPartDistance(part, p);
    if (!std::isfinite(d)) {
      d = b;
      continue;
    }
    if (k > 0) {
      const double h = std::max(k - std::abs(d - b), 0.0) / k;
      d = std::min(d, b) - h * h * k * 0.25;
    } else {
      d = std::min(d, b);
    }
  }
  return d;
}

}  // namespace gpos::sim
