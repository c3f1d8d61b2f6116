// gpos/sim/room_build.h: turns a SceneSpec into renderable geometry and remembers what is where.
//
// Instance ids in the rendered instance buffer:
//   0 room (floor, walls, gantry, clutter) | 1 table | 2 coil | 3 panel on the table (calibration board)
//   10 patient body, 11 patient left hand, 12 patient right hand
//   20 + 10 t technician t's body, 21 + 10 t its left hand, 22 + 10 t its right hand
#pragma once

#include <optional>
#include <vector>

#include "gpos/sim/twin.h"

namespace gpos::sim {

inline constexpr int kInstanceTable = 1;
inline constexpr int kInstanceCoil = 2;
inline constexpr int kInstancePanel = 3;
inline int BodyInstance(int person) { return person < 0 ? 10 : 20 + 10 * person; }  // -1 = patient
inline int HandInstance(int person, int side) { return BodyInstance(person) + 1 + side; }

struct BuiltPerson {
  Role role = Role::kTechnician;
  int person = -1;  // -1 patient, else technician index
  BodyBuild build;
  std::array<Gesture, 2> gestures{};
};

struct BuiltScene {
  Scene scene;
  RoomLayout layout;
  std::vector<BuiltPerson> people;  // patient first, then technicians
};

BuiltScene BuildScene(const SceneSpec& spec);

}  // namespace gpos::sim

namespace gpos::sim {
// The raised wrist pose of a patient making an OK sign over the chest, ring toward the camera.
Isometry3d PatientOkWrist(const SceneSpec& spec, int side);
}  // namespace gpos::sim
