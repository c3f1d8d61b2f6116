add_subdirectory(gpos)
