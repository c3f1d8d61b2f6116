# workflow: the duty cycle (and, later, the confirmation state machine and prompts). Pure logic on
# injected time: depends on core only, never on images or networks.
gpos_add_component(gpos_workflow DEPS gpos_core)
