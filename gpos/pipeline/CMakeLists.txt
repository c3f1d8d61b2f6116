# pipeline: the runtime pieces between the stages: the depth reading at the "O", pixel + depth ->
# scanner mm, the hand tracker with One Euro smoothing, and the latest-frame slot (header-only).
# Sources are listed explicitly (not gpos_add_component's glob): the Pipeline runner is added here
# separately.
# The Pipeline itself (pipeline.cc) wires the detector and hand stages with these; model_set.cc
# finds the shipped models through their manifest; draw.cc draws a result; benchmark_eval.cc runs
# the pipeline on a benchmark folder for `gpos eval benchmark` (data loaders and metrics only, no
# training code).
gpos_add_library(gpos_pipeline
  SRCS depth_reading.cc target_geometry.cc tracker.cc model_set.cc pipeline.cc draw.cc benchmark_eval.cc bore_zone.cc
  DEPS gpos_core gpos_io gpos_data gpos_eval gpos_detector gpos_stages_hands Threads::Threads)

gpos_add_test(gpos_pipeline_depth_reading_test SRCS depth_reading_test.cc DEPS gpos_pipeline LABELS unit)
gpos_add_test(gpos_pipeline_target_geometry_test SRCS target_geometry_test.cc DEPS gpos_pipeline LABELS unit)
gpos_add_test(gpos_pipeline_tracker_test SRCS tracker_test.cc DEPS gpos_pipeline LABELS unit)
gpos_add_test(gpos_pipeline_latest_frame_test SRCS latest_frame_test.cc DEPS gpos_pipeline LABELS unit)
gpos_add_test(gpos_pipeline_model_set_test SRCS model_set_test.cc DEPS gpos_pipeline LABELS unit)
gpos_add_test(gpos_pipeline_bore_zone_test SRCS bore_zone_test.cc DEPS gpos_pipeline LABELS unit)
gpos_add_test(gpos_pipeline_hand_path_rules_test SRCS hand_path_rules_test.cc DEPS gpos_pipeline LABELS unit)
