// gpos/sim/scene.h: what the digital twin renders — primitives, materials, lights.
//
// World frame = the scanner frame (origin at the isocentre, z along the bore axis into the bore,
// y up, x = y × z), in METRES. The renderer (render.h) ray-casts this description from a pinhole
// camera; the hand/body builders (hand_model.h, body_model.h) and the room builder (room.h) only
// append to it. Nothing here knows about networks or files.
//
//   Scene scene;
//   int skin = scene.AddMaterial(Material::Skin(...));
//   scene.AddCapsule({0, 0.1, 0}, {0, 0.1, 0.3}, 0.04, skin, /*instance=*/3);
//   SdfBlob hand;  hand.parts.push_back(...);  scene.blobs.push_back(hand);   // smooth union
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

namespace gpos::sim {

using Vec3d = Eigen::Vector3d;
using Vec3f = Eigen::Vector3f;
using Isometry3d = Eigen::Isometry3d;

// Procedural surface patterns, evaluated at the world-space hit point.
enum class Texture {
  kNone = 0,
  kNoise,    // value noise modulating the albedo (skin, fabric, painted metal)
  kFolds,    // soft stripes along local x with noise: sheets, scrubs
  kTiles,    // floor tiles with grout lines
  kChecker,  // checker board of two colours (albedo and albedo2)
  kImage,    // Material::image over the object's local x-y plane (printed panels: calibration boards)
};

// The texels of a Texture::kImage material: linear RGB, row-major. The image spans the object's
// local x in [-extent_x_m / 2, extent_x_m / 2] along its columns and local y in
// [-extent_y_m / 2, extent_y_m / 2] along its rows; texel (c, r) covers [c, c + 1) x [r, r + 1) of
// that span in texel units. Sampled bilinearly between texel centres (clamped at the border), on the
// faces whose local normal is +-z; the object's other faces show `albedo`.
struct ImageTexture {
  int width = 0, height = 0;
  std::vector<Vec3f> texels;  // width * height, linear RGB in [0, 1]
  double extent_x_m = 0, extent_y_m = 0;
};

struct Material {
  std::string name;           // "skin", "glove_blue", "sheet", ... (for debugging and stats)
  Vec3f albedo{0.5f, 0.5f, 0.5f};   // linear RGB in [0, 1]
  Vec3f albedo2{0.2f, 0.2f, 0.2f};  // second colour of kChecker / kTiles grout
  Texture texture = Texture::kNone;
  float texture_amp = 0.0f;     // 0..1 strength of the pattern
  float texture_scale_m = 0.05f;  // feature size of the pattern
  float specular = 0.04f;       // 0..1 Blinn-Phong highlight strength (gloves are shinier than skin)
  float shininess = 16.0f;      // Blinn-Phong exponent
  float subsurface = 0.0f;      // 0..1 wrap-lighting softness (skin)
  float emissive = 0.0f;        // self-lit strength (bore light, screens), linear
  float depth_dropout = 0.0f;   // 0..1 chance that the depth sensor gets no return (black, shiny)
  std::shared_ptr<const ImageTexture> image;  // Texture::kImage only
};

enum class PrimitiveType {
  kSphere,     // centre = pose translation, radius = size.x
  kEllipsoid,  // local frame = pose, radii = size
  kCapsule,    // segment a..b, radius
  kBox,        // local frame = pose, half extents = size
  kCylinder,   // local frame = pose, axis = local z, radius = size.x, half length = size.z, capped
  kGantry,     // a kBox with a cylindrical hole of radius `hole_radius` along its local z (the bore),
               // whose inner wall is rendered with `inner_material`
};

struct Primitive {
  PrimitiveType type = PrimitiveType::kBox;
  Isometry3d pose = Isometry3d::Identity();  // world_from_local
  Vec3d size = Vec3d::Zero();
  Vec3d a = Vec3d::Zero(), b = Vec3d::Zero();  // capsule end points, world
  double radius = 0.0;                          // capsule radius
  double hole_radius = 0.0;                     // kGantry
  int material = 0;                             // index into Scene::materials
  int inner_material = 0;                       // kGantry bore wall
  int instance = 0;                             // written to the instance buffer (0 = background)
};

// One part of a smooth-union blob: a capsule (a..b, radius; when a == b a sphere) or an
// ellipsoid (pose + radii). Hands are blobs: fingers blend into the palm.
struct BlobPart {
  bool ellipsoid = false;
  Vec3d a = Vec3d::Zero(), b = Vec3d::Zero();
  double radius = 0.0;
  Isometry3d pose = Isometry3d::Identity();  // ellipsoid only
  Vec3d radii = Vec3d::Zero();               // ellipsoid only
  int material = -1;                         // -1: the blob's material
};

// Smooth union (polynomial smooth-min with radius `smooth_m`) of its parts, ray-marched by the
// renderer inside its bounding sphere. A part's own material wins where that part is nearest
// (a sleeve on the forearm, a glove on the hand).
struct SdfBlob {
  std::vector<BlobPart> parts;
  double smooth_m = 0.006;
  int material = 0;
  int instance = 0;
};

struct Light {
  Vec3d position = Vec3d(0, 2, 0);  // world, metres
  Vec3f color{1.0f, 1.0f, 1.0f};     // linear RGB (colour temperature applied by the builder)
  float intensity = 1.0f;            // radiant intensity; irradiance = intensity / d^2
  bool casts_shadow = true;
};

struct Scene {
  std::vector<Material> materials;
  std::vector<Primitive> primitives;
  std::vector<SdfBlob> blobs;
  std::vector<Light> lights;
  Vec3f ambient{0.05f, 0.05f, 0.05f};  // linear RGB irradiance from everywhere

  int AddMaterial(const Material& m) {
    materials.push_back(m);
    return static_cast<int>(materials.size()) - 1;
  }
  void AddBox(const Isometry3d& pose, const Vec3d& half_extents, int material, int instance = 0) {
    Primitive p;
    p.type = PrimitiveType::kBox;
    p.pose = pose;
    p.size = half_extents;
    p.material = material;
    p.instance = instance;
    primitives.push_back(p);
  }
  void AddCapsule(const Vec3d& a, const Vec3d& b, double radius, int material, int instance = 0) {
    Primitive p;
    p.type = PrimitiveType::kCapsule;
    p.a = a;
    p.b = b;
    p.radius = radius;
    p.material = material;
    p.instance = instance;
    primitives.push_back(p);
  }
  void AddEllipsoid(const Isometry3d& pose, const Vec3d& radii, int material, int instance = 0) {
    Primitive p;
    p.type = PrimitiveType::kEllipsoid;
    p.pose = pose;
    p.size = radii;
    p.material = material;
    p.instance = instance;
    primitives.push_back(p);
  }
  void AddCylinder(const Isometry3d& pose, double radius, double half_length, int material, int instance = 0) {
    Primitive p;
    p.type = PrimitiveType::kCylinder;
    p.pose = pose;
    p.size = Vec3d(radius, radius, half_length);
    p.material = material;
    p.instance = instance;
    primitives.push_back(p);
  }
};

}  // namespace gpos::sim
