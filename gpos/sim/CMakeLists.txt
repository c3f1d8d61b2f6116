# sim: the scan-room digital twin (knows nothing of networks).
gpos_add_component(gpos_sim DEPS gpos_core gpos_io)

# Google Benchmark targets: every *_bench.cc in this folder -> build/bin/gpos_bench_sim.
file(GLOB sim_bench_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
if(sim_bench_srcs)
  gpos_add_benchmark(gpos_bench_sim SRCS ${sim_bench_srcs} DEPS gpos_sim benchmark::benchmark_main)
endif()
