# sim: the scan-room digital twin (knows nothing of networks).
gpos_add_component(gpos_sim DEPS gpos_core gpos_io)
