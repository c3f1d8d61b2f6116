# calib: camera-to-scanner calibration (docs/calibration.md): the calibration file (read, write,
# checksum, acceptance, SAFETY 9) and the ChArUco solve from views of a board lying on the table at
# known table positions. Depends on core (and OpenCV's aruco and calib3d); never on sim. The twin
# end-to-end tests (*_integration_test.cc) render the board with gpos_sim.
gpos_add_component(gpos_calib DEPS gpos_core gpos_io ${OpenCV_LIBS} TEST_DEPS gpos_sim)

# libFuzzer target (SAFETY 20) for the calibration file parser (calibration_file_fuzz.cc); clang only.
if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  add_executable(gpos_fuzz_calibration_file calibration_file_fuzz.cc calibration_file.cc depth_reference.cc)
  target_link_libraries(gpos_fuzz_calibration_file PRIVATE gpos_core)
  target_compile_options(gpos_fuzz_calibration_file PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(gpos_fuzz_calibration_file PRIVATE -fsanitize=fuzzer,address,undefined)
endif()

# Google Benchmark: the per-frame depth-scale check -> build/bin/gpos_bench_calib.
gpos_add_benchmark(gpos_bench_calib SRCS depth_reference_bench.cc DEPS gpos_calib benchmark::benchmark_main)
