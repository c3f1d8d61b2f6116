// gpos/sim/render.h: the digital twin's ray caster — Scene (scene.h) + pinhole camera -> linear
// radiance, depth, instance ids, depth-dropout and normals, one primary ray per pixel.
//
// Frames and units: the scene is in the world (= scanner) frame, metres. `world_from_camera`
// places an OpenCV camera (x right, y down, z forward) in it. Pixel (u, v) is sampled at its
// integer coordinates, the OpenCV convention (the centre of the top-left pixel is (0, 0)); the
// ray through it is PinholeCamera::Ray((u, v)), so lens distortion is honoured exactly.
//
// Output buffers (all W x H, row-major, as cv::Mat):
//   radiance  CV_32FC3  linear radiance, channel order B, G, R (albedo is in [0, 1], a light of
//                       intensity I at d metres gives irradiance I / d^2); 0 on background.
//   depth_m   CV_32FC1  z of the visible surface along the optical axis, metres; 0 = no hit.
//   instance  CV_16UC1  Primitive::instance / SdfBlob::instance of the visible surface (clamped to
//                       0..65535); 0 = background.
//   dropout   CV_32FC1  Material::depth_dropout of the visible surface (0..1); 0 on background.
//   normal    CV_32FC3  unit surface normal in the CAMERA frame, channels (x, y, z), turned to
//                       face the camera (n . ray <= 0); (0, 0, 0) on background.
//   view_cos  CV_32FC1  |n . ray| of the visible surface, 0..1 (1 = seen head-on); 0 on background.
//
// Shading (per light l at distance d, unit direction L, facing normal n, view direction V):
//   radiance = albedo * (ambient + sum_l E_l * wrap(n.L) * visible_l)
//            + sum_l E_l * specular * max(0, n.H)^shininess * [n.L > 0] * visible_l
//            + emissive * albedo
//   E_l = color * intensity / d^2, wrap(x) = max(0, (x + s) / (1 + s)) with s = subsurface
//   (plain Lambert when s = 0), H = normalize(L + V), visible_l in {0, 1} from a shadow ray when
//   `shadows` and Light::casts_shadow are set.
// Textures are procedural and stateless (hash-based value noise), so the same scene renders the
// same bytes on every run and for every thread count:
//   kNoise   albedo * (1 + amp * (2 * fbm(p_world / scale) - 1))
//   kFolds   albedo * (1 - amp * stripe), soft noisy stripes along the object's local x
//   kTiles   square tiles of side `texture_scale_m` on the object's local faces, grout (6 % of a
//            tile) in albedo2, per-tile brightness jitter of +-amp/2
//   kChecker squares of side `texture_scale_m` on the object's local faces, albedo / albedo2
// An object's local frame is Primitive::pose (boxes, ellipsoids, cylinders, gantries, spheres)
// or, for capsules and capsule blob parts, origin `a` with local x along a -> b; an ellipsoid blob
// part uses BlobPart::pose.
//
// Speed: objects are culled per 16x16-pixel tile by their projected bounds; visibility runs in
// branch-free float kernels over the tile's rays (depth is then accurate to ~3e-6 relative, a few
// 1e-5 m at grazing rays); SdfBlobs are sphere traced in double over only the parts whose
// bounding spheres the ray crosses; shadow rays test only the objects near the cone from the
// light to the points of one object in one tile, at every other pixel where neighbours agree
// (adaptive_shadows). See render_bench.cc for the frame times.
//
//   RenderOptions opt;
//   opt.camera = PinholeCamera::FromFov(640, 480, 70.0);
//   opt.world_from_camera = T_scanner_from_camera;
//   RenderResult r = Render(scene, opt);          // r.radiance -> SimulateColorSensor (sensor.h)
//   auto hit = CastRay(scene, origin, dir, /*ignore_instance=*/hand_id);
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "gpos/core/geometry.h"
#include "gpos/core/status.h"
#include "gpos/sim/scene.h"

namespace gpos::sim {

// The normalised (undistorted) image coordinates of every pixel of one camera, computed once.
// Undistorting each pixel costs ~10 % of a frame with lens distortion; hand the cache to every
// Render with that camera:
//   auto rays = std::make_shared<const CameraRays>(camera);
//   options.rays = rays;  // used only while rays->Matches(options.camera)
// Cached and computed rays are bit-identical. Thread-safe to share (immutable).
class CameraRays {
 public:
  explicit CameraRays(const PinholeCamera& camera);  // empty (Matches nothing) if camera invalid
  const PinholeCamera& camera() const { return camera_; }
  // Same size, intrinsics and distortion, exactly.
  bool Matches(const PinholeCamera& camera) const;
  // x/z and y/z of the ray through pixel (u, v); u, v inside the image.
  Vec2d Normalized(int u, int v) const;
  // Row v as x0, y0, x1, y1, ... (2 * width doubles).
  const double* Row(int v) const { return xy_.data() + static_cast<size_t>(v) * camera_.width_px * 2; }

 private:
  PinholeCamera camera_;
  std::vector<double> xy_;  // 2 per pixel, row-major
};

struct RenderOptions {
  PinholeCamera camera;                                     // intrinsics, size and distortion
  Isometry3d world_from_camera = Isometry3d::Identity();    // camera pose in the world, metres
  bool shadows = true;                                      // cast shadow rays to shadow lights
  // Trace shadow rays at every other pixel (and at each 16x16 tile's last row and column) and
  // give a pixel between such anchors their answer when they all agree, end on its object and
  // face the light as it does; elsewhere trace it too. Saves ~60 % of the shadow rays; may miss
  // shadows (or lit gaps) narrower than a pixel that fall between anchors. false: trace all.
  bool adaptive_shadows = true;
  int threads = 1;  // worker threads (tile rows are split); output is bit-identical for any count
  double max_distance_m = 100.0;  // rays end here (nothing beyond is rendered)
  std::shared_ptr<const CameraRays> rays;  // optional ray cache for `camera` (see CameraRays)

  Status Validate() const;
};

struct RenderResult {
  cv::Mat radiance;  // CV_32FC3, linear, B G R
  cv::Mat depth_m;   // CV_32FC1, metres along the optical axis, 0 = no hit
  cv::Mat instance;  // CV_16UC1, instance id, 0 = background
  cv::Mat dropout;   // CV_32FC1, Material::depth_dropout of the visible surface
  cv::Mat normal;    // CV_32FC3, camera-frame unit normal facing the camera, channels x y z
  cv::Mat view_cos;  // CV_32FC1, |n . ray| in 0..1, 0 = no hit (SimulateDepthSensor's grazing test)
  PinholeCamera camera;  // the camera the buffers were rendered with
};

// Renders the scene. With an invalid camera or thread count (see RenderOptions::Validate) the
// result's buffers are empty. Material indices out of range render with a default grey material.
RenderResult Render(const Scene& scene, const RenderOptions& options);

// Checks options and that every material index in the scene is valid.
Status ValidateRenderInputs(const Scene& scene, const RenderOptions& options);

struct RayHit {
  double t = 0;                       // distance along the (normalised) ray, metres
  Vec3d point = Vec3d::Zero();        // world, metres
  Vec3d normal = Vec3d::UnitZ();      // world unit normal, turned to face the ray origin
  int material = 0;                   // index into Scene::materials (nearest part's for blobs)
  int instance = 0;                   // Primitive::instance / SdfBlob::instance
};

// First surface along origin + t * dir (t > 1e-9, dir need not be normalised) up to
// `max_distance_m`, ignoring every primitive and blob whose instance == ignore_instance (-1 ignores
// nothing). Brute force over all objects with bounding-sphere rejection: fine for hundreds of
// rays; use Render for images.
std::optional<RayHit> CastRay(const Scene& scene, const Vec3d& origin_world, const Vec3d& dir_world,
                              int ignore_instance = -1, double max_distance_m = 100.0);

// The blob's field at a world point, metres: negative inside, the polynomial smooth minimum
// (radius SdfBlob::smooth_m) of its parts' distances, in part order. It is <= the minimum of the
// parts' distances. `material` (optional) receives the nearest part's material (the blob's when
// the part says -1). An empty blob gives +infinity.
double BlobDistance(const SdfBlob& blob, const Vec3d& p_world, int* material = nullptr);

// Linear RGB albedo of the material at a surface point, as the renderer shades it: `p_local` and
// `n_local` are the point and normal in the object's local frame (see the header comment),
// `p_world` the world point. Pure function of its arguments.
Vec3f MaterialAlbedo(const Material& material, const Vec3d& p_world, const Vec3d& p_local,
                     const Vec3d& n_local);

}  // namespace gpos::sim
