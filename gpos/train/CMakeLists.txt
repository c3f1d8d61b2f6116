# train: detector training (augmentations, target encoding via the detector codec, loss, loop,
# checkpoints) and the detector's evaluation metrics. Never linked into the runtime pipeline.
gpos_add_component(gpos_train DEPS gpos_core gpos_data gpos_eval gpos_nn gpos_detector gpos_stages_hands
  TEST_DEPS gpos_sim)
