# train: detector training (augmentations, target encoding via the detector codec, loss, loop,
# checkpoints) and the detector's evaluation metrics. Never linked into the runtime pipeline.
gpos_add_component(gpos_train DEPS gpos_core gpos_data gpos_eval gpos_nn gpos_detector gpos_stages_hands
  TEST_DEPS gpos_sim
  TORCH_SRCS detector_trainer.cc hand_trainer.cc train_util.cc detector_trainer_test.cc hand_trainer_test.cc)
