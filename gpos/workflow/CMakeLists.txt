# workflow: the duty cycle, the confirmation state machine, its prompt sinks (log, sound command,
# light) and the append-only audit log. Pure logic on injected time: depends on core only, never on
# images or networks.
gpos_add_component(gpos_workflow DEPS gpos_core)
