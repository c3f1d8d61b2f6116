# Cross-component tests: the twin's data sets read back by the data loaders, scenario recordings
# read back by io, and the gpos command line as a user runs it.
gpos_add_test(twin_dataset_integration_test SRCS integration/twin_dataset_integration_test.cc
  DEPS gpos_sim gpos_data gpos_io LABELS integration TIMEOUT 600)
gpos_add_test(cli_integration_test SRCS integration/cli_integration_test.cc
  DEPS gpos_core LABELS integration TIMEOUT 600 DISCOVER)
add_dependencies(cli_integration_test gpos)
gpos_add_test(shipped_models_test SRCS integration/shipped_models_test.cc
  DEPS gpos_detector gpos_train gpos_sim LABELS golden TIMEOUT 600)
gpos_add_test(pipeline_integration_test SRCS integration/pipeline_integration_test.cc
  DEPS gpos_pipeline gpos_sim gpos_data gpos_io LABELS integration TIMEOUT 900)
gpos_add_test(camera_faults_integration_test SRCS integration/camera_faults_integration_test.cc
  DEPS gpos_io gpos_workflow LABELS integration)
# The whole system in the loop (gpos run --table sim on twin scenarios): stops, faults, no motion.
gpos_add_test(closed_loop_integration_test SRCS integration/closed_loop_integration_test.cc
  DEPS gpos_core LABELS integration TIMEOUT 300 DISCOVER)
add_dependencies(closed_loop_integration_test gpos)
