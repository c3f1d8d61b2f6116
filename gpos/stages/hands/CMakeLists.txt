# stages/hands: the 2D hand landmark heatmap codec (target encoding for training, DARK decoding at
# runtime), the crop <-> frame mapping, and the HandModels stage: OpenCV DNN on the ONNX files (the
# real-time path), or LibTorch on the checkpoints (debugging; the reference for the ONNX path).
gpos_add_component(gpos_stages_hands DEPS gpos_core gpos_stages_common gpos_nn ${OpenCV_LIBS}
  TORCH_SRCS torch_hand_nets.cc)
# The benchmark exports random-weight networks of the shipped architectures.
gpos_add_benchmark(gpos_bench_hands SRCS hand_models_bench.cc DEPS gpos_stages_hands gpos_nn gpos_eval
  benchmark::benchmark_main TORCH)
