# io: recordings (read/write), public RGB-D sequence formats, frame sources.
gpos_add_component(gpos_io DEPS gpos_core)

# The CLI smoke test runs the gpos binary: build it first.
if(TARGET gpos_io_record_cli_test)
  add_dependencies(gpos_io_record_cli_test gpos)
endif()
