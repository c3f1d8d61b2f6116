// gpos/sim/render_bench.cc: proves the renderer's frame budget (<= 40 ms per 640x480 frame on
// one core) on a scan-room-like scene, and times the two sensor models.
//
// The scene, built here so the benchmark depends on nothing but scene.h (world = scanner frame,
// metres, y up, z into the bore): floor (tiles), four walls and a ceiling as boxes; a gantry with
// its bore; a patient table with a folded sheet; a patient lying on it and four staff standing
// around it (15 capsules/spheres each); clutter (cart, IV stand, coils, pillow); four hands as
// SdfBlobs of 25 parts each, ~40-60 px on screen; three point lights with shadows. About 100
// analytic primitives in all. The camera hangs from the ceiling above the table's foot end,
// tilted towards the gantry.
//
//   build-render/bin/gpos_bench_sim --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "gpos/sim/render.h"
#include "gpos/sim/rng.h"
#include "gpos/sim/scene.h"
#include "gpos/sim/sensor.h"

namespace gpos::sim {
namespace {

Isometry3d At(const Vec3d& t, double yaw_deg = 0.0) {
  Isometry3d p = Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(yaw_deg * M_PI / 180.0, Vec3d::UnitY()).toRotationMatrix();
  p.translation() = t;
  return p;
}

Material Mat(const char* name, Vec3f albedo, Texture tex = Texture::kNone, float amp = 0.0f,
             float scale = 0.05f) {
  Material m;
  m.name = name;
  m.albedo = albedo;
  m.texture = tex;
  m.texture_amp = amp;
  m.texture_scale_m = scale;
  return m;
}

// A standing person (or, with lying = true, a patient on the table along z), 15 parts.
void AddBody(Scene* s, const Vec3d& feet, double yaw_deg, bool lying, int scrubs, int skin,
             int instance) {
  const Eigen::Matrix3d r = At(Vec3d::Zero(), yaw_deg).linear();
  // Body-local: x left-right, y up, z front. Lying: up -> +z (towards the gantry), front -> +y.
  const auto P = [&](double x, double y, double z) {
    const Vec3d local = lying ? Vec3d(x, z, y) : Vec3d(x, y, z);
    return Vec3d(feet + r * local);
  };
  const auto cap = [&](Vec3d a, Vec3d b, double rad, int m) { s->AddCapsule(a, b, rad, m, instance); };
  cap(P(-0.10, 0.05, 0), P(-0.10, 0.48, 0), 0.06, scrubs);   // shins
  cap(P(0.10, 0.05, 0), P(0.10, 0.48, 0), 0.06, scrubs);
  cap(P(-0.10, 0.48, 0), P(-0.10, 0.90, 0), 0.075, scrubs);  // thighs
  cap(P(0.10, 0.48, 0), P(0.10, 0.90, 0), 0.075, scrubs);
  cap(P(-0.12, 0.92, 0), P(0.12, 0.92, 0), 0.11, scrubs);    // hips
  cap(P(0, 0.98, 0), P(0, 1.30, 0), 0.15, scrubs);           // torso
  cap(P(-0.17, 1.38, 0), P(0.17, 1.38, 0), 0.08, scrubs);    // shoulders
  cap(P(-0.22, 1.38, 0), P(-0.26, 1.10, 0.05), 0.05, scrubs);  // upper arms
  cap(P(0.22, 1.38, 0), P(0.26, 1.10, 0.05), 0.05, scrubs);
  cap(P(-0.26, 1.10, 0.05), P(-0.20, 0.95, 0.30), 0.04, skin);  // forearms
  cap(P(0.26, 1.10, 0.05), P(0.20, 0.95, 0.30), 0.04, skin);
  cap(P(0, 1.45, 0), P(0, 1.53, 0), 0.05, skin);  // neck
  cap(P(0, 1.64, 0), P(0, 1.64, 0), 0.11, skin);  // head
  cap(P(-0.10, 0.03, 0.02), P(-0.10, 0.03, 0.14), 0.045, scrubs);  // feet
  cap(P(0.10, 0.03, 0.02), P(0.10, 0.03, 0.14), 0.045, scrubs);
}

// A hand as a 25-part blob: palm, thenar, 4 fingers and thumb of 3 phalanges, 4 knuckles, wrist,
// sleeve cuff. `at` = wrist centre, the hand points along `dir` with the palm facing `palm_normal`.
SdfBlob MakeHand(const Vec3d& at, const Vec3d& dir, const Vec3d& palm_normal, double curl,
                 int skin, int glove, int sleeve, int instance) {
  const Vec3d fwd = dir.normalized();
  const Vec3d up = (palm_normal - palm_normal.dot(fwd) * fwd).normalized();
  const Vec3d side = fwd.cross(up);
  SdfBlob blob;
  blob.material = glove >= 0 ? glove : skin;
  blob.instance = instance;
  blob.smooth_m = 0.006;
  const auto capsule = [&](const Vec3d& a, const Vec3d& b, double r, int m) {
    BlobPart p;
    p.a = a;
    p.b = b;
    p.radius = r;
    p.material = m;
    blob.parts.push_back(p);
  };
  const auto ellipsoid = [&](const Vec3d& c, const Vec3d& radii) {
    BlobPart p;
    p.ellipsoid = true;
    Eigen::Matrix3d rot;
    rot.col(0) = side;
    rot.col(1) = up;
    rot.col(2) = fwd;
    p.pose = MakeIsometry(rot, c);
    p.radii = radii;
    blob.parts.push_back(p);
  };
  const Vec3d palm = at + 0.05 * fwd;
  ellipsoid(palm, Vec3d(0.042, 0.014, 0.048));
  ellipsoid(palm - 0.025 * side - 0.01 * fwd, Vec3d(0.018, 0.014, 0.026));
  const double lengths[4][3] = {{0.045, 0.025, 0.02}, {0.05, 0.03, 0.022}, {0.047, 0.028, 0.021},
                                {0.038, 0.022, 0.018}};
  for (int f = 0; f < 4; ++f) {
    Vec3d p = palm + 0.045 * fwd + (0.03 - 0.02 * f) * side;
    capsule(p, p, 0.01, -1);  // knuckle
    Vec3d d = fwd;
    for (int k = 0; k < 3; ++k) {
      const Vec3d q = p + lengths[f][k] * d;
      capsule(p, q, 0.0085 - 0.001 * k, -1);
      p = q;
      d = (d * std::cos(curl) - up * std::sin(curl)).normalized();
    }
  }
  Vec3d p = palm - 0.03 * side;
  Vec3d d = (fwd - side).normalized();
  for (int k = 0; k < 3; ++k) {
    const Vec3d q = p + 0.035 * d;
    capsule(p, q, 0.01 - 0.001 * k, -1);
    p = q;
    d = (d * std::cos(0.5 * curl) + fwd * 0.3).normalized();
  }
  capsule(at - 0.02 * fwd, at + 0.02 * fwd, 0.028, skin);     // wrist
  capsule(at - 0.07 * fwd, at - 0.03 * fwd, 0.036, sleeve);  // cuff of the sleeve
  return blob;
}

struct BenchScene {
  Scene scene;
  Isometry3d world_from_camera;
};

BenchScene MakeScanRoom() {
  BenchScene b;
  Scene& s = b.scene;
  s.ambient = Vec3f(0.04f, 0.04f, 0.045f);
  const int floor = s.AddMaterial(Mat("floor", {0.45f, 0.45f, 0.42f}, Texture::kTiles, 0.2f, 0.3f));
  const int wall = s.AddMaterial(Mat("wall", {0.7f, 0.72f, 0.7f}, Texture::kNoise, 0.05f, 0.2f));
  const int gantry = s.AddMaterial(Mat("gantry", {0.85f, 0.85f, 0.88f}));
  const int bore = s.AddMaterial(Mat("bore", {0.8f, 0.8f, 0.82f}));
  const int table = s.AddMaterial(Mat("table", {0.3f, 0.3f, 0.33f}));
  const int sheet = s.AddMaterial(Mat("sheet", {0.8f, 0.82f, 0.85f}, Texture::kFolds, 0.3f, 0.08f));
  const int scrubs_a = s.AddMaterial(Mat("scrubs", {0.1f, 0.3f, 0.45f}, Texture::kNoise, 0.2f));
  const int scrubs_b = s.AddMaterial(Mat("scrubs2", {0.2f, 0.45f, 0.35f}, Texture::kFolds, 0.2f));
  Material skin_m = Mat("skin", {0.6f, 0.42f, 0.33f}, Texture::kNoise, 0.1f, 0.01f);
  skin_m.subsurface = 0.3f;
  const int skin = s.AddMaterial(skin_m);
  Material glove_m = Mat("glove_blue", {0.15f, 0.3f, 0.7f});
  glove_m.specular = 0.3f;
  glove_m.shininess = 40.0f;
  const int glove = s.AddMaterial(glove_m);
  Material black = Mat("glove_black", {0.03f, 0.03f, 0.03f});
  black.specular = 0.4f;
  black.depth_dropout = 0.5f;
  const int glove_black = s.AddMaterial(black);
  const int metal = s.AddMaterial(Mat("metal", {0.6f, 0.6f, 0.62f}));
  const int coil = s.AddMaterial(Mat("coil", {0.9f, 0.9f, 0.9f}, Texture::kChecker, 0.0f, 0.04f));

  // Room: 6 m x 8 m x 2.7 m, floor at y = -1.1.
  s.AddBox(At({0, -1.15, 0}), {3.0, 0.05, 4.0}, floor, 1);
  s.AddBox(At({0, 1.65, 0}), {3.0, 0.05, 4.0}, wall, 1);
  s.AddBox(At({-3.05, 0.25, 0}), {0.05, 1.4, 4.0}, wall, 1);
  s.AddBox(At({3.05, 0.25, 0}), {0.05, 1.4, 4.0}, wall, 1);
  s.AddBox(At({0, 0.25, -4.05}), {3.0, 1.4, 0.05}, wall, 1);
  s.AddBox(At({0, 0.25, 4.05}), {3.0, 1.4, 0.05}, wall, 1);
  // Gantry with its bore along z, centred on the isocentre.
  Primitive g;
  g.type = PrimitiveType::kGantry;
  g.pose = At({0, 0, 0.3});
  g.size = {1.1, 1.1, 0.5};
  g.hole_radius = 0.35;
  g.material = gantry;
  g.inner_material = bore;
  g.instance = 2;
  s.primitives.push_back(g);
  // Table: top, mattress/sheet, base.
  s.AddBox(At({0, -0.33, -1.2}), {0.3, 0.05, 1.3}, table, 3);
  s.AddBox(At({0, -0.24, -1.2}), {0.29, 0.04, 1.25}, sheet, 3);
  s.AddBox(At({0, -0.75, -1.6}), {0.22, 0.37, 0.7}, table, 3);
  // Patient lying on the table, feet towards -z.
  AddBody(&s, {0, -0.08, -2.35}, 0, true, scrubs_b, skin, 10);
  // Staff standing around the table.
  AddBody(&s, {-0.85, -1.1, -1.5}, 90, false, scrubs_a, skin, 11);
  AddBody(&s, {0.85, -1.1, -1.0}, -90, false, scrubs_a, skin, 12);
  AddBody(&s, {-0.9, -1.1, -0.3}, 60, false, scrubs_b, skin, 13);
  AddBody(&s, {1.2, -1.1, -2.3}, -40, false, scrubs_a, skin, 14);
  // Clutter: cart, IV stand, coils, pillow, straps: 18 primitives.
  s.AddBox(At({2.0, -0.7, -2.5}, 20), {0.3, 0.4, 0.25}, metal, 20);
  s.AddBox(At({2.0, -0.25, -2.5}, 20), {0.32, 0.03, 0.27}, metal, 20);
  s.AddCylinder(At({-1.8, -0.2, -2.8}), 0.015, 0.9, metal, 21);
  s.AddCylinder(At({-1.8, -1.05, -2.8}), 0.25, 0.03, metal, 21);
  s.AddEllipsoid(At({-1.8, 0.75, -2.8}), {0.06, 0.1, 0.03}, sheet, 21);
  for (int i = 0; i < 4; ++i) {
    s.AddCylinder(At({-0.15 + 0.1 * i, -0.15, -0.2 - 0.35 * i}, 90), 0.05, 0.2, coil, 22 + i);
    s.AddBox(At({0, -0.19, -0.6 - 0.5 * i}), {0.31, 0.005, 0.03}, table, 26);  // straps
  }
  s.AddEllipsoid(At({0, -0.12, -0.1}), {0.25, 0.06, 0.15}, sheet, 27);  // pillow
  s.AddBox(At({2.6, 0.2, 1.5}, -30), {0.3, 0.3, 0.05}, metal, 28);      // screen
  s.AddBox(At({-2.6, -0.6, 1.8}), {0.35, 0.5, 0.35}, metal, 29);        // cabinet
  s.AddCylinder(At({2.2, -0.9, -0.5}), 0.2, 0.2, metal, 30);             // bin
  // Hands: two OK-ish gestures from staff, one on the patient, one gloved black.
  const Vec3d up(0, 1, 0);
  s.blobs.push_back(MakeHand({-0.55, 0.25, -1.35}, {0.3, 1, 0.1}, {0.6, 0, 0.8}, 0.5, skin, glove,
                             scrubs_a, 40));
  s.blobs.push_back(MakeHand({0.55, 0.2, -0.9}, {-0.2, 1, 0.2}, {-0.5, 0.2, 0.8}, 0.9, skin, -1,
                             scrubs_a, 41));
  s.blobs.push_back(MakeHand({0.22, -0.05, -1.3}, {0, 0.3, 1}, up, 0.3, skin, -1, scrubs_b, 42));
  s.blobs.push_back(MakeHand({-0.6, 0.15, -0.2}, {0.4, 1, 0.3}, {0.8, 0, -0.3}, 1.2, skin,
                             glove_black, scrubs_b, 43));
  // Lights: two ceiling panels and the bore light.
  Light l1, l2, l3;
  l1.position = {-0.8, 1.5, -1.5};
  l1.intensity = 3.0f;
  l2.position = {1.0, 1.5, 0.5};
  l2.intensity = 2.5f;
  l2.color = Vec3f(1.0f, 0.92f, 0.8f);
  l3.position = {0, 0.3, 0.3};
  l3.intensity = 0.3f;
  l3.color = Vec3f(0.8f, 0.9f, 1.0f);
  s.lights = {l1, l2, l3};
  // Camera: ceiling, above the foot of the table, looking down at the table and the gantry.
  const Vec3d eye(0.0, 1.5, -2.4);
  const Vec3d target(0.0, -0.3, -1.0);
  const Vec3d z = (target - eye).normalized();                            // optical axis
  const Vec3d down = -(Vec3d(0, 1, 0) - Vec3d(0, 1, 0).dot(z) * z).normalized();  // image y
  Eigen::Matrix3d r;
  r.col(0) = down.cross(z);  // image x (right), so that x = y * z
  r.col(1) = down;
  r.col(2) = z;
  b.world_from_camera = MakeIsometry(r, eye);
  return b;
}

RenderOptions BenchOptions(const BenchScene& b, int w, int h, int threads) {
  RenderOptions o;
  o.camera = PinholeCamera::FromFov(w, h, 75.0);
  o.camera.distortion = {-0.05, 0.01, 0.0, 0.0, 0.0};
  o.world_from_camera = b.world_from_camera;
  o.threads = threads;
  return o;
}

// Args: width, height, threads, ray cache (1: CameraRays made once, as a data generator that
// renders many frames with one camera does; 0: undistorted in every frame).
void BM_RenderScanRoomLike(benchmark::State& state) {
  const BenchScene b = MakeScanRoom();
  RenderOptions o = BenchOptions(b, static_cast<int>(state.range(0)),
                                 static_cast<int>(state.range(1)),
                                 static_cast<int>(state.range(2)));
  if (state.range(3)) o.rays = std::make_shared<const CameraRays>(o.camera);
  RenderResult r;
  for (auto _ : state) {
    r = Render(b.scene, o);
    benchmark::DoNotOptimize(r.radiance.data);
  }
  // Scene statistics: hand sizes on screen (largest bounding-box side, pixels, cuff included).
  double hand_px = 0;
  int hands_seen = 0;
  for (int id = 40; id <= 43; ++id) {
    const cv::Mat mask = r.instance == id;
    if (cv::countNonZero(mask) == 0) continue;
    const cv::Rect box = cv::boundingRect(mask);
    hand_px += std::max(box.width, box.height);
    ++hands_seen;
  }
  state.counters["primitives"] = static_cast<double>(b.scene.primitives.size());
  state.counters["blobs"] = static_cast<double>(b.scene.blobs.size());
  state.counters["hands_seen"] = hands_seen;
  state.counters["hand_px"] = hands_seen ? hand_px / hands_seen : 0.0;
}
BENCHMARK(BM_RenderScanRoomLike)
    ->ArgNames({"w", "h", "threads", "cache"})
    ->Args({640, 480, 1, 1})
    ->Args({640, 480, 1, 0})
    ->Args({640, 480, 2, 1})
    ->Args({1280, 720, 1, 1})
    ->Args({1280, 720, 2, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_ColorSensor(benchmark::State& state) {
  const BenchScene b = MakeScanRoom();
  const RenderResult r = Render(b.scene, BenchOptions(b, 640, 480, 1));
  ColorSensorOptions opt;
  opt.gain = 4.0;
  opt.blur_sigma_px = 0.7;
  opt.motion_blur_px = static_cast<double>(state.range(0));
  opt.jpeg_quality = static_cast<int>(state.range(1));
  Rng rng(1);
  for (auto _ : state) {
    cv::Mat out = SimulateColorSensor(r.radiance, opt, rng);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_ColorSensor)
    ->ArgNames({"motion_px", "jpeg"})
    ->Args({0, 0})
    ->Args({3, 90})
    ->Unit(benchmark::kMillisecond);

void BM_DepthSensor(benchmark::State& state) {
  const BenchScene b = MakeScanRoom();
  const RenderResult r = Render(b.scene, BenchOptions(b, 640, 480, 1));
  const DepthSensorOptions opt;
  Rng rng(2);
  for (auto _ : state) {
    cv::Mat out = SimulateDepthSensor(r, opt, rng);
    benchmark::DoNotOptimize(out.data);
  }
}
BENCHMARK(BM_DepthSensor)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace gpos::sim
