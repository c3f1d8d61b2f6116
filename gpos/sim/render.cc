// gpos/sim/render.cc: tile-binned ray caster for the digital twin (see render.h for the contract).
//
// Pipeline per frame (everything in the CAMERA frame, so every primary ray starts at the origin):
//   1. Prepare: every Primitive and SdfBlob becomes an Object with its local frame, a bounding
//      sphere and, for box-like shapes, an oriented box. Blob parts get k-inflated bounding
//      spheres (k = smooth_m: a part cannot change the blended surface outside that sphere).
//   2. Ray origins shared by many rays — the camera centre and every light (shadow rays are cast
//      from the light towards the surface point) — get per-object constants (the origin in the
//      object's local frame, |o - c|^2 - r^2, ...), in double and in float.
//   3. Per object: a lower bound of its distance from the camera (front-to-back skipping) and its
//      bounds in normalised image coordinates (x/z, y/z): exact tangent planes of the bounding
//      sphere, intersected with the hull of the box corners (clipped at a near plane).
//   4. Per 16x16 tile: the rays (undistorted by Newton's method, or from a CameraRays cache),
//      their bounds, and the objects (and blob parts) whose bounds overlap them, nearest first.
//   5. Primary visibility object by object over the tile's 256 rays with branch-free float
//      kernels (SoA, auto-vectorised to SSE by -O3): the nearest root per ray. Blobs are sphere
//      traced in double for the rays that reach their bounding sphere first. Normals and
//      materials of the winners come from masked float kernels at the hit points.
//   6. Shading in float SoA loops: per light n.L, then shadows, then Lambert (with wrap) and a
//      Blinn-Phong highlight. Shadow rays (light -> surface) are grouped by the object they end
//      on; each group is tested against the objects near the cone from the light around its
//      points (a convex object never shadows its own lit side) with segment kernels. With
//      adaptive_shadows only every other pixel is traced unless its neighbours disagree.
//   7. Textures (scalar, hash-based value noise) and the buffers are written.
// Tile rows are dealt to threads round-robin; every value depends only on its tile, so any
// thread count gives the same bytes. CastRay uses the same intersection code in double.
#include "gpos/sim/render.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>
#include <thread>
#include <vector>

namespace gpos::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kTMin = 1e-9;        // smallest accepted ray parameter, metres
constexpr int kTilePx = 16;           // tile side, pixels
constexpr int kTilePixels = kTilePx * kTilePx;
constexpr double kBlobHitEps = 2e-5;  // sphere-tracing hit threshold, metres
constexpr int kBlobMaxSteps = 128;    // sphere-tracing step limit per ray
constexpr double kShadowBias = 2e-4;  // shadow-ray end point offset along the normal, metres
constexpr double kRectMargin = 1e-7;  // slack on normalised-coordinate rectangle tests
constexpr double kSpecularCutoff = 1e-4;  // highlights below this fraction are skipped
constexpr double kNearZ = 1e-4;       // near plane for screen bounds of boxes, metres

// ---------------------------------------------------------------------------------------------
// Small POD vector maths for the hot loops.

struct V3 {
  double x = 0, y = 0, z = 0;
};
inline V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
inline V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
inline V3 operator-(const V3& a) { return {-a.x, -a.y, -a.z}; }
inline V3 operator*(const V3& a, double s) { return {a.x * s, a.y * s, a.z * s}; }
inline V3 operator*(double s, const V3& a) { return {a.x * s, a.y * s, a.z * s}; }
inline double Dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
inline double Norm2(const V3& a) { return Dot(a, a); }
inline double Norm(const V3& a) { return std::sqrt(Dot(a, a)); }
inline V3 Mul(const V3& a, const V3& b) { return {a.x * b.x, a.y * b.y, a.z * b.z}; }
inline V3 Normalized(const V3& a) {
  const double n = Norm(a);
  return n > 0 ? a * (1.0 / n) : V3{0, 0, 1};
}
inline V3 Min(const V3& a, const V3& b) {
  return {std::min(a.x, b.x), std::min(a.y, b.y), std::min(a.z, b.z)};
}
inline V3 Max(const V3& a, const V3& b) {
  return {std::max(a.x, b.x), std::max(a.y, b.y), std::max(a.z, b.z)};
}
inline double Get(const V3& a, int i) { return i == 0 ? a.x : (i == 1 ? a.y : a.z); }
inline V3 ToV3(const Vec3d& v) { return {v.x(), v.y(), v.z()}; }
inline Vec3d ToEigen(const V3& v) { return Vec3d(v.x, v.y, v.z); }

// Row-major 3x3.
struct M3 {
  double m[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  V3 operator*(const V3& v) const {
    return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
            m[6] * v.x + m[7] * v.y + m[8] * v.z};
  }
  V3 TransposeTimes(const V3& v) const {
    return {m[0] * v.x + m[3] * v.y + m[6] * v.z, m[1] * v.x + m[4] * v.y + m[7] * v.z,
            m[2] * v.x + m[5] * v.y + m[8] * v.z};
  }
};
inline M3 ToM3(const Eigen::Matrix3d& r) {
  M3 o;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) o.m[3 * i + j] = r(i, j);
  return o;
}

// local = rot_t * (p - origin), in whatever frame the object lives in.
struct Frame {
  M3 rot_t;
  V3 origin;
  V3 PointToLocal(const V3& p) const { return rot_t * (p - origin); }
  V3 DirToLocal(const V3& v) const { return rot_t * v; }
  V3 DirToFrame(const V3& v) const { return rot_t.TransposeTimes(v); }
};

// A world-space local frame (world_from_local) re-expressed for objects stored in frame F,
// given F_from_world: local = R^T (p_world - t) = R^T (W^T (p_F - w)) with p_world = W^T(p_F - w).
Frame MakeFrame(const Isometry3d& f_from_world, const Isometry3d& world_from_local) {
  const Isometry3d f_from_local = f_from_world * world_from_local;
  Frame fr;
  fr.rot_t = ToM3(f_from_local.linear().transpose());
  fr.origin = ToV3(f_from_local.translation());
  return fr;
}

// World frame with origin a and local x along a -> b (identity rotation when a == b).
Isometry3d SegmentPose(const Vec3d& a, const Vec3d& b) {
  Isometry3d pose = Isometry3d::Identity();
  pose.translation() = a;
  Vec3d x = b - a;
  const double len = x.norm();
  if (len < 1e-12) return pose;
  x /= len;
  const Vec3d helper = std::abs(x.x()) < 0.9 ? Vec3d::UnitX() : Vec3d::UnitY();
  const Vec3d y = helper.cross(x).normalized();
  pose.linear().col(0) = x;
  pose.linear().col(1) = y;
  pose.linear().col(2) = x.cross(y);
  return pose;
}

// Ray vs sphere given oc = origin - centre and cc = |oc|^2 - r^2; unit d. Both roots.
inline bool SphereRootsK(const V3& oc, double cc, const V3& d, double* t0, double* t1) {
  const double b = Dot(oc, d);
  const double disc = b * b - cc;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  *t0 = -b - s;
  *t1 = -b + s;
  return true;
}

// Quick rejection: can the ray meet the sphere (oc, cc) at some t < tmax?
inline bool SphereMayHitK(const V3& oc, double cc, const V3& d, double tmax) {
  const double b = Dot(oc, d);       // -(t of the closest approach)
  if (cc > 0 && b > 0) return false;  // outside and moving away
  const double disc = b * b - cc;
  if (disc < 0) return false;
  const double e = -b - tmax;  // entry = -b - sqrt(disc) > tmax  <=>  e > sqrt(disc)
  return !(e > 0 && e * e > disc);
}

// Ray vs the box [-h, h] (local coordinates). Interval and entry/exit axes with outward signs.
inline bool SlabInterval(const V3& o, const V3& d, const V3& h, double* t0, double* t1, int* ax0,
                         double* s0, int* ax1, double* s1) {
  double lo = -kInf, hi = kInf;
  const double oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z}, hh[3] = {h.x, h.y, h.z};
  *ax0 = *ax1 = -1;
  for (int i = 0; i < 3; ++i) {
    if (std::abs(dd[i]) < 1e-300) {
      if (std::abs(oo[i]) > hh[i]) return false;
      continue;
    }
    const double inv = 1.0 / dd[i];
    double ta = (-hh[i] - oo[i]) * inv;
    double tb = (hh[i] - oo[i]) * inv;
    if (ta > tb) std::swap(ta, tb);
    if (ta > lo) {
      lo = ta;
      *ax0 = i;
      *s0 = dd[i] > 0 ? -1.0 : 1.0;
    }
    if (tb < hi) {
      hi = tb;
      *ax1 = i;
      *s1 = dd[i] > 0 ? 1.0 : -1.0;
    }
    if (lo > hi) return false;
  }
  *t0 = lo;
  *t1 = hi;
  return true;
}

inline V3 AxisNormal(int axis, double sign) {
  if (axis == 0) return V3{sign, 0, 0};
  if (axis == 1) return V3{0, sign, 0};
  if (axis == 2) return V3{0, 0, sign};
  return V3{0, 0, 1};
}

// Ray vs the infinite cylinder x^2 + y^2 <= r^2 around local z.
inline bool CylinderInterval(const V3& o, const V3& d, double r, double* t0, double* t1) {
  const double a = d.x * d.x + d.y * d.y;
  const double c = o.x * o.x + o.y * o.y - r * r;
  if (a < 1e-300) {
    if (c > 0) return false;
    *t0 = -kInf;
    *t1 = kInf;
    return true;
  }
  const double b = o.x * d.x + o.y * d.y;
  const double disc = b * b - a * c;
  if (disc < 0) return false;
  const double s = std::sqrt(disc);
  const double inv = 1.0 / a;
  *t0 = (-b - s) * inv;
  *t1 = (-b + s) * inv;
  return true;
}

inline double SegmentDistance(const V3& p, const V3& a, const V3& b) {
  const V3 ba = b - a;
  const double baba = Norm2(ba);
  const double h = baba > 0 ? std::clamp(Dot(p - a, ba) / baba, 0.0, 1.0) : 0.0;
  return Norm(p - a - ba * h);
}

// ---------------------------------------------------------------------------------------------
// Prepared scene (all geometry in one frame F: the camera frame for Render, world for CastRay).

struct PartGeom {
  bool ellipsoid = false;
  V3 a, ba;  // capsule
  double inv_baba = 0, r = 0;
  Frame frame;  // ellipsoid pose; texture frame
  V3 inv_radii{1, 1, 1}, inv_radii2{1, 1, 1};
  double min_radius = 0;
  V3 bc;  // bounding sphere, inflated by the blob's k
  double br = 0;
  int material = 0;

  double Distance(const V3& p) const {
    if (!ellipsoid) {
      const V3 pa = p - a;
      const double h = std::clamp(Dot(pa, ba) * inv_baba, 0.0, 1.0);
      return Norm(pa - ba * h) - r;
    }
    // Inigo Quilez's ellipsoid bound: k0 (k0 - 1) / k1.
    const V3 q = frame.PointToLocal(p);
    const double k0 = Norm(Mul(q, inv_radii));
    const double k1 = Norm(Mul(q, inv_radii2));
    if (k1 < 1e-300) return -min_radius;
    return k0 * (k0 - 1.0) / k1;
  }
  // Distance and its unit gradient.
  double DistanceGrad(const V3& p, V3* g) const {
    if (!ellipsoid) {
      const V3 pa = p - a;
      const double h = std::clamp(Dot(pa, ba) * inv_baba, 0.0, 1.0);
      const V3 v = pa - ba * h;
      const double len = Norm(v);
      *g = len > 1e-300 ? v * (1.0 / len) : V3{0, 1, 0};
      return len - r;
    }
    const V3 q = frame.PointToLocal(p);
    const double k0 = Norm(Mul(q, inv_radii));
    const V3 q2 = Mul(q, inv_radii2);
    const double k1 = Norm(q2);
    if (k1 < 1e-300) {
      *g = V3{0, 1, 0};
      return -min_radius;
    }
    *g = frame.DirToFrame(q2 * (1.0 / k1));
    return k0 * (k0 - 1.0) / k1;
  }
};

struct BlobGeom {
  std::vector<PartGeom> parts;
  double k = 0;         // smooth-min radius, metres
  int part_offset = 0;  // index of parts[0] among all blob parts of the scene
};

// Polynomial smooth minimum (iq): blends where |a - b| < k, lowers by at most k / 4.
// Its gradient is h * grad(a) + (1 - h) * grad(b).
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
inline double BlobField(const BlobGeom& g, const int* ids, int n, const V3& p) {
  double d = g.parts[ids[0]].Distance(p);
  double h;
  for (int i = 1; i < n; ++i) d = SmoothMin(d, g.parts[ids[i]].Distance(p), g.k, &h);
  return d;
}

// Field, unit gradient and the nearest part.
inline double BlobFieldGrad(const BlobGeom& g, const int* ids, int n, const V3& p, V3* grad,
                            int* nearest) {
  V3 gp;
  double d = g.parts[ids[0]].DistanceGrad(p, &gp);
  V3 gd = gp;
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
  const double len = Norm(gd);
  *grad = len > 1e-300 ? gd * (1.0 / len) : V3{0, 1, 0};
  return d;
}

struct Object {
  bool is_blob = false;
  PrimitiveType type = PrimitiveType::kBox;
  Frame frame;                 // local frame (also the texture frame)
  V3 half;                     // box/gantry half extents, ellipsoid radii, cylinder (r, r, h)
  V3 inv_radii{1, 1, 1};       // ellipsoid
  V3 a, b;                     // capsule ends; sphere centre in a
  double r = 0;                // capsule / sphere radius
  double hole_r = 0;           // gantry bore
  bool has_obb = false;        // frame + half bound the object
  int blob = -1;               // index into Prepared::blobs
  V3 bc;                       // bounding sphere
  double br = 0;
  bool convex = true;
  int material = 0, inner_material = 0, instance = 0;
};

// Constants of one object for rays from one fixed origin O.
struct OriginConst {
  V3 oc;            // O - bc (bounding sphere; the sphere itself for kSphere)
  double cc = 0;    // |oc|^2 - br^2
  V3 ol;            // O in local coordinates (ellipsoid: divided by the radii)
  double olc = 0;   // ellipsoid: |ol|^2 - 1
  V3 oa, ob;        // capsule: O - a, O - b
  double baoa = 0, cq = 0, cca = 0, ccb = 0;
  bool inside = false;  // O inside a capsule (the exit is then the first surface)
};

struct PartConst {
  V3 oc;
  double cc = 0;
};

struct Prepared {
  std::vector<Object> objects;
  std::vector<BlobGeom> blobs;
  std::vector<Material> materials;  // the scene's, then one default
  int total_parts = 0;

  int ResolveMaterial(int m) const {
    const int n = static_cast<int>(materials.size()) - 1;
    return (m >= 0 && m < n) ? m : n;
  }
};

BlobGeom PrepareBlob(const SdfBlob& blob, const Isometry3d& f_from_world, const Prepared* prep) {
  BlobGeom g;
  g.k = std::max(0.0, blob.smooth_m);
  g.parts.reserve(blob.parts.size());
  for (const BlobPart& bp : blob.parts) {
    PartGeom p;
    p.ellipsoid = bp.ellipsoid;
    const int mat = bp.material >= 0 ? bp.material : blob.material;
    p.material = prep ? prep->ResolveMaterial(mat) : mat;
    if (bp.ellipsoid) {
      p.frame = MakeFrame(f_from_world, bp.pose);
      const Vec3d radii = bp.radii.cwiseMax(1e-9);
      p.inv_radii = ToV3(radii.cwiseInverse());
      p.inv_radii2 = Mul(p.inv_radii, p.inv_radii);
      p.min_radius = radii.minCoeff();
      p.bc = ToV3(f_from_world * bp.pose.translation());
      p.br = radii.maxCoeff() + g.k;
    } else {
      p.a = ToV3(f_from_world * bp.a);
      p.ba = ToV3(f_from_world.linear() * (bp.b - bp.a));
      const double baba = Norm2(p.ba);
      p.inv_baba = baba > 1e-24 ? 1.0 / baba : 0.0;
      p.r = bp.radius;
      p.frame = MakeFrame(f_from_world, SegmentPose(bp.a, bp.b));
      p.bc = p.a + 0.5 * p.ba;
      p.br = 0.5 * std::sqrt(baba) + bp.radius + g.k;
    }
    g.parts.push_back(p);
  }
  return g;
}

Prepared PrepareScene(const Scene& scene, const Isometry3d& f_from_world) {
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
    o.frame = MakeFrame(f_from_world, p.pose);
    const V3 c = ToV3(f_from_world * p.pose.translation());
    o.bc = c;
    switch (p.type) {
      case PrimitiveType::kSphere:
        o.a = c;
        o.r = std::max(0.0, p.size.x());
        o.br = o.r;
        break;
      case PrimitiveType::kEllipsoid: {
        const Vec3d radii = p.size.cwiseMax(1e-9);
        o.half = ToV3(radii);
        o.inv_radii = ToV3(radii.cwiseInverse());
        o.has_obb = true;
        o.br = radii.maxCoeff();
        break;
      }
      case PrimitiveType::kCapsule:
        o.a = ToV3(f_from_world * p.a);
        o.b = ToV3(f_from_world * p.b);
        o.r = std::max(0.0, p.radius);
        o.frame = MakeFrame(f_from_world, SegmentPose(p.a, p.b));
        o.bc = 0.5 * (o.a + o.b);
        o.br = 0.5 * Norm(o.b - o.a) + o.r;
        break;
      case PrimitiveType::kBox:
        o.half = ToV3(p.size.cwiseAbs());
        o.has_obb = true;
        o.br = Norm(o.half);
        break;
      case PrimitiveType::kCylinder:
        o.half = V3{std::abs(p.size.x()), std::abs(p.size.x()), std::abs(p.size.z())};
        o.has_obb = true;
        o.br = std::hypot(o.half.x, o.half.z);
        break;
      case PrimitiveType::kGantry:
        o.half = ToV3(p.size.cwiseAbs());
        o.hole_r = std::max(0.0, p.hole_radius);
        o.has_obb = true;
        o.convex = o.hole_r <= 0;
        o.br = Norm(o.half);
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
    prep.blobs.push_back(PrepareBlob(blob, f_from_world, &prep));
    BlobGeom& g = prep.blobs.back();
    g.part_offset = prep.total_parts;
    prep.total_parts += static_cast<int>(g.parts.size());
    V3 lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
    for (const PartGeom& pg : g.parts) {
      lo = Min(lo, pg.bc - V3{pg.br, pg.br, pg.br});
      hi = Max(hi, pg.bc + V3{pg.br, pg.br, pg.br});
    }
    o.bc = 0.5 * (lo + hi);
    o.br = 0;
    for (const PartGeom& pg : g.parts) o.br = std::max(o.br, Norm(pg.bc - o.bc) + pg.br);
    prep.objects.push_back(o);
  }
  return prep;
}

OriginConst MakeOriginConst(const Object& ob, const V3& o) {
  OriginConst k;
  k.oc = o - ob.bc;
  k.cc = Norm2(k.oc) - ob.br * ob.br;
  if (ob.is_blob) return k;
  switch (ob.type) {
    case PrimitiveType::kSphere:
      break;
    case PrimitiveType::kEllipsoid:
      k.ol = Mul(ob.frame.PointToLocal(o), ob.inv_radii);
      k.olc = Norm2(k.ol) - 1.0;
      break;
    case PrimitiveType::kCapsule: {
      const V3 ba = ob.b - ob.a;
      k.oa = o - ob.a;
      k.ob = o - ob.b;
      const double baba = Norm2(ba);
      k.baoa = Dot(ba, k.oa);
      k.cq = baba * Norm2(k.oa) - k.baoa * k.baoa - ob.r * ob.r * baba;
      k.cca = Norm2(k.oa) - ob.r * ob.r;
      k.ccb = Norm2(k.ob) - ob.r * ob.r;
      k.inside = SegmentDistance(o, ob.a, ob.b) < ob.r;
      break;
    }
    case PrimitiveType::kBox:
    case PrimitiveType::kCylinder:
    case PrimitiveType::kGantry:
      k.ol = ob.frame.PointToLocal(o);
      break;
  }
  return k;
}

// ---------------------------------------------------------------------------------------------
// Intersection.

struct Hit {
  double t = kInf;
  int object = -1;
  V3 normal{0, 0, 1};  // outward
  int material = 0;
  const Frame* frame = nullptr;  // texture frame
};

// Entry of a unit ray into a capsule (Inigo Quilez's capsule intersection), outward normal.
bool CapsuleEntry(const Object& ob, const OriginConst& k, const V3& d, double* t, V3* n) {
  const V3 ba = ob.b - ob.a;
  const double baba = Norm2(ba);
  if (baba > 1e-24) {
    const double bard = Dot(ba, d);
    const double a = baba - bard * bard;
    if (a > 1e-12 * baba) {
      const double b = baba * Dot(d, k.oa) - k.baoa * bard;
      const double h = b * b - a * k.cq;
      if (h < 0) return false;  // misses the infinite cylinder, hence the caps too
      const double tt = (-b - std::sqrt(h)) / a;
      const double y = k.baoa + tt * bard;
      if (y > 0 && y < baba) {
        *t = tt;
        if (n) *n = (k.oa + tt * d - ba * (y / baba)) * (1.0 / ob.r);
        return true;
      }
    }
  }
  // A cap: the nearer entry of the two end spheres (each lies inside the capsule).
  double best = kInf, t0, t1;
  bool at_b = false;
  if (SphereRootsK(k.oa, k.cca, d, &t0, &t1)) best = t0;
  if (baba > 1e-24 && SphereRootsK(k.ob, k.ccb, d, &t0, &t1) && t0 < best) {
    best = t0;
    at_b = true;
  }
  if (best == kInf) return false;
  *t = best;
  if (n) *n = ((at_b ? k.ob : k.oa) + best * d) * (1.0 / ob.r);
  return true;
}

// Sphere-traces the blob over the listed parts (all when ids == nullptr). `pk` holds the part
// constants for the ray origin `o` (indexed by the blob's local part index).
bool MarchBlob(const BlobGeom& g, const PartConst* pk, const int* ids, int n, const V3& o,
               const V3& d, double tmin, double tmax, std::vector<int>* scratch, Hit* hit) {
  std::vector<int>& act = *scratch;
  act.clear();
  double t_enter = kInf, t_exit = -kInf;
  const int count = ids ? n : static_cast<int>(g.parts.size());
  for (int i = 0; i < count; ++i) {
    const int id = ids ? ids[i] : i;
    double s0, s1;
    if (!SphereRootsK(pk[id].oc, pk[id].cc, d, &s0, &s1)) continue;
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
    const V3 p = o + t * d;
    const double dist = BlobField(g, act.data(), na, p);
    if (dist < kBlobHitEps) {  // also when starting inside: a shadow ray from a crease is blocked
      if (hit) {
        V3 grad;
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

// First surface of one object along the unit ray o + t d with t in (tmin, tmax); `k` holds the
// object's constants for origin o. kAnyHit answers only "is there one" (hit unused), kFull sets
// t, normal, material and frame.
// `parts`/`nparts` restrict a blob's parts (nullptr = all); `pk` are the blob's part constants.
enum HitMode { kAnyHit, kFull };

template <HitMode kMode>
bool IntersectObject(const Prepared& prep, const Object& ob, const OriginConst& k,
                     const PartConst* pk, const V3& o, const V3& d, double tmin, double tmax,
                     const int* parts, int nparts, std::vector<int>* scratch, Hit* hit) {
  if (ob.is_blob)
    return MarchBlob(prep.blobs[ob.blob], pk, parts, nparts, o, d, tmin, tmax, scratch,
                     kMode == kAnyHit ? nullptr : hit);
  double t = kInf;
  V3 n{0, 0, 1};
  int material = ob.material;
  switch (ob.type) {
    case PrimitiveType::kSphere: {
      double t0, t1;
      if (!SphereRootsK(k.oc, k.cc, d, &t0, &t1)) return false;
      t = t0 > tmin ? t0 : t1;
      if (t <= tmin || t >= tmax) return false;
      if constexpr (kMode == kAnyHit) return true;
      n = ob.r > 0 ? (k.oc + t * d) * (1.0 / ob.r) : V3{0, 0, 1};
      break;
    }
    case PrimitiveType::kEllipsoid: {
      const V3 dl = Mul(ob.frame.DirToLocal(d), ob.inv_radii);
      const double a = Norm2(dl);
      const double b = Dot(k.ol, dl);
      const double disc = b * b - a * k.olc;
      if (disc < 0 || a <= 0) return false;
      const double s = std::sqrt(disc);
      const double t0 = (-b - s) / a, t1 = (-b + s) / a;
      t = t0 > tmin ? t0 : t1;
      if (t <= tmin || t >= tmax) return false;
      if constexpr (kMode == kAnyHit) return true;
      n = Normalized(ob.frame.DirToFrame(Mul(k.ol + t * dl, ob.inv_radii)));
      break;
    }
    case PrimitiveType::kCapsule: {
      if (!k.inside) {
        if (!CapsuleEntry(ob, k, d, &t, kMode == kFull ? &n : nullptr)) return false;
      } else {
        // Inside: the exit is the entry of the reversed ray started beyond the capsule.
        const double far = Norm(k.oc) + ob.br + 1.0;
        const OriginConst kr = MakeOriginConst(ob, o + far * d);
        double tr;
        if (!CapsuleEntry(ob, kr, -d, &tr, kMode == kFull ? &n : nullptr)) return false;
        t = far - tr;
      }
      if (t <= tmin || t >= tmax) return false;
      if constexpr (kMode == kAnyHit) return true;
      break;
    }
    case PrimitiveType::kBox: {
      const V3 dl = ob.frame.DirToLocal(d);
      double t0, t1, s0 = 1, s1 = 1;
      int a0, a1;
      if (!SlabInterval(k.ol, dl, ob.half, &t0, &t1, &a0, &s0, &a1, &s1)) return false;
      const bool entry = t0 > tmin;
      t = entry ? t0 : t1;
      if (t <= tmin || t >= tmax) return false;
      if constexpr (kMode == kAnyHit) return true;
      n = ob.frame.DirToFrame(entry ? AxisNormal(a0, s0) : AxisNormal(a1, s1));
      break;
    }
    case PrimitiveType::kCylinder: {
      const V3 dl = ob.frame.DirToLocal(d);
      double c0, c1;
      if (!CylinderInterval(k.ol, dl, ob.half.x, &c0, &c1)) return false;
      double z0 = -kInf, z1 = kInf;
      const double h = ob.half.z;
      if (std::abs(dl.z) < 1e-300) {
        if (std::abs(k.ol.z) > h) return false;
      } else {
        const double inv = 1.0 / dl.z;
        z0 = (-h - k.ol.z) * inv;
        z1 = (h - k.ol.z) * inv;
        if (z0 > z1) std::swap(z0, z1);
      }
      const double t0 = std::max(c0, z0), t1 = std::min(c1, z1);
      if (t0 > t1) return false;
      const bool entry = t0 > tmin;
      t = entry ? t0 : t1;
      if (t <= tmin || t >= tmax) return false;
      if constexpr (kMode == kAnyHit) return true;
      const bool cap = entry ? (z0 >= c0) : (z1 <= c1);
      const V3 pl = k.ol + t * dl;
      n = ob.frame.DirToFrame(cap ? V3{0, 0, pl.z >= 0 ? 1.0 : -1.0}
                                  : Normalized(V3{pl.x, pl.y, 0}));
      break;
    }
    case PrimitiveType::kGantry: {
      // Solid = box minus the bore (infinite cylinder along local z). The first boundary
      // crossing of the solid after tmin: box faces outside the bore, bore wall inside the box.
      const V3 dl = ob.frame.DirToLocal(d);
      double b0, b1, s0 = 1, s1 = 1;
      int a0, a1;
      if (!SlabInterval(k.ol, dl, ob.half, &b0, &b1, &a0, &s0, &a1, &s1)) return false;
      double c0 = kInf, c1 = -kInf;  // empty bore interval
      if (ob.hole_r > 0 && !CylinderInterval(k.ol, dl, ob.hole_r, &c0, &c1)) {
        c0 = kInf;
        c1 = -kInf;
      }
      double best = kInf;
      int which = -1;  // 0 box entry, 1 box exit, 2 entering the bore, 3 leaving the bore
      const auto consider = [&](double tt, int w) {
        if (tt > tmin && tt < best) {
          best = tt;
          which = w;
        }
      };
      if (!(b0 > c0 && b0 < c1)) consider(b0, 0);
      if (!(b1 > c0 && b1 < c1)) consider(b1, 1);
      if (ob.hole_r > 0) {
        if (c0 >= b0 && c0 <= b1) consider(c0, 2);
        if (c1 >= b0 && c1 <= b1) consider(c1, 3);
      }
      if (which < 0 || best >= tmax) return false;
      t = best;
      if constexpr (kMode == kAnyHit) return true;
      if (which <= 1) {
        n = ob.frame.DirToFrame(which == 0 ? AxisNormal(a0, s0) : AxisNormal(a1, s1));
      } else {
        const V3 pl = k.ol + t * dl;
        const V3 radial{pl.x, pl.y, 0};
        const double len = Norm(radial);
        // Outward from the solid = towards the bore axis.
        n = ob.frame.DirToFrame(len > 0 ? radial * (-1.0 / len) : V3{1, 0, 0});
        material = ob.inner_material;
      }
      break;
    }
  }
  hit->t = t;
  hit->normal = n;
  hit->material = material;
  hit->frame = &ob.frame;
  return true;
}

// ---------------------------------------------------------------------------------------------
// Procedural textures.

inline uint32_t HashMix(uint32_t h) {
  h ^= h >> 15;
  h *= 0x2c1b3c6du;
  h ^= h >> 12;
  h *= 0x297a2d39u;
  h ^= h >> 15;
  return h;
}

constexpr uint32_t kHashX = 0x8da6b343u, kHashY = 0xd8163841u, kHashZ = 0xcb1ab31fu;

inline uint32_t Hash3(int32_t x, int32_t y, int32_t z) {
  return HashMix(static_cast<uint32_t>(x) * kHashX ^ static_cast<uint32_t>(y) * kHashY ^
                 static_cast<uint32_t>(z) * kHashZ);
}

inline double HashUnit(int32_t x, int32_t y, int32_t z) {
  return static_cast<double>(Hash3(x, y, z) >> 8) * (1.0 / 16777216.0);
}

inline double UnitOf(uint32_t h) { return static_cast<double>(HashMix(h) >> 8) * (1.0 / 16777216.0); }

// floor() without a libm call (the build targets baseline x86-64, which has no roundsd).
inline double FastFloor(double x) {
  if (!(std::abs(x) < 1e15)) return std::floor(x);
  const double t = static_cast<double>(static_cast<int64_t>(x));
  return t > x ? t - 1.0 : t;
}

// sin(2 pi x) to ~0.2 % (Bhaskara's rational approximation on each half turn).
inline double SinTurns(double x) {
  double f = x - FastFloor(x);  // [0, 1)
  const double sign = f < 0.5 ? 1.0 : -1.0;
  const double t = f < 0.5 ? 2 * f : 2 * f - 1;  // half turn in [0, 1)
  const double q = t * (1 - t);
  return sign * 16 * q / (5 - 4 * q);
}

// Trilinear value noise with smoothstep weights, in [0, 1).
double ValueNoise(double px, double py, double pz) {
  const double fx = FastFloor(px), fy = FastFloor(py), fz = FastFloor(pz);
  const int32_t ix = static_cast<int32_t>(fx), iy = static_cast<int32_t>(fy),
                iz = static_cast<int32_t>(fz);
  double ux = px - fx, uy = py - fy, uz = pz - fz;
  ux = ux * ux * (3 - 2 * ux);
  uy = uy * uy * (3 - 2 * uy);
  uz = uz * uz * (3 - 2 * uz);
  const auto lerp = [](double a, double b, double w) { return a + (b - a) * w; };
  // Hash3 of the 8 corners, sharing the per-axis products ((i + 1) * k = i * k + k mod 2^32).
  const uint32_t x0 = static_cast<uint32_t>(ix) * kHashX, x1 = x0 + kHashX;
  const uint32_t y0 = static_cast<uint32_t>(iy) * kHashY, y1 = y0 + kHashY;
  const uint32_t z0 = static_cast<uint32_t>(iz) * kHashZ, z1 = z0 + kHashZ;
  const double c000 = UnitOf(x0 ^ y0 ^ z0), c100 = UnitOf(x1 ^ y0 ^ z0);
  const double c010 = UnitOf(x0 ^ y1 ^ z0), c110 = UnitOf(x1 ^ y1 ^ z0);
  const double c001 = UnitOf(x0 ^ y0 ^ z1), c101 = UnitOf(x1 ^ y0 ^ z1);
  const double c011 = UnitOf(x0 ^ y1 ^ z1), c111 = UnitOf(x1 ^ y1 ^ z1);
  return lerp(lerp(lerp(c000, c100, ux), lerp(c010, c110, ux), uy),
              lerp(lerp(c001, c101, ux), lerp(c011, c111, ux), uy), uz);
}

double Fbm2(double x, double y, double z) {
  return 0.65 * ValueNoise(x, y, z) +
         0.35 * ValueNoise(2.03 * x + 17.1, 2.03 * y + 3.7, 2.03 * z + 9.3);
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
// Screen-space bounds.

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

// Exact bounds of a camera-frame sphere's image: the planes x = k z (and y = k z) tangent to it,
// (cx - k cz)^2 = r^2 (1 + k^2).
Rect SphereRect(const V3& c, double r) {
  Rect rect;
  if (c.z + r <= 0) {
    rect.none = true;
    return rect;
  }
  if (c.z <= r * (1 + 1e-9) + 1e-9) {
    rect.all = true;
    return rect;
  }
  const double a = c.z * c.z - r * r;
  const auto extent = [&](double cx, double* k0, double* k1) {
    const double s = r * std::sqrt(std::max(0.0, cx * cx + a));
    *k0 = (cx * c.z - s) / a;
    *k1 = (cx * c.z + s) / a;
  };
  extent(c.x, &rect.x0, &rect.x1);
  extent(c.y, &rect.y0, &rect.y1);
  return rect;
}

// Bounds of a camera-frame oriented box: its part in front of the near plane z = kNearZ is the
// convex hull of the corners in front and the edges' crossings of the plane, so the projections
// of those points bound it. Surfaces nearer than kNearZ are not rendered.
Rect BoxRect(const Frame& frame, const V3& half) {
  V3 c[8];
  for (int i = 0; i < 8; ++i) {
    const V3 corner{(i & 1) ? half.x : -half.x, (i & 2) ? half.y : -half.y,
                    (i & 4) ? half.z : -half.z};
    c[i] = frame.origin + frame.DirToFrame(corner);
  }
  Rect rect;
  bool any = false;
  const auto add = [&](double x, double y, double z) {
    rect.x0 = std::min(rect.x0, x / z);
    rect.x1 = std::max(rect.x1, x / z);
    rect.y0 = std::min(rect.y0, y / z);
    rect.y1 = std::max(rect.y1, y / z);
    any = true;
  };
  for (int i = 0; i < 8; ++i)
    if (c[i].z >= kNearZ) add(c[i].x, c[i].y, c[i].z);
  for (int i = 0; i < 8; ++i)
    for (int bit = 1; bit < 8; bit <<= 1) {
      if (i & bit) continue;
      const V3& a = c[i];
      const V3& b = c[i | bit];
      if ((a.z - kNearZ) * (b.z - kNearZ) >= 0) continue;
      const double s = (kNearZ - a.z) / (b.z - a.z);
      add(a.x + s * (b.x - a.x), a.y + s * (b.y - a.y), kNearZ);
    }
  if (!any) rect.none = true;
  return rect;
}

// Lower bound on the distance from p to any point of the object.
double ObjectDistanceLowerBound(const Prepared& prep, const Object& ob, const V3& p) {
  if (ob.is_blob) {
    double best = kInf;
    for (const PartGeom& pg : prep.blobs[ob.blob].parts)
      best = std::min(best, Norm(p - pg.bc) - pg.br);
    return std::max(0.0, best);
  }
  if (ob.type == PrimitiveType::kCapsule)
    return std::max(0.0, SegmentDistance(p, ob.a, ob.b) - ob.r);
  double d = std::max(0.0, Norm(p - ob.bc) - ob.br);
  if (ob.has_obb) {
    const V3 q = ob.frame.PointToLocal(p);
    const V3 e{std::max(0.0, std::abs(q.x) - ob.half.x), std::max(0.0, std::abs(q.y) - ob.half.y),
               std::max(0.0, std::abs(q.z) - ob.half.z)};
    d = std::max(d, Norm(e));
  }
  return d;
}

// Squared distance between the segments p0 -> p1 and q0 -> q1 (Ericson, Real-Time Collision
// Detection 5.1.9).
double SegmentSegmentDistance2(const V3& p0, const V3& p1, const V3& q0, const V3& q1) {
  const V3 d1 = p1 - p0, d2 = q1 - q0, r = p0 - q0;
  const double a = Norm2(d1), e = Norm2(d2), f = Dot(d2, r);
  double s = 0, t = 0;
  if (a <= 1e-24 && e <= 1e-24) return Norm2(r);
  if (a <= 1e-24) {
    t = std::clamp(f / e, 0.0, 1.0);
  } else {
    const double c = Dot(d1, r);
    if (e <= 1e-24) {
      s = std::clamp(-c / a, 0.0, 1.0);
    } else {
      const double b = Dot(d1, d2);
      const double denom = a * e - b * b;
      s = denom > 1e-24 ? std::clamp((b * f - c * e) / denom, 0.0, 1.0) : 0.0;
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
  return Norm2(p0 + s * d1 - (q0 + t * d2));
}

// Can the capsule (segment s0 -> s1, radius rho) touch the object?
bool CapsuleMayTouch(const Object& ob, const V3& s0, const V3& s1, double rho) {
  if (SegmentDistance(ob.bc, s0, s1) > ob.br + rho) return false;
  if (!ob.is_blob && ob.type == PrimitiveType::kCapsule) {
    const double r = ob.r + rho;
    return SegmentSegmentDistance2(s0, s1, ob.a, ob.b) <= r * r;
  }
  if (ob.has_obb) {
    // Segment vs the box grown by rho (which contains the box's rho-neighbourhood).
    const V3 a = ob.frame.PointToLocal(s0);
    const V3 dl = ob.frame.PointToLocal(s1) - a;
    double lo = 0, hi = 1;
    for (int i = 0; i < 3; ++i) {
      const double ai = Get(a, i), di = Get(dl, i), hi_ext = Get(ob.half, i) + rho;
      if (std::abs(di) < 1e-300) {
        if (std::abs(ai) > hi_ext) return false;
        continue;
      }
      double ta = (-hi_ext - ai) / di, tb = (hi_ext - ai) / di;
      if (ta > tb) std::swap(ta, tb);
      lo = std::max(lo, ta);
      hi = std::min(hi, tb);
      if (lo > hi) return false;
    }
  }
  return true;
}

// The capsule apex -> m of radius rho, set up for many cheap bounding-sphere rejections.
struct ConeQuick {
  V3 apex, axis;
  double inv_len2 = 0, rho = 0;
  ConeQuick(const V3& apex_in, const V3& m, double rho_in)
      : apex(apex_in), axis(m - apex_in), rho(rho_in) {
    const double l2 = Norm2(axis);
    inv_len2 = l2 > 0 ? 1.0 / l2 : 0.0;
  }
  // True when the sphere (c, r) is certainly outside the capsule (hence the cone).
  bool Rejects(const V3& c, double r) const {
    const V3 w = c - apex;
    const double t = std::clamp(Dot(w, axis) * inv_len2, 0.0, 1.0);
    const double rr = r + rho;
    return Norm2(w - t * axis) > rr * rr;
  }
};

// Can the cone with apex `apex` around the sphere (m, rho) (the hull of every segment from the
// apex into the sphere) touch the object? The capsule apex -> m of radius rho contains it; when
// that touches, four capsules of growing radius along the axis contain it more tightly.
bool ConeMayTouch(const Object& ob, const V3& apex, const V3& m, double rho) {
  if (!CapsuleMayTouch(ob, m, apex, rho)) return false;
  if (ob.has_obb) {
    // A face plane of the box with the apex and the whole sphere outside it separates them.
    const V3 a = ob.frame.PointToLocal(apex), c = ob.frame.PointToLocal(m);
    for (int i = 0; i < 3; ++i) {
      const double ai = Get(a, i), ci = Get(c, i), h = Get(ob.half, i);
      if ((ai > h && ci - h > rho) || (ai < -h && -h - ci > rho)) return false;
    }
  }
  constexpr int kPieces = 4;
  const V3 axis = m - apex;
  for (int i = 0; i < kPieces; ++i) {
    const double s0 = static_cast<double>(i) / kPieces, s1 = static_cast<double>(i + 1) / kPieces;
    if (CapsuleMayTouch(ob, apex + s0 * axis, apex + s1 * axis, rho * s1)) return true;
  }
  return false;
}

// Newton solve of Distort(x) = xd from the seed in *x. Stops once a step is below 1e-7 (the
// iterate is then accurate to ~1e-14). False when it does not converge.
bool UndistortNewton(const Distortion& dist, double xd, double yd, double* x, double* y) {
  const double k1 = dist.k1, k2 = dist.k2, k3 = dist.k3, p1 = dist.p1, p2 = dist.p2;
  double u = *x, v = *y;
  for (int it = 0; it < 10; ++it) {
    const double r2 = u * u + v * v;
    const double rad = 1 + r2 * (k1 + r2 * (k2 + r2 * k3));
    const double drad = k1 + r2 * (2 * k2 + 3 * k3 * r2);  // d rad / d r2
    const double fx = u * rad + 2 * p1 * u * v + p2 * (r2 + 2 * u * u) - xd;
    const double fy = v * rad + p1 * (r2 + 2 * v * v) + 2 * p2 * u * v - yd;
    const double j00 = rad + 2 * u * u * drad + 2 * p1 * v + 6 * p2 * u;
    const double j01 = 2 * u * v * drad + 2 * p1 * u + 2 * p2 * v;
    const double j11 = rad + 2 * v * v * drad + 6 * p1 * v + 2 * p2 * u;
    const double det = j00 * j11 - j01 * j01;
    if (!(std::abs(det) > 1e-12)) return false;
    const double inv = 1.0 / det;
    const double du = (fx * j11 - fy * j01) * inv;
    const double dv = (fy * j00 - fx * j01) * inv;
    u -= du;
    v -= dv;
    if (du * du + dv * dv < 1e-14) {  // quadratic convergence: the new error is ~1e-14
      *x = u;
      *y = v;
      return std::isfinite(u) && std::isfinite(v);
    }
  }
  return false;
}

// Normalised undistorted coordinates of the pixels u0..u1-1 of row v, as rendering visits them
// (one tile row): Newton's method seeded by extrapolating the row's previous solutions
// (quadratically from the fourth pixel on) or, for the row's first pixel, by the solution above
// it in `col0` (the fixed-point solver for the tile's first row). Render and CameraRays both use
// this, so a cached ray is bit-identical to a computed one.
void UndistortTileRow(const PinholeCamera& cam, int v, int u0, int u1, bool first_row,
                      double col0[2], double* xs, double* ys) {
  const bool distorted = !cam.distortion.IsZero();
  const double yd = (v - cam.cy) / cam.fy;
  double p1x = 0, p1y = 0, p2x = 0, p2y = 0, p3x = 0, p3y = 0;  // previous three solutions
  for (int u = u0; u < u1; ++u) {
    const double xd = (u - cam.cx) / cam.fx;
    double x = xd, y = yd;
    if (distorted) {
      const int i = u - u0;
      bool ok = false;
      if (i == 0) {
        if (!first_row) {
          x = col0[0];
          y = col0[1];
          ok = UndistortNewton(cam.distortion, xd, yd, &x, &y);
        }
      } else {
        if (i >= 3) {
          x = 3 * (p1x - p2x) + p3x;
          y = 3 * (p1y - p2y) + p3y;
        } else if (i == 2) {
          x = 2 * p1x - p2x;
          y = 2 * p1y - p2y;
        } else {
          x = p1x;
          y = p1y;
        }
        ok = UndistortNewton(cam.distortion, xd, yd, &x, &y);
      }
      if (!ok) {
        const Vec2d xn = cam.Undistort(Vec2d(xd, yd));
        x = xn.x();
        y = xn.y();
      }
      if (i == 0) {
        col0[0] = x;
        col0[1] = y;
      }
      p3x = p2x;
      p3y = p2y;
      p2x = p1x;
      p2y = p1y;
      p1x = x;
      p1y = y;
    }
    xs[u - u0] = x;
    ys[u - u0] = y;
  }
}

// ---------------------------------------------------------------------------------------------
// Vectorisable float kernels: many rays from one origin against one object.
//
// Each writes, per ray, the first root t > tmin of the object along the unit ray (+inf when
// missed). The loops are branch-free (selects instead of branches, FastSqrt instead of
// std::sqrt, whose errno contract stops GCC from vectorising) so -O3 turns them into SSE code.
// They only decide visibility; the visible surface is then recomputed exactly in double.

constexpr float kFInf = std::numeric_limits<float>::infinity();

// sqrt for x >= 0 to ~2e-7 relative (bit-trick reciprocal square root + 3 Newton steps); NaN or
// garbage for x < 0, which callers mask.
inline float FastSqrt(float x) {
  uint32_t u;
  std::memcpy(&u, &x, sizeof(u));
  u = 0x5f3759dfu - (u >> 1);
  float y;
  std::memcpy(&y, &u, sizeof(y));
  const float hx = 0.5f * x;
  y = y * (1.5f - hx * y * y);
  y = y * (1.5f - hx * y * y);
  y = y * (1.5f - hx * y * y);
  return x * y;
}

// Float geometry of one object in the render frame.
struct FObj {
  float m[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};  // local_from_frame rotation (ellipsoid: rows / radii)
  float half[3] = {0, 0, 0};                 // box/gantry half extents; cylinder (r, r, h)
  float ba[3] = {0, 0, 0};                   // capsule b - a
  float baba = 0;                            // capsule |b - a|^2
  float r2 = 0;                              // capsule radius^2
  float c[3] = {0, 0, 0};                    // frame origin (sphere centre, capsule end a)
  float inv_r = 0;                           // sphere 1 / radius
  float hole_r = 0;                          // gantry bore radius
};

// Float constants of one object for rays from one origin.
struct FConst {
  float oc[3] = {0, 0, 0};  // origin - bounding-sphere centre (the sphere itself for kSphere)
  float cc = 0;             // |oc|^2 - r^2
  float ol[3] = {0, 0, 0};  // origin in local coordinates (ellipsoid: divided by the radii)
  float olc = 0;            // ellipsoid |ol|^2 - 1; cylinder ol.x^2 + ol.y^2 - r^2; gantry: bore's
  float oa[3] = {0, 0, 0}, ob[3] = {0, 0, 0};  // capsule: origin - a, origin - b
  float baoa = 0, cq = 0, cca = 0, ccb = 0;    // capsule
  bool scalar = false;      // use the scalar double path (blobs, origin inside a capsule)
};

// c ? a : b by bit masks: GCC if-converts it where a ternary would sink `a`'s computation into
// a branch and stop vectorisation.
inline float SelectF(bool c, float a, float b) {
  uint32_t ua, ub;
  std::memcpy(&ua, &a, sizeof(ua));
  std::memcpy(&ub, &b, sizeof(ub));
  const uint32_t m = 0u - static_cast<uint32_t>(c);
  const uint32_t r = (ua & m) | (ub & ~m);
  float f;
  std::memcpy(&f, &r, sizeof(f));
  return f;
}

inline float MinF(float a, float b) { return SelectF(a < b, a, b); }
inline float MaxF(float a, float b) { return SelectF(a > b, a, b); }

struct RaySoA {
  const float* dx;
  const float* dy;
  const float* dz;
};

void KernelSphere(int n, RaySoA r, const FConst& k, float tmin, float* t) {
  const float ox = k.oc[0], oy = k.oc[1], oz = k.oc[2], cc = k.cc;
  for (int i = 0; i < n; ++i) {
    const float b = ox * r.dx[i] + oy * r.dy[i] + oz * r.dz[i];
    const float disc = b * b - cc;
    const float s = FastSqrt(disc);
    const float t0 = -b - s, t1 = -b + s;
    const float tt = std::min(t0 > tmin ? t0 : kFInf, t1 > tmin ? t1 : kFInf);
    t[i] = disc >= 0 ? tt : kFInf;
  }
}

void KernelEllipsoid(int n, RaySoA r, const FObj& f, const FConst& k, float tmin, float* t) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float ox = k.ol[0], oy = k.ol[1], oz = k.ol[2], c = k.olc;
  for (int i = 0; i < n; ++i) {
    const float lx = m[0] * r.dx[i] + m[1] * r.dy[i] + m[2] * r.dz[i];
    const float ly = m[3] * r.dx[i] + m[4] * r.dy[i] + m[5] * r.dz[i];
    const float lz = m[6] * r.dx[i] + m[7] * r.dy[i] + m[8] * r.dz[i];
    const float a = lx * lx + ly * ly + lz * lz;
    const float b = ox * lx + oy * ly + oz * lz;
    const float disc = b * b - a * c;
    const float s = FastSqrt(disc);
    const float inv = 1.0f / a;
    const float t0 = (-b - s) * inv, t1 = (-b + s) * inv;
    const float tt = std::min(t0 > tmin ? t0 : kFInf, t1 > tmin ? t1 : kFInf);
    t[i] = disc >= 0 ? tt : kFInf;
  }
}

void KernelBox(int n, RaySoA r, const FObj& f, const FConst& k, float tmin, float* t) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float ox = k.ol[0], oy = k.ol[1], oz = k.ol[2];
  const float hx = f.half[0], hy = f.half[1], hz = f.half[2];
  for (int i = 0; i < n; ++i) {
    const float lx = m[0] * r.dx[i] + m[1] * r.dy[i] + m[2] * r.dz[i];
    const float ly = m[3] * r.dx[i] + m[4] * r.dy[i] + m[5] * r.dz[i];
    const float lz = m[6] * r.dx[i] + m[7] * r.dy[i] + m[8] * r.dz[i];
    const float ix = 1.0f / lx, iy = 1.0f / ly, iz = 1.0f / lz;
    const float ax = (-hx - ox) * ix, bx = (hx - ox) * ix;
    const float ay = (-hy - oy) * iy, by = (hy - oy) * iy;
    const float az = (-hz - oz) * iz, bz = (hz - oz) * iz;
    const float t0 = std::max(std::max(std::min(ax, bx), std::min(ay, by)), std::min(az, bz));
    const float t1 = std::min(std::min(std::max(ax, bx), std::max(ay, by)), std::max(az, bz));
    const float tt = std::min(t0 > tmin ? t0 : kFInf, t1 > tmin ? t1 : kFInf);
    t[i] = t0 <= t1 ? tt : kFInf;
  }
}

// The slab interval [t0, t1] of the box (t0 > t1 when missed).
void KernelBoxInterval(int n, RaySoA r, const FObj& f, const FConst& k, float* __restrict t0,
                       float* __restrict t1) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float ox = k.ol[0], oy = k.ol[1], oz = k.ol[2];
  const float hx = f.half[0], hy = f.half[1], hz = f.half[2];
  for (int i = 0; i < n; ++i) {
    const float lx = m[0] * r.dx[i] + m[1] * r.dy[i] + m[2] * r.dz[i];
    const float ly = m[3] * r.dx[i] + m[4] * r.dy[i] + m[5] * r.dz[i];
    const float lz = m[6] * r.dx[i] + m[7] * r.dy[i] + m[8] * r.dz[i];
    const float ix = 1.0f / lx, iy = 1.0f / ly, iz = 1.0f / lz;
    const float ax = (-hx - ox) * ix, bx = (hx - ox) * ix;
    const float ay = (-hy - oy) * iy, by = (hy - oy) * iy;
    const float az = (-hz - oz) * iz, bz = (hz - oz) * iz;
    t0[i] = std::max(std::max(std::min(ax, bx), std::min(ay, by)), std::min(az, bz));
    t1[i] = std::min(std::min(std::max(ax, bx), std::max(ay, by)), std::max(az, bz));
  }
}

void KernelCylinder(int n, RaySoA r, const FObj& f, const FConst& k, float tmin, float* t) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float ox = k.ol[0], oy = k.ol[1], oz = k.ol[2], c = k.olc, h = f.half[2];
  for (int i = 0; i < n; ++i) {
    const float lx = m[0] * r.dx[i] + m[1] * r.dy[i] + m[2] * r.dz[i];
    const float ly = m[3] * r.dx[i] + m[4] * r.dy[i] + m[5] * r.dz[i];
    const float lz = m[6] * r.dx[i] + m[7] * r.dy[i] + m[8] * r.dz[i];
    const float a = lx * lx + ly * ly + 1e-30f;  // along the axis: a huge interval
    const float b = ox * lx + oy * ly;
    const float disc = b * b - a * c;
    const float s = FastSqrt(disc);
    const float inv = 1.0f / a;
    const float c0 = (-b - s) * inv, c1 = (-b + s) * inv;
    const float iz = 1.0f / lz;
    const float za = (-h - oz) * iz, zb = (h - oz) * iz;
    const float t0 = std::max(c0, std::min(za, zb));
    const float t1 = std::min(c1, std::max(za, zb));
    const float tt = std::min(t0 > tmin ? t0 : kFInf, t1 > tmin ? t1 : kFInf);
    t[i] = ((disc >= 0) & (t0 <= t1)) ? tt : kFInf;
  }
}

void KernelCapsule(int n, RaySoA r, const FObj& f, const FConst& k, float tmin, float* t) {
  const float bax = f.ba[0], bay = f.ba[1], baz = f.ba[2], baba = f.baba;
  const float oax = k.oa[0], oay = k.oa[1], oaz = k.oa[2];
  const float obx = k.ob[0], oby = k.ob[1], obz = k.ob[2];
  const float baoa = k.baoa, cq = k.cq, cca = k.cca, ccb = k.ccb;
  const float tiny = 1e-6f * baba;
  for (int i = 0; i < n; ++i) {
    const float dx = r.dx[i], dy = r.dy[i], dz = r.dz[i];
    // Body (Inigo Quilez's capsule intersection).
    const float bard = bax * dx + bay * dy + baz * dz;
    const float rdoa = dx * oax + dy * oay + dz * oaz;
    const float a = baba - bard * bard;
    const float b = baba * rdoa - baoa * bard;
    const float h = b * b - a * cq;
    const float tb = (-b - FastSqrt(h)) / std::max(a, tiny);
    const float y = baoa + tb * bard;
    const bool body = (h >= 0) & (a > tiny) & (y > 0) & (y < baba);
    // Caps: the nearer entry of the end spheres.
    const float b1 = rdoa;
    const float d1 = b1 * b1 - cca;
    const float t1 = -b1 - FastSqrt(d1);
    const float b2 = dx * obx + dy * oby + dz * obz;
    const float d2 = b2 * b2 - ccb;
    const float t2 = -b2 - FastSqrt(d2);
    const float ta = d1 >= 0 ? t1 : kFInf;
    const float tc = d2 >= 0 ? t2 : kFInf;
    const float tcap = std::min(ta, tc);
    const float tt = body ? tb : tcap;
    t[i] = (tt > tmin) ? tt : kFInf;
  }
}

// Box minus the bore (infinite cylinder along local z of radius^2 = olc + ol.x^2 + ol.y^2): the
// first boundary crossing after tmin among box faces outside the bore and bore wall inside the
// box. Three simple loops (GCC does not if-convert the fused one); `c0`/`c1` are scratch.
void KernelGantry(int n, RaySoA r, const FObj& f, const FConst& k, float tmin, float* t,
                  float* __restrict c0, float* __restrict c1) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float ox = k.ol[0], oy = k.ol[1], c = k.olc;
  for (int i = 0; i < n; ++i) {  // the bore interval, empty (+inf, -inf) when missed
    const float lx = m[0] * r.dx[i] + m[1] * r.dy[i] + m[2] * r.dz[i];
    const float ly = m[3] * r.dx[i] + m[4] * r.dy[i] + m[5] * r.dz[i];
    const float a = lx * lx + ly * ly + 1e-30f;  // along the axis: a huge interval
    const float b = ox * lx + oy * ly;
    const float disc = b * b - a * c;
    const float s = FastSqrt(disc);
    const float inv = 1.0f / a;
    const float e = (-b - s) * inv, x = (-b + s) * inv;
    c0[i] = SelectF(disc >= 0, e, kFInf);
    c1[i] = SelectF(disc >= 0, x, -kFInf);
  }
  KernelBoxInterval(n, r, f, k, t, c1 + kTilePixels);  // b0 -> t, b1 -> scratch
  const float* b1s = c1 + kTilePixels;
  for (int i = 0; i < n; ++i) {
    const float b0 = t[i], b1 = b1s[i], e = c0[i], x = c1[i];
    const int box = b0 <= b1;
    const int out0 = (b0 <= e) | (b0 >= x);  // box entry outside the bore
    const int out1 = (b1 <= e) | (b1 >= x);
    const int in0 = (e >= b0) & (e <= b1);   // bore ends inside the box
    const int in1 = (x >= b0) & (x <= b1);
    const float e0 = (box & out0 & (b0 > tmin)) ? b0 : kFInf;
    const float e1 = (box & out1 & (b1 > tmin)) ? b1 : kFInf;
    const float e2 = (box & in0 & (e > tmin)) ? e : kFInf;
    const float e3 = (box & in1 & (x > tmin)) ? x : kFInf;
    t[i] = std::min(std::min(e0, e1), std::min(e2, e3));
  }
}

// Dispatch: the first roots of n rays against one (non-scalar) object.
// `scratch` holds 3 * kTilePixels floats.
void ObjectRoots(const Object& ob, const FObj& f, const FConst& k, int n, RaySoA r, float tmin,
                 float* t, float* scratch) {
  switch (ob.type) {
    case PrimitiveType::kSphere:
      KernelSphere(n, r, k, tmin, t);
      return;
    case PrimitiveType::kEllipsoid:
      KernelEllipsoid(n, r, f, k, tmin, t);
      return;
    case PrimitiveType::kCapsule:
      KernelCapsule(n, r, f, k, tmin, t);
      return;
    case PrimitiveType::kBox:
      KernelBox(n, r, f, k, tmin, t);
      return;
    case PrimitiveType::kCylinder:
      KernelCylinder(n, r, f, k, tmin, t);
      return;
    case PrimitiveType::kGantry:
      KernelGantry(n, r, f, k, tmin, t, scratch, scratch + kTilePixels);
      return;
  }
}

// Shadow-segment kernels: does the segment origin + s d, s in [0, dist], touch the object? They
// write 0 (blocked) or +inf per ray, so UpdateOccluded treats them like roots. Closest-approach
// tests need no square root, unlike the first-root kernels.
void SegmentSphere(int n, RaySoA r, const float* __restrict dist, const FConst& k, float* t) {
  const float ox = k.oc[0], oy = k.oc[1], oz = k.oc[2], cc = k.cc;
  for (int i = 0; i < n; ++i) {
    const float b = ox * r.dx[i] + oy * r.dy[i] + oz * r.dz[i];
    const float sc = std::min(std::max(-b, 0.0f), dist[i]);
    t[i] = (cc + sc * (2 * b + sc) <= 0) ? 0.0f : kFInf;
  }
}

void SegmentEllipsoid(int n, RaySoA r, const float* __restrict dist, const FObj& f,
                      const FConst& k, float* t) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float ox = k.ol[0], oy = k.ol[1], oz = k.ol[2], c = k.olc;
  for (int i = 0; i < n; ++i) {
    const float lx = m[0] * r.dx[i] + m[1] * r.dy[i] + m[2] * r.dz[i];
    const float ly = m[3] * r.dx[i] + m[4] * r.dy[i] + m[5] * r.dz[i];
    const float lz = m[6] * r.dx[i] + m[7] * r.dy[i] + m[8] * r.dz[i];
    const float a = lx * lx + ly * ly + lz * lz;
    const float b = ox * lx + oy * ly + oz * lz;
    const float sc = std::min(std::max(-b / a, 0.0f), dist[i]);
    t[i] = (c + sc * (2 * b + sc * a) <= 0) ? 0.0f : kFInf;
  }
}

// Closest points of the segment and the capsule's axis (Ericson, Real-Time Collision Detection
// 5.1.9, with the clamped parameter recomputed unconditionally).
void SegmentCapsule(int n, RaySoA r, const float* __restrict dist, const FObj& f,
                    const FConst& k, float* t) {
  const float bax = f.ba[0], bay = f.ba[1], baz = f.ba[2], e = f.baba, r2 = f.r2;
  const float oax = k.oa[0], oay = k.oa[1], oaz = k.oa[2], fb = k.baoa;
  const float inv_e = e > 0 ? 1.0f / e : 0.0f;
  const float tiny = 1e-7f * e + 1e-30f;
  for (int i = 0; i < n; ++i) {
    const float dx = r.dx[i], dy = r.dy[i], dz = r.dz[i];
    const float b = bax * dx + bay * dy + baz * dz;
    const float c = oax * dx + oay * dy + oaz * dz;
    const float denom = MaxF(e - b * b, tiny);
    const float s0 = MinF(MaxF((b * fb - c * e) / denom, 0.0f), dist[i]);
    const float u = MinF(MaxF((b * s0 + fb) * inv_e, 0.0f), 1.0f);
    const float sc = MinF(MaxF(b * u - c, 0.0f), dist[i]);
    const float wx = oax + sc * dx - u * bax;
    const float wy = oay + sc * dy - u * bay;
    const float wz = oaz + sc * dz - u * baz;
    t[i] = SelectF(wx * wx + wy * wy + wz * wz <= r2, 0.0f, kFInf);
  }
}

// Shadow test dispatch: t[i] < dist[i] where the segment is blocked.
void ObjectSegments(const Object& ob, const FObj& f, const FConst& k, int n, RaySoA r,
                    const float* dist, float tmin, float* t, float* scratch) {
  switch (ob.type) {
    case PrimitiveType::kSphere:
      SegmentSphere(n, r, dist, k, t);
      return;
    case PrimitiveType::kEllipsoid:
      SegmentEllipsoid(n, r, dist, f, k, t);
      return;
    case PrimitiveType::kCapsule:
      SegmentCapsule(n, r, dist, f, k, t);
      return;
    default:
      ObjectRoots(ob, f, k, n, r, tmin, t, scratch);
      return;
  }
}

// tmax = min(tmax, t) and best = oi where t won (NaN t never wins).
void UpdateNearest(int n, const float* __restrict t, float* __restrict tmax, int* __restrict best,
                   int oi) {
  for (int i = 0; i < n; ++i) {
    const float tt = t[i], tm = tmax[i];
    const int b0 = best[i];
    const int won = -static_cast<int>(tt < tm);
    tmax[i] = std::min(tm, tt);
    best[i] = (oi & won) | (b0 & ~won);
  }
}

// occ |= t < dist, except for the ray's own object when that cannot shadow it (always, or on
// the wrap-lit side: unlit = 1).
void UpdateOccluded(int n, const float* __restrict t, const float* __restrict dist,
                    const int* __restrict self, const int* __restrict unlit, int* __restrict occ,
                    int oi, int always) {
  for (int j = 0; j < n; ++j) {
    const int skip = static_cast<int>(self[j] == oi) & (always | unlit[j]);
    occ[j] |= static_cast<int>(t[j] < dist[j]) & (skip ^ 1);
  }
}

// log2(x) for x > 0 (atanh series on the mantissa; ~1e-6 absolute).
inline float FastLog2(float x) {
  uint32_t u;
  std::memcpy(&u, &x, sizeof(u));
  const float e = static_cast<float>(static_cast<int32_t>(u >> 23) - 127);
  u = (u & 0x007FFFFFu) | 0x3F800000u;
  float m;
  std::memcpy(&m, &u, sizeof(m));
  const float z = (m - 1.0f) / (m + 1.0f), z2 = z * z;
  const float ln =
      2.0f * z * (1.0f + z2 * (1.0f / 3 + z2 * (1.0f / 5 + z2 * (1.0f / 7 + z2 * (1.0f / 9)))));
  return e + ln * 1.44269504f;
}

// 2^y for y <= 0 (Taylor series on the fraction; ~2e-6 relative), flushed to 2^-125 below.
inline float FastExp2(float y) {
  y = MaxF(y, -125.0f);
  const int32_t ti = static_cast<int32_t>(y);
  const int32_t i = ti - (y < static_cast<float>(ti) ? 1 : 0);
  const float t = (y - static_cast<float>(i)) * 0.69314718f;
  const float p =
      1.0f +
      t * (1.0f + t * (0.5f + t * (1.0f / 6 + t * (1.0f / 24 + t * (1.0f / 120 + t / 720)))));
  uint32_t u;
  std::memcpy(&u, &p, sizeof(u));
  u += static_cast<uint32_t>(i) << 23;
  float r;
  std::memcpy(&r, &u, sizeof(r));
  return r;
}

// Per-tile shading inputs and accumulators, one float per pixel (structure of arrays).
struct ShadeSoA {
  alignas(16) float px[kTilePixels], py[kTilePixels], pz[kTilePixels];  // point, camera frame
  alignas(16) float nx[kTilePixels], ny[kTilePixels], nz[kTilePixels];  // normal facing the camera
  alignas(16) float vx[kTilePixels], vy[kTilePixels], vz[kTilePixels];  // towards the camera
  alignas(16) float wrap[kTilePixels], inv_wrap[kTilePixels];           // subsurface wrap
  alignas(16) float ks[kTilePixels], kn[kTilePixels], kcut[kTilePixels];  // specular
  alignas(16) float ir[kTilePixels], ig[kTilePixels], ib[kTilePixels];  // irradiance
  alignas(16) float sr[kTilePixels], sg[kTilePixels], sb[kTilePixels];  // specular radiance
  alignas(16) float ndl[kTilePixels], vis[kTilePixels];                 // current light
  int need[kTilePixels];  // current light: the surface faces it (within the wrap band)
};

// n.L of every pixel for the light at (lx, ly, lz), and whether it needs a shadow ray.
void LightFacing(int n, ShadeSoA* a, const int* __restrict valid, float lx, float ly, float lz) {
  for (int i = 0; i < n; ++i) {
    const float dx = lx - a->px[i], dy = ly - a->py[i], dz = lz - a->pz[i];
    const float d2 = dx * dx + dy * dy + dz * dz;
    const float ndl = (a->nx[i] * dx + a->ny[i] * dy + a->nz[i] * dz) / FastSqrt(d2 + 1e-30f);
    a->ndl[i] = ndl;
    a->need[i] = valid[i] & static_cast<int>(ndl + a->wrap[i] > 0) & static_cast<int>(d2 > 1e-18f);
    a->vis[i] = 1.0f;
  }
}

// Adds one light: Lambert with wrap, Blinn-Phong highlight, times vis (0 in shadow).
void AddLight(int n, ShadeSoA* a, float lx, float ly, float lz, float cr, float cg, float cb,
              float intensity) {
  for (int i = 0; i < n; ++i) {
    const float dx = lx - a->px[i], dy = ly - a->py[i], dz = lz - a->pz[i];
    const float d2 = dx * dx + dy * dy + dz * dz + 1e-30f;
    const float inv_d = 1.0f / FastSqrt(d2);
    const float ux = dx * inv_d, uy = dy * inv_d, uz = dz * inv_d;
    const float ndl = a->nx[i] * ux + a->ny[i] * uy + a->nz[i] * uz;
    const float e = intensity * inv_d * inv_d * a->vis[i];
    const float dif = MaxF((ndl + a->wrap[i]) * a->inv_wrap[i], 0.0f) * e;
    a->ir[i] += cr * dif;
    a->ig[i] += cg * dif;
    a->ib[i] += cb * dif;
    const float hx = ux + a->vx[i], hy = uy + a->vy[i], hz = uz + a->vz[i];
    const float nh = (a->nx[i] * hx + a->ny[i] * hy + a->nz[i] * hz) /
                     FastSqrt(hx * hx + hy * hy + hz * hz + 1e-30f);
    const float pw = FastExp2(a->kn[i] * FastLog2(MaxF(nh, 1e-30f)));
    const float sp = SelectF((ndl > 0) & (nh > a->kcut[i]), a->ks[i] * pw * e, 0.0f);
    a->sr[i] += cr * sp;
    a->sg[i] += cg * sp;
    a->sb[i] += cb * sp;
  }
}

// The face of a box whose outward normal the local point q is nearest to: the largest
// |q_i| / h_i; its normal is the sign times that row of m (local_from_frame).
struct FaceNormal {
  float nx, ny, nz, gap;  // normal (frame) and the distance h_i - |q_i| to that face
};
inline FaceNormal BoxFace(const float* m, float hx, float hy, float hz, float ihx, float ihy,
                          float ihz, float qx, float qy, float qz) {
  const float ax = std::abs(qx), ay = std::abs(qy), az = std::abs(qz);
  const float sx = ax * ihx, sy = ay * ihy, sz = az * ihz;
  const bool fx = (sx >= sy) & (sx >= sz);
  const bool fy = !fx & (sy >= sz);
  const float sgx = SelectF(qx >= 0, 1.0f, -1.0f), sgy = SelectF(qy >= 0, 1.0f, -1.0f),
              sgz = SelectF(qz >= 0, 1.0f, -1.0f);
  FaceNormal fn;
  fn.nx = SelectF(fx, sgx * m[0], SelectF(fy, sgy * m[3], sgz * m[6]));
  fn.ny = SelectF(fx, sgx * m[1], SelectF(fy, sgy * m[4], sgz * m[7]));
  fn.nz = SelectF(fx, sgx * m[2], SelectF(fy, sgy * m[5], sgz * m[8]));
  fn.gap = SelectF(fx, hx - ax, SelectF(fy, hy - ay, hz - az));
  return fn;
}

void BoxNormals(const FObj& f, int oi, int n, const int* __restrict best, ShadeSoA* a) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float cx = f.c[0], cy = f.c[1], cz = f.c[2];
  const float hx = f.half[0], hy = f.half[1], hz = f.half[2];  // locals: a-> stores may alias f
  const float ihx = 1.0f / std::max(hx, 1e-20f), ihy = 1.0f / std::max(hy, 1e-20f),
              ihz = 1.0f / std::max(hz, 1e-20f);
  for (int i = 0; i < n; ++i) {
    const float px = a->px[i] - cx, py = a->py[i] - cy, pz = a->pz[i] - cz;
    const float qx = m[0] * px + m[1] * py + m[2] * pz;
    const float qy = m[3] * px + m[4] * py + m[5] * pz;
    const float qz = m[6] * px + m[7] * py + m[8] * pz;
    const FaceNormal fn = BoxFace(m, hx, hy, hz, ihx, ihy, ihz, qx, qy, qz);
    const bool me = best[i] == oi;
    a->nx[i] = SelectF(me, fn.nx, a->nx[i]);
    a->ny[i] = SelectF(me, fn.ny, a->ny[i]);
    a->nz[i] = SelectF(me, fn.nz, a->nz[i]);
  }
}

// Box faces, or the bore wall (inner material) where the point is nearer to it than to a face.
void GantryNormals(const FObj& f, int oi, int n, const int* __restrict best, ShadeSoA* a,
                   int* __restrict mat, int inner) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float cx = f.c[0], cy = f.c[1], cz = f.c[2], hr = f.hole_r;
  const float hx = f.half[0], hy = f.half[1], hz = f.half[2];  // locals: a-> stores may alias f
  const float ihx = 1.0f / std::max(hx, 1e-20f), ihy = 1.0f / std::max(hy, 1e-20f),
              ihz = 1.0f / std::max(hz, 1e-20f);
  for (int i = 0; i < n; ++i) {
    const float px = a->px[i] - cx, py = a->py[i] - cy, pz = a->pz[i] - cz;
    const float qx = m[0] * px + m[1] * py + m[2] * pz;
    const float qy = m[3] * px + m[4] * py + m[5] * pz;
    const float qz = m[6] * px + m[7] * py + m[8] * pz;
    const FaceNormal fn = BoxFace(m, hx, hy, hz, ihx, ihy, ihz, qx, qy, qz);
    const float rho = FastSqrt(qx * qx + qy * qy);
    const bool wall = std::abs(rho - hr) < fn.gap;
    const float ir = -1.0f / MaxF(rho, 1e-20f);  // towards the axis
    const bool me = best[i] == oi;
    const bool mw = me & wall;
    a->nx[i] = SelectF(me, SelectF(wall, (qx * m[0] + qy * m[3]) * ir, fn.nx), a->nx[i]);
    a->ny[i] = SelectF(me, SelectF(wall, (qx * m[1] + qy * m[4]) * ir, fn.ny), a->ny[i]);
    a->nz[i] = SelectF(me, SelectF(wall, (qx * m[2] + qy * m[5]) * ir, fn.nz), a->nz[i]);
    const int mk = -static_cast<int>(mw);
    mat[i] = (inner & mk) | (mat[i] & ~mk);
  }
}

// Outward unit normals (camera frame) and materials at the pixels whose nearest object is `oi`,
// from the float hit points in a->p*: masked, so the loops vectorise.
void ObjectNormals(const Object& ob, const FObj& f, int oi, int n, const int* __restrict best,
                   ShadeSoA* a, int* __restrict mat) {
  float m[9];  // a local copy: stores through the output pointers might alias f
  std::copy(f.m, f.m + 9, m);
  const float cx = f.c[0], cy = f.c[1], cz = f.c[2];
  const int outer = ob.material, inner = ob.inner_material;
  const auto store = [&](int i, bool me, float nx, float ny, float nz, int mt) {
    a->nx[i] = SelectF(me, nx, a->nx[i]);
    a->ny[i] = SelectF(me, ny, a->ny[i]);
    a->nz[i] = SelectF(me, nz, a->nz[i]);
    const int mk = -static_cast<int>(me);
    mat[i] = (mt & mk) | (mat[i] & ~mk);
  };
  switch (ob.type) {
    case PrimitiveType::kSphere: {
      const float ir = f.inv_r;
      for (int i = 0; i < n; ++i) {
        const bool me = best[i] == oi;
        store(i, me, (a->px[i] - cx) * ir, (a->py[i] - cy) * ir, (a->pz[i] - cz) * ir, outer);
      }
      return;
    }
    case PrimitiveType::kEllipsoid: {
      for (int i = 0; i < n; ++i) {
        const float qx = a->px[i] - cx, qy = a->py[i] - cy, qz = a->pz[i] - cz;
        // q' = M' q (M' = rows / radii); the gradient is M'^T q'.
        const float ux = m[0] * qx + m[1] * qy + m[2] * qz;
        const float uy = m[3] * qx + m[4] * qy + m[5] * qz;
        const float uz = m[6] * qx + m[7] * qy + m[8] * qz;
        const float gx = m[0] * ux + m[3] * uy + m[6] * uz;
        const float gy = m[1] * ux + m[4] * uy + m[7] * uz;
        const float gz = m[2] * ux + m[5] * uy + m[8] * uz;
        const float inv = 1.0f / FastSqrt(gx * gx + gy * gy + gz * gz + 1e-30f);
        store(i, best[i] == oi, gx * inv, gy * inv, gz * inv, outer);
      }
      return;
    }
    case PrimitiveType::kCapsule: {
      const float ax = f.c[0], ay = f.c[1], az = f.c[2];  // end a
      const float bx = f.ba[0], by = f.ba[1], bz = f.ba[2];
      const float ie = f.baba > 0 ? 1.0f / f.baba : 0.0f;
      for (int i = 0; i < n; ++i) {
        const float qx = a->px[i] - ax, qy = a->py[i] - ay, qz = a->pz[i] - az;
        const float h = MinF(MaxF((qx * bx + qy * by + qz * bz) * ie, 0.0f), 1.0f);
        const float vx = qx - h * bx, vy = qy - h * by, vz = qz - h * bz;
        const float inv = 1.0f / FastSqrt(vx * vx + vy * vy + vz * vz + 1e-30f);
        store(i, best[i] == oi, vx * inv, vy * inv, vz * inv, outer);
      }
      return;
    }
    case PrimitiveType::kBox:
      BoxNormals(f, oi, n, best, a);
      return;
    case PrimitiveType::kGantry:
      if (f.hole_r > 0) {
        GantryNormals(f, oi, n, best, a, mat, inner);
      } else {
        BoxNormals(f, oi, n, best, a);
      }
      return;
    case PrimitiveType::kCylinder: {
      const float r = f.half[0], h = f.half[2];
      const float ir = 1.0f / std::max(r, 1e-20f), ih = 1.0f / std::max(h, 1e-20f);
      for (int i = 0; i < n; ++i) {
        const float px = a->px[i] - cx, py = a->py[i] - cy, pz = a->pz[i] - cz;
        const float qx = m[0] * px + m[1] * py + m[2] * pz;
        const float qy = m[3] * px + m[4] * py + m[5] * pz;
        const float qz = m[6] * px + m[7] * py + m[8] * pz;
        const float rho = FastSqrt(qx * qx + qy * qy);
        const bool cap = std::abs(qz) * ih > rho * ir;
        const float sg = SelectF(qz >= 0, 1.0f, -1.0f);
        const float irho = 1.0f / MaxF(rho, 1e-20f);
        const float nx = SelectF(cap, sg * m[6], (qx * m[0] + qy * m[3]) * irho);
        const float ny = SelectF(cap, sg * m[7], (qx * m[1] + qy * m[4]) * irho);
        const float nz = SelectF(cap, sg * m[8], (qx * m[2] + qy * m[5]) * irho);
        store(i, best[i] == oi, nx, ny, nz, outer);
      }
      return;
    }
  }
}

FObj MakeFObj(const Object& ob) {
  FObj f;
  for (int i = 0; i < 9; ++i) f.m[i] = static_cast<float>(ob.frame.rot_t.m[i]);
  if (ob.type == PrimitiveType::kEllipsoid) {
    const double inv[3] = {ob.inv_radii.x, ob.inv_radii.y, ob.inv_radii.z};
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        f.m[3 * i + j] = static_cast<float>(ob.frame.rot_t.m[3 * i + j] * inv[i]);
  }
  f.half[0] = static_cast<float>(ob.half.x);
  f.half[1] = static_cast<float>(ob.half.y);
  f.half[2] = static_cast<float>(ob.half.z);
  const V3 ba = ob.b - ob.a;
  f.ba[0] = static_cast<float>(ba.x);
  f.ba[1] = static_cast<float>(ba.y);
  f.ba[2] = static_cast<float>(ba.z);
  f.baba = static_cast<float>(Norm2(ba));
  f.r2 = static_cast<float>(ob.r * ob.r);
  const V3 c = ob.type == PrimitiveType::kSphere    ? ob.a
               : ob.type == PrimitiveType::kCapsule ? ob.a
                                                    : ob.frame.origin;
  f.c[0] = static_cast<float>(c.x);
  f.c[1] = static_cast<float>(c.y);
  f.c[2] = static_cast<float>(c.z);
  f.inv_r = ob.r > 0 ? static_cast<float>(1.0 / ob.r) : 0.0f;
  f.hole_r = static_cast<float>(ob.hole_r);
  return f;
}

FConst MakeFConst(const Object& ob, const OriginConst& k, const V3& o) {
  FConst f;
  f.scalar = ob.is_blob || (ob.type == PrimitiveType::kCapsule && k.inside);
  const auto set3 = [](float* dst, const V3& v) {
    dst[0] = static_cast<float>(v.x);
    dst[1] = static_cast<float>(v.y);
    dst[2] = static_cast<float>(v.z);
  };
  set3(f.oc, k.oc);
  f.cc = static_cast<float>(k.cc);
  set3(f.ol, k.ol);
  f.olc = static_cast<float>(k.olc);
  if (ob.type == PrimitiveType::kCylinder)
    f.olc = static_cast<float>(k.ol.x * k.ol.x + k.ol.y * k.ol.y - ob.half.x * ob.half.x);
  if (ob.type == PrimitiveType::kGantry)
    f.olc = ob.hole_r > 0
                ? static_cast<float>(k.ol.x * k.ol.x + k.ol.y * k.ol.y - ob.hole_r * ob.hole_r)
                : std::numeric_limits<float>::infinity();  // no bore: never inside it
  set3(f.oa, k.oa);
  set3(f.ob, k.ob);
  f.baoa = static_cast<float>(k.baoa);
  f.cq = static_cast<float>(k.cq);
  f.cca = static_cast<float>(k.cca);
  f.ccb = static_cast<float>(k.ccb);
  (void)o;
  return f;
}

// ---------------------------------------------------------------------------------------------
// The frame renderer (everything in the camera frame).

// Shadow rays of one tile and light that end on one object: the object's points' bounds, its
// shadow candidates (ocand_ids[begin, begin + count)) and its current batch range [b0, b0 + n).
struct ObjCand {
  int object;
  int begin, count;
  V3 lo, hi;
  int b0 = 0, n = 0;
};

// Shading constants of one material in float.
struct MaterialF {
  float wrap = 0, inv_wrap = 1;  // subsurface wrap and 1 / (1 + wrap)
  float ks = 0, kn = 0;          // specular strength and exponent
  float kcut = 2;                // n.h below which the highlight is negligible (2: none)
};

struct ThreadScratch {
  // Tile rays: double for the exact recompute, float SoA for the kernels.
  std::array<V3, kTilePixels> rays;
  alignas(16) float dx[kTilePixels], dy[kTilePixels], dz[kTilePixels];
  alignas(16) float tmax[kTilePixels], troot[kTilePixels];
  alignas(16) float kscratch[3 * kTilePixels];  // kernel scratch
  int best[kTilePixels];
  std::array<Hit, kTilePixels> hit;  // hits of scalar-path objects (blobs)
  // Tile lists.
  std::vector<int> objs;        // tile objects, nearest first
  std::vector<int> part_begin;  // per tile object: offset into parts (blobs), size objs + 1
  std::vector<int> parts;
  // Shadow batch of one light: rays from the light towards the tile's surface points.
  std::vector<int> shadow_objs;
  alignas(16) float sx[kTilePixels], sy[kTilePixels], sz[kTilePixels], sdist[kTilePixels];
  int sself[kTilePixels], sunlit2[kTilePixels], socc[kTilePixels], spix[kTilePixels];
  int sunlit[kTilePixels];  // per pixel: 1 on the wrap-lit side of the current light (n.L <= 0)
  int pocc[kTilePixels];    // per pixel: shadow state for the current light (see RenderTile)
  std::vector<int> todo;    // pixels to trace
  ShadeSoA shade;
  int valid[kTilePixels];   // per pixel: 1 where something was hit
  int mat[kTilePixels];     // per pixel: material of the visible surface
  const Frame* frm[kTilePixels];  // per pixel: its texture frame
  std::vector<ObjCand> ocand;                  // shadow-ray groups by the object they end on
  std::vector<int> ocand_ids;                  // their candidates
  std::vector<int> group_of;                   // per object: its group, or -1
  std::vector<int> march;
};

class FrameRenderer {
 public:
  FrameRenderer(const Scene& scene, const RenderOptions& opt)
      : scene_(scene),
        opt_(opt),
        world_from_camera_(opt.world_from_camera),
        prep_(PrepareScene(scene, opt.world_from_camera.inverse())) {
    const PinholeCamera& cam = opt.camera;
    width_ = cam.width_px;
    height_ = cam.height_px;
    tiles_x_ = (width_ + kTilePx - 1) / kTilePx;
    tiles_y_ = (height_ + kTilePx - 1) / kTilePx;
    max_t_ = opt.max_distance_m;
    if (opt.rays && opt.rays->Matches(cam)) rays_ = opt.rays.get();
    r_wc_ = ToM3(opt.world_from_camera.linear());
    t_wc_ = ToV3(opt.world_from_camera.translation());
    const Isometry3d camera_from_world = opt.world_from_camera.inverse();
    for (const Light& l : scene.lights) {
      lights_.push_back(l);
      light_pos_.push_back(ToV3(camera_from_world * l.position));
    }

    const int n = static_cast<int>(prep_.objects.size());
    num_objects_ = n;
    near_.resize(n);
    rects_.resize(n);
    part_rects_.resize(prep_.blobs.size());
    for (const Object& ob : prep_.objects) fobjs_.push_back(MakeFObj(ob));
    // Origin 0 = the camera, 1 + l = light l.
    const int origins = 1 + static_cast<int>(lights_.size());
    consts_.resize(static_cast<size_t>(origins) * n);
    fconsts_.resize(static_cast<size_t>(origins) * n);
    part_consts_.resize(static_cast<size_t>(origins) * prep_.total_parts);
    for (int org = 0; org < origins; ++org) {
      const V3 o = org == 0 ? V3{0, 0, 0} : light_pos_[org - 1];
      for (int i = 0; i < n; ++i) {
        const size_t idx = static_cast<size_t>(org) * n + i;
        consts_[idx] = MakeOriginConst(prep_.objects[i], o);
        fconsts_[idx] = MakeFConst(prep_.objects[i], consts_[idx], o);
      }
      for (const BlobGeom& g : prep_.blobs)
        for (size_t p = 0; p < g.parts.size(); ++p) {
          PartConst& pc = part_consts_[static_cast<size_t>(org) * prep_.total_parts +
                                       g.part_offset + p];
          pc.oc = o - g.parts[p].bc;
          pc.cc = Norm2(pc.oc) - g.parts[p].br * g.parts[p].br;
        }
    }
    for (int i = 0; i < n; ++i) {
      const Object& ob = prep_.objects[i];
      near_[i] = ObjectDistanceLowerBound(prep_, ob, V3{0, 0, 0});
      Rect rect;
      if (ob.is_blob) {
        rect.none = true;
        std::vector<Rect>& pr = part_rects_[ob.blob];
        for (const PartGeom& pg : prep_.blobs[ob.blob].parts) {
          pr.push_back(SphereRect(pg.bc, pg.br));
          rect = rect.Union(pr.back());
        }
      } else if (ob.type == PrimitiveType::kCapsule) {
        rect = SphereRect(ob.a, ob.r).Union(SphereRect(ob.b, ob.r));
      } else {
        rect = SphereRect(ob.bc, ob.br);
        if (ob.has_obb) rect = rect.Intersect(BoxRect(ob.frame, ob.half));
      }
      rects_[i] = rect;
      if (!rect.none) order_.push_back(i);
    }
    std::sort(order_.begin(), order_.end(), [&](int a, int b) {
      return near_[a] != near_[b] ? near_[a] < near_[b] : a < b;
    });
    for (size_t k = 0; k < prep_.materials.size(); ++k) {
      const Material& mt = prep_.materials[k];
      MaterialF mf;
      mf.wrap = static_cast<float>(std::clamp(static_cast<double>(mt.subsurface), 0.0, 1.0));
      mf.inv_wrap = 1.0f / (1.0f + mf.wrap);
      mf.ks = mt.specular;
      mf.kn = mt.shininess;
      mf.kcut = mt.specular > 0 && mt.shininess > 0
                    ? static_cast<float>(std::pow(kSpecularCutoff, 1.0 / mt.shininess))
                    : 2.0f;
      matf_.push_back(mf);
    }
    anchor_full_.resize(kTilePixels);
    for (int i = 0; i < kTilePixels; ++i) {
      const int x = i % kTilePx, y = i / kTilePx;
      anchor_full_[i] = ((x % 2 == 0) || x == kTilePx - 1) && ((y % 2 == 0) || y == kTilePx - 1);
    }
    neighbours_full_.resize(kTilePixels);
    for (int i = 0; i < kTilePixels; ++i)
      if (!anchor_full_[i])
        neighbours_full_[i].count =
            AnchorNeighbours(i, kTilePx, kTilePx, neighbours_full_[i].index);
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
      auto s = std::make_unique<ThreadScratch>();
      s->group_of.assign(num_objects_, -1);
      for (int ty = k; ty < tiles_y_; ty += threads)
        for (int tx = 0; tx < tiles_x_; ++tx) RenderTile(tx, ty, s.get(), &res);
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
  size_t Index(int origin, int object) const {
    return static_cast<size_t>(origin) * num_objects_ + object;
  }
  const PartConst* PartConsts(int origin, const Object& ob) const {
    if (!ob.is_blob) return nullptr;
    return &part_consts_[static_cast<size_t>(origin) * prep_.total_parts +
                         prep_.blobs[ob.blob].part_offset];
  }

  // Unit rays of one tile row and their bounds in normalised coordinates, from the ray cache when
  // there is one, else undistorted here (UndistortTileRow).
  void RowRays(int v, int u0, int u1, bool first_row, double col0[2], V3* out, Rect* bounds) const {
    double xs[kTilePx], ys[kTilePx];
    const int n = u1 - u0;
    if (rays_) {
      const double* xy = rays_->Row(v) + 2 * u0;
      for (int k = 0; k < n; ++k) {
        xs[k] = xy[2 * k];
        ys[k] = xy[2 * k + 1];
      }
    } else {
      UndistortTileRow(opt_.camera, v, u0, u1, first_row, col0, xs, ys);
    }
    for (int k = 0; k < n; ++k) {
      const double x = xs[k], y = ys[k];
      const double inv = 1.0 / std::sqrt(x * x + y * y + 1.0);
      out[k] = V3{x * inv, y * inv, inv};
      bounds->x0 = std::min(bounds->x0, x);
      bounds->x1 = std::max(bounds->x1, x);
      bounds->y0 = std::min(bounds->y0, y);
      bounds->y1 = std::max(bounds->y1, y);
    }
  }

  void RenderTile(int tx, int ty, ThreadScratch* s, RenderResult* res) const {
    const int u0 = tx * kTilePx, v0 = ty * kTilePx;
    const int u1 = std::min(u0 + kTilePx, width_), v1 = std::min(v0 + kTilePx, height_);
    const int tw = u1 - u0;
    const int npx = tw * (v1 - v0);
    // 1. Rays and their bounds.
    Rect tile;
    double col0[2] = {0, 0};
    for (int v = v0; v < v1; ++v)
      RowRays(v, u0, u1, v == v0, col0, &s->rays[(v - v0) * tw], &tile);
    for (int i = 0; i < npx; ++i) {
      s->dx[i] = static_cast<float>(s->rays[i].x);
      s->dy[i] = static_cast<float>(s->rays[i].y);
      s->dz[i] = static_cast<float>(s->rays[i].z);
      s->tmax[i] = static_cast<float>(max_t_);
      s->best[i] = -1;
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

    // 3. Primary visibility, object by object over all the tile's rays.
    const RaySoA rays{s->dx, s->dy, s->dz};
    const float tmin_f = static_cast<float>(kTMin);
    float tile_far = static_cast<float>(max_t_);  // an upper bound of max_i tmax[i]
    for (int k = 0; k < nobj; ++k) {
      const int oi = s->objs[k];
      if (near_[oi] >= tile_far) {
        tile_far = *std::max_element(s->tmax, s->tmax + npx);
        if (near_[oi] >= tile_far) continue;
      }
      const Object& ob = prep_.objects[oi];
      const FConst& fk = fconsts_[Index(0, oi)];
      if (fk.scalar) {
        // Blobs (and a capsule around the camera): the rays that reach the bounding sphere before
        // the current nearest surface, then the exact double path.
        const bool inside = fk.cc < 0;
        if (!inside) KernelSphere(npx, rays, fk, tmin_f, s->troot);
        const OriginConst& kc = consts_[Index(0, oi)];
        const int pb = s->part_begin[k];
        const int pn = s->part_begin[k + 1] - pb;
        Hit h;
        for (int i = 0; i < npx; ++i) {
          if (!inside && !(s->troot[i] < s->tmax[i])) continue;
          if (IntersectObject<kFull>(prep_, ob, kc, PartConsts(0, ob), V3{0, 0, 0}, s->rays[i],
                                     kTMin, s->tmax[i], ob.is_blob ? s->parts.data() + pb : nullptr,
                                     pn, &s->march, &h) &&
              static_cast<float>(h.t) < s->tmax[i]) {
            h.object = oi;
            s->hit[i] = h;
            s->tmax[i] = static_cast<float>(h.t);
            s->best[i] = oi;
          }
        }
        continue;
      }
      ObjectRoots(ob, fobjs_[oi], fk, npx, rays, tmin_f, s->troot, s->kscratch);
      UpdateNearest(npx, s->troot, s->tmax, s->best, oi);
    }

    // 4. Surface points (t * ray) and normals, in float; blob hits come from the march.
    ShadeSoA& a = s->shade;
    int any_hit = 0;
    for (int i = 0; i < npx; ++i) {
      const float t = s->tmax[i];
      a.px[i] = t * s->dx[i];
      a.py[i] = t * s->dy[i];
      a.pz[i] = t * s->dz[i];
      s->valid[i] = s->best[i] >= 0 ? 1 : 0;
      any_hit |= s->valid[i];
    }
    if (!any_hit) return;
    for (int i = 0; i < npx; ++i)
      s->mat[i] = s->best[i] >= 0 ? prep_.objects[s->best[i]].material : 0;
    for (int k = 0; k < nobj; ++k) {
      const int oi = s->objs[k];
      if (fconsts_[Index(0, oi)].scalar) continue;
      ObjectNormals(prep_.objects[oi], fobjs_[oi], oi, npx, s->best, &a, s->mat);
    }
    V3 lo{kInf, kInf, kInf}, hi{-kInf, -kInf, -kInf};
    for (int i = 0; i < npx; ++i) {
      const int b = s->best[i];
      if (b < 0) continue;
      const Object& ob = prep_.objects[b];
      if (fconsts_[Index(0, b)].scalar) {
        const Hit& h = s->hit[i];
        a.nx[i] = static_cast<float>(h.normal.x);
        a.ny[i] = static_cast<float>(h.normal.y);
        a.nz[i] = static_cast<float>(h.normal.z);
        s->mat[i] = h.material;
        s->frm[i] = h.frame ? h.frame : &ob.frame;
      } else {
        s->frm[i] = &ob.frame;
      }
      // Face the camera.
      if (a.nx[i] * s->dx[i] + a.ny[i] * s->dy[i] + a.nz[i] * s->dz[i] > 0) {
        a.nx[i] = -a.nx[i];
        a.ny[i] = -a.ny[i];
        a.nz[i] = -a.nz[i];
      }
      const V3 p{a.px[i], a.py[i], a.pz[i]};
      lo = Min(lo, p);
      hi = Max(hi, p);
    }

    // 5. Shading inputs.
    const Vec3f amb = scene_.ambient;
    for (int i = 0; i < npx; ++i) {
      a.ir[i] = amb.x();
      a.ig[i] = amb.y();
      a.ib[i] = amb.z();
      a.sr[i] = a.sg[i] = a.sb[i] = 0;
      a.vx[i] = -s->dx[i];
      a.vy[i] = -s->dy[i];
      a.vz[i] = -s->dz[i];
      if (!s->valid[i]) {
        a.px[i] = a.py[i] = a.pz[i] = 0;
        a.nx[i] = a.ny[i] = 0;
        a.nz[i] = -1;
        a.wrap[i] = 0;
        a.inv_wrap[i] = 1;
        a.ks[i] = a.kn[i] = 0;
        a.kcut[i] = 2;
        continue;
      }
      const MaterialF& mf = matf_[s->mat[i]];
      a.wrap[i] = mf.wrap;
      a.inv_wrap[i] = mf.inv_wrap;
      a.ks[i] = mf.ks;
      a.kn[i] = mf.kn;
      a.kcut[i] = mf.kcut;
    }

    // 6. Lights. Shadows (see ShadowTile): with adaptive_shadows only the anchor pixels (even tile
    // coordinates, and the tile's last row and column) are traced first; a pixel between anchors
    // that all end on its object, face the light as it does and agree takes their answer, the
    // others are traced too.
    const int nl = static_cast<int>(lights_.size());
    const V3 m = 0.5 * (lo + hi);
    const double rho = 0.5 * Norm(hi - lo) + 2 * kShadowBias;
    const int th = v1 - v0;
    for (int l = 0; l < nl; ++l) {
      const Light& light = lights_[l];
      const V3& lp = light_pos_[l];
      const float lx = static_cast<float>(lp.x), ly = static_cast<float>(lp.y),
                  lz = static_cast<float>(lp.z);
      LightFacing(npx, &a, s->valid, lx, ly, lz);
      if (opt_.shadows && light.casts_shadow) ShadowTile(l, m, rho, tw, th, npx, s);
      AddLight(npx, &a, lx, ly, lz, light.color.x(), light.color.y(), light.color.z(),
               light.intensity);
    }

    // 7. Write.
    for (int v = v0; v < v1; ++v) {
      auto* rad = res->radiance.ptr<cv::Vec3f>(v);
      auto* dep = res->depth_m.ptr<float>(v);
      auto* ins = res->instance.ptr<uint16_t>(v);
      auto* drp = res->dropout.ptr<float>(v);
      auto* nrm = res->normal.ptr<cv::Vec3f>(v);
      auto* vcs = res->view_cos.ptr<float>(v);
      for (int u = u0; u < u1; ++u) {
        const int i = (v - v0) * tw + (u - u0);
        if (!s->valid[i]) continue;
        const Object& ob = prep_.objects[s->best[i]];
        const Material& mat = prep_.materials[s->mat[i]];
        Vec3f albedo = mat.albedo;
        if (mat.texture != Texture::kNone) {
          const V3 p{a.px[i], a.py[i], a.pz[i]};
          if (mat.texture == Texture::kNoise) {  // world point only
            const V3 pw = r_wc_ * p + t_wc_;
            albedo = MaterialAlbedo(mat, ToEigen(pw), Vec3d::Zero(), Vec3d::UnitZ());
          } else {  // local point and normal only
            const Frame& frame = *s->frm[i];
            const V3 n{a.nx[i], a.ny[i], a.nz[i]};
            albedo = MaterialAlbedo(mat, Vec3d::Zero(), ToEigen(frame.PointToLocal(p)),
                                    ToEigen(frame.DirToLocal(n)));
          }
        }
        const float em = mat.emissive;
        rad[u] = cv::Vec3f(albedo.z() * (a.ib[i] + em) + a.sb[i],
                           albedo.y() * (a.ig[i] + em) + a.sg[i],
                           albedo.x() * (a.ir[i] + em) + a.sr[i]);
        dep[u] = a.pz[i];
        ins[u] = static_cast<uint16_t>(std::clamp(ob.instance, 0, 65535));
        drp[u] = mat.depth_dropout;
        nrm[u] = cv::Vec3f(a.nx[i], a.ny[i], a.nz[i]);
        vcs[u] = std::min(1.0f, std::abs(a.nx[i] * s->dx[i] + a.ny[i] * s->dy[i] +
                                         a.nz[i] * s->dz[i]));
      }
    }
  }

  // The anchors around a non-anchor pixel i of a tw x th tile: left/right, above/below or the
  // four diagonal ones.
  static int AnchorNeighbours(int i, int tw, int th, int nb[4]) {
    const int x = i % tw, y = i / tw;
    const bool ax = (x % 2 == 0) || x == tw - 1, ay = (y % 2 == 0) || y == th - 1;
    if (!ax && ay) {
      nb[0] = i - 1;
      nb[1] = i + 1;
      return 2;
    }
    if (ax && !ay) {
      nb[0] = i - tw;
      nb[1] = i + tw;
      return 2;
    }
    nb[0] = i - tw - 1;
    nb[1] = i - tw + 1;
    nb[2] = i + tw - 1;
    nb[3] = i + tw + 1;
    return 4;
  }

  // Shadows of light l over the tile: sets shade.vis[i] = 0 where blocked, for the pixels with
  // shade.need[i]. (m, rho) bounds the tile's surface points.
  void ShadowTile(int l, const V3& m, double rho, int tw, int th, int npx,
                  ThreadScratch* s) const {
    ShadeSoA& a = s->shade;
    std::vector<int>& cand = s->shadow_objs;
    cand.clear();
    const ConeQuick quick(light_pos_[l], m, rho);
    for (int oi = 0; oi < num_objects_; ++oi) {
      const Object& ob = prep_.objects[oi];
      if (!quick.Rejects(ob.bc, ob.br)) cand.push_back(oi);
    }
    if (cand.empty()) return;
    int nshadow = 0;
    for (int i = 0; i < npx; ++i) {
      s->pocc[i] = a.need[i] ? 2 : -1;  // 2: to be decided; -1: no shadow ray
      s->sunlit[i] = a.ndl[i] > 0 ? 0 : 1;
      nshadow += a.need[i];
    }
    if (nshadow == 0) return;
    // Per object that shadow rays end on: the candidates near the cone around its points.
    s->ocand.clear();
    s->ocand_ids.clear();
    for (int i = 0; i < npx; ++i) {
      if (!a.need[i]) continue;
      const int obj = s->best[i];
      int g = s->group_of[obj];
      if (g < 0) {
        g = s->group_of[obj] = static_cast<int>(s->ocand.size());
        s->ocand.push_back(ObjCand{obj, 0, 0, V3{kInf, kInf, kInf}, V3{-kInf, -kInf, -kInf}});
      }
      const V3 p{a.px[i], a.py[i], a.pz[i]};
      s->ocand[g].lo = Min(s->ocand[g].lo, p);
      s->ocand[g].hi = Max(s->ocand[g].hi, p);
    }
    for (ObjCand& oc : s->ocand) {
      const V3 gm = 0.5 * (oc.lo + oc.hi);
      const double grho = 0.5 * Norm(oc.hi - oc.lo) + 2 * kShadowBias;
      const ConeQuick gq(light_pos_[l], gm, grho);
      oc.begin = static_cast<int>(s->ocand_ids.size());
      for (int oi : cand) {
        const Object& ob = prep_.objects[oi];
        if (oi == oc.object && ob.convex) continue;  // a convex object never shadows itself
        if (gq.Rejects(ob.bc, ob.br) || !ConeMayTouch(ob, light_pos_[l], gm, grho)) continue;
        s->ocand_ids.push_back(oi);
      }
      oc.count = static_cast<int>(s->ocand_ids.size()) - oc.begin;
    }
    s->todo.clear();
    if (!opt_.adaptive_shadows) {
      for (int i = 0; i < npx; ++i)
        if (s->pocc[i] == 2) s->todo.push_back(i);
      TraceShadows(l, s);
    } else {
      const bool full = tw == kTilePx && th == kTilePx;
      const auto is_anchor = [&](int i) {
        if (full) return anchor_full_[i] != 0;
        const int x = i % tw, y = i / tw;
        return ((x % 2 == 0) || x == tw - 1) && ((y % 2 == 0) || y == th - 1);
      };
      for (int i = 0; i < npx; ++i)
        if (s->pocc[i] == 2 && is_anchor(i)) s->todo.push_back(i);
      TraceShadows(l, s);
      s->todo.clear();
      for (int i = 0; i < npx; ++i) {
        if (s->pocc[i] != 2) continue;
        int nbuf[4], nn;
        const int* nb;
        if (full) {
          nn = neighbours_full_[i].count;
          nb = neighbours_full_[i].index;
        } else {
          nn = AnchorNeighbours(i, tw, th, nbuf);
          nb = nbuf;
        }
        const int first = s->pocc[nb[0]];
        bool agree = first == 0 || first == 1;
        for (int k = 0; k < nn && agree; ++k) {
          const int q = nb[k];
          agree = s->pocc[q] == first && s->best[q] == s->best[i] && s->sunlit[q] == s->sunlit[i];
        }
        if (agree) {
          s->pocc[i] = first + 4;  // 4/5: copied (kept apart so that they do not vote)
        } else {
          s->todo.push_back(i);
        }
      }
      TraceShadows(l, s);
    }
    for (const ObjCand& oc : s->ocand) s->group_of[oc.object] = -1;
    for (int i = 0; i < npx; ++i)
      if (s->pocc[i] == 1 || s->pocc[i] == 5) a.vis[i] = 0.0f;
  }

  // Shadow rays from light l to the pixels in s->todo (which have a hit and face the light),
  // writing s->pocc[i] = 1 (blocked) or 0. The rays are grouped by the object they end on, and
  // each group is tested, object by object, against that object's candidates (s->ocand, from
  // ShadowTile: the objects near the cone around its points, which lie close together unlike a
  // tile's points that straddle a depth edge).
  void TraceShadows(int l, ThreadScratch* s) const {
    const int nt = static_cast<int>(s->todo.size());
    if (nt == 0) return;
    const ShadeSoA& a = s->shade;
    const V3& lp = light_pos_[l];
    const float lx = static_cast<float>(lp.x), ly = static_cast<float>(lp.y),
                lz = static_cast<float>(lp.z);
    const float bias = static_cast<float>(kShadowBias);
    const float tmin_f = static_cast<float>(kTMin);
    // Batch ranges per group (s->group_of maps an object to its ObjCand).
    for (ObjCand& oc : s->ocand) oc.n = 0;
    for (int i : s->todo) ++s->ocand[s->group_of[s->best[i]]].n;
    int offset = 0;
    for (ObjCand& oc : s->ocand) {
      oc.b0 = offset;
      offset += oc.n;
      oc.n = 0;
    }
    for (int i : s->todo) {
      ObjCand& oc = s->ocand[s->group_of[s->best[i]]];
      const int j = oc.b0 + oc.n++;
      const float dx = a.px[i] + bias * a.nx[i] - lx, dy = a.py[i] + bias * a.ny[i] - ly,
                  dz = a.pz[i] + bias * a.nz[i] - lz;
      const float dist = std::sqrt(dx * dx + dy * dy + dz * dz);
      const float inv = 1.0f / std::max(dist, 1e-30f);
      s->sx[j] = dx * inv;
      s->sy[j] = dy * inv;
      s->sz[j] = dz * inv;
      s->sdist[j] = dist;
      s->sself[j] = s->best[i];
      s->sunlit2[j] = s->sunlit[i];
      s->socc[j] = 0;
      s->spix[j] = i;
    }
    for (const ObjCand& oc : s->ocand) {
      const int nb = oc.n;
      if (nb == 0) continue;
      const int b0 = oc.b0;
      const RaySoA srays{s->sx + b0, s->sy + b0, s->sz + b0};
      for (int c = 0; c < oc.count; ++c) {
        const int oi = s->ocand_ids[oc.begin + c];
        const Object& ob = prep_.objects[oi];
        // On the wrap-lit side (n.L <= 0, the subsurface terminator) a ray's own object is
        // ignored, or wrap lighting would vanish; convex objects are never their own candidates.
        const int self_always = ob.convex ? 1 : 0;
        const FConst& fk = fconsts_[Index(1 + l, oi)];
        if (fk.scalar) {
          // Rays near the bounding sphere, then the exact (marched) test.
          SegmentSphere(nb, srays, s->sdist + b0, fk, s->troot);
          const OriginConst& kc = consts_[Index(1 + l, oi)];
          for (int j = b0; j < b0 + nb; ++j) {
            if (s->socc[j] || s->troot[j - b0] != 0.0f) continue;
            if (s->sself[j] == oi && (self_always || s->sunlit2[j])) continue;
            const V3 dn = Normalized(V3{s->sx[j], s->sy[j], s->sz[j]});
            if (IntersectObject<kAnyHit>(prep_, ob, kc, PartConsts(1 + l, ob), lp, dn, kTMin,
                                         s->sdist[j], nullptr, 0, &s->march, nullptr))
              s->socc[j] = 1;
          }
          continue;
        }
        ObjectSegments(ob, fobjs_[oi], fk, nb, srays, s->sdist + b0, tmin_f, s->troot,
                       s->kscratch);
        UpdateOccluded(nb, s->troot, s->sdist + b0, s->sself + b0, s->sunlit2 + b0, s->socc + b0,
                       oi, self_always);
      }
    }
    for (int j = 0; j < nt; ++j) s->pocc[s->spix[j]] = s->socc[j];
  }


  const Scene& scene_;
  const RenderOptions& opt_;
  Isometry3d world_from_camera_;
  Prepared prep_;
  int width_ = 0, height_ = 0, tiles_x_ = 0, tiles_y_ = 0, num_objects_ = 0;
  double max_t_ = 100;
  const CameraRays* rays_ = nullptr;  // the caller's ray cache, when it matches the camera
  M3 r_wc_;                           // world_from_camera rotation
  V3 t_wc_;                           // and translation
  std::vector<Light> lights_;
  std::vector<V3> light_pos_;  // camera frame
  std::vector<double> near_;
  std::vector<Rect> rects_;
  std::vector<std::vector<Rect>> part_rects_;
  std::vector<int> order_;
  std::vector<FObj> fobjs_;             // per object
  std::vector<OriginConst> consts_;     // [origin][object]
  std::vector<FConst> fconsts_;         // [origin][object]
  std::vector<PartConst> part_consts_;  // [origin][blob part]
  std::vector<MaterialF> matf_;         // per material
  std::vector<uint8_t> anchor_full_;    // adaptive-shadow anchors of a full tile
  struct Neighbours {
    int count = 0;
    int index[4] = {0, 0, 0, 0};
  };
  std::vector<Neighbours> neighbours_full_;  // and each non-anchor's anchors
};

}  // namespace

CameraRays::CameraRays(const PinholeCamera& camera) : camera_(camera) {
  if (!camera.Validate().ok()) return;
  const int w = camera.width_px, h = camera.height_px;
  xy_.resize(static_cast<size_t>(w) * h * 2);
  double xs[kTilePx], ys[kTilePx];
  for (int v0 = 0; v0 < h; v0 += kTilePx)
    for (int u0 = 0; u0 < w; u0 += kTilePx) {
      const int u1 = std::min(u0 + kTilePx, w), v1 = std::min(v0 + kTilePx, h);
      double col0[2] = {0, 0};
      for (int v = v0; v < v1; ++v) {
        UndistortTileRow(camera, v, u0, u1, v == v0, col0, xs, ys);
        double* out = xy_.data() + (static_cast<size_t>(v) * w + u0) * 2;
        for (int k = 0; k < u1 - u0; ++k) {
          out[2 * k] = xs[k];
          out[2 * k + 1] = ys[k];
        }
      }
    }
}

bool CameraRays::Matches(const PinholeCamera& c) const {
  const Distortion& a = camera_.distortion;
  const Distortion& b = c.distortion;
  return !xy_.empty() && c.width_px == camera_.width_px && c.height_px == camera_.height_px &&
         c.fx == camera_.fx && c.fy == camera_.fy && c.cx == camera_.cx && c.cy == camera_.cy &&
         a.k1 == b.k1 && a.k2 == b.k2 && a.p1 == b.p1 && a.p2 == b.p2 && a.k3 == b.k3;
}

Vec2d CameraRays::Normalized(int u, int v) const {
  const double* p = Row(v) + 2 * u;
  return Vec2d(p[0], p[1]);
}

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
  if (!(len > 0) || !std::isfinite(len) || !origin_world.allFinite()) return std::nullopt;
  const V3 d = ToV3(dir_world / len);
  const V3 o = ToV3(origin_world);
  const Prepared prep = PrepareScene(scene, Isometry3d::Identity());
  std::vector<int> march;
  std::vector<PartConst> pk;
  Hit best;
  double tmax = max_distance_m;
  for (int oi = 0; oi < static_cast<int>(prep.objects.size()); ++oi) {
    const Object& ob = prep.objects[oi];
    if (ob.instance == ignore_instance) continue;
    const OriginConst k = MakeOriginConst(ob, o);
    if (!SphereMayHitK(k.oc, k.cc, d, tmax)) continue;
    if (ob.is_blob) {
      const BlobGeom& g = prep.blobs[ob.blob];
      pk.resize(g.parts.size());
      for (size_t p = 0; p < g.parts.size(); ++p) {
        pk[p].oc = o - g.parts[p].bc;
        pk[p].cc = Norm2(pk[p].oc) - g.parts[p].br * g.parts[p].br;
      }
    }
    Hit h;
    if (IntersectObject<kFull>(prep, ob, k, pk.data(), o, d, kTMin, tmax, nullptr, 0, &march, &h)) {
      tmax = h.t;
      h.object = oi;
      best = h;
    }
  }
  if (best.object < 0) return std::nullopt;
  RayHit out;
  out.t = best.t;
  out.point = origin_world + best.t * ToEigen(d);
  const Vec3d n = ToEigen(best.normal);
  out.normal = Dot(best.normal, d) > 0 ? Vec3d(-n) : n;
  out.material = best.material;
  out.instance = prep.objects[best.object].instance;
  return out;
}

double BlobDistance(const SdfBlob& blob, const Vec3d& p_world, int* material) {
  if (blob.parts.empty()) return kInf;
  const BlobGeom g = PrepareBlob(blob, Isometry3d::Identity(), nullptr);
  std::vector<int> ids(g.parts.size());
  for (size_t i = 0; i < ids.size(); ++i) ids[i] = static_cast<int>(i);
  const V3 p = ToV3(p_world);
  if (!material) return BlobField(g, ids.data(), static_cast<int>(ids.size()), p);
  V3 grad;
  int nearest = 0;
  const double d = BlobFieldGrad(g, ids.data(), static_cast<int>(ids.size()), p, &grad, &nearest);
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
      const Vec3d q = p_world / scale;
      const double f = 1.0 + amp * (2.0 * Fbm2(q.x(), q.y(), q.z()) - 1.0);
      return (m.albedo.cast<double>() * std::max(0.0, f)).cast<float>();
    }
    case Texture::kFolds: {
      const Vec3d q = p_local / scale;
      const double wobble = 2.5 * ValueNoise(0.35 * q.x(), 0.5 * q.y(), 0.5 * q.z());
      const double s = 0.5 + 0.5 * SinTurns(q.x() + wobble * (0.5 / M_PI));
      const double stripe = s * s;  // narrow dark folds, wide flat cloth
      const double f = 1.0 - amp * stripe;
      return (m.albedo.cast<double>() * std::max(0.0, f)).cast<float>();
    }
    case Texture::kTiles: {
      double u, v;
      FaceCoords(p_local, n_local, &u, &v);
      u /= scale;
      v /= scale;
      const double iu = FastFloor(u), iv = FastFloor(v);
      const double fu = u - iu, fv = v - iv;
      constexpr double kGrout = 0.06;
      const double g = 0.5 * kGrout;
      if (fu < g || fu > 1.0 - g || fv < g || fv > 1.0 - g) return m.albedo2;
      const double j = HashUnit(static_cast<int32_t>(iu), static_cast<int32_t>(iv), 7) -
                       0.5;
      return (m.albedo.cast<double>() * std::max(0.0, 1.0 + amp * j)).cast<float>();
    }
    case Texture::kChecker: {
      double u, v;
      FaceCoords(p_local, n_local, &u, &v);
      const int64_t parity = static_cast<int64_t>(FastFloor(u / scale)) +
                             static_cast<int64_t>(FastFloor(v / scale));
      return (parity & 1) ? m.albedo2 : m.albedo;
    }
    case Texture::kImage: {
      const ImageTexture* im = m.image.get();
      if (!im || im->width <= 0 || im->height <= 0 || std::abs(n_local.z()) < 0.5 || !(im->extent_x_m > 0) ||
          !(im->extent_y_m > 0) || im->texels.size() != static_cast<size_t>(im->width) * im->height)
        return m.albedo;
      // Texel space: x in [0, width) along the columns; texel centres at c + 0.5.
      const double x = (p_local.x() / im->extent_x_m + 0.5) * im->width - 0.5;
      const double y = (p_local.y() / im->extent_y_m + 0.5) * im->height - 0.5;
      const double cx = std::clamp(x, 0.0, im->width - 1.0), cy = std::clamp(y, 0.0, im->height - 1.0);
      const int x0 = std::min(static_cast<int>(cx), im->width - 1), y0 = std::min(static_cast<int>(cy), im->height - 1);
      const int x1 = std::min(x0 + 1, im->width - 1), y1 = std::min(y0 + 1, im->height - 1);
      const float fx = static_cast<float>(cx - x0), fy = static_cast<float>(cy - y0);
      const Vec3f* t = im->texels.data();
      const Vec3f top = t[y0 * im->width + x0] * (1 - fx) + t[y0 * im->width + x1] * fx;
      const Vec3f bot = t[y1 * im->width + x0] * (1 - fx) + t[y1 * im->width + x1] * fx;
      return top * (1 - fy) + bot * fy;
    }
  }
  return m.albedo;
}

}  // namespace gpos::sim
