# stages/detector: decode, NMS, association and the patient rule (torch-free), and the HandDetector
# stage that runs the network (LibTorch for now; ONNX / OpenCV DNN is issue 7).
gpos_add_component(gpos_detector DEPS gpos_core gpos_nn)
