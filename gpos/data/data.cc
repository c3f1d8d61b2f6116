namespace gpos::data { int DataLibraryVersion() { return 1; } }  // anchor
