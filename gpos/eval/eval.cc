namespace gpos::eval { int EvalLibraryVersion() { return 1; } }  // anchor
