# nn: LibTorch modules (the hand/body/bed detector, the landmark net, the MobileOne pose net), their
# checkpoints, their ONNX export, and the caching CPU allocator the trainers install. Tests compare
# the exports with OpenCV DNN, hence its libraries.
gpos_add_component(gpos_nn DEPS gpos_core ${TORCH_LIBRARIES} onnx onnx_proto protobuf::libprotobuf
  TEST_DEPS ${OpenCV_LIBS}
  TORCH_SRCS caching_allocator.cc checkpoint.cc detector_net.cc landmark_net.cc mobileone.cc onnx_export.cc onnx_graph.cc pose_net.cc
             caching_allocator_test.cc detector_export_test.cc landmark_net_test.cc mobileone_test.cc pose_net_test.cc)
gpos_add_benchmark(gpos_bench_mobileone SRCS mobileone_bench.cc DEPS gpos_nn ${OpenCV_LIBS} benchmark::benchmark_main
  TORCH)
gpos_add_benchmark(gpos_bench_landmark SRCS landmark_bench.cc DEPS gpos_nn ${OpenCV_LIBS} benchmark::benchmark_main
  TORCH)
