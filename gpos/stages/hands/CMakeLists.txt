# stages/hands: the 2D hand landmark heatmap codec (target encoding for training, DARK decoding at
# runtime) and the crop <-> frame mapping. Torch-free: it is on the runtime path.
gpos_add_component(gpos_stages_hands DEPS gpos_core gpos_stages_common ${OpenCV_LIBS})
