file(GLOB gpos_cli_srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
add_executable(gpos ${gpos_cli_srcs})
target_link_libraries(gpos PRIVATE gpos_core gpos_io gpos_sim CLI11::CLI11)
target_compile_definitions(gpos PRIVATE GPOS_VERSION="${PROJECT_VERSION}" GPOS_GIT_SHA="${GPOS_GIT_SHA}"
                           GPOS_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
gpos_apply_common(gpos)
# Detector commands: gpos train detector, gpos eval detector.
target_link_libraries(gpos PRIVATE gpos_train gpos_detector)
# The runtime pipeline: gpos run, gpos eval benchmark, gpos bench pipeline.
target_link_libraries(gpos PRIVATE gpos_pipeline gpos_workflow)
target_link_libraries(gpos PRIVATE gpos_control)
target_link_libraries(gpos PRIVATE gpos_calib)
gpos_use_torch_pch(gpos cmd_export.cc)
