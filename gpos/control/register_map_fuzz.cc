// gpos/control/register_map_fuzz.cc: libFuzzer target (SAFETY 20) for what the table parses from
// the network: CheckRequest on whole frames, and the command / status decoders on register
// contents. Every input must give a value, never a crash, and the invariants below must hold.
// clang only (see CMakeLists.txt):
//   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Release
//   cmake --build build-fuzz --target gpos_fuzz_register_map
//   build-fuzz/bin/gpos_fuzz_register_map -max_total_time=60
// The same invariants run on a seeded random sweep in register_map_test.cc
// (CheckRequestTest.RandomFramesNeverBreakTheInvariants) in every build.
#include <cstdint>
#include <cstdlib>
#include <cstring>

#include "gpos/control/register_map.h"

namespace {
void Require(bool c) {
  if (!c) std::abort();
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace gpos::control;
  const ModbusRequest r = CheckRequest(data, size);
  switch (r.kind) {
    case ModbusRequest::Kind::kRead:
      Require(r.count >= 1 && r.count <= kMaxReadRegisters &&
              r.address + r.count <= kRegisterCount);
      break;
    case ModbusRequest::Kind::kWrite:
      Require(r.count >= 1 && r.count <= kMaxWriteRegisters);
      for (int a = r.address; a < r.address + r.count; ++a) Require(IsWritableRegister(a));
      break;
    case ModbusRequest::Kind::kException:
      Require(r.exception_code >= 1 && r.exception_code <= 3);
      break;
    case ModbusRequest::Kind::kMalformed:
      break;
  }
  // The same bytes as register contents.
  if (size >= sizeof(CommandRegisters)) {
    CommandRegisters cr;
    std::memcpy(cr.data(), data, sizeof(cr));
    const CommandBlock b = DecodeCommand(cr);
    Require(EncodeCommand(b) == cr);  // lossless
    (void)VerifyCommandMac("fuzz-key-0123456789abcdef", b);
  }
  if (size >= sizeof(StatusRegisters)) {
    StatusRegisters sr;
    std::memcpy(sr.data(), data, sizeof(sr));
    auto st = DecodeStatus(sr);
    if (st.ok()) {
      Require(st->limits.longitudinal_min_mm < st->limits.longitudinal_max_mm);
      auto again = DecodeStatus(EncodeStatus(*st));  // what decodes re-encodes and decodes
      Require(again.ok());
    }
  }
  return 0;
}
