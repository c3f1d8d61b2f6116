// gpos/sim/sim.cc: anchor translation unit for the sim library.
namespace gpos::sim {
int SimLibraryVersion() { return 1; }
}  // namespace gpos::sim
