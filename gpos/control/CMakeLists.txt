# control: the table side of the system (docs/table-modbus.md). The TableController interface, its
# Modbus TCP adapter (client), a deterministic simulated patient table (TableModel) and that model
# behind a real Modbus TCP server. Knows nothing of images or neural networks: depends on core, plus
# libmodbus (linked privately; found with pkg-config, Debian package libmodbus-dev).
find_package(PkgConfig REQUIRED)
# GLOBAL: the imported target stays resolvable wherever gpos_control (a static library, whose
# private link dependencies travel with it) is linked, e.g. from apps/.
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET GLOBAL libmodbus)

gpos_add_component(gpos_control DEPS gpos_core TEST_DEPS PkgConfig::MODBUS Threads::Threads)
target_link_libraries(gpos_control PRIVATE PkgConfig::MODBUS Threads::Threads)

# Google Benchmark: exact timings of the Modbus round trips (stop latency) and the model step.
gpos_add_benchmark(gpos_bench_control SRCS control_bench.cc DEPS gpos_control Threads::Threads)

# libFuzzer target (SAFETY 20) for the network-facing parsers (register_map_fuzz.cc); clang only.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(gpos_fuzz_register_map register_map_fuzz.cc register_map.cc table_types.cc)
  target_link_libraries(gpos_fuzz_register_map PRIVATE gpos_core)
  target_compile_options(gpos_fuzz_register_map PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(gpos_fuzz_register_map PRIVATE -fsanitize=fuzzer,address,undefined)
endif()
