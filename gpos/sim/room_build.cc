// gpos/sim/room_build.cc: room, gantry, table, coil, clutter, patient and technicians as
// primitives and blobs for the renderer.
#include "gpos/sim/room_build.h"

#include <cmath>

namespace gpos::sim {
namespace {

Material Mat(const std::string& name, const Vec3f& albedo, Texture tex = Texture::kNoise, float amp = 0.08f,
             float scale = 0.05f, float specular = 0.04f, float shininess = 16.f) {
  Material m;
  m.name = name;
  m.albedo = albedo;
  m.texture = tex;
  m.texture_amp = amp;
  m.texture_scale_m = scale;
  m.specular = specular;
  m.shininess = shininess;
  return m;
}

Vec3f GloveAlbedo(Glove g) {
  auto lin = [](double r, double gg, double b) {
    return Vec3f(std::pow(r, 2.2), std::pow(gg, 2.2), std::pow(b, 2.2));
  };
  switch (g) {
    case Glove::kWhite: return lin(0.92, 0.92, 0.90);
    case Glove::kBlue: return lin(0.30, 0.50, 0.88);
    case Glove::kPurple: return lin(0.52, 0.34, 0.78);
    case Glove::kBlack: return lin(0.07, 0.07, 0.08);
    case Glove::kGreen: return lin(0.35, 0.72, 0.55);
    case Glove::kNone: break;
  }
  return lin(0.8, 0.6, 0.5);
}

Isometry3d Translation(const Vec3d& t) {
  Isometry3d T = Isometry3d::Identity();
  T.translation() = t;
  return T;
}

BodyMaterials MakeBodyMaterials(Scene& scene, const Appearance& look, const std::string& who) {
  BodyMaterials m;
  Material skin = Mat(who + "_skin", look.skin, Texture::kNoise, 0.06f, 0.01f, 0.03f, 8.f);
  skin.subsurface = 0.35f;
  m.skin = scene.AddMaterial(skin);
  m.top = scene.AddMaterial(Mat(who + "_top", look.top, Texture::kFolds, 0.15f, 0.04f));
  m.bottom = scene.AddMaterial(Mat(who + "_bottom", look.bottom, Texture::kFolds, 0.15f, 0.05f));
  m.hair = scene.AddMaterial(Mat(who + "_hair", look.hair, Texture::kNoise, 0.25f, 0.005f, 0.1f, 20.f));
  m.shoes = scene.AddMaterial(Mat(who + "_shoes", look.shoes, Texture::kNone));
  int hand = m.skin;
  if (look.glove != Glove::kNone) {
    Material g = Mat(who + "_glove_" + GloveName(look.glove), GloveAlbedo(look.glove), Texture::kNoise,
                     0.03f, 0.01f, look.glove == Glove::kBlack ? 0.35f : 0.25f, 40.f);
    g.depth_dropout = look.glove == Glove::kBlack ? 0.45f : 0.02f;
    hand = scene.AddMaterial(g);
  }
  m.hand[0] = m.hand[1] = hand;
  m.sleeve_start_m = look.sleeve_start_m;
  return m;
}

void AddRoom(const SceneSpec& spec, const RoomLayout& L, Scene& scene) {
  const RoomSpec& r = spec.room;
  int floor = scene.AddMaterial(Mat("floor", r.floor_color, Texture::kTiles, 0.12f, 0.6f, 0.06f, 30.f));
  scene.materials[floor].albedo2 = r.floor_color * 0.6f;
  int wall = scene.AddMaterial(Mat("wall", r.wall_color, Texture::kNoise, 0.04f, 0.2f));
  int gantry = scene.AddMaterial(Mat("gantry", r.gantry_color, Texture::kNoise, 0.02f, 0.3f, 0.12f, 30.f));
  Material bore = Mat("bore", r.gantry_color * 0.9f, Texture::kNone);
  bore.emissive = r.bore_light;
  int bore_m = scene.AddMaterial(bore);
  int table = scene.AddMaterial(Mat("table", r.table_color, Texture::kNoise, 0.05f, 0.1f, 0.1f, 20.f));
  int mattress = scene.AddMaterial(Mat("sheet", r.sheet_color, Texture::kFolds, 0.12f, 0.06f));
  int coil = scene.AddMaterial(Mat("coil", r.coil_color, Texture::kNoise, 0.04f, 0.05f, 0.15f, 25.f));

  double fy = r.floor_y_m;
  // Floor and walls as large thin boxes.
  scene.AddBox(Translation(Vec3d(0, fy - 0.05, -2.0)), Vec3d(4.0, 0.05, 4.0), floor);
  scene.AddBox(Translation(Vec3d(0, fy + 1.5, -5.2)), Vec3d(4.0, 1.6, 0.05), wall);
  scene.AddBox(Translation(Vec3d(2.8, fy + 1.5, -2.0)), Vec3d(0.05, 1.6, 4.0), wall);
  scene.AddBox(Translation(Vec3d(-2.8, fy + 1.5, -2.0)), Vec3d(0.05, 1.6, 4.0), wall);
  // Gantry: a box around the isocentre with the bore along z.
  {
    Primitive g;
    g.type = PrimitiveType::kGantry;
    double half_depth = -r.gantry_face_z_m;
    double top = 1.15;
    double half_h = (top - fy) / 2;
    // The bore axis passes through the local origin, so centre the box vertically on y = 0 and
    // clip it at the floor by making it symmetric about the bore axis.
    g.pose = Translation(Vec3d(0, 0, 0));
    g.size = Vec3d(1.15, std::max(half_h, -fy), half_depth);
    g.hole_radius = r.bore_radius_m;
    g.material = gantry;
    g.inner_material = bore_m;
    scene.primitives.push_back(g);
  }
  // Table: mattress on a tabletop; the pedestal stands still while the top slides.
  {
    Vec3d c = 0.5 * (L.table_min + L.table_max);
    double top = L.table_max.y();
    double len = r.table_length_m;
    scene.AddBox(Translation(Vec3d(0, top - 0.035, c.z())), Vec3d(r.table_width_m / 2, 0.035, len / 2), mattress,
                 kInstanceTable);
    scene.AddBox(Translation(Vec3d(0, top - 0.09, c.z())), Vec3d(r.table_width_m / 2 + 0.02, 0.02, len / 2 + 0.02),
                 table, kInstanceTable);
    double ped_top = top - 0.11;
    scene.AddBox(Translation(Vec3d(0, 0.5 * (ped_top + fy), r.gantry_face_z_m - 1.25)),
                 Vec3d(0.22, 0.5 * (ped_top - fy), 0.55), table);
  }
  if (r.empty_table) {  // calibration views: nothing on the table
    scene.lights = r.lights;
    float amb = static_cast<float>(0.05 * r.light_level + 0.002);
    scene.ambient = Vec3f(amb, amb, amb);
    return;
  }
  // Coil.
  const Vec3d& cc = L.coil_centre_world;
  switch (r.coil) {
    case CoilType::kHead: {
      Isometry3d T = Translation(Vec3d(0, cc.y() - 0.14, cc.z()));
      scene.AddCylinder(T, 0.15, 0.14, coil, kInstanceCoil);
      break;
    }
    case CoilType::kKnee: {
      Isometry3d T = Translation(Vec3d(cc.x(), cc.y() - 0.095, cc.z()));
      scene.AddCylinder(T, 0.095, 0.12, coil, kInstanceCoil);
      break;
    }
    case CoilType::kTorso: {
      Isometry3d T = Translation(Vec3d(0, cc.y() - 0.03, cc.z()));
      scene.AddEllipsoid(T, Vec3d(0.24, 0.035, 0.19), coil, kInstanceCoil);
      break;
    }
    case CoilType::kSpine: {
      Isometry3d T = Translation(Vec3d(0, L.table_max.y() + 0.005, cc.z()));
      scene.AddBox(T, Vec3d(0.21, 0.012, 0.38), coil, kInstanceCoil);
      break;
    }
  }
  // Clutter.
  for (const ClutterItem& it : r.clutter) {
    int m = scene.AddMaterial(Mat("clutter", it.color, Texture::kNoise, 0.08f, 0.05f));
    double top = L.table_max.y();
    Vec3d pelvis = L.world_from_pelvis.translation();
    double s = spec.patient.shape.height_m / 1.75;
    switch (it.kind) {
      case ClutterItem::kBlanket: {
        scene.materials[m].texture = Texture::kFolds;
        scene.materials[m].texture_amp = 0.2f;
        Isometry3d T = Translation(Vec3d(0, top + 0.09, pelvis.z() - 0.55 * s));
        scene.AddEllipsoid(T, Vec3d(0.26, 0.08, 0.42 * s), m);
        break;
      }
      case ClutterItem::kStrap: {
        double z = r.coil == CoilType::kKnee ? pelvis.z() - 0.2 * s : pelvis.z() - 0.05;
        Isometry3d T = Translation(Vec3d(0, top + 0.14, z));
        scene.AddBox(T, Vec3d(r.table_width_m / 2 + 0.01, 0.01, 0.03), m);
        break;
      }
      case ClutterItem::kCable: {
        Vec3d a = cc + Vec3d(0.12, -0.02, -0.05);
        Vec3d b = Vec3d(r.table_width_m / 2 + 0.02, top + 0.02, cc.z() - 0.25);
        Vec3d mid = 0.5 * (a + b) + Vec3d(0, 0.04, 0);
        scene.AddCapsule(a, mid, 0.006, m);
        scene.AddCapsule(mid, b, 0.006, m);
        scene.AddCapsule(b, Vec3d(b.x() + 0.02, r.floor_y_m + 0.3, b.z() - 0.3), 0.006, m);
        break;
      }
      case ClutterItem::kIvStand: {
        Vec3d base = it.pose.translation();
        scene.AddCapsule(base + Vec3d(0, 0.05, 0), base + Vec3d(0, 1.9, 0), 0.012, m);
        scene.AddCapsule(base + Vec3d(-0.15, 1.85, 0), base + Vec3d(0.15, 1.85, 0), 0.01, m);
        scene.AddCylinder(Isometry3d(Translation(base + Vec3d(0, 0.03, 0)) *
                                     Eigen::AngleAxisd(M_PI / 2, Vec3d::UnitX())),
                          0.25, 0.02, m);
        break;
      }
      case ClutterItem::kCart: {
        Vec3d base = it.pose.translation();
        scene.AddBox(Translation(base + Vec3d(0, it.size.y() + 0.1, 0)), it.size, m);
        break;
      }
      case ClutterItem::kPillow:
        break;
    }
  }
  // A pillow under the head (except with the head coil, which has its own cradle).
  if (r.coil != CoilType::kHead) {
    int m = scene.AddMaterial(Mat("pillow", r.sheet_color * 0.97f, Texture::kFolds, 0.1f, 0.05f));
    double s = spec.patient.shape.height_m / 1.75;
    Vec3d pelvis = L.world_from_pelvis.translation();
    scene.AddEllipsoid(Translation(Vec3d(0, L.table_max.y() + 0.03, pelvis.z() + 0.74 * s)),
                       Vec3d(0.2, 0.05, 0.14), m);
  }
  // Lights and ambient.
  scene.lights = r.lights;
  float amb = static_cast<float>(0.05 * r.light_level + 0.002);
  scene.ambient = Vec3f(amb, amb, amb);
}

}  // namespace

Isometry3d PatientOkWrist(const SceneSpec& spec, int side) {
  const PersonSpec& p = spec.patient;
  RoomLayout L = ComputeLayout(spec);
  Vec3d pelvis = L.world_from_pelvis.translation();
  double s = p.shape.height_m / 1.75;
  // The patient frame's +x is the patient's right (supine, head toward +z): the left hand rises
  // on the -x side.
  Vec3d ring(side == 0 ? -0.12 : 0.12, L.table_max.y() + 0.40, pelvis.z() + 0.35 * s);
  double yaw = side == 0 ? 0.3 : -0.3;
  return OkWristPose(p.hands[side].shape, p.hands[side].pose, ring, spec.room.T_scanner_from_camera.translation(),
                     yaw, 0.0);
}

BuiltScene BuildScene(const SceneSpec& spec) {
  BuiltScene out;
  out.layout = ComputeLayout(spec);
  AddRoom(spec, out.layout, out.scene);
  Rng geometry_rng(0x5eedULL);  // body geometry details are a function of the spec only
  // Patient.
  if (!spec.room.empty_table) {
    const PersonSpec& p = spec.patient;
    BodyMaterials m = MakeBodyMaterials(out.scene, p.look, "patient");
    std::array<HandPose, 2> poses = {p.hands[0].pose, p.hands[1].pose};
    BodyShape shape = p.shape;
    shape.hand = p.hands[1].shape;
    PatientOptions opt;
    for (int side = 0; side < 2; ++side) {
      opt.wrist_world[side] = p.hands[side].wrist_target;
      // A patient's OK hand is raised over the chest with the ring toward the camera.
      if (p.hands[side].gesture == Gesture::kOk && !opt.wrist_world[side]) opt.wrist_world[side] = PatientOkWrist(spec, side);
    }
    BuiltPerson bp;
    bp.role = Role::kPatient;
    bp.person = -1;
    bp.gestures = {p.hands[0].gesture, p.hands[1].gesture};
    bp.build = BuildPatient(out.scene, shape, out.layout.world_from_pelvis, p.arms, poses, m, BodyInstance(-1),
                            {HandInstance(-1, 0), HandInstance(-1, 1)}, geometry_rng, opt);
    out.people.push_back(std::move(bp));
  }
  // Technicians.
  for (size_t t = 0; t < spec.technicians.size(); ++t) {
    const PersonSpec& p = spec.technicians[t];
    BodyMaterials m = MakeBodyMaterials(out.scene, p.look, "tech" + std::to_string(t));
    std::array<HandPose, 2> poses = {p.hands[0].pose, p.hands[1].pose};
    std::array<std::optional<Isometry3d>, 2> wrists = {p.hands[0].wrist_target, p.hands[1].wrist_target};
    BodyShape shape = p.shape;
    shape.hand = p.hands[1].shape;
    int ti = static_cast<int>(t);
    BuiltPerson bp;
    bp.role = Role::kTechnician;
    bp.person = ti;
    bp.gestures = {p.hands[0].gesture, p.hands[1].gesture};
    bp.build = BuildTechnician(out.scene, shape, p.feet, p.yaw_rad, wrists, poses, m, BodyInstance(ti),
                               {HandInstance(ti, 0), HandInstance(ti, 1)}, geometry_rng);
    out.people.push_back(std::move(bp));
  }
  // A printed panel on the table top (calibration board), last so that nothing else changes.
  if (spec.room.panel && spec.room.panel->image) {
    const TablePanel& pn = *spec.room.panel;
    const ImageTexture& im = *pn.image;
    Material m = Mat("panel", Vec3f(0.8f, 0.8f, 0.8f), Texture::kImage, 0.f, 0.05f, 0.02f, 8.f);
    m.image = pn.image;
    const int mat = out.scene.AddMaterial(m);
    const Isometry3d pose =
        WorldFromTable(spec.room.table) * pn.table_from_panel *
        Translation(Vec3d(0.5 * im.extent_x_m, 0.5 * im.extent_y_m, 0.5 * pn.thickness_m));
    out.scene.AddBox(pose, Vec3d(0.5 * im.extent_x_m, 0.5 * im.extent_y_m, 0.5 * pn.thickness_m), mat,
                     kInstancePanel);
  }
  return out;
}

}  // namespace gpos::sim
