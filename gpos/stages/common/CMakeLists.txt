# stages/common: what every runtime stage shares — reading and checking ONNX model files.
gpos_add_component(gpos_stages_common DEPS gpos_core onnx_proto protobuf::libprotobuf)
