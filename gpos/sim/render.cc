// gpos/sim/render.cc: tile-binned ray caster for the digital twin (see render.h for the contract).
//
// Pipeline per frame:
//   1. Prepare: every Primitive and SdfBlob becomes an Object with its local frame, a bounding
//      sphere and (for box-like shapes) an oriented box; blob parts get k-inflated bounding
//      spheres (k = smooth_m: a part cannot change the blended surface outside that sphere).
//   2. Per object: the distance from the camera centre (a lower bound on any primary hit t, used
//      for front-to-back early exit) and its bounds in normalised image coordinates (x/z, y/z):
//      exact tangent planes of the bounding sphere, intersected with the box corners' hull.
//   3. Per 16x16 tile: the tile's rays (undistorted by Newton's method, seeded per pixel from its
//      left neighbour), their bounds in normalised coordinates, the objects (and blob parts) whose
//      bounds overlap them, nearest first. Primary rays test only those.
//   4. Per tile and light: the tile's surface points lie in a sphere (m, rho); every shadow ray
//      lies in the capsule from m to the light of radius rho, so only objects touching that
//      capsule are shadow candidates. A convex object never shadows its own lit side.
//   5. Shade and write the buffers. Tile rows are dealt to threads round-robin; every value
//      depends only on its pixel, so any thread count gives the same bytes.
#include "gpos/sim/render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <sstream>
#include <thread>
#include <vector>

namespace gpos::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTMin = 1e-9;          // smallest accepted ray parameter, metres
constexpr int kTilePx = 16;             // tile side, pixels
constexpr double kBlobHitEps = 2e-5;    // sphere-tracing hit threshold, metres
constexpr int kBlobMaxSteps = 128;      // sphere-tracing step limit per ray
constexpr double kShadowBias = 2e-4;    // shadow-ray origin offset along the normal, metres
constexpr double kRectMargin = 1e-7;    // slack on normalised-coordinate rectangle tests

// ---------------------------------------------------------------------------------------------
// Geometry helpers.

// local = rot_t * (world - origin)
struct Frame {
  Eigen::Matrix3d rot_t = Eigen::Matrix3d::Identity();
  Vec3d origin = Vec3d::Zero();
  Vec3d PointToLocal(const Vec3d& p) const { return rot_t * (p - origin); }
  Vec3d DirToLocal(const Vec3d& v) const { return rot_t * v; }
  Vec3d DirToWorld(const Vec3d& v) const { return rot_t.transpose() * v; }
};

Frame FrameFromPose(const Isometry3d& world_from_local) {
  Frame f;
  f.rot_t = world_from_local.linear().transpose();
  f.origin = world_from_local.translation();
  return f;
}

// Origin at a, local x along a -> b (identity rotation when a == b).
Frame FrameFromSegment(const Vec3d& a, const Vec3d& b) {
  Frame f;
  f.origin = a;
  Vec3d x = b - a;
  const double len = x.norm();
  if (len < 1e-12) return f;
  x /= len;
  Vec3d helper = std::abs(x.x()) < 0.9 ? Vec3d::UnitX() : Vec3d::UnitY();
  Vec3d y = helper.cross(x).normalized();
  Vec3d z = x.cross(y);
  f.rot_t.row(0) = x.transpose();
  f.rot_t.row(1) = y.transpose();
  f.rot_t.row(2) = z.transpose();
  return f;
}

// Ray vs sphere, both roots (t0 <= t1). False when missed.
inline bool SphereRoots(const Vec3d& o, const Vec3d& d, const Vec3d& c, double r, double* t0,
                        double* t1) {
  const Vec3d oc = o - c;
  const double b = oc.dot(d);
  const double cc = oc.squaredNorm() - r * r;
  const double disc = b * b - cc;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  *t0 = -b - s;
  *t1 = -b + s;
  return true;
}

// Quick rejection: can the ray (unit d) meet the sphere at some t in (tmin, tmax)?
inline bool SphereMayHit(const Vec3d& o, const Vec3d& d, const Vec3d& c, double r, double tmax) {
  const Vec3d oc = c - o;
  const double b = oc.dot(d);  // t of the closest approach
  const double cc = oc.squaredNorm() - r * r;
  if (cc > 0 && b < 0) return false;  // outside and moving away
  const double disc = b * b - cc;
  if (disc < 0) return false;
  // entry = b - sqrt(disc) > tmax  <=>  b - tmax > sqrt(disc)
  const double e = b - tmax;
  if (e > 0 && e * e > disc) return false;
  return true;
}

// Ray vs axis-aligned box [-h, h] in local coordinates. Returns the interval and the outward
// normals at entry and exit.
inline bool SlabInterval(const Vec3d& o, const Vec3d& d, const Vec3d& h, double* t0, double* t1,
                         Vec3d* n0, Vec3d* n1) {
  double lo = -kInf, hi = kInf;
  int ax0 = -1, ax1 = -1;
  double s0 = 0, s1 = 0;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(d[i]) < 1e-300) {
      if (std::abs(o[i]) > h[i]) return false;
      continue;
    }
    const double inv = 1.0 / d[i];
    double ta = (-h[i] - o[i]) * inv;
    double tb = (h[i] - o[i]) * inv;
    if (ta > tb) std::swap(ta, tb);
    if (ta > lo) {
      lo = ta;
      ax0 = i;
      s0 = d[i] > 0 ? -1.0 : 1.0;
    }
    if (tb < hi) {
      hi = tb;
      ax1 = i;
      s1 = d[i] > 0 ? 1.0 : -1.0;
    }
    if (lo > hi) return false;
  }
  *t0 = lo;
  *t1 = hi;
  if (n0) *n0 = ax0 >= 0 ? Vec3d(Vec3d::Unit(ax0) * s0) : Vec3d::UnitZ();
  if (n1) *n1 = ax1 >= 0 ? Vec3d(Vec3d::Unit(ax1) * s1) : Vec3d::UnitZ();
  return true;
}

// Ray vs the infinite cylinder x^2 + y^2 <= r^2 (local z axis). `all` is set when the ray runs
// parallel to the axis inside it.
inline bool CylinderInterval(const Vec3d& o, const Vec3d& d, double r, double* t0, double* t1) {
  const double a = d.x() * d.x() + d.y() * d.y();
  const double c = o.x() * o.x() + o.y() * o.y() - r * r;
  if (a < 1e-300) {
    if (c > 0) return false;
    *t0 = -kInf;
    *t1 = kInf;
    return true;
  }
  const double b = o.x() * d.x() + o.y() * d.y();
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  *t0 = (-b - s) / a;
  *t1 = (-b + s) / a;
  return true;
}

inline double SegmentDistance(const Vec3d& p, const Vec3d& a, const Vec3d& b) {
  const Vec3d ba = b - a;
  const double baba = ba.squaredNorm();
  const double h = baba > 0 ? std::clamp((p - a).dot(ba) / baba, 0.0, 1.0) : 0.0;
  return (p - a - ba * h).norm();
}

// Entry of a unit ray into a capsule (Inigo Quilez's capsule intersection), outward normal.
bool CapsuleEntry(const Vec3d& o, const Vec3d& d, const Vec3d& pa, const Vec3d& pb, double r,
                  double* t, Vec3d* n) {
  const Vec3d ba = pb - pa;
  const Vec3d oa = o - pa;
  const double baba = ba.squaredNorm();
  if (baba > 1e-24) {
    const double bard = ba.dot(d);
    const double baoa = ba.dot(oa);
    const double a = baba - bard * bard;
    if (a > 1e-12 * baba) {
      const double rdoa = d.dot(oa);
      const double oaoa = oa.squaredNorm();
      const double b = baba * rdoa - baoa * bard;
      const double c = baba * oaoa - baoa * baoa - r * r * baba;
      const double h = b * b - a * c;
      if (h < 0) return false;  // misses the infinite cylinder, hence the caps too
      const double tt = (-b - std::sqrt(h)) / a;
      const double y = baoa + tt * bard;
      if (y > 0 && y < baba) {
        *t = tt;
        if (n) *n = (oa + tt * d - ba * (y / baba)) / r;
        return true;
      }
    }
  }
  // A cap: the nearer entry of the two end spheres.
  double best = kInf;
  Vec3d best_c = pa;
  double t0, t1;
  if (SphereRoots(o, d, pa, r, &t0, &t1)) best = t0;
  if (baba > 1e-24 && SphereRoots(o, d, pb, r, &t0, &t1) && t0 < best) {
    best = t0;
    best_c = pb;
  }
  if (best == kInf) return false;
  *t = best;
  if (n) *n = (o + best * d - best_c) / r;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Prepared scene.

struct PartGeom {
  bool ellipsoid = false;
  Vec3d a = Vec3d::Zero(), ba = Vec3d::Zero();  // capsule
  double inv_baba = 0, r = 0;
  Frame frame;                                   // texture frame; ellipsoid pose
  Vec3d inv_radii = Vec3d::Ones(), inv_radii2 = Vec3d::Ones();
  double min_radius = 0;
  Vec3d bc = Vec3d::Zero();  // bounding sphere, inflated by the blob's k
  double br = 0;
  int material = 0;

  double Distance(const Vec3d& p) const {
    if (!ellipsoid) {
      const Vec3d pa = p - a;
      const double h = std::clamp(pa.dot(ba) * inv_baba, 0.0, 1.0);
      return (pa - ba * h).norm() - r;
    }
    // Inigo Quilez's ellipsoid bound: k0 (k0 - 1) / k1.
    const Vec3d q = frame.PointToLocal(p);
    const double k0 = q.cwiseProduct(inv_radii).norm();
    const double k1 = q.cwiseProduct(inv_radii2).norm();
    if (k1 < 1e-300) return -min_radius;
    return k0 * (k0 - 1.0) / k1;
  }
  // Distance and its unit gradient.
  double DistanceGrad(const Vec3d& p, Vec3d* g) const {
    if (!ellipsoid) {
      const Vec3d pa = p - a;
      const double h = std::clamp(pa.dot(ba) * inv_baba, 0.0, 1.0);
      const Vec3d v = pa - ba * h;
      const double len = v.norm();
      *g = len > 1e-300 ? Vec3d(v / len) : Vec3d::UnitY();
      return len - r;
    }
    const Vec3d q = frame.PointToLocal(p);
    const double k0 = q.cwiseProduct(inv_radii).norm();
    const Vec3d q2 = q.cwiseProduct(inv_radii2);
    const double k1 = q2.norm();
    if (k1 < 1e-300) {
      *g = Vec3d::UnitY();
      return -min_radius;
    }
    *g = frame.DirToWorld(q2 / k1);
    return k0 * (k0 - 1.0) / k1;
  }
};

struct BlobGeom {
  std::vector<PartGeom> parts;
  double k = 0;  // smooth-min radius, metres
};

// Polynomial smooth minimum (iq): blends where |a - b| < k, lowers by at most k / 4.
inline double SmoothMin(double a, double b, double k, double* h_out) {
  if (k <= 0) {
    *h_out = a <= b ? 1.0 : 0.0;
    return std::min(a, b);
  }
  const double h = std::clamp(0.5 + 0.5 * (b - a) / k, 0.0, 1.0);
  *h_out = h;
  return b + h * (a - b) - k * h * (1.0 - h);
}

// Field of the listed parts, in list order.
inline double BlobField(const BlobGeom& g, const int* ids, int n, const Vec3d& p) {
  double d = g.parts[ids[0]].Distance(p);
  double h;
  for (int i = 1; i < n; ++i) d = SmoothMin(d, g.parts[ids[i]].Distance(p), g.k, &h);
  return d;
}

// Field, unit gradient (the smooth-min gradient is the h-weighted mix of the parts') and the
// nearest part.
inline double BlobFieldGrad(const BlobGeom& g, const int* ids, int n, const Vec3d& p, Vec3d* grad,
                            int* nearest) {
  Vec3d gp;
  double d = g.parts[ids[0]].DistanceGrad(p, &gp);
  Vec3d gd = gp;
  double dmin = d;
  *nearest = ids[0];
  for (int i = 1; i < n; ++i) {
    const double di = g.parts[ids[i]].DistanceGrad(p, &gp);
    if (di < dmin) {
      dmin = di;
      *nearest = ids[i];
    }
    double h;
    d = SmoothMin(d, di, g.k, &h);
    gd = h * gd + (1.0 - h) * gp;
  }
  const double len = gd.norm();
  *grad = len > 1e-300 ? Vec3d(gd / len) : Vec3d::UnitY();
  return d;
}

struct Object {
  bool is_blob = false;
  PrimitiveType type = PrimitiveType::kBox;
  Frame frame;                      // local frame (also the texture frame)
  Vec3d half = Vec3d::Zero();       // box/gantry half extents, ellipsoid radii, cylinder (r, r, h)
  Vec3d inv_radii = Vec3d::Ones();  // ellipsoid
  Vec3d a = Vec3d::Zero(), b = Vec3d::Zero();  // capsule ends; sphere centre in a
  double r = 0;                     // capsule / sphere radius
  double hole_r = 0;                // gantry bore
  bool has_obb = false;             // frame + half bound the object
  int blob = -1;                    // index into Prepared::blobs
  Vec3d bc = Vec3d::Zero();         // bounding sphere
  double br = 0;
  bool convex = true;
  int material = 0, inner_material = 0, instance = 0;
};

struct Prepared {
  std::vector<Object> objects;
  std::vector<BlobGeom> blobs;
  std::vector<Material> materials;  // the scene's, then one default

  int ResolveMaterial(int m) const {
    const int n = static_cast<int>(materials.size()) - 1;
    return (m >= 0 && m < n) ? m : n;
  }
};

BlobGeom PrepareBlob(const SdfBlob& blob, const Prepared* prep) {
  BlobGeom g;
  g.k = std::max(0.0, blob.smooth_m);
  g.parts.reserve(blob.parts.size());
  for (const BlobPart& bp : blob.parts) {
    PartGeom p;
    p.ellipsoid = bp.ellipsoid;
    const int mat = bp.material >= 0 ? bp.material : blob.material;
    p.material = prep ? prep->ResolveMaterial(mat) : mat;
    if (bp.ellipsoid) {
      p.frame = FrameFromPose(bp.pose);
      const Vec3d radii = bp.radii.cwiseMax(1e-9);
      p.inv_radii = radii.cwiseInverse();
      p.inv_radii2 = p.inv_radii.cwiseProduct(p.inv_radii);
      p.min_radius = radii.minCoeff();
      p.bc = bp.pose.translation();
      p.br = radii.maxCoeff() + g.k;
    } else {
      p.a = bp.a;
      p.ba = bp.b - bp.a;
      const double baba = p.ba.squaredNorm();
      p.inv_baba = baba > 1e-24 ? 1.0 / baba : 0.0;
      p.r = bp.radius;
      p.frame = FrameFromSegment(bp.a, bp.b);
      p.bc = 0.5 * (bp.a + bp.b);
      p.br = 0.5 * std::sqrt(baba) + bp.radius + g.k;
    }
    g.parts.push_back(p);
  }
  return g;
}

Prepared PrepareScene(const Scene& scene) {
  Prepared prep;
  prep.materials = scene.materials;
  Material fallback;
  fallback.name = "default";
  prep.materials.push_back(fallback);
  prep.objects.reserve(scene.primitives.size() + scene.blobs.size());
  for (const Primitive& p : scene.primitives) {
    Object o;
    o.type = p.type;
    o.material = prep.ResolveMaterial(p.material);
    o.inner_material = prep.ResolveMaterial(p.inner_material);
    o.instance = p.instance;
    o.frame = FrameFromPose(p.pose);
    const Vec3d c = p.pose.translation();
    switch (p.type) {
      case PrimitiveType::kSphere:
        o.a = c;
        o.r = std::max(0.0, p.size.x());
        o.bc = c;
        o.br = o.r;
        break;
      case PrimitiveType::kEllipsoid:
        o.half = p.size.cwiseMax(1e-9);
        o.inv_radii = o.half.cwiseInverse();
        o.has_obb = true;
        o.bc = c;
        o.br = o.half.maxCoeff();
        break;
      case PrimitiveType::kCapsule:
        o.a = p.a;
        o.b = p.b;
        o.r = std::max(0.0, p.radius);
        o.frame = FrameFromSegment(p.a, p.b);
        o.bc = 0.5 * (p.a + p.b);
        o.br = 0.5 * (p.b - p.a).norm() + o.r;
        break;
      case PrimitiveType::kBox:
        o.half = p.size.cwiseAbs();
        o.has_obb = true;
        o.bc = c;
        o.br = o.half.norm();
        break;
      case PrimitiveType::kCylinder:
        o.half = Vec3d(std::abs(p.size.x()), std::abs(p.size.x()), std::abs(p.size.z()));
        o.has_obb = true;
        o.bc = c;
        o.br = std::hypot(o.half.x(), o.half.z());
        break;
      case PrimitiveType::kGantry:
        o.half = p.size.cwiseAbs();
        o.hole_r = std::max(0.0, p.hole_radius);
        o.has_obb = true;
        o.convex = o.hole_r <= 0;
        o.bc = c;
        o.br = o.half.norm();
        break;
    }
    prep.objects.push_back(o);
  }
  for (const SdfBlob& blob : scene.blobs) {
    if (blob.parts.empty()) continue;
    Object o;
    o.is_blob = true;
    o.convex = false;
    o.blob = static_cast<int>(prep.blobs.size());
    o.material = prep.ResolveMaterial(blob.material);
    o.instance = blob.instance;
    prep.blobs.push_back(PrepareBlob(blob, &prep));
    const BlobGeom& g = prep.blobs.back();
    Vec3d lo = Vec3d::Constant(kInf), hi = Vec3d::Constant(-kInf);
    for (const PartGeom& pg : g.parts) {
      lo = lo.cwiseMin(pg.bc - Vec3d::Constant(pg.br));
      hi = hi.cwiseMax(pg.bc + Vec3d::Constant(pg.br));
    }
    o.bc = 0.5 * (lo + hi);
    o.br = 0;
    for (const PartGeom& pg : g.parts) o.br = std::max(o.br, (pg.bc - o.bc).norm() + pg.br);
    prep.objects.push_back(o);
  }
  return prep;
}

// ---------------------------------------------------------------------------------------------
// Intersection.

struct Hit {
  double t = kInf;
  int object = -1;
  Vec3d normal = Vec3d::UnitZ();  // world, outward
  int material = 0;
  const Frame* frame = nullptr;  // texture frame
};

// Scratch space for blob marching (per thread).
struct MarchScratch {
  std::vector<int> active;
};

// Sphere-traces the blob over the parts listed in `ids` (all parts when ids == nullptr).
bool MarchBlob(const BlobGeom& g, const int* ids, int n, const Vec3d& o, const Vec3d& d,
               double tmin, double tmax, MarchScratch* scratch, Hit* hit) {
  std::vector<int>& act = scratch->active;
  act.clear();
  double t_enter = kInf, t_exit = -kInf;
  const int count = ids ? n : static_cast<int>(g.parts.size());
  for (int i = 0; i < count; ++i) {
    const int id = ids ? ids[i] : i;
    const PartGeom& p = g.parts[id];
    double s0, s1;
    if (!SphereRoots(o, d, p.bc, p.br, &s0, &s1)) continue;
    if (s1 < tmin || s0 > tmax) continue;
    act.push_back(id);
    t_enter = std::min(t_enter, s0);
    t_exit = std::max(t_exit, s1);
  }
  if (act.empty()) return false;
  // `ids` ascend (tile lists and the full list are built in part order), so the smooth-min chain
  // runs in the blob's part order for any tile split.
  const int na = static_cast<int>(act.size());
  double t = std::max(t_enter, tmin);
  const double t_end = std::min(t_exit, tmax);
  for (int step = 0; step < kBlobMaxSteps && t <= t_end; ++step) {
    const Vec3d p = o + t * d;
    const double dist = BlobField(g, act.data(), na, p);
    if (dist < kBlobHitEps) {  // also when starting inside: a shadow ray from a crease is blocked
      if (hit) {
        Vec3d grad;
        int nearest = act[0];
        BlobFieldGrad(g, act.data(), na, p, &grad, &nearest);
        hit->t = t;
        hit->normal = grad;
        hit->material = g.parts[nearest].material;
        hit->frame = &g.parts[nearest].frame;
      }
      return true;
    }
    t += dist;
  }
  return false;
}

// First surface of one object along the unit ray with t in (tmin, tmax). With hit == nullptr it
// answers only "is there one" (shadow rays). `parts`/`nparts` restrict a blob's parts (nullptr =
// all).
bool IntersectObject(const Prepared& prep, const Object& ob, const Vec3d& o, const Vec3d& d,
                     double tmin, double tmax, const int* parts, int nparts,
                     MarchScratch* scratch, Hit* hit) {
  if (ob.is_blob) {
    return MarchBlob(prep.blobs[ob.blob], parts, nparts, o, d, tmin, tmax, scratch, hit);
  }
  double t = kInf;
  Vec3d n_world = Vec3d::UnitZ();
  int material = ob.material;
  switch (ob.type) {
    case PrimitiveType::kSphere: {
      double t0, t1;
      if (!SphereRoots(o, d, ob.a, ob.r, &t0, &t1)) return false;
      t = t0 > tmin ? t0 : t1;
      if (t <= tmin || t >= tmax) return false;
      if (!hit) return true;
      n_world = ob.r > 0 ? Vec3d((o + t * d - ob.a) / ob.r) : Vec3d::UnitZ();
      break;
    }
    case PrimitiveType::kEllipsoid: {
      const Vec3d ol = ob.frame.PointToLocal(o).cwiseProduct(ob.inv_radii);
      const Vec3d dl = ob.frame.DirToLocal(d).cwiseProduct(ob.inv_radii);
      const double a = dl.squaredNorm();
      const double b = ol.dot(dl);
      const double c = ol.squaredNorm() - 1.0;
      const double disc = b * b - a * c;
      if (disc < 0 || a <= 0) return false;
      const double s = std::sqrt(disc);
      const double t0 = (-b - s) / a, t1 = (-b + s) / a;
      t = t0 > tmin ? t0 : t1;
      if (t <= tmin || t >= tmax) return false;
      if (!hit) return true;
      const Vec3d pl = (ol + t * dl).cwiseProduct(ob.inv_radii);  // unit-sphere point / radii
      n_world = ob.frame.DirToWorld(pl).normalized();
      break;
    }
    case PrimitiveType::kCapsule: {
      Vec3d n;
      double te;
      if (!CapsuleEntry(o, d, ob.a, ob.b, ob.r, &te, &n)) return false;
      if (te > tmin) {
        t = te;
      } else {
        // Entry behind: the origin is inside or the capsule is behind. The exit is the entry of
        // the reversed ray started beyond the capsule.
        if (SegmentDistance(o, ob.a, ob.b) >= ob.r) return false;
        const double far = (o - ob.bc).norm() + ob.br + 1.0;
        double tr;
        if (!CapsuleEntry(o + far * d, -d, ob.a, ob.b, ob.r, &tr, &n)) return false;
        t = far - tr;
      }
      if (t <= tmin || t >= tmax) return false;
      if (!hit) return true;
      n_world = n;
      break;
    }
    case PrimitiveType::kBox: {
      const Vec3d ol = ob.frame.PointToLocal(o);
      const Vec3d dl = ob.frame.DirToLocal(d);
      double t0, t1;
      Vec3d n0, n1;
      if (!SlabInterval(ol, dl, ob.half, &t0, &t1, hit ? &n0 : nullptr, hit ? &n1 : nullptr))
        return false;
      const bool entry = t0 > tmin;
      t = entry ? t0 : t1;
      if (t <= tmin || t >= tmax) return false;
      if (!hit) return true;
      n_world = ob.frame.DirToWorld(entry ? n0 : n1);
      break;
    }
    case PrimitiveType::kCylinder: {
      const Vec3d ol = ob.frame.PointToLocal(o);
      const Vec3d dl = ob.frame.DirToLocal(d);
      double c0, c1;
      if (!CylinderInterval(ol, dl, ob.half.x(), &c0, &c1)) return false;
      double z0 = -kInf, z1 = kInf;
      const double h = ob.half.z();
      if (std::abs(dl.z()) < 1e-300) {
        if (std::abs(ol.z()) > h) return false;
      } else {
        z0 = (-h - ol.z()) / dl.z();
        z1 = (h - ol.z()) / dl.z();
        if (z0 > z1) std::swap(z0, z1);
      }
      const double t0 = std::max(c0, z0), t1 = std::min(c1, z1);
      if (t0 > t1) return false;
      const bool entry = t0 > tmin;
      t = entry ? t0 : t1;
      if (t <= tmin || t >= tmax) return false;
      if (!hit) return true;
      const bool cap = entry ? (z0 >= c0) : (z1 <= c1);
      const Vec3d pl = ol + t * dl;
      Vec3d nl = cap ? Vec3d(0, 0, pl.z() >= 0 ? 1.0 : -1.0) : Vec3d(pl.x(), pl.y(), 0);
      n_world = ob.frame.DirToWorld(nl.normalized());
      break;
    }
    case PrimitiveType::kGantry: {
      // Solid = box minus the bore (infinite cylinder along local z). The first boundary
      // crossing of the solid after tmin: box faces outside the bore, bore wall inside the box.
      const Vec3d ol = ob.frame.PointToLocal(o);
      const Vec3d dl = ob.frame.DirToLocal(d);
      double b0, b1;
      Vec3d n0, n1;
      if (!SlabInterval(ol, dl, ob.half, &b0, &b1, &n0, &n1)) return false;
      double c0 = kInf, c1 = -kInf;  // empty bore interval
      if (ob.hole_r > 0 && !CylinderInterval(ol, dl, ob.hole_r, &c0, &c1)) {
        c0 = kInf;
        c1 = -kInf;
      }
      const auto in_bore = [&](double tt) { return tt > c0 && tt < c1; };
      const auto in_box = [&](double tt) { return tt >= b0 && tt <= b1; };
      double best = kInf;
      int which = -1;  // 0 box entry, 1 box exit, 2 bore entry (leaving solid), 3 bore exit
      const auto consider = [&](double tt, int w) {
        if (tt > tmin && tt < best) {
          best = tt;
          which = w;
        }
      };
      if (!in_bore(b0)) consider(b0, 0);
      if (!in_bore(b1)) consider(b1, 1);
      if (ob.hole_r > 0) {
        if (in_box(c0)) consider(c0, 2);
        if (in_box(c1)) consider(c1, 3);
      }
      if (which < 0 || best >= tmax) return false;
      t = best;
      if (!hit) return true;
      if (which <= 1) {
        n_world = ob.frame.DirToWorld(which == 0 ? n0 : n1);
      } else {
        const Vec3d pl = ol + t * dl;
        const Vec3d radial(pl.x(), pl.y(), 0);
        const double len = radial.norm();
        // Outward from the solid = towards the bore axis.
        n_world = ob.frame.DirToWorld(len > 0 ? Vec3d(-radial / len) : Vec3d::UnitX());
        material = ob.inner_material;
      }
      break;
    }
  }
  hit->t = t;
  hit->normal = n_world;
  hit->material = material;
  hit->frame = &ob.frame;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Procedural textures.

inline uint32_t Hash3(int32_t x, int32_t y, int32_t z) {
  uint32_t h = static_cast<uint32_t>(x) * 0x8da6b343u ^ static_cast<uint32_t>(y) * 0xd8163841u ^
               static_cast<uint32_t>(z) * 0xcb1ab31fu;
  h ^= h >> 15;
  h *= 0x2c1b3c6du;
  h ^= h >> 12;
  h *= 0x297a2d39u;
  h ^= h >> 15;
  return h;
}

inline double HashUnit(int32_t x, int32_t y, int32_t z) {
  return static_cast<double>(Hash3(x, y, z) >> 8) * (1.0 / 16777216.0);
}

// Trilinear value noise with smoothstep weights, in [0, 1).
double ValueNoise(const Vec3d& p) {
  const double fx = std::floor(p.x()), fy = std::floor(p.y()), fz = std::floor(p.z());
  const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy),
                iz = static_cast<int32_t>(fz);
  double ux = p.x() - fx, uy = p.y() - fy, uz = p.z() - fz;
  ux = ux * ux * (3 - 2 * ux);
  uy = uy * uy * (3 - 2 * uy);
  uz = uz * uz * (3 - 2 * uz);
  const auto lerp = [](double a, double b, double w) { return a + (b - a) * w; };
  const double c000 = HashUnit(ix, iy, iz), c100 = HashUnit(ix + 1, iy, iz);
  const double c010 = HashUnit(ix, iy + 1, iz), c110 = HashUnit(ix + 1, iy + 1, iz);
  const double c001 = HashUnit(ix, iy, iz + 1), c101 = HashUnit(ix + 1, iy, iz + 1);
  const double c011 = HashUnit(ix, iy + 1, iz + 1), c111 = HashUnit(ix + 1, iy + 1, iz + 1);
  return lerp(lerp(lerp(c000, c100, ux), lerp(c010, c110, ux), uy),
              lerp(lerp(c001, c101, ux), lerp(c011, c111, ux), uy), uz);
}

double Fbm2(const Vec3d& p) {
  return 0.65 * ValueNoise(p) + 0.35 * ValueNoise(2.03 * p + Vec3d(17.1, 3.7, 9.3));
}

// The two local coordinates of the face the normal points out of (dominant axis dropped).
inline void FaceCoords(const Vec3d& p_local, const Vec3d& n_local, double* u, double* v) {
  const Vec3d an = n_local.cwiseAbs();
  if (an.x() >= an.y() && an.x() >= an.z()) {
    *u = p_local.y();
    *v = p_local.z();
  } else if (an.y() >= an.z()) {
    *u = p_local.x();
    *v = p_local.z();
  } else {
    *u = p_local.x();
    *v = p_local.y();
  }
}

// ---------------------------------------------------------------------------------------------
// Camera rays and screen-space bounds.

// Rectangle in normalised image coordinates (x/z, y/z).
struct Rect {
  double x0 = kInf, x1 = -kInf, y0 = kInf, y1 = -kInf;
  bool all = false;   // covers every ray (crosses the camera plane)
  bool none = false;  // entirely behind the camera
  bool Overlaps(const Rect& o) const {
    if (none || o.none) return false;
    if (all || o.all) return true;
    return x0 <= o.x1 + kRectMargin && o.x0 <= x1 + kRectMargin && y0 <= o.y1 + kRectMargin &&
           o.y0 <= y1 + kRectMargin;
  }
  Rect Intersect(const Rect& o) const {
    if (all) return o;
    if (o.all) return *this;
    Rect r;
    if (none || o.none) {
      r.none = true;
      return r;
    }
    r.x0 = std::max(x0, o.x0);
    r.x1 = std::min(x1, o.x1);
    r.y0 = std::max(y0, o.y0);
    r.y1 = std::min(y1, o.y1);
    if (r.x0 > r.x1 || r.y0 > r.y1) r.none = true;
    return r;
  }
  Rect Union(const Rect& o) const {
    if (none) return o;
    if (o.none) return *this;
    Rect r;
    if (all || o.all) {
      r.all = true;
      return r;
    }
    r.x0 = std::min(x0, o.x0);
    r.x1 = std::max(x1, o.x1);
    r.y0 = std::min(y0, o.y0);
    r.y1 = std::max(y1, o.y1);
    return r;
  }
};

// Exact bounds of a camera-frame sphere's image: the planes x = k z (and y = k z) tangent to it.
Rect SphereRect(const Vec3d& c, double r) {
  Rect rect;
  if (c.z() + r <= 0) {
    rect.none = true;
    return rect;
  }
  if (c.z() <= r * (1 + 1e-9) + 1e-9) {
    rect.all = true;
    return rect;
  }
  const double a = c.z() * c.z() - r * r;
  const auto extent = [&](double cx, double* k0, double* k1) {
    const double s = r * std::sqrt(std::max(0.0, cx * cx + a));
    *k0 = (cx * c.z() - s) / a;
    *k1 = (cx * c.z() + s) / a;
  };
  extent(c.x(), &rect.x0, &rect.x1);
  extent(c.y(), &rect.y0, &rect.y1);
  return rect;
}

// Bounds of an oriented box from its corners (all in front of the camera), else "all".
Rect BoxRect(const Isometry3d& camera_from_world, const Frame& frame, const Vec3d& half) {
  Rect rect;
  const Eigen::Matrix3d world_from_local = frame.rot_t.transpose();
  for (int i = 0; i < 8; ++i) {
    const Vec3d corner((i & 1) ? half.x() : -half.x(), (i & 2) ? half.y() : -half.y(),
                       (i & 4) ? half.z() : -half.z());
    const Vec3d pc = camera_from_world * (frame.origin + world_from_local * corner);
    if (pc.z() <= 1e-6) {
      Rect all;
      all.all = true;
      return all;
    }
    const double x = pc.x() / pc.z(), y = pc.y() / pc.z();
    rect.x0 = std::min(rect.x0, x);
    rect.x1 = std::max(rect.x1, x);
    rect.y0 = std::min(rect.y0, y);
    rect.y1 = std::max(rect.y1, y);
  }
  return rect;
}

// Lower bound on the distance from p to any point of the object.
double ObjectDistanceLowerBound(const Prepared& prep, const Object& ob, const Vec3d& p) {
  if (ob.is_blob) {
    double best = kInf;
    for (const PartGeom& pg : prep.blobs[ob.blob].parts)
      best = std::min(best, (p - pg.bc).norm() - pg.br);
    return std::max(0.0, best);
  }
  if (ob.type == PrimitiveType::kCapsule)
    return std::max(0.0, SegmentDistance(p, ob.a, ob.b) - ob.r);
  double d = std::max(0.0, (p - ob.bc).norm() - ob.br);
  if (ob.has_obb) {
    const Vec3d q = ob.frame.PointToLocal(p);
    d = std::max(d, (q.cwiseAbs() - ob.half).cwiseMax(0.0).norm());
  }
  return d;
}

// Can the capsule (segment s0 -> s1, radius rho) touch the object?
bool CapsuleMayTouch(const Object& ob, const Vec3d& s0, const Vec3d& s1, double rho) {
  if (SegmentDistance(ob.bc, s0, s1) > ob.br + rho) return false;
  if (ob.has_obb && !ob.is_blob) {
    // Segment vs the box grown by rho (contains the box's rho-neighbourhood).
    const Vec3d a = ob.frame.PointToLocal(s0);
    const Vec3d dl = ob.frame.PointToLocal(s1) - a;
    const Vec3d h = ob.half + Vec3d::Constant(rho);
    double lo = 0, hi = 1;
    for (int i = 0; i < 3; ++i) {
      if (std::abs(dl[i]) < 1e-300) {
        if (std::abs(a[i]) > h[i]) return false;
        continue;
      }
      double ta = (-h[i] - a[i]) / dl[i], tb = (h[i] - a[i]) / dl[i];
      if (ta > tb) std::swap(ta, tb);
      lo = std::max(lo, ta);
      hi = std::min(hi, tb);
      if (lo > hi) return false;
    }
  }
  return true;
}

// Newton solve of Distort(x) = xd, from `seed`. False when it does not converge.
bool UndistortNewton(const Distortion& dist, const Vec2d& xd, Vec2d* x) {
  const double k1 = dist.k1, k2 = dist.k2, k3 = dist.k3, p1 = dist.p1, p2 = dist.p2;
  double u = x->x(), v = x->y();
  for (int it = 0; it < 12; ++it) {
    const double r2 = u * u + v * v;
    const double rad = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double drad = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d rad / d r2
    const double fx = u * rad + 2 * p1 * u * v + p2 * (r2 + 2 * u * u) - xd.x();
    const double fy = v * rad + p1 * (r2 + 2 * v * v) + 2 * p2 * u * v - xd.y();
    const double j00 = rad + 2 * u * u * drad + 2 * p1 * v + 6 * p2 * u;
    const double j01 = 2 * u * v * drad + 2 * p1 * u + 2 * p2 * v;
    const double j11 = rad + 2 * v * v * drad + 6 * p1 * v + 2 * p2 * u;
    const double det = j00 * j11 - j01 * j01;
    if (!(std::abs(det) > 1e-12)) return false;
    const double du = (fx * j11 - fy * j01) / det;
    const double dv = (fy * j00 - fx * j01) / det;
    u -= du;
    v -= dv;
    if (du * du + dv * dv < 1e-30) {
      *x = Vec2d(u, v);
      return std::isfinite(u) && std::isfinite(v);
    }
  }
  return false;
}

// ---------------------------------------------------------------------------------------------
// The frame renderer.

struct TileHit {
  Hit hit;
  Vec3d dir_world = Vec3d::UnitZ();
  Vec3d ray_cam = Vec3d::UnitZ();
  Vec3d point = Vec3d::Zero();
};

struct ThreadScratch {
  std::vector<int> objs;         // tile objects, nearest first
  std::vector<int> part_begin;   // per tile object: offset into parts (blobs), size objs + 1
  std::vector<int> parts;
  std::vector<std::vector<int>> shadow_objs;  // per light
  std::array<TileHit, kTilePx * kTilePx> hits;
  std::array<Vec3d, kTilePx * kTilePx> rays;
  MarchScratch march;
};

class FrameRenderer {
 public:
  FrameRenderer(const Scene& scene, const RenderOptions& opt)
      : scene_(scene), opt_(opt), prep_(PrepareScene(scene)) {
    const PinholeCamera& cam = opt.camera;
    width_ = cam.width_px;
    height_ = cam.height_px;
    tiles_x_ = (width_ + kTilePx - 1) / kTilePx;
    tiles_y_ = (height_ + kTilePx - 1) / kTilePx;
    world_from_camera_ = opt.world_from_camera;
    camera_from_world_ = opt.world_from_camera.inverse();
    r_wc_ = world_from_camera_.linear();
    origin_ = world_from_camera_.translation();
    max_t_ = opt.max_distance_m > 0 ? opt.max_distance_m : 100.0;
    distorted_ = !cam.distortion.IsZero();

    const int n = static_cast<int>(prep_.objects.size());
    near_.resize(n);
    rects_.resize(n);
    part_rects_.resize(prep_.blobs.size());
    for (int i = 0; i < n; ++i) {
      const Object& ob = prep_.objects[i];
      near_[i] = ObjectDistanceLowerBound(prep_, ob, origin_);
      Rect rect;
      if (ob.is_blob) {
        rect.none = true;
        std::vector<Rect>& pr = part_rects_[ob.blob];
        for (const PartGeom& pg : prep_.blobs[ob.blob].parts) {
          pr.push_back(SphereRect(camera_from_world_ * pg.bc, pg.br));
          rect = rect.Union(pr.back());
        }
      } else if (ob.type == PrimitiveType::kCapsule) {
        const double rr = ob.r;
        rect = SphereRect(camera_from_world_ * ob.a, rr)
                   .Union(SphereRect(camera_from_world_ * ob.b, rr));
      } else {
        rect = SphereRect(camera_from_world_ * ob.bc, ob.br);
        if (ob.has_obb) rect = rect.Intersect(BoxRect(camera_from_world_, ob.frame, ob.half));
      }
      rects_[i] = rect;
      if (!rect.none) order_.push_back(i);
    }
    std::sort(order_.begin(), order_.end(), [&](int a, int b) {
      return near_[a] != near_[b] ? near_[a] < near_[b] : a < b;
    });
    for (const Light& l : scene.lights) lights_.push_back(l);
  }

  RenderResult Run(int threads) {
    RenderResult res;
    res.camera = opt_.camera;
    res.radiance = cv::Mat(height_, width_, CV_32FC3, cv::Scalar::all(0));
    res.depth_m = cv::Mat(height_, width_, CV_32FC1, cv::Scalar(0));
    res.instance = cv::Mat(height_, width_, CV_16UC1, cv::Scalar(0));
    res.dropout = cv::Mat(height_, width_, CV_32FC1, cv::Scalar(0));
    res.normal = cv::Mat(height_, width_, CV_32FC3, cv::Scalar::all(0));
    res.view_cos = cv::Mat(height_, width_, CV_32FC1, cv::Scalar(0));
    threads = std::clamp(threads, 1, std::max(1, tiles_y_));
    const auto worker = [&](int k) {
      ThreadScratch s;
      s.shadow_objs.resize(lights_.size());
      for (int ty = k; ty < tiles_y_; ty += threads)
        for (int tx = 0; tx < tiles_x_; ++tx) RenderTile(tx, ty, &s, &res);
    };
    if (threads == 1) {
      worker(0);
    } else {
      std::vector<std::thread> pool;
      pool.reserve(threads);
      for (int k = 0; k < threads; ++k) pool.emplace_back(worker, k);
      for (std::thread& t : pool) t.join();
    }
    return res;
  }

 private:
  // Camera-frame unit ray through pixel (u, v); `seed` carries the previous undistorted point.
  Vec3d PixelRay(int u, int v, Vec2d* seed, bool have_seed) const {
    const PinholeCamera& cam = opt_.camera;
    const Vec2d xd((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy);
    Vec2d xn = xd;
    if (distorted_) {
      Vec2d x = have_seed ? *seed : xd;
      if (!UndistortNewton(cam.distortion, xd, &x)) x = cam.Undistort(xd);
      *seed = x;
      xn = x;
    }
    return Vec3d(xn.x(), xn.y(), 1.0).normalized();
  }

  void RenderTile(int tx, int ty, ThreadScratch* s, RenderResult* res) const {
    const int u0 = tx * kTilePx, v0 = ty * kTilePx;
    const int u1 = std::min(u0 + kTilePx, width_), v1 = std::min(v0 + kTilePx, height_);
    const int tw = u1 - u0;
    // 1. Rays and their bounds.
    Rect tile;
    for (int v = v0; v < v1; ++v) {
      Vec2d seed;
      for (int u = u0; u < u1; ++u) {
        const Vec3d r = PixelRay(u, v, &seed, u > u0);
        s->rays[(v - v0) * tw + (u - u0)] = r;
        const double x = r.x() / r.z(), y = r.y() / r.z();
        tile.x0 = std::min(tile.x0, x);
        tile.x1 = std::max(tile.x1, x);
        tile.y0 = std::min(tile.y0, y);
        tile.y1 = std::max(tile.y1, y);
      }
    }
    // 2. Objects (and blob parts) overlapping the tile, nearest first.
    s->objs.clear();
    s->part_begin.clear();
    s->parts.clear();
    for (int oi : order_) {
      if (!rects_[oi].Overlaps(tile)) continue;
      const Object& ob = prep_.objects[oi];
      const int begin = static_cast<int>(s->parts.size());
      if (ob.is_blob) {
        const std::vector<Rect>& pr = part_rects_[ob.blob];
        for (int p = 0; p < static_cast<int>(pr.size()); ++p)
          if (pr[p].Overlaps(tile)) s->parts.push_back(p);
        if (static_cast<int>(s->parts.size()) == begin) continue;
      }
      s->objs.push_back(oi);
      s->part_begin.push_back(begin);
    }
    s->part_begin.push_back(static_cast<int>(s->parts.size()));
    const int nobj = static_cast<int>(s->objs.size());

    // 3. Primary rays.
    Vec3d lo = Vec3d::Constant(kInf), hi = Vec3d::Constant(-kInf);
    bool any_hit = false;
    for (int v = v0; v < v1; ++v) {
      for (int u = u0; u < u1; ++u) {
        TileHit& th = s->hits[(v - v0) * tw + (u - u0)];
        th.ray_cam = s->rays[(v - v0) * tw + (u - u0)];
        th.dir_world = r_wc_ * th.ray_cam;
        th.hit = Hit();
        double tmax = max_t_;
        Hit h;
        for (int k = 0; k < nobj; ++k) {
          const int oi = s->objs[k];
          if (near_[oi] >= tmax) break;
          const Object& ob = prep_.objects[oi];
          if (!SphereMayHit(origin_, th.dir_world, ob.bc, ob.br, tmax)) continue;
          const int pb = s->part_begin[k];
          const int pn = s->part_begin[k + 1] - pb;
          if (IntersectObject(prep_, ob, origin_, th.dir_world, kTMin, tmax,
                              ob.is_blob ? s->parts.data() + pb : nullptr, pn, &s->march, &h)) {
            tmax = h.t;
            h.object = oi;
            th.hit = h;
          }
        }
        if (th.hit.object >= 0) {
          th.point = origin_ + th.hit.t * th.dir_world;
          lo = lo.cwiseMin(th.point);
          hi = hi.cwiseMax(th.point);
          any_hit = true;
        }
      }
    }
    if (!any_hit) return;

    // 4. Shadow candidates per light.
    const Vec3d m = 0.5 * (lo + hi);
    const double rho = 0.5 * (hi - lo).norm() + 2 * kShadowBias;
    for (size_t l = 0; l < lights_.size(); ++l) {
      std::vector<int>& cand = s->shadow_objs[l];
      cand.clear();
      if (!opt_.shadows || !lights_[l].casts_shadow) continue;
      for (int oi = 0; oi < static_cast<int>(prep_.objects.size()); ++oi)
        if (CapsuleMayTouch(prep_.objects[oi], m, lights_[l].position, rho)) cand.push_back(oi);
    }

    // 5. Shade and write.
    for (int v = v0; v < v1; ++v) {
      auto* rad = res->radiance.ptr<cv::Vec3f>(v);
      auto* dep = res->depth_m.ptr<float>(v);
      auto* ins = res->instance.ptr<uint16_t>(v);
      auto* drp = res->dropout.ptr<float>(v);
      auto* nrm = res->normal.ptr<cv::Vec3f>(v);
      auto* vcs = res->view_cos.ptr<float>(v);
      for (int u = u0; u < u1; ++u) {
        const TileHit& th = s->hits[(v - v0) * tw + (u - u0)];
        if (th.hit.object < 0) continue;
        const Object& ob = prep_.objects[th.hit.object];
        Vec3d n = th.hit.normal;
        if (n.dot(th.dir_world) > 0) n = -n;
        const Vec3f c = Shade(th, n, ob, s);
        rad[u] = cv::Vec3f(c.z(), c.y(), c.x());
        dep[u] = static_cast<float>(th.hit.t * th.ray_cam.z());
        ins[u] = static_cast<uint16_t>(std::clamp(ob.instance, 0, 65535));
        drp[u] = prep_.materials[th.hit.material].depth_dropout;
        const Vec3d nc = r_wc_.transpose() * n;
        nrm[u] = cv::Vec3f(static_cast<float>(nc.x()), static_cast<float>(nc.y()),
                           static_cast<float>(nc.z()));
        vcs[u] = static_cast<float>(std::min(1.0, std::abs(n.dot(th.dir_world))));
      }
    }
  }

  // Linear RGB radiance at a primary hit; n faces the camera.
  Vec3f Shade(const TileHit& th, const Vec3d& n, const Object& ob, ThreadScratch* s) const {
    const Material& mat = prep_.materials[th.hit.material];
    const Vec3d& p = th.point;
    const Frame& frame = th.hit.frame ? *th.hit.frame : ob.frame;
    const Vec3f albedo = MaterialAlbedo(mat, p, frame.PointToLocal(p), frame.DirToLocal(n));
    const Vec3d view = -th.dir_world;
    Vec3d irradiance = scene_.ambient.cast<double>();
    Vec3d spec = Vec3d::Zero();
    const double wrap = std::clamp(static_cast<double>(mat.subsurface), 0.0, 1.0);
    const Vec3d shadow_origin = p + kShadowBias * n;
    for (size_t l = 0; l < lights_.size(); ++l) {
      const Light& light = lights_[l];
      const Vec3d to_light = light.position - p;
      const double d2 = to_light.squaredNorm();
      if (d2 <= 1e-18) continue;
      const double dist = std::sqrt(d2);
      const Vec3d ldir = to_light / dist;
      const double ndl = n.dot(ldir);
      const double diffuse = std::max(0.0, (ndl + wrap) / (1.0 + wrap));
      if (diffuse <= 0) continue;
      if (!s->shadow_objs[l].empty() &&
          Occluded(shadow_origin, light.position, th.hit.object, ndl > 0, s->shadow_objs[l],
                   &s->march))
        continue;
      const Vec3d e = light.color.cast<double>() * (light.intensity / d2);
      irradiance += e * diffuse;
      if (ndl > 0 && mat.specular > 0) {
        const Vec3d hv = (ldir + view).normalized();
        const double nh = n.dot(hv);
        if (nh > 0) spec += e * (mat.specular * std::pow(nh, static_cast<double>(mat.shininess)));
      }
    }
    const Vec3d a = albedo.cast<double>();
    const Vec3d out = a.cwiseProduct(irradiance) + spec + mat.emissive * a;
    return out.cast<float>();
  }

  bool Occluded(const Vec3d& from, const Vec3d& light_pos, int self, bool self_lit,
                const std::vector<int>& cand, MarchScratch* march) const {
    const Vec3d delta = light_pos - from;
    const double dist = delta.norm();
    if (dist <= kShadowBias) return false;
    const Vec3d d = delta / dist;
    const double tmax = dist - kShadowBias;
    for (int oi : cand) {
      const Object& ob = prep_.objects[oi];
      // A convex object never shadows its own lit side; on the wrap-lit side (n.L <= 0, the
      // subsurface terminator) the object's own body is ignored, or wrap lighting would vanish.
      if (oi == self && (ob.convex || !self_lit)) continue;
      if (!SphereMayHit(from, d, ob.bc, ob.br, tmax)) continue;
      if (IntersectObject(prep_, ob, from, d, kTMin, tmax, nullptr, 0, march, nullptr)) return true;
    }
    return false;
  }

  const Scene& scene_;
  const RenderOptions& opt_;
  Prepared prep_;
  int width_ = 0, height_ = 0, tiles_x_ = 0, tiles_y_ = 0;
  Isometry3d world_from_camera_, camera_from_world_;
  Eigen::Matrix3d r_wc_;
  Vec3d origin_;
  double max_t_ = 100;
  bool distorted_ = false;
  std::vector<double> near_;
  std::vector<Rect> rects_;
  std::vector<std::vector<Rect>> part_rects_;
  std::vector<int> order_;
  std::vector<Light> lights_;
};

}  // namespace

Status RenderOptions::Validate() const {
  Status s = camera.Validate();
  if (!s.ok()) return s.WithContext("RenderOptions.camera");
  if (threads < 1 || threads > 256) {
    std::ostringstream os;
    os << "RenderOptions.threads must be in 1..256, got " << threads;
    return InvalidArgumentError(os.str());
  }
  if (!(max_distance_m > 0) || !std::isfinite(max_distance_m)) {
    std::ostringstream os;
    os << "RenderOptions.max_distance_m must be positive and finite, got " << max_distance_m;
    return InvalidArgumentError(os.str());
  }
  return OkStatus();
}

Status ValidateRenderInputs(const Scene& scene, const RenderOptions& options) {
  Status s = options.Validate();
  if (!s.ok()) return s;
  const int nm = static_cast<int>(scene.materials.size());
  const auto bad = [&](const char* what, size_t i, int m) {
    std::ostringstream os;
    os << what << " " << i << " uses material " << m << ", but the scene has " << nm
       << " materials";
    return InvalidArgumentError(os.str());
  };
  for (size_t i = 0; i < scene.primitives.size(); ++i) {
    const Primitive& p = scene.primitives[i];
    if (p.material < 0 || p.material >= nm) return bad("primitive", i, p.material);
    if (p.type == PrimitiveType::kGantry && (p.inner_material < 0 || p.inner_material >= nm))
      return bad("gantry primitive (inner_material)", i, p.inner_material);
  }
  for (size_t i = 0; i < scene.blobs.size(); ++i) {
    const SdfBlob& b = scene.blobs[i];
    if (b.material < 0 || b.material >= nm) return bad("blob", i, b.material);
    for (const BlobPart& part : b.parts)
      if (part.material >= nm) return bad("blob part of blob", i, part.material);
  }
  return OkStatus();
}

RenderResult Render(const Scene& scene, const RenderOptions& options) {
  if (!options.Validate().ok()) return RenderResult();
  FrameRenderer renderer(scene, options);
  return renderer.Run(options.threads);
}

std::optional<RayHit> CastRay(const Scene& scene, const Vec3d& origin_world, const Vec3d& dir_world,
                              int ignore_instance, double max_distance_m) {
  const double len = dir_world.norm();
  if (!(len > 0) || !std::isfinite(len)) return std::nullopt;
  const Vec3d d = dir_world / len;
  const Prepared prep = PrepareScene(scene);
  MarchScratch march;
  Hit best;
  double tmax = max_distance_m;
  for (int oi = 0; oi < static_cast<int>(prep.objects.size()); ++oi) {
    const Object& ob = prep.objects[oi];
    if (ob.instance == ignore_instance) continue;
    if (!SphereMayHit(origin_world, d, ob.bc, ob.br, tmax)) continue;
    Hit h;
    if (IntersectObject(prep, ob, origin_world, d, kTMin, tmax, nullptr, 0, &march, &h)) {
      tmax = h.t;
      h.object = oi;
      best = h;
    }
  }
  if (best.object < 0) return std::nullopt;
  RayHit out;
  out.t = best.t;
  out.point = origin_world + best.t * d;
  out.normal = best.normal.dot(d) > 0 ? Vec3d(-best.normal) : best.normal;
  out.material = best.material;
  out.instance = prep.objects[best.object].instance;
  return out;
}

double BlobDistance(const SdfBlob& blob, const Vec3d& p_world, int* material) {
  if (blob.parts.empty()) return kInf;
  const BlobGeom g = PrepareBlob(blob, nullptr);
  std::vector<int> ids(g.parts.size());
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  if (!material) return BlobField(g, ids.data(), static_cast<int>(ids.size()), p_world);
  Vec3d grad;
  int nearest = 0;
  const double d =
      BlobFieldGrad(g, ids.data(), static_cast<int>(ids.size()), p_world, &grad, &nearest);
  *material = g.parts[nearest].material;
  return d;
}

Vec3f MaterialAlbedo(const Material& m, const Vec3d& p_world, const Vec3d& p_local,
                     const Vec3d& n_local) {
  const double scale = m.texture_scale_m > 1e-6f ? m.texture_scale_m : 1e-6;
  const double amp = m.texture_amp;
  switch (m.texture) {
    case Texture::kNone:
      return m.albedo;
    case Texture::kNoise: {
      const double f = 1.0 + amp * (2.0 * Fbm2(p_world / scale) - 1.0);
      return (m.albedo.cast<double>() * std::max(0.0, f)).cast<float>();
    }
    case Texture::kFolds: {
      const Vec3d q = p_local / scale;
      const double wobble = 2.5 * ValueNoise(Vec3d(0.35 * q.x(), 0.5 * q.y(), 0.5 * q.z()));
      const double s = 0.5 + 0.5 * std::sin(2.0 * M_PI * q.x() + wobble);
      const double stripe = s * s;  // narrow dark folds, wide flat cloth
      const double f = 1.0 - amp * stripe;
      return (m.albedo.cast<double>() * std::max(0.0, f)).cast<float>();
    }
    case Texture::kTiles: {
      double u, v;
      FaceCoords(p_local, n_local, &u, &v);
      u /= scale;
      v /= scale;
      const double fu = u - std::floor(u), fv = v - std::floor(v);
      constexpr double kGrout = 0.06;
      const double g = 0.5 * kGrout;
      if (fu < g || fu > 1.0 - g || fv < g || fv > 1.0 - g) return m.albedo2;
      const double j = HashUnit(static_cast<int32_t>(std::floor(u)),
                                static_cast<int32_t>(std::floor(v)), 7) - 0.5;
      return (m.albedo.cast<double>() * std::max(0.0, 1.0 + amp * j)).cast<float>();
    }
    case Texture::kChecker: {
      double u, v;
      FaceCoords(p_local, n_local, &u, &v);
      const int64_t parity =
          static_cast<int64_t>(std::floor(u / scale)) + static_cast<int64_t>(std::floor(v / scale));
      return (parity & 1) ? m.albedo2 : m.albedo;
    }
  }
  return m.albedo;
}

}  // namespace gpos::sim
