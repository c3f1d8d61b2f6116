# io: recordings (read/write), public RGB-D sequence formats, frame sources (files and live cameras).
# OpenNI2 (Debian libopenni2-dev) for the "openni2:" RGB-D cameras; its headers stay inside
# openni2_source.cc, so it is a private (link-only) dependency.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OPENNI2 REQUIRED IMPORTED_TARGET libopenni2)

gpos_add_component(gpos_io DEPS gpos_core)
target_link_libraries(gpos_io PRIVATE PkgConfig::OPENNI2)

# The CLI smoke test runs the gpos binary: build it first.
if(TARGET gpos_io_record_cli_test)
  add_dependencies(gpos_io_record_cli_test gpos)
endif()
