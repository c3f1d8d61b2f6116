# Test-only helpers (never linked into gpos itself).
gpos_add_library(gpos_testing SRCS status_matchers.cc DEPS gpos_core GTest::gtest GTest::gmock)
