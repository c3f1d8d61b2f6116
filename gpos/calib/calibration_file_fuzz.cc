// libFuzzer target for the calibration file parser (SAFETY 20). Clang only (gpos/calib/CMakeLists.txt):
//   build-clang/gpos/calib/gpos_fuzz_calibration_file -max_total_time=60 corpus/
// Whatever the bytes, ParseCalibration returns a Status (never crashes, throws or hangs), and what it
// accepts survives a save/parse round trip.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "gpos/calib/calibration_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  auto c = gpos::calib::ParseCalibration(text, "fuzz.json");
  if (c.ok()) {
    auto again = gpos::calib::CalibrationFromJson(gpos::calib::CalibrationToJson(*c), "fuzz.json (again)");
    if (!again.ok()) std::abort();
  }
  return 0;
}
