# stages/detector: decode, NMS, association and the patient rule (torch-free), and the HandDetector
# stage that runs the network: OpenCV DNN on the exported ONNX model (the real-time path), or
# LibTorch on the checkpoint (debugging, and the reference the ONNX path is checked against).
gpos_add_component(gpos_detector DEPS gpos_core gpos_nn gpos_stages_common ${OpenCV_LIBS}
  TEST_DEPS gpos_sim
  TORCH_SRCS hand_detector.cc hand_detector_test.cc)
gpos_add_benchmark(gpos_bench_detector SRCS detector_bench.cc DEPS gpos_detector gpos_eval benchmark::benchmark_main
  TORCH)
