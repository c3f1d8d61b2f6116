// gpos/sim/render_test.cc: the ray caster against analytic answers — depth and silhouettes of
// every primitive, the gantry bore, blobs vs capsules, instance ids and occlusion, Lambert
// fall-off, shadows, textures, thread-count invariance and lens distortion.
//
// Unless a test says otherwise the camera sits at the world origin looking along +z with the
// world axes as its own (x right, y down, z forward), so camera and world coordinates coincide.
#include "gpos/sim/render.h"

#include <cmath>
#include <memory>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "gpos/sim/rng.h"
#include "gpos/testing/status_matchers.h"

namespace gpos::sim {
namespace {

using ::gpos::testing::StatusIs;
using ::testing::HasSubstr;

constexpr double kDepthTolM = 1e-4;  // analytic primitives
constexpr double kBlobTolM = 5e-4;   // sphere-traced blobs
constexpr double kFloatTolM = 1e-4;  // renderer (float kernels; worst at grazing rays) vs CastRay

Isometry3d Translation(double x, double y, double z) {
  Isometry3d t = Isometry3d::Identity();
  t.translation() = Vec3d(x, y, z);
  return t;
}

Isometry3d Pose(double yaw_deg_about_y, const Vec3d& t) {
  Isometry3d p = Isometry3d::Identity();
  p.linear() = Eigen::AngleAxisd(yaw_deg_about_y * M_PI / 180.0, Vec3d::UnitY()).toRotationMatrix();
  p.translation() = t;
  return p;
}

RenderOptions Options(int w = 160, int h = 120, double hfov_deg = 60.0) {
  RenderOptions o;
  o.camera = PinholeCamera::FromFov(w, h, hfov_deg);
  o.world_from_camera = Isometry3d::Identity();
  return o;
}

Scene SceneWithGrey() {
  Scene s;
  s.ambient = Vec3f(0, 0, 0);
  Material m;
  m.name = "grey";
  m.albedo = Vec3f(0.5f, 0.5f, 0.5f);
  m.specular = 0;
  s.AddMaterial(m);
  return s;
}

float DepthAt(const RenderResult& r, int u, int v) { return r.depth_m.at<float>(v, u); }
int InstanceAt(const RenderResult& r, int u, int v) { return r.instance.at<uint16_t>(v, u); }

// Centre pixel of the default 160x120 camera (the principal point is at (80, 60)).
constexpr int kCu = 80, kCv = 60;

TEST(RenderTest, OutputBuffersHaveDocumentedTypes) {
  Scene s = SceneWithGrey();
  s.AddBox(Translation(0, 0, 3), Vec3d(5, 5, 0.1), 0, 1);
  const RenderResult r = Render(s, Options(64, 48));
  EXPECT_EQ(r.radiance.type(), CV_32FC3);
  EXPECT_EQ(r.depth_m.type(), CV_32FC1);
  EXPECT_EQ(r.instance.type(), CV_16UC1);
  EXPECT_EQ(r.dropout.type(), CV_32FC1);
  EXPECT_EQ(r.normal.type(), CV_32FC3);
  EXPECT_EQ(r.view_cos.type(), CV_32FC1);
  EXPECT_EQ(r.radiance.size(), cv::Size(64, 48));
}

TEST(RenderTest, InvalidOptionsGiveEmptyBuffers) {
  Scene s = SceneWithGrey();
  RenderOptions o = Options();
  o.camera.fx = 0;
  EXPECT_TRUE(Render(s, o).depth_m.empty());
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("camera")));
  o = Options();
  o.threads = 0;
  EXPECT_THAT(o.Validate(), StatusIs(StatusCode::kInvalidArgument, HasSubstr("threads")));
}

TEST(RenderTest, ValidateRenderInputsRejectsBadMaterialIndex) {
  Scene s = SceneWithGrey();
  s.AddBox(Translation(0, 0, 3), Vec3d(1, 1, 1), 3, 1);
  EXPECT_THAT(ValidateRenderInputs(s, Options()),
              StatusIs(StatusCode::kInvalidArgument, HasSubstr("uses material 3")));
  // Rendering still works, with the default material.
  const RenderResult r = Render(s, Options());
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 2.0, kDepthTolM);
}

TEST(RenderTest, SphereDepthAndSilhouetteRadius) {
  Scene s = SceneWithGrey();
  Primitive p;
  p.type = PrimitiveType::kSphere;
  p.pose = Translation(0, 0, 2.0);
  p.size = Vec3d(0.25, 0, 0);
  p.instance = 7;
  s.primitives.push_back(p);
  const RenderOptions o = Options();
  const RenderResult r = Render(s, o);
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 2.0 - 0.25, kDepthTolM);
  // Silhouette: a circle of radius f * r / sqrt(d^2 - r^2) for a sphere on the axis.
  const double expected_px = o.camera.fx * 0.25 / std::sqrt(4.0 - 0.0625);
  const double area = cv::countNonZero(r.instance == 7);
  EXPECT_NEAR(std::sqrt(area / M_PI), expected_px, 0.3);
  // Depth off-centre follows the sphere: z = t * ray.z with t the ray-sphere root.
  const Vec3d ray = o.camera.Ray(Vec2d(kCu + 10, kCv - 6));
  const double b = ray.dot(Vec3d(0, 0, 2.0));
  const double t = b - std::sqrt(b * b - (4.0 - 0.0625));
  EXPECT_NEAR(DepthAt(r, kCu + 10, kCv - 6), t * ray.z(), kDepthTolM);
  // Normal there: (p - c) / r, camera frame.
  const Vec3d n = (t * ray - Vec3d(0, 0, 2.0)) / 0.25;
  const cv::Vec3f nr = r.normal.at<cv::Vec3f>(kCv - 6, kCu + 10);
  EXPECT_NEAR(nr[0], n.x(), 1e-4);
  EXPECT_NEAR(nr[1], n.y(), 1e-4);
  EXPECT_NEAR(nr[2], n.z(), 1e-4);
}

TEST(RenderTest, BoxDepthFrontFaceAndRotated) {
  Scene s = SceneWithGrey();
  s.AddBox(Translation(0, 0, 2.0), Vec3d(0.3, 0.2, 0.1), 0, 1);
  RenderResult r = Render(s, Options());
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 1.9, kDepthTolM);
  // Normal of the front face faces the camera.
  const cv::Vec3f n = r.normal.at<cv::Vec3f>(kCv, kCu);
  EXPECT_NEAR(n[2], -1.0f, 1e-6);

  Scene s2 = SceneWithGrey();
  s2.AddBox(Pose(30, Vec3d(0, 0, 2.0)), Vec3d(0.3, 0.2, 0.1), 0, 1);
  r = Render(s2, Options());
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 2.0 - 0.1 / std::cos(30 * M_PI / 180), kDepthTolM);
}

TEST(RenderTest, CylinderCapAndSide) {
  Scene s = SceneWithGrey();
  s.AddCylinder(Translation(0, 0, 2.0), 0.2, 0.15, 0, 1);  // axis along the view: the cap
  RenderResult r = Render(s, Options());
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 1.85, kDepthTolM);
  EXPECT_EQ(InstanceAt(r, kCu, kCv), 1);

  Scene s2 = SceneWithGrey();
  s2.AddCylinder(Pose(90, Vec3d(0, 0, 2.0)), 0.2, 0.5, 0, 1);  // axis along x: the side
  r = Render(s2, Options());
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 1.8, kDepthTolM);
  // Beyond the cap (x > 0.5 at z = 2) nothing.
  const Vec2d beyond = *Options().camera.Project(Vec3d(0.56, 0, 2.0));
  EXPECT_EQ(InstanceAt(r, static_cast<int>(std::lround(beyond.x())), kCv), 0);
}

TEST(RenderTest, CapsuleBodyAndCap) {
  Scene s = SceneWithGrey();
  s.AddCapsule(Vec3d(-0.2, 0, 2.0), Vec3d(0.2, 0, 2.0), 0.1, 0, 2);
  const RenderOptions o = Options();
  const RenderResult r = Render(s, o);
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 1.9, kDepthTolM);
  // At the pixel of the end point's cap: a sphere of radius 0.1 around (0.2, 0, 2).
  const Vec2d px = *o.camera.Project(Vec3d(0.25, 0, 2.0));
  const int u = static_cast<int>(std::lround(px.x()));
  const Vec3d ray = o.camera.Ray(Vec2d(u, kCv));
  const Vec3d c(0.2, 0, 2.0);
  const double b = ray.dot(c);
  const double t = b - std::sqrt(b * b - (c.squaredNorm() - 0.01));
  EXPECT_NEAR(DepthAt(r, u, kCv), t * ray.z(), kDepthTolM);
}

TEST(RenderTest, EllipsoidDepth) {
  Scene s = SceneWithGrey();
  s.AddEllipsoid(Translation(0, 0, 2.0), Vec3d(0.3, 0.2, 0.15), 0, 3);
  RenderResult r = Render(s, Options());
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 1.85, kDepthTolM);
  Scene s2 = SceneWithGrey();
  s2.AddEllipsoid(Pose(90, Vec3d(0, 0, 2.0)), Vec3d(0.3, 0.2, 0.15), 0, 3);  // local x -> view
  r = Render(s2, Options());
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 1.7, kDepthTolM);
}

Primitive Gantry(const Isometry3d& pose, int inner_material) {
  Primitive g;
  g.type = PrimitiveType::kGantry;
  g.pose = pose;
  g.size = Vec3d(1.0, 1.0, 0.3);
  g.hole_radius = 0.4;
  g.material = 0;
  g.inner_material = inner_material;
  g.instance = 4;
  return g;
}

TEST(RenderTest, GantryBoreShowsWhatIsBehindAndFaceIsSolid) {
  Scene s = SceneWithGrey();
  Material inner;
  inner.name = "bore";
  const int inner_id = s.AddMaterial(inner);
  s.primitives.push_back(Gantry(Translation(0, 0, 3.0), inner_id));
  s.AddBox(Translation(0, 0, 5.1), Vec3d(3, 3, 0.1), 0, 9);  // wall behind
  const RenderOptions o = Options();
  const RenderResult r = Render(s, o);
  // Through the hole: the wall.
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 5.0, kDepthTolM);
  EXPECT_EQ(InstanceAt(r, kCu, kCv), 9);
  // On the face outside the hole: the gantry at z = 2.7.
  const Vec2d face = *o.camera.Project(Vec3d(0.6, 0.0, 2.7));
  const int u = static_cast<int>(std::lround(face.x()));
  EXPECT_NEAR(DepthAt(r, u, kCv), 2.7, kDepthTolM);
  EXPECT_EQ(InstanceAt(r, u, kCv), 4);
  // Same answers from CastRay.
  auto through = CastRay(s, Vec3d::Zero(), Vec3d::UnitZ());
  ASSERT_TRUE(through.has_value());
  EXPECT_EQ(through->instance, 9);
  auto at_face = CastRay(s, Vec3d::Zero(), Vec3d(0.6, 0, 2.7));
  ASSERT_TRUE(at_face.has_value());
  EXPECT_EQ(at_face->instance, 4);
  EXPECT_EQ(at_face->material, 0);
  EXPECT_NEAR(at_face->t, Vec3d(0.6, 0, 2.7).norm(), 1e-9);
}

TEST(RenderTest, GantryInnerWallUsesInnerMaterialAndFacesTheAxis) {
  Scene s = SceneWithGrey();
  Material inner;
  inner.name = "bore";
  const int inner_id = s.AddMaterial(inner);
  // Ray from the side into the bore opening, hitting the inner wall.
  s.primitives.push_back(Gantry(Translation(0, 0, 3.0), inner_id));
  const Vec3d origin(0, 0, 0);
  const Vec3d dir = Vec3d(0.135, 0, 1.0).normalized();  // enters the bore, meets its wall at x=0.4
  auto hit = CastRay(s, origin, dir);
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->material, inner_id);
  EXPECT_NEAR(std::hypot(hit->point.x(), hit->point.y()), 0.4, 1e-9);
  EXPECT_GT(hit->point.z(), 2.7);
  EXPECT_LT(hit->point.z(), 3.3);
  EXPECT_LT(hit->normal.x(), -0.99);  // towards the axis
  // A ray from inside the bore outwards hits the inner wall too.
  auto from_inside = CastRay(s, Vec3d(0, 0, 3.0), Vec3d(0, 1, 0));
  ASSERT_TRUE(from_inside.has_value());
  EXPECT_NEAR(from_inside->t, 0.4, 1e-9);
  EXPECT_EQ(from_inside->material, inner_id);
}

SdfBlob OneCapsuleBlob(const Vec3d& a, const Vec3d& b, double r, int instance) {
  SdfBlob blob;
  BlobPart part;
  part.a = a;
  part.b = b;
  part.radius = r;
  blob.parts.push_back(part);
  blob.material = 0;
  blob.instance = instance;
  return blob;
}

TEST(RenderTest, SinglePartBlobMatchesCapsuleDepth) {
  const Vec3d a(-0.1, 0.02, 1.5), b(0.1, -0.01, 1.45);
  const double radius = 0.03;
  Scene blob_scene = SceneWithGrey();
  blob_scene.blobs.push_back(OneCapsuleBlob(a, b, radius, 5));
  Scene cap_scene = SceneWithGrey();
  cap_scene.AddCapsule(a, b, radius, 0, 5);
  const RenderResult rb = Render(blob_scene, Options(320, 240));
  const RenderResult rc = Render(cap_scene, Options(320, 240));
  int both = 0, mismatched = 0;
  double worst = 0;
  for (int v = 0; v < rb.depth_m.rows; ++v)
    for (int u = 0; u < rb.depth_m.cols; ++u) {
      const float db = DepthAt(rb, u, v), dc = DepthAt(rc, u, v);
      if (db > 0 && dc > 0) {
        ++both;
        worst = std::max(worst, static_cast<double>(std::abs(db - dc)));
      } else if ((db > 0) != (dc > 0)) {
        ++mismatched;
      }
    }
  EXPECT_GT(both, 300);
  EXPECT_LT(worst, kBlobTolM);
  EXPECT_LE(mismatched, 2);
  EXPECT_EQ(InstanceAt(rb, 2 * kCu, 2 * kCv), 5);
}

TEST(RenderTest, SingleEllipsoidBlobMatchesEllipsoidDepth) {
  Scene blob_scene = SceneWithGrey();
  SdfBlob blob;
  BlobPart part;
  part.ellipsoid = true;
  part.pose = Pose(20, Vec3d(0.01, 0, 1.2));
  part.radii = Vec3d(0.05, 0.03, 0.02);
  blob.parts.push_back(part);
  blob.instance = 6;
  blob_scene.blobs.push_back(blob);
  Scene ell_scene = SceneWithGrey();
  ell_scene.AddEllipsoid(part.pose, part.radii, 0, 6);
  const RenderResult rb = Render(blob_scene, Options(320, 240));
  const RenderResult re = Render(ell_scene, Options(320, 240));
  // The ellipsoid field is a bound, exact on the surface: depths agree where both hit.
  double worst = 0;
  int both = 0;
  for (int v = 0; v < rb.depth_m.rows; ++v)
    for (int u = 0; u < rb.depth_m.cols; ++u) {
      const float db = DepthAt(rb, u, v), de = DepthAt(re, u, v);
      if (db > 0 && de > 0) {
        ++both;
        worst = std::max(worst, static_cast<double>(std::abs(db - de)));
      }
    }
  EXPECT_GT(both, 100);
  EXPECT_LT(worst, kBlobTolM);
}

TEST(RenderTest, SmoothUnionIsBelowMinimumOfParts) {
  SdfBlob blob;
  blob.smooth_m = 0.01;
  for (int i = 0; i < 3; ++i) {
    BlobPart p;
    p.a = Vec3d(0.02 * i, 0, 1.0);
    p.b = Vec3d(0.02 * i + 0.01, 0.05, 1.0);
    p.radius = 0.008;
    p.material = i == 2 ? 1 : -1;
    blob.parts.push_back(p);
  }
  BlobPart e;
  e.ellipsoid = true;
  e.pose = Translation(0.02, -0.02, 1.0);
  e.radii = Vec3d(0.03, 0.015, 0.01);
  blob.parts.push_back(e);
  Rng rng(11);
  for (int i = 0; i < 2000; ++i) {
    const Vec3d p(rng.Uniform(-0.05, 0.1), rng.Uniform(-0.05, 0.1), rng.Uniform(0.95, 1.05));
    double min_part = 1e9;
    for (const BlobPart& part : blob.parts) {
      SdfBlob single;
      single.parts.push_back(part);
      min_part = std::min(min_part, BlobDistance(single, p));
    }
    const double d = BlobDistance(blob, p);
    EXPECT_LE(d, min_part + 1e-12);
    // Each polynomial smooth-min step lowers by at most k/4.
    EXPECT_GE(d, min_part - (blob.parts.size() - 1) * blob.smooth_m / 4 - 1e-12);
  }
  // Nearest part's material: next to part 2 (material 1), far from the others.
  int mat = -5;
  BlobDistance(blob, Vec3d(0.05, 0.06, 1.0), &mat);
  EXPECT_EQ(mat, 1);
  BlobDistance(blob, Vec3d(-0.01, 0.0, 1.0), &mat);
  EXPECT_EQ(mat, 0);
  EXPECT_TRUE(std::isinf(BlobDistance(SdfBlob(), Vec3d::Zero())));
}

TEST(RenderTest, BlobDepthIsAtMostEachPartsDepth) {
  SdfBlob blob;
  blob.smooth_m = 0.01;
  blob.instance = 3;
  BlobPart p1, p2;
  p1.a = Vec3d(-0.06, 0, 1.0);
  p1.b = Vec3d(0.0, 0.0, 1.0);
  p1.radius = 0.015;
  p2.a = Vec3d(0.0, 0.0, 1.0);
  p2.b = Vec3d(0.03, 0.05, 1.02);
  p2.radius = 0.012;
  blob.parts = {p1, p2};
  Scene s = SceneWithGrey();
  s.blobs.push_back(blob);
  const RenderResult rb = Render(s, Options(320, 240));
  int checked = 0;
  for (const BlobPart& part : blob.parts) {
    Scene cs = SceneWithGrey();
    cs.AddCapsule(part.a, part.b, part.radius, 0, 3);
    const RenderResult rc = Render(cs, Options(320, 240));
    for (int v = 0; v < rc.depth_m.rows; ++v)
      for (int u = 0; u < rc.depth_m.cols; ++u) {
        const float dc = DepthAt(rc, u, v);
        if (dc <= 0) continue;
        const float db = DepthAt(rb, u, v);
        ASSERT_GT(db, 0) << "blob must cover every part pixel " << u << "," << v;
        EXPECT_LE(db, dc + 5e-5);
        ++checked;
      }
  }
  EXPECT_GT(checked, 200);
}

TEST(RenderTest, InstanceIdsAndOcclusionOrder) {
  Scene s = SceneWithGrey();
  Primitive near, far;
  near.type = far.type = PrimitiveType::kSphere;
  near.pose = Translation(0, 0, 1.5);
  near.size.x() = 0.1;
  near.instance = 11;
  far.pose = Translation(0.15, 0, 2.5);
  far.size.x() = 0.3;
  far.instance = 12;
  // Far one first in the list: order in the scene must not matter.
  s.primitives.push_back(far);
  s.primitives.push_back(near);
  const RenderOptions o = Options();
  const RenderResult r = Render(s, o);
  EXPECT_EQ(InstanceAt(r, kCu, kCv), 11);
  EXPECT_NEAR(DepthAt(r, kCu, kCv), 1.4, kDepthTolM);
  const Vec2d far_only = *o.camera.Project(Vec3d(0.35, 0, 2.5));
  EXPECT_EQ(InstanceAt(r, static_cast<int>(far_only.x()), kCv), 12);
  EXPECT_EQ(InstanceAt(r, 2, 2), 0);
  EXPECT_EQ(DepthAt(r, 2, 2), 0.0f);
}

TEST(RenderTest, DropoutBufferCarriesMaterialValue) {
  Scene s = SceneWithGrey();
  Material black;
  black.depth_dropout = 0.6f;
  const int m = s.AddMaterial(black);
  s.AddBox(Translation(0, 0, 2), Vec3d(0.2, 0.2, 0.1), m, 1);
  const RenderResult r = Render(s, Options());
  EXPECT_FLOAT_EQ(r.dropout.at<float>(kCv, kCu), 0.6f);
  EXPECT_FLOAT_EQ(r.dropout.at<float>(2, 2), 0.0f);
}

TEST(RenderTest, PointLightLambertFalloffMatchesFormula) {
  Scene s = SceneWithGrey();
  s.AddBox(Translation(0, 0, 2.05), Vec3d(5, 5, 0.05), 0, 1);  // plane z = 2, normal -z
  Light l;
  l.position = Vec3d(0.3, -0.2, 1.0);
  l.color = Vec3f(1.0f, 0.8f, 0.6f);
  l.intensity = 2.0f;
  s.lights.push_back(l);
  const RenderOptions o = Options();
  const RenderResult r = Render(s, o);
  for (const Vec2d& px : {Vec2d(80, 60), Vec2d(10, 100), Vec2d(150, 5), Vec2d(120, 70)}) {
    const int u = static_cast<int>(px.x()), v = static_cast<int>(px.y());
    const Vec3d p = o.camera.BackProject(Vec2d(u, v), DepthAt(r, u, v));
    const Vec3d to_l = l.position - p;
    const double cos_i = Vec3d(0, 0, -1).dot(to_l.normalized());
    const double e = l.intensity * cos_i / to_l.squaredNorm();
    const cv::Vec3f c = r.radiance.at<cv::Vec3f>(v, u);  // B G R
    EXPECT_NEAR(c[2], 0.5 * 1.0 * e, 1e-5 * e) << u << "," << v;
    EXPECT_NEAR(c[1], 0.5 * 0.8 * e, 1e-5 * e);
    EXPECT_NEAR(c[0], 0.5 * 0.6 * e, 1e-5 * e);
  }
}

TEST(RenderTest, ShadowRemovesExactlyTheOccludedLightsShare) {
  Scene s = SceneWithGrey();
  s.ambient = Vec3f(0.1f, 0.1f, 0.1f);
  s.AddBox(Translation(0, 0, 2.05), Vec3d(5, 5, 0.05), 0, 1);  // plane z = 2
  Primitive ball;
  ball.type = PrimitiveType::kSphere;
  ball.pose = Translation(0, 0, 1.5);
  ball.size.x() = 0.05;
  ball.instance = 2;
  s.primitives.push_back(ball);
  Light a, b;
  a.position = Vec3d(0.4, 0, 1.0);  // its shadow of the ball falls at x = -0.4 on the plane
  a.intensity = 1.0f;
  b.position = Vec3d(0, 0.5, 0.5);
  b.intensity = 0.5f;
  b.casts_shadow = false;
  s.lights = {a, b};
  const RenderOptions o = Options();
  const RenderResult with = Render(s, o);
  RenderOptions no_shadow = o;
  no_shadow.shadows = false;
  const RenderResult without = Render(s, no_shadow);
  const Vec2d px = *o.camera.Project(Vec3d(-0.4, 0, 2.0));
  const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
  ASSERT_EQ(InstanceAt(with, u, v), 1);
  const Vec3d p = o.camera.BackProject(Vec2d(u, v), DepthAt(with, u, v));
  const Vec3d to_a = a.position - p;
  const double share = 0.5 * a.intensity * Vec3d(0, 0, -1).dot(to_a.normalized()) /
                       to_a.squaredNorm();
  const float lit = without.radiance.at<cv::Vec3f>(v, u)[1];
  const float shadowed = with.radiance.at<cv::Vec3f>(v, u)[1];
  EXPECT_NEAR(lit - shadowed, share, 1e-6);
  // Outside the shadow nothing changes.
  EXPECT_EQ(with.radiance.at<cv::Vec3f>(5, 5), without.radiance.at<cv::Vec3f>(5, 5));
  // The ball itself is lit on its light side (a convex object does not shadow itself).
  const Vec2d lit_side = *o.camera.Project(Vec3d(0.03, 0, 1.46));
  const int lu = static_cast<int>(std::lround(lit_side.x()));
  EXPECT_EQ(InstanceAt(with, lu, kCv), 2);
  EXPECT_EQ(with.radiance.at<cv::Vec3f>(kCv, lu), without.radiance.at<cv::Vec3f>(kCv, lu));
}

TEST(RenderTest, BlobCastsShadowOnPlane) {
  Scene s = SceneWithGrey();
  s.AddBox(Translation(0, 0, 2.05), Vec3d(5, 5, 0.05), 0, 1);
  s.blobs.push_back(OneCapsuleBlob(Vec3d(-0.05, 0, 1.5), Vec3d(0.05, 0, 1.5), 0.03, 2));
  Light a;
  a.position = Vec3d(0.4, 0, 1.0);
  s.lights = {a};
  const RenderOptions o = Options();
  const RenderResult r = Render(s, o);
  const Vec2d px = *o.camera.Project(Vec3d(-0.4, 0, 2.0));
  const int u = static_cast<int>(std::lround(px.x())), v = static_cast<int>(std::lround(px.y()));
  EXPECT_EQ(r.radiance.at<cv::Vec3f>(v, u)[1], 0.0f);   // ambient 0: black in the shadow
  EXPECT_GT(r.radiance.at<cv::Vec3f>(v + 25, u)[1], 0.0f);  // lit beside it
}

TEST(RenderTest, SubsurfaceWrapLightsBeyondTheTerminator) {
  Scene s = SceneWithGrey();
  Material skin = s.materials[0];
  skin.subsurface = 0.5f;
  const int skin_id = s.AddMaterial(skin);
  Primitive ball;
  ball.type = PrimitiveType::kSphere;
  ball.pose = Translation(0, 0, 2.0);
  ball.size.x() = 0.3;
  ball.material = 0;
  ball.instance = 1;
  s.primitives.push_back(ball);
  Light l;
  l.position = Vec3d(5, 0, 2.0);  // lights the +x half
  s.lights = {l};
  const RenderOptions o = Options();
  const Vec2d px = *o.camera.Project(Vec3d(-0.1, 0, 2.0 - std::sqrt(0.09 - 0.01)));
  const int u = static_cast<int>(std::lround(px.x()));
  EXPECT_EQ(Render(s, o).radiance.at<cv::Vec3f>(kCv, u)[1], 0.0f);
  s.primitives[0].material = skin_id;
  EXPECT_GT(Render(s, o).radiance.at<cv::Vec3f>(kCv, u)[1], 0.0f);
}

TEST(RenderTest, SpecularHighlightOnShinyMaterial) {
  Scene s = SceneWithGrey();
  Material glove = s.materials[0];
  glove.specular = 0.5f;
  glove.shininess = 40.0f;
  s.AddMaterial(glove);
  s.AddBox(Translation(0, 0, 2.05), Vec3d(5, 5, 0.05), 0, 1);
  Light l;
  l.position = Vec3d(0, 0, 0.5);  // mirror point at the image centre
  s.lights = {l};
  const RenderOptions o = Options();
  const float matte = Render(s, o).radiance.at<cv::Vec3f>(kCv, kCu)[1];
  s.primitives[0].material = 1;
  const RenderResult shiny = Render(s, o);
  const float at_mirror = shiny.radiance.at<cv::Vec3f>(kCv, kCu)[1];
  const double e = 1.0 / (1.5 * 1.5);
  EXPECT_NEAR(at_mirror - matte, 0.5 * e, 1e-5);
  // The highlight is narrow: 40 px away it has mostly gone.
  const float off = shiny.radiance.at<cv::Vec3f>(kCv, kCu + 40)[1];
  EXPECT_LT(off, matte + 0.1 * 0.5 * e);
}

TEST(RenderTest, EmissiveAddsAlbedoTimesStrength) {
  Scene s = SceneWithGrey();
  s.materials[0].emissive = 0.2f;
  s.AddBox(Translation(0, 0, 2.05), Vec3d(5, 5, 0.05), 0, 1);
  const RenderResult r = Render(s, Options());
  EXPECT_NEAR(r.radiance.at<cv::Vec3f>(kCv, kCu)[0], 0.5 * 0.2, 1e-6);
}

Scene TexturedScene() {
  Scene s = SceneWithGrey();
  s.ambient = Vec3f(1, 1, 1);
  const Texture kinds[] = {Texture::kNoise, Texture::kFolds, Texture::kTiles, Texture::kChecker};
  for (int i = 0; i < 4; ++i) {
    Material m;
    m.albedo = Vec3f(0.8f, 0.6f, 0.4f);
    m.albedo2 = Vec3f(0.1f, 0.1f, 0.1f);
    m.texture = kinds[i];
    m.texture_amp = 0.5f;
    m.texture_scale_m = 0.05f;
    const int id = s.AddMaterial(m);
    s.AddBox(Pose(10.0 * i, Vec3d(-0.45 + 0.3 * i, 0, 2.0)), Vec3d(0.14, 0.4, 0.05), id, i + 1);
  }
  return s;
}

TEST(RenderTest, TexturesAreDeterministicAndVary) {
  const Scene s = TexturedScene();
  const RenderResult a = Render(s, Options());
  const RenderResult b = Render(s, Options());
  EXPECT_EQ(cv::norm(a.radiance, b.radiance, cv::NORM_INF), 0.0);
  // Each textured box shows more than one albedo.
  for (int inst = 1; inst <= 4; ++inst) {
    cv::Mat g;
    cv::extractChannel(a.radiance, g, 1);
    double lo, hi;
    cv::minMaxLoc(g, &lo, &hi, nullptr, nullptr, a.instance == inst);
    EXPECT_GT(hi - lo, 0.05) << "instance " << inst;
  }
}

TEST(RenderTest, CheckerAlternatesBetweenItsTwoColours) {
  Material m;
  m.texture = Texture::kChecker;
  m.albedo = Vec3f(1, 1, 1);
  m.albedo2 = Vec3f(0, 0, 0);
  m.texture_scale_m = 0.1f;
  const Vec3d n(0, 0, 1);
  EXPECT_EQ(MaterialAlbedo(m, Vec3d::Zero(), Vec3d(0.05, 0.05, 0), n), m.albedo);
  EXPECT_EQ(MaterialAlbedo(m, Vec3d::Zero(), Vec3d(0.15, 0.05, 0), n), m.albedo2);
  EXPECT_EQ(MaterialAlbedo(m, Vec3d::Zero(), Vec3d(0.15, 0.15, 0), n), m.albedo);
  // The coordinate along the normal does not matter (a face at a cell boundary stays clean).
  EXPECT_EQ(MaterialAlbedo(m, Vec3d::Zero(), Vec3d(0.05, 0.05, 0.1), n), m.albedo);
  Material tiles = m;
  tiles.texture = Texture::kTiles;
  EXPECT_EQ(MaterialAlbedo(tiles, Vec3d::Zero(), Vec3d(0.1, 0.05, 0), n), tiles.albedo2);  // grout
  // Value noise is a pure function of the point.
  Material noise = m;
  noise.texture = Texture::kNoise;
  noise.texture_amp = 1.0f;
  const Vec3d p(0.123, 0.456, 0.789);
  EXPECT_EQ(MaterialAlbedo(noise, p, p, n), MaterialAlbedo(noise, p, p, n));
}

Scene BusyScene() {
  Scene s = TexturedScene();
  s.ambient = Vec3f(0.05f, 0.05f, 0.05f);
  s.AddBox(Translation(0, 0, 3.0), Vec3d(4, 4, 0.05), 0, 20);
  s.AddCapsule(Vec3d(-0.3, 0.2, 1.6), Vec3d(0.3, 0.1, 1.7), 0.06, 1, 21);
  Primitive g = Gantry(Translation(0.2, -0.1, 2.6), 2);
  s.primitives.push_back(g);
  SdfBlob hand;
  hand.instance = 22;
  hand.material = 3;
  for (int f = 0; f < 5; ++f) {
    BlobPart p;
    p.a = Vec3d(0.0, -0.05, 1.2);
    p.b = Vec3d(-0.04 + 0.02 * f, -0.12, 1.18);
    p.radius = 0.008;
    p.material = f == 0 ? 4 : -1;
    hand.parts.push_back(p);
  }
  BlobPart palm;
  palm.ellipsoid = true;
  palm.pose = Translation(0, -0.04, 1.2);
  palm.radii = Vec3d(0.04, 0.03, 0.015);
  hand.parts.push_back(palm);
  s.blobs.push_back(hand);
  Light l1, l2;
  l1.position = Vec3d(0.5, -1.0, 0.5);
  l1.intensity = 2;
  l2.position = Vec3d(-0.6, -0.4, 1.0);
  l2.color = Vec3f(1.0f, 0.9f, 0.7f);
  s.lights = {l1, l2};
  return s;
}

TEST(RenderTest, ThreadCountDoesNotChangeTheBytes) {
  const Scene s = BusyScene();
  RenderOptions o = Options(203, 157, 70.0);  // odd size: partial tiles
  o.camera.distortion = {-0.1, 0.02, 0.001, -0.0005, 0.0};
  o.threads = 1;
  const RenderResult a = Render(s, o);
  for (int threads : {2, 3, 7}) {
    o.threads = threads;
    const RenderResult b = Render(s, o);
    EXPECT_EQ(cv::norm(a.radiance, b.radiance, cv::NORM_INF), 0.0) << threads;
    EXPECT_EQ(cv::norm(a.depth_m, b.depth_m, cv::NORM_INF), 0.0) << threads;
    EXPECT_EQ(cv::norm(a.instance, b.instance, cv::NORM_INF), 0.0) << threads;
    EXPECT_EQ(cv::norm(a.normal, b.normal, cv::NORM_INF), 0.0) << threads;
  }
  EXPECT_GT(cv::countNonZero(a.instance == 22), 50);  // the hand is on screen
}

// Reference: every pixel by brute force with CastRay along PinholeCamera::Ray (no tiles, no
// culling). Tile binning, culling and Newton undistortion must not change what is seen.
TEST(RenderTest, MatchesBruteForceCastRayWithDistortion) {
  const Scene s = BusyScene();
  RenderOptions o = Options(97, 75, 80.0);
  o.camera.distortion = {-0.2, 0.04, 0.002, -0.001, 0.0};
  o.world_from_camera = Pose(4, Vec3d(0.02, -0.03, 0.01));
  o.shadows = false;
  const RenderResult r = Render(s, o);
  int mismatches = 0;
  for (int v = 0; v < 75; ++v)
    for (int u = 0; u < 97; ++u) {
      const Vec3d ray_cam = o.camera.Ray(Vec2d(u, v));
      const Vec3d dir = o.world_from_camera.linear() * ray_cam;
      const auto hit = CastRay(s, o.world_from_camera.translation(), dir);
      const int inst = hit ? hit->instance : 0;
      if (inst != InstanceAt(r, u, v)) {
        ++mismatches;
        continue;
      }
      if (!hit) continue;
      const double z = hit->t * ray_cam.z();
      EXPECT_NEAR(DepthAt(r, u, v), z, kFloatTolM + (inst == 22 ? kBlobTolM : 0.0)) << u << "," << v;
    }
  EXPECT_LE(mismatches, 2);  // sphere-tracing silhouettes may differ by a pixel
}

TEST(RenderTest, DistortionMovesObjectsWherePinholeCameraProjects) {
  RenderOptions o = Options(320, 240, 90.0);
  o.camera.distortion = {-0.25, 0.05, 0.001, 0.0, 0.0};
  const std::vector<Vec3d> centres = {Vec3d(0.7, 0.5, 1.0), Vec3d(-0.8, -0.45, 1.0),
                                      Vec3d(0.2, -0.6, 1.0)};
  Scene s = SceneWithGrey();
  for (size_t i = 0; i < centres.size(); ++i) {
    Primitive ball;
    ball.type = PrimitiveType::kSphere;
    ball.pose = Translation(centres[i].x(), centres[i].y(), centres[i].z());
    ball.size.x() = 0.03;
    ball.instance = static_cast<int>(i) + 1;
    s.primitives.push_back(ball);
  }
  const RenderResult r = Render(s, o);
  for (size_t i = 0; i < centres.size(); ++i) {
    const cv::Moments mo = cv::moments(r.instance == static_cast<int>(i) + 1, true);
    ASSERT_GT(mo.m00, 10);
    const Vec2d centroid(mo.m10 / mo.m00, mo.m01 / mo.m00);
    const Vec2d expected = *o.camera.Project(centres[i]);
    PinholeCamera ideal = o.camera;
    ideal.distortion = Distortion();
    const Vec2d undistorted = *ideal.Project(centres[i]);
    EXPECT_GT((expected - undistorted).norm(), 5.0);  // the distortion matters here
    EXPECT_LT((centroid - expected).norm(), 0.35) << "ball " << i;
  }
}

TEST(RenderTest, GantryBoreWallSeenThroughTheOpeningUsesInnerMaterial) {
  Scene s = SceneWithGrey();
  Material inner;
  inner.name = "bore";
  inner.depth_dropout = 0.9f;  // marks inner-wall pixels in the dropout buffer
  const int inner_id = s.AddMaterial(inner);
  s.primitives.push_back(Gantry(Pose(12, Vec3d(0, 0, 3.0)), inner_id));
  s.AddBox(Translation(0, 0, 5.1), Vec3d(3, 3, 0.1), 0, 9);
  const RenderResult r = Render(s, Options(320, 240, 60.0));
  int wall = 0;
  for (int v = 0; v < 240; ++v)
    for (int u = 0; u < 320; ++u) {
      if (r.dropout.at<float>(v, u) != 0.9f) continue;
      ++wall;
      // Inner-wall pixels lie inside the gantry's slab (local |z| <= 0.3) at the bore radius.
      const Vec3d p = Options(320, 240, 60.0).camera.BackProject(Vec2d(u, v), DepthAt(r, u, v));
      const Vec3d q = Pose(12, Vec3d(0, 0, 3.0)).inverse() * p;
      EXPECT_NEAR(std::hypot(q.x(), q.y()), 0.4, 2e-3) << u << "," << v;
      EXPECT_LE(std::abs(q.z()), 0.3 + 1e-3);
      EXPECT_EQ(InstanceAt(r, u, v), 4);
    }
  EXPECT_GT(wall, 200);
}

TEST(RenderTest, RayCacheGivesTheSameBytes) {
  const Scene s = BusyScene();
  RenderOptions o = Options(203, 157, 70.0);
  o.camera.distortion = {-0.15, 0.03, 0.001, -0.0005, 0.0};
  const RenderResult plain = Render(s, o);
  o.rays = std::make_shared<const CameraRays>(o.camera);
  ASSERT_TRUE(o.rays->Matches(o.camera));
  const RenderResult cached = Render(s, o);
  EXPECT_EQ(cv::norm(plain.radiance, cached.radiance, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(plain.depth_m, cached.depth_m, cv::NORM_INF), 0.0);
  // The cache's rays are PinholeCamera::Ray's.
  for (const Vec2d& px : {Vec2d(0, 0), Vec2d(101, 77), Vec2d(202, 156)}) {
    const Vec2d xn = o.rays->Normalized(static_cast<int>(px.x()), static_cast<int>(px.y()));
    const Vec3d ray = Vec3d(xn.x(), xn.y(), 1.0).normalized();
    EXPECT_LT((ray - o.camera.Ray(px)).norm(), 1e-9);
  }
  // A cache for another camera is ignored.
  RenderOptions other = o;
  other.camera.fx *= 1.01;
  EXPECT_FALSE(o.rays->Matches(other.camera));
  other.rays = o.rays;
  RenderOptions fresh = other;
  fresh.rays = nullptr;
  EXPECT_EQ(cv::norm(Render(s, other).depth_m, Render(s, fresh).depth_m, cv::NORM_INF), 0.0);
}

TEST(RenderTest, AdaptiveShadowsAgreeWithFullShadowsAlmostEverywhere) {
  const Scene s = BusyScene();
  RenderOptions o = Options(320, 240, 70.0);
  o.adaptive_shadows = false;
  const RenderResult full = Render(s, o);
  o.adaptive_shadows = true;
  const RenderResult adaptive = Render(s, o);
  cv::Mat diff;
  cv::absdiff(full.radiance, adaptive.radiance, diff);
  cv::Mat grey;
  cv::cvtColor(diff, grey, cv::COLOR_BGR2GRAY);
  const int differing = cv::countNonZero(grey > 1e-6);
  EXPECT_LT(differing, 0.005 * 320 * 240) << differing;
  EXPECT_EQ(cv::norm(full.depth_m, adaptive.depth_m, cv::NORM_INF), 0.0);
}

TEST(RenderTest, CastRayIgnoresInstance) {
  Scene s = SceneWithGrey();
  s.AddBox(Translation(0, 0, 3.05), Vec3d(2, 2, 0.05), 0, 1);
  s.blobs.push_back(OneCapsuleBlob(Vec3d(-0.1, 0, 1.0), Vec3d(0.1, 0, 1.0), 0.03, 5));
  auto hit = CastRay(s, Vec3d::Zero(), Vec3d(0, 0, 2.0));
  ASSERT_TRUE(hit.has_value());
  EXPECT_EQ(hit->instance, 5);
  EXPECT_NEAR(hit->t, 0.97, kBlobTolM);
  EXPECT_LT(hit->normal.z(), -0.99);
  auto through = CastRay(s, Vec3d::Zero(), Vec3d(0, 0, 2.0), /*ignore_instance=*/5);
  ASSERT_TRUE(through.has_value());
  EXPECT_EQ(through->instance, 1);
  EXPECT_NEAR(through->t, 3.0, 1e-9);
  EXPECT_FALSE(CastRay(s, Vec3d::Zero(), Vec3d(0, 0, -1)).has_value());
  EXPECT_FALSE(CastRay(s, Vec3d::Zero(), Vec3d::Zero()).has_value());
}

TEST(RenderTest, CameraPoseIsHonoured) {
  // Ceiling camera 2 m above a floor (world y up), looking down: depth to the floor = 2 m.
  Scene s = SceneWithGrey();
  s.AddBox(Translation(0, -1.05, 0), Vec3d(5, 0.05, 5), 0, 1);  // floor top at y = -1
  RenderOptions o = Options();
  Eigen::Matrix3d r;
  r.col(0) = Vec3d(1, 0, 0);   // camera x = world x
  r.col(1) = Vec3d(0, 0, 1);   // camera y (down in the image) = world z
  r.col(2) = Vec3d(0, -1, 0);  // camera z (forward) = world -y
  o.world_from_camera = MakeIsometry(r, Vec3d(0, 1.0, 0));
  const RenderResult res = Render(s, o);
  EXPECT_NEAR(DepthAt(res, kCu, kCv), 2.0, kDepthTolM);
  EXPECT_NEAR(DepthAt(res, 10, 10), 2.0, kDepthTolM);  // z, not ray length
  const cv::Vec3f n = res.normal.at<cv::Vec3f>(kCv, kCu);
  EXPECT_NEAR(n[2], -1.0f, 1e-6);
  EXPECT_NEAR(res.view_cos.at<float>(kCv, kCu), 1.0f, 1e-6);
}

}  // namespace
}  // namespace gpos::sim
