# nn: LibTorch modules (the hand/body/bed detector), their checkpoints and their ONNX export.
gpos_add_component(gpos_nn DEPS gpos_core ${TORCH_LIBRARIES} onnx onnx_proto protobuf::libprotobuf)
