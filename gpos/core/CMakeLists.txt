gpos_add_library(gpos_core
  SRCS status.cc geometry.cc hand.cc frame.cc log.cc json.cc progress.cc checksum.cc time.cc parse.cc malloc_tuning.cc
  DEPS OpenSSL::Crypto Eigen3::Eigen ${OpenCV_LIBS} nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt)

gpos_add_test(core_test SRCS status_test.cc geometry_test.cc hand_test.cc frame_test.cc json_test.cc checksum_test.cc parse_test.cc
  DEPS gpos_core LABELS unit)

# Its own binary: mallopt changes the whole process.
gpos_add_test(core_malloc_tuning_test SRCS malloc_tuning_test.cc DEPS gpos_core LABELS unit)
