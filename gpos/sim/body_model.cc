// gpos/sim/body_model.cc: patient and technician bodies: primitives, arm IK, hands on the arms.
// Frames, units and proportions: see body_model.h.
#include "gpos/sim/body_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace gpos::sim {
namespace {

constexpr double kDeg = M_PI / 180.0;
using Mat3 = Eigen::Matrix3d;

// Body dimensions derived from a BodyShape (metres).
struct Dims {
  double h, g, head_scale;
  Vec3d head_radii;  // (width/2, crown-chin/2, front-back/2)
  double shoulder_half, hip_half;
  double upper_arm, forearm, thigh, shank, foot;
  double r_neck, r_shoulder, r_upper_arm, r_thigh, r_shank;
  Vec3d chest_radii, abdomen_radii, pelvis_radii;  // (width/2, length/2 along the spine, depth/2)
  double shoulder_y, hip_y, knee_y, ankle_y;       // standing heights
};

Dims MakeDims(const BodyShape& s) {
  Dims d;
  d.h = s.height_m;
  d.g = s.girth;
  d.head_scale = std::pow(s.height_m / 1.75, 0.35);
  d.head_radii = Vec3d(0.077, 0.115, 0.097) * d.head_scale;
  d.shoulder_half = 0.5 * s.shoulder_width_m - 0.04;  // joint centres inside the acromion
  d.hip_half = 0.052 * d.h * std::sqrt(d.g);
  d.upper_arm = 0.186 * d.h;
  d.forearm = 0.146 * d.h;
  d.thigh = 0.245 * d.h;
  d.shank = 0.246 * d.h;
  d.foot = 0.152 * d.h;
  d.r_neck = 0.052 * d.g;
  d.r_shoulder = 0.055 * d.g;
  d.r_upper_arm = 0.045 * d.g;
  d.r_thigh = 0.075 * d.g;
  d.r_shank = 0.05 * d.g;
  d.chest_radii = Vec3d(0.41 * s.shoulder_width_m * std::sqrt(d.g), 0.095 * d.h, 0.105 * d.g);
  d.abdomen_radii = Vec3d(0.15 * d.g, 0.085 * d.h, 0.10 * std::pow(d.g, 1.5));
  d.pelvis_radii = Vec3d(0.18 * d.g, 0.07 * d.h, 0.105 * d.g);
  d.shoulder_y = 0.818 * d.h;
  d.hip_y = 0.53 * d.h;
  d.knee_y = 0.285 * d.h;
  d.ankle_y = 0.039 * d.h;
  return d;
}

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

Isometry3d MakePose(const Mat3& r, const Vec3d& t) {
  Isometry3d p = Isometry3d::Identity();
  p.linear() = r;
  p.translation() = t;
  return p;
}

// 26 directions: the faces, edges and corners of a cube.
const std::array<Vec3d, 26>& SampleDirections() {
  static const std::array<Vec3d, 26> kDirs = [] {
    std::array<Vec3d, 26> d;
    int n = 0;
    for (int i = -1; i <= 1; ++i) {
      for (int j = -1; j <= 1; ++j) {
        for (int k = -1; k <= 1; ++k) {
          if (i != 0 || j != 0 || k != 0) d[n++] = Vec3d(i, j, k).normalized();
        }
      }
    }
    return d;
  }();
  return kDirs;
}

// Support point of an ellipsoid (pose, radii) in world direction u.
Vec3d EllipsoidSupport(const Isometry3d& pose, const Vec3d& radii, const Vec3d& u) {
  const Vec3d ul = pose.linear().transpose() * u;
  const Vec3d ru = radii.cwiseProduct(ul);
  const double n = ru.norm();
  if (n < 1e-12) return pose.translation();
  return pose * Vec3d(radii.cwiseProduct(ru) / n);
}

void AppendSamples(const Primitive& p, std::vector<Vec3d>* out) {
  for (const Vec3d& u : SampleDirections()) {
    switch (p.type) {
      case PrimitiveType::kCapsule:
        out->push_back((u.dot(p.a) > u.dot(p.b) ? p.a : p.b) + u * p.radius);
        break;
      case PrimitiveType::kSphere:
        out->push_back(p.pose.translation() + u * p.size.x());
        break;
      case PrimitiveType::kEllipsoid:
        out->push_back(EllipsoidSupport(p.pose, p.size, u));
        break;
      default:
        out->push_back(p.pose.translation());
        break;
    }
  }
}

void AppendSamples(const BlobPart& p, std::vector<Vec3d>* out) {
  for (const Vec3d& u : SampleDirections()) {
    if (p.ellipsoid) {
      out->push_back(EllipsoidSupport(p.pose, p.radii, u));
    } else {
      out->push_back((u.dot(p.a) > u.dot(p.b) ? p.a : p.b) + u * p.radius);
    }
  }
}

// Collects the body's primitives (all with the body's instance) before they go to the scene.
class BodyPrims {
 public:
  explicit BodyPrims(int instance) : instance_(instance) {}
  void Capsule(const Vec3d& a, const Vec3d& b, double r, int material) {
    Primitive p;
    p.type = PrimitiveType::kCapsule;
    p.a = a;
    p.b = b;
    p.radius = r;
    p.material = material;
    p.instance = instance_;
    prims_.push_back(p);
  }
  void Ellipsoid(const Isometry3d& pose, const Vec3d& radii, int material) {
    Primitive p;
    p.type = PrimitiveType::kEllipsoid;
    p.pose = pose;
    p.size = radii;
    p.material = material;
    p.instance = instance_;
    prims_.push_back(p);
  }
  std::vector<Primitive>& prims() { return prims_; }

 private:
  int instance_;
  std::vector<Primitive> prims_;
};

// Upper arm from the shoulder to the elbow: top/sleeve material down to where the sleeve ends
// (short sleeves end on the upper arm), bare skin below.
void AddUpperArm(BodyPrims* prims, const Vec3d& shoulder, const Vec3d& elbow, const Dims& d,
                 const BodyMaterials& m, double forearm_len) {
  const int sleeve = m.sleeve >= 0 ? m.sleeve : m.top;
  const double bare_from_elbow =
      std::clamp(m.sleeve_start_m - forearm_len, 0.0, 0.85 * (elbow - shoulder).norm());
  const double r = d.r_upper_arm;
  if (bare_from_elbow <= 1e-4) {
    prims->Capsule(shoulder, elbow, r, m.sleeve_start_m < forearm_len ? sleeve : m.top);
    return;
  }
  const Vec3d split = elbow + (shoulder - elbow).normalized() * bare_from_elbow;
  prims->Capsule(elbow, split, r * 0.97, m.skin);
  prims->Capsule(split, shoulder, r * 1.08, m.top);  // a loose short sleeve
}

HandMaterials HandMats(const BodyMaterials& m, int side) {
  HandMaterials h;
  h.skin_or_glove = m.hand[side];
  h.forearm_skin = m.skin;
  h.sleeve = m.sleeve >= 0 ? m.sleeve : m.top;
  h.sleeve_start_m = m.sleeve_start_m;
  return h;
}

// The arm frame at a wrist: +y along the forearm (elbow -> wrist), +z (palm normal before the
// pose's wrist rotation) as close as possible to palm_hint.
Isometry3d ArmFrame(const Vec3d& elbow, const Vec3d& wrist, const Vec3d& palm_hint) {
  return MakePose(FrameYZ(wrist - elbow, palm_hint), wrist);
}

// Elbow bent toward `hint`, then the swivel about the shoulder-wrist axis (within ±70°) that best
// lines the forearm up with `forearm_dir` (the wanted arm-frame +y), preferring the hint.
Vec3d SwivelElbow(const Vec3d& shoulder, const Vec3d& wrist, double upper, double fore,
                  const Vec3d& hint, const Vec3d& forearm_dir) {
  const Vec3d axis = (wrist - shoulder).normalized();
  Vec3d best = SolveElbow(shoulder, wrist, upper, fore, hint);
  double best_score = -std::numeric_limits<double>::infinity();
  for (int deg = -70; deg <= 70; deg += 5) {
    const Vec3d h = Eigen::AngleAxisd(deg * kDeg, axis) * hint;
    const Vec3d e = SolveElbow(shoulder, wrist, upper, fore, h);
    const Vec3d f = (wrist - e).normalized();
    const double score = f.dot(forearm_dir) - 0.35 * std::abs(deg) / 70.0;
    if (score > best_score) {
      best_score = score;
      best = e;
    }
  }
  return best;
}

// The point at distance len from `from` in the vertical plane through horiz_dir whose height
// (along up, from `origin`) is `height` (as close as the length allows).
Vec3d AtHeight(const Vec3d& from, const Vec3d& horiz_dir, double len, const Vec3d& up,
               const Vec3d& origin, double height) {
  const double dh = std::clamp(height - (from - origin).dot(up), -0.95 * len, 0.95 * len);
  Vec3d h = horiz_dir - horiz_dir.dot(up) * up;
  h.normalize();
  return from + h * std::sqrt(len * len - dh * dh) + up * dh;
}

}  // namespace

BodyShape BodyShape::Random(Rng& rng) {
  BodyShape s;
  s.height_m = std::clamp(rng.Normal(1.72, 0.09), 1.5, 1.95);
  s.girth = std::clamp(rng.Normal(1.0, 0.1), 0.8, 1.3);
  s.shoulder_width_m =
      std::clamp(0.23 * s.height_m * std::pow(s.girth, 0.3) * rng.Normal(1.0, 0.04), 0.30, 0.50);
  s.hand = HandShape::Random(rng);
  s.hand.length_m = std::clamp(0.108 * s.height_m * rng.Normal(1.0, 0.035), 0.165, 0.205);
  s.hand.palm_width_m =
      std::clamp(s.hand.palm_width_m + 0.4 * (s.hand.length_m - 0.185), 0.075, 0.095);
  return s;
}

Vec3d SolveElbow(const Vec3d& shoulder, const Vec3d& wrist, double upper_m, double fore_m,
                 const Vec3d& elbow_hint) {
  Vec3d sw = wrist - shoulder;
  double dist = sw.norm();
  const Vec3d e = dist > 1e-9 ? Vec3d(sw / dist) : Vec3d(-Vec3d::UnitY());
  dist = std::clamp(dist, std::abs(upper_m - fore_m) + 1e-9, upper_m + fore_m);
  const double cos_a = std::clamp(
      (upper_m * upper_m + dist * dist - fore_m * fore_m) / (2 * upper_m * dist), -1.0, 1.0);
  Vec3d n = elbow_hint - elbow_hint.dot(e) * e;
  if (n.norm() < 1e-9) n = e.unitOrthogonal();
  n.normalize();
  return shoulder + upper_m * (cos_a * e + std::sqrt(1 - cos_a * cos_a) * n);
}

BodyBuild BuildPatient(Scene& scene, const BodyShape& shape, const Isometry3d& world_from_pelvis,
                       PatientArms arms, const std::array<HandPose, 2>& hand_poses,
                       const BodyMaterials& materials, int body_instance,
                       std::array<int, 2> hand_instances, Rng& rng, const PatientOptions& options) {
  const Dims d = MakeDims(shape);
  const BodyMaterials& m = materials;
  const Isometry3d& w = world_from_pelvis;
  const Vec3d up = w.linear().col(1), head_dir = w.linear().col(2), right = w.linear().col(0);
  auto at = [&](double x, double y, double z) { return Vec3d(w * Vec3d(x, y, z)); };
  BodyPrims prims(body_instance);
  BodyBuild out;
  out.upper_arm_m = d.upper_arm;
  out.forearm_m = d.forearm;
  BodyJoints& j = out.joints;

  // Trunk: pelvis, abdomen, chest, shoulders (long axes along the patient frame's z).
  const Mat3 trunk_rot = w.linear() * FrameYZ(Vec3d::UnitZ(), Vec3d::UnitY());  // local y = spine
  auto trunk = [&](double z, const Vec3d& r) {
    // r = (width/2, length/2, depth/2) -> ellipsoid axes (x, spine, up); resting on the table.
    return std::make_pair(MakePose(trunk_rot, at(0, r.z(), z)), Vec3d(r.x(), r.y(), r.z()));
  };
  // FrameYZ(z, y): columns x' = z × y = -x, y' = z (spine), z' = y (up); radii map accordingly.
  const double z_sh = d.shoulder_y - d.hip_y;
  const auto pelvis = trunk(0.02 * d.h, d.pelvis_radii);
  const auto abdomen = trunk(0.15 * d.h, d.abdomen_radii);
  const auto chest = trunk(z_sh - 0.075 * d.h, d.chest_radii);
  prims.Ellipsoid(pelvis.first, pelvis.second, m.bottom);
  prims.Ellipsoid(abdomen.first, abdomen.second, m.top);
  prims.Ellipsoid(chest.first, chest.second, m.top);
  const double y_sh = 0.085 * d.g;
  j.shoulder[0] = at(-d.shoulder_half, y_sh, z_sh);  // patient's left is -x
  j.shoulder[1] = at(d.shoulder_half, y_sh, z_sh);
  prims.Capsule(j.shoulder[0], j.shoulder[1], d.r_shoulder, m.top);
  j.pelvis = at(0, 0.09 * d.g, 0);
  j.chest = chest.first.translation();
  // Neck and head (face up, turned a little), hair cap toward the back and the crown.
  const double z_head = z_sh + 0.055 * d.h + d.head_radii.y();
  j.neck = at(0, 0.075 * d.g, z_sh + 0.03);
  prims.Capsule(j.neck, at(0, 0.075 * d.g, z_head - 0.6 * d.head_radii.y()), d.r_neck, m.skin);
  const double head_turn = rng.Normal(0, 12 * kDeg);
  const Mat3 head_rot = w.linear() *
                        Eigen::AngleAxisd(head_turn, Vec3d::UnitZ()).toRotationMatrix() *
                        FrameYZ(Vec3d::UnitZ(), Vec3d::UnitY());
  const Vec3d head_c = at(0, d.head_radii.z(), z_head);
  j.head = head_c;
  j.head_top = at(0, d.head_radii.z(), z_head + d.head_radii.y());
  // Local axes of head_rot: x' = width, y' = crown (+z), z' = face (+y up).
  prims.Ellipsoid(MakePose(head_rot, head_c),
                  Vec3d(d.head_radii.x(), d.head_radii.y(), d.head_radii.z()), m.skin);
  if (m.hair >= 0) {
    const Vec3d hair_c = head_c + head_rot * (Vec3d(0, 0.03, -0.018) * d.head_scale);
    prims.Ellipsoid(MakePose(head_rot, hair_c), Vec3d(0.081, 0.095, 0.095) * d.head_scale, m.hair);
  }
  // Legs, slightly apart, feet pointing up and falling outward.
  const double spread = rng.Uniform(0.0, 6.0) * kDeg;
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? -1.0 : 1.0;
    j.hip[side] = at(sx * d.hip_half, d.r_thigh * 0.95, 0);
    const Vec3d leg_dir = w.linear() * Vec3d(sx * std::sin(spread), 0, -std::cos(spread));
    j.knee[side] = j.hip[side] + leg_dir * d.thigh;
    j.knee[side] += up * (d.r_shank * 1.1 - (j.knee[side] - w.translation()).dot(up));
    j.ankle[side] = j.knee[side] + leg_dir * d.shank;
    j.ankle[side] += up * (0.045 - (j.ankle[side] - w.translation()).dot(up));
    prims.Capsule(j.hip[side], j.knee[side], d.r_thigh, m.bottom);
    prims.Capsule(j.knee[side], j.ankle[side], d.r_shank, m.bottom);
    const double fall = sx * rng.Uniform(10.0, 35.0) * kDeg;
    const Vec3d toe_dir = Eigen::AngleAxisd(fall, head_dir) * up;
    j.toe[side] = j.ankle[side] + toe_dir * (0.75 * d.foot) - head_dir * 0.02;
    const Mat3 foot_rot = FrameYZ(toe_dir, -head_dir);
    prims.Ellipsoid(MakePose(foot_rot, j.ankle[side] + toe_dir * 0.06 - head_dir * 0.02),
                    Vec3d(0.045, 0.5 * d.foot, 0.045), m.shoes);
  }

  // Support surface under a point: the table top, or the trunk's upper surface.
  const std::pair<Isometry3d, Vec3d> supports[] = {pelvis, abdomen, chest};
  auto support_height = [&](const Vec3d& p_world) {
    const Vec3d q = w.inverse() * p_world;
    double hgt = 0;
    for (const auto& s : supports) {
      const Vec3d c = w.inverse() * s.first.translation();
      const double rx = s.second.x(), rz = s.second.y(), ry = s.second.z();
      const double u = 1 - std::pow((q.x() - c.x()) / rx, 2) - std::pow((q.z() - c.z()) / rz, 2);
      if (u > 0) hgt = std::max(hgt, c.y() + ry * std::sqrt(u));
    }
    return hgt;
  };

  // Arms and hands.
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? -1.0 : 1.0;
    const Vec3d lateral = right * sx;
    const PatientArms mode = options.arm[side].value_or(arms);
    const Vec3d s = j.shoulder[side];
    HandPose pose = hand_poses[side];
    Vec3d elbow, wrist, palm_hint;
    std::optional<Isometry3d> wrist_frame;  // explicit arm frame (override or gesturing)
    bool rest_on_support = true;
    const double palm_draw = rng.Uniform();
    // Palm toward the table (back of the hand to the camera), toward the ceiling, or medial.
    const Vec3d palm_rest = palm_draw < 0.5 ? Vec3d(-up) : palm_draw < 0.75 ? up : Vec3d(-lateral);
    if (options.wrist_world[side]) {
      wrist_frame = *options.wrist_world[side];
      wrist = wrist_frame->translation();
      const double reach = d.upper_arm + d.forearm - 1e-9;
      if ((wrist - s).norm() > reach) {
        out.reached[side] = false;
        wrist = s + (wrist - s).normalized() * reach;
        wrist_frame->translation() = wrist;
      }
      elbow = SwivelElbow(s, wrist, d.upper_arm, d.forearm, lateral - up * 0.8,
                          wrist_frame->linear().col(1));
      rest_on_support = false;
    } else if (mode == PatientArms::kSides) {
      const double a1 = rng.Uniform(6.0, 18.0) * kDeg, a2 = a1 + rng.Uniform(-6.0, 6.0) * kDeg;
      elbow = AtHeight(s, w.linear() * Vec3d(sx * std::sin(a1), 0, -std::cos(a1)), d.upper_arm, up,
                       w.translation(), d.r_upper_arm);
      wrist = AtHeight(elbow, w.linear() * Vec3d(sx * std::sin(a2), 0, -std::cos(a2)), d.forearm,
                       up, w.translation(), 0.03);
      palm_hint = palm_rest;
    } else if (mode == PatientArms::kChest) {
      const Vec3d target = at(sx * rng.Uniform(0.01, 0.09), 0, rng.Uniform(0.10, 0.22) * d.h);
      wrist = target + up * (support_height(target) + 0.03);
      elbow = SolveElbow(s, wrist, d.upper_arm, d.forearm, lateral * 0.8 - up);
      palm_hint = palm_draw < 0.8 ? Vec3d(-up) : Vec3d(-lateral);
    } else if (mode == PatientArms::kRaised) {
      const double a1 = rng.Uniform(35.0, 75.0) * kDeg, a2 = rng.Uniform(20.0, 80.0) * kDeg;
      elbow = AtHeight(s, w.linear() * Vec3d(sx * std::sin(a1), 0, std::cos(a1)), d.upper_arm, up,
                       w.translation(), d.r_upper_arm);
      Vec3d fdir = w.linear() * Vec3d(-sx * std::sin(a2), 0, std::cos(a2));
      wrist = AtHeight(elbow, fdir, d.forearm, up, w.translation(), 0.03);
      // Keep the hand clear of the face: straight up past the head instead.
      const Vec3d rel = w.inverse() * wrist;
      if (std::abs(rel.x()) < d.head_radii.x() + 0.05 && rel.z() > z_sh) {
        wrist = AtHeight(elbow, head_dir, d.forearm, up, w.translation(), 0.03);
      }
      palm_hint = palm_rest;
    } else {  // kGesturing: elbow on the table by the waist, forearm up, palm to the ceiling.
      const double a1 = rng.Uniform(8.0, 20.0) * kDeg;
      elbow = AtHeight(s, w.linear() * Vec3d(sx * std::sin(a1), 0, -std::cos(a1)), d.upper_arm, up,
                       w.translation(), d.r_upper_arm);
      const Vec3d fdir =
          (up * 0.9 - lateral * rng.Uniform(0.1, 0.4) + head_dir * rng.Uniform(0.0, 0.4))
              .normalized();
      wrist = elbow + fdir * d.forearm;
      // Wrist extension turns the palm toward the ceiling, fingers toward the head.
      const double ext = rng.Uniform(55.0, 75.0) * kDeg, roll = rng.Normal(0, 12 * kDeg);
      pose.wrist = Eigen::Quaterniond(Eigen::AngleAxisd(roll, Vec3d::UnitY()) *
                                      Eigen::AngleAxisd(-ext, Vec3d::UnitX())) *
                   pose.wrist;
      wrist_frame = ArmFrame(elbow, wrist, -head_dir);
      rest_on_support = false;
    }
    if (!wrist_frame) wrist_frame = ArmFrame(elbow, wrist, palm_hint);
    j.elbow[side] = elbow;
    j.wrist[side] = wrist_frame->translation();
    AddUpperArm(&prims, s, elbow, d, m, d.forearm);
    if (hand_instances[side] < 0) continue;
    HandShape hs = shape.hand;
    hs.left = side == 0;
    HandBuild hb =
        BuildHandOnArm(hs, pose, *wrist_frame, elbow, HandMats(m, side), hand_instances[side]);
    if (rest_on_support) {
      // Lift the hand so that it rests on (does not sink into) the table or the trunk.
      double sink = 0;
      for (int i = 0; i < kNumHandKeypoints; ++i) {
        const double surf = support_height(hb.keypoints_world[i]);
        const double hgt =
            (hb.keypoints_world[i] - w.translation()).dot(up) - hb.keypoint_radius_m[i];
        sink = std::max(sink, surf - hgt);
      }
      if (sink > 0) {
        // Raise the wrist about the elbow (the forearm keeps its length).
        Vec3d p = wrist_frame->translation();
        const double want = (p - w.translation()).dot(up) + sink;
        for (int it = 0; it < 12; ++it) {
          p += up * (want - (p - w.translation()).dot(up));
          p = elbow + (p - elbow).normalized() * d.forearm;
        }
        wrist_frame->translation() = p;
        j.wrist[side] = wrist_frame->translation();
        hb = BuildHandOnArm(hs, pose, *wrist_frame, elbow, HandMats(m, side), hand_instances[side]);
      }
    }
    out.hands[side] = std::move(hb);
  }

  // To the scene, with outline samples and instances.
  out.instances_used.push_back(body_instance);
  for (const Primitive& p : prims.prims()) {
    AppendSamples(p, &out.outline_world);
    scene.primitives.push_back(p);
  }
  for (int side = 0; side < 2; ++side) {
    if (!out.hands[side]) continue;
    for (const BlobPart& part : out.hands[side]->blob.parts)
      AppendSamples(part, &out.outline_world);
    scene.blobs.push_back(out.hands[side]->blob);
    out.instances_used.push_back(hand_instances[side]);
  }
  return out;
}

BodyBuild BuildTechnician(Scene& scene, const BodyShape& shape, const Vec3d& feet_world,
                          double yaw_rad,
                          const std::array<std::optional<Isometry3d>, 2>& wrist_targets_world,
                          const std::array<HandPose, 2>& hand_poses, const BodyMaterials& materials,
                          int body_instance, std::array<int, 2> hand_instances, Rng& rng) {
  const Dims d = MakeDims(shape);
  const BodyMaterials& m = materials;
  const Vec3d up = Vec3d::UnitY();
  const Vec3d fwd(std::sin(yaw_rad), 0, std::cos(yaw_rad));
  const Vec3d left = up.cross(fwd);
  Mat3 body_rot;
  body_rot << left, up, fwd;
  const Isometry3d world_from_body = MakePose(body_rot, feet_world);
  auto at = [&](double x, double y, double z) { return Vec3d(world_from_body * Vec3d(x, y, z)); };
  BodyPrims prims(body_instance);
  BodyBuild out;
  out.upper_arm_m = d.upper_arm;
  out.forearm_m = d.forearm;
  BodyJoints& j = out.joints;
  const double reach = d.upper_arm + d.forearm;
  const Vec3d hip_centre = at(0, d.hip_y, 0);

  // Upper body, before the lean (body frame: x left, y up, z forward).
  const Vec3d shoulder0[2] = {at(d.shoulder_half, d.shoulder_y, -0.01),
                              at(-d.shoulder_half, d.shoulder_y, -0.01)};
  // Lean: the smallest forward/sideways bend (about the hips, up to 35°) that brings every
  // target within reach; otherwise the bend that brings them closest.
  Vec3d toward = Vec3d::Zero();
  int num_targets = 0;
  for (int side = 0; side < 2; ++side) {
    if (!wrist_targets_world[side]) continue;
    Vec3d h = wrist_targets_world[side]->translation() - hip_centre;
    h -= h.dot(up) * up;
    toward += h;
    ++num_targets;
  }
  if (toward.norm() < 1e-6) toward = fwd;
  toward.normalize();
  const Vec3d lean_axis = up.cross(toward).normalized();
  auto lean_rot = [&](double a) { return Eigen::AngleAxisd(a, lean_axis).toRotationMatrix(); };
  auto shortfall = [&](double a) {
    double total = 0;
    for (int side = 0; side < 2; ++side) {
      if (!wrist_targets_world[side]) continue;
      const Vec3d s = hip_centre + lean_rot(a) * (shoulder0[side] - hip_centre);
      total += std::max(0.0, (wrist_targets_world[side]->translation() - s).norm() - reach);
    }
    return total;
  };
  double lean = 0;
  if (num_targets > 0 && shortfall(0) > 0) {
    double best = shortfall(0);
    lean = 0;
    for (int step = 1; step <= 70; ++step) {
      const double a = step * 0.5 * kDeg;
      const double sf = shortfall(a);
      if (sf < best - 1e-9) {
        best = sf;
        lean = a;
      }
      if (sf <= 0) break;
    }
  }
  out.lean_rad = lean;
  const Mat3 rl = lean_rot(lean);
  auto upper = [&](const Vec3d& p) { return Vec3d(hip_centre + rl * (p - hip_centre)); };
  const Mat3 upper_rot = rl * body_rot;

  // Legs and feet (not leaning).
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? 1.0 : -1.0;  // left is +x of the body frame
    const double stance = rng.Uniform(0.0, 0.05);
    j.hip[side] = at(sx * d.hip_half, d.hip_y, 0);
    j.knee[side] = at(sx * (d.hip_half + 0.3 * stance), d.knee_y, 0.01);
    j.ankle[side] = at(sx * (d.hip_half + stance), d.ankle_y + 0.02, -0.02);
    prims.Capsule(j.hip[side], j.knee[side], d.r_thigh, m.bottom);
    prims.Capsule(j.knee[side], j.ankle[side], d.r_shank, m.bottom);
    const double out_turn = sx * rng.Uniform(5.0, 15.0) * kDeg;
    const Vec3d toe_dir = Eigen::AngleAxisd(out_turn, up) * fwd;
    j.toe[side] = j.ankle[side] + toe_dir * (0.72 * d.foot) - up * (d.ankle_y - 0.01);
    const Vec3d foot_c = j.ankle[side] + toe_dir * (0.25 * d.foot) - up * (d.ankle_y - 0.035);
    prims.Ellipsoid(MakePose(FrameYZ(toe_dir, up), foot_c), Vec3d(0.045, 0.5 * d.foot, 0.04),
                    m.shoes);
  }
  // Trunk (ellipsoid local axes: x width, y spine, z depth).
  prims.Ellipsoid(MakePose(body_rot, at(0, d.hip_y + 0.02 * d.h, 0)), d.pelvis_radii, m.bottom);
  prims.Ellipsoid(MakePose(upper_rot, upper(at(0, d.hip_y + 0.13 * d.h, 0.01))), d.abdomen_radii,
                  m.top);
  prims.Ellipsoid(MakePose(upper_rot, upper(at(0, d.shoulder_y - 0.075 * d.h, 0))), d.chest_radii,
                  m.top);
  j.pelvis = hip_centre;
  j.chest = upper(at(0, d.shoulder_y - 0.075 * d.h, 0));
  j.shoulder[0] = upper(shoulder0[0]);
  j.shoulder[1] = upper(shoulder0[1]);
  prims.Capsule(j.shoulder[0], j.shoulder[1], d.r_shoulder, m.top);
  // Neck and head (a little nod/turn), hair cap.
  j.neck = upper(at(0, d.shoulder_y + 0.01, -0.01));
  const double head_y = d.h - d.head_radii.y();
  const Vec3d head_c = upper(at(0, head_y, 0.01));
  prims.Capsule(j.neck, upper(at(0, head_y - 0.5 * d.head_radii.y(), -0.005)), d.r_neck, m.skin);
  const Mat3 head_rot =
      upper_rot * Eigen::AngleAxisd(rng.Normal(0, 15 * kDeg), Vec3d::UnitY()) *
      Eigen::AngleAxisd(rng.Uniform(0.0, 25.0) * kDeg, Vec3d::UnitX());  // look down
  // Head local axes: x width, y crown, z face.
  prims.Ellipsoid(MakePose(head_rot, head_c),
                  Vec3d(d.head_radii.x(), d.head_radii.y(), d.head_radii.z()), m.skin);
  j.head = head_c;
  j.head_top = head_c + head_rot.col(1) * d.head_radii.y();
  if (m.hair >= 0) {
    prims.Ellipsoid(MakePose(head_rot, head_c + head_rot * (Vec3d(0, 0.03, -0.018) * d.head_scale)),
                    Vec3d(0.081, 0.095, 0.095) * d.head_scale, m.hair);
  }

  // Arms.
  for (int side = 0; side < 2; ++side) {
    const double sx = side == 0 ? 1.0 : -1.0;
    const Vec3d lateral = upper_rot.col(0) * sx;
    const Vec3d s = j.shoulder[side];
    Isometry3d frame;
    Vec3d elbow;
    if (wrist_targets_world[side]) {
      frame = *wrist_targets_world[side];
      Vec3d wrist = frame.translation();
      const double dist = (wrist - s).norm();
      const double min_reach = std::abs(d.upper_arm - d.forearm) + 0.05;
      if (dist > reach || dist < min_reach) {
        out.reached[side] = false;
        const Vec3d dir = dist > 1e-9 ? Vec3d((wrist - s) / dist) : Vec3d(fwd);
        wrist = s + dir * std::clamp(dist, min_reach, reach);
        frame.translation() = wrist;
      }
      // Elbow outward and down, swivelled to line the forearm up with the wanted arm frame.
      elbow = SwivelElbow(s, wrist, d.upper_arm, d.forearm, lateral * 0.6 - up * 0.8,
                          frame.linear().col(1));
    } else {
      // Relaxed: hanging at the side, slightly abducted, elbow a little bent forward, palm to the
      // thigh.
      const double abd = rng.Uniform(3.0, 10.0) * kDeg, flex = rng.Uniform(8.0, 30.0) * kDeg;
      const Vec3d down_out = (-up * std::cos(abd) + lateral * std::sin(abd)).normalized();
      elbow = s + down_out * d.upper_arm;
      const Vec3d fdir = (Eigen::AngleAxisd(-flex, upper_rot.col(0)) * down_out).normalized();
      const Vec3d wrist = elbow + fdir * d.forearm;
      frame = ArmFrame(elbow, wrist, -lateral);
    }
    j.elbow[side] = elbow;
    j.wrist[side] = frame.translation();
    AddUpperArm(&prims, s, elbow, d, m, d.forearm);
    if (hand_instances[side] < 0) continue;
    HandShape hs = shape.hand;
    hs.left = side == 0;
    out.hands[side] =
        BuildHandOnArm(hs, hand_poses[side], frame, elbow, HandMats(m, side), hand_instances[side]);
  }

  out.instances_used.push_back(body_instance);
  for (const Primitive& p : prims.prims()) {
    AppendSamples(p, &out.outline_world);
    scene.primitives.push_back(p);
  }
  for (int side = 0; side < 2; ++side) {
    if (!out.hands[side]) continue;
    for (const BlobPart& part : out.hands[side]->blob.parts)
      AppendSamples(part, &out.outline_world);
    scene.blobs.push_back(out.hands[side]->blob);
    out.instances_used.push_back(hand_instances[side]);
  }
  return out;
}

}  // namespace gpos::sim
