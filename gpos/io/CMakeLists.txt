# io: recordings (read/write), public RGB-D sequence formats, frame sources.
gpos_add_component(gpos_io DEPS gpos_core)
