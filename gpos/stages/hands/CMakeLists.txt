# stages/hands: the 2D hand landmark heatmap codec (target encoding for training, DARK decoding at
# runtime) and the crop <-> frame mapping. Torch-free: it is on the runtime path.
gpos_add_component(gpos_stages_hands DEPS gpos_core gpos_stages_common ${OpenCV_LIBS})
# Tests and the benchmark export random-weight networks, hence LibTorch (never in the library).
gpos_add_benchmark(gpos_bench_hands SRCS hand_models_bench.cc DEPS gpos_stages_hands gpos_nn gpos_eval
  benchmark::benchmark_main)
