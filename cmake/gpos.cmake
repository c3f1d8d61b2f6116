# Helpers shared by every component: gpos_add_library(), gpos_add_test(), gpos_add_benchmark().
# Modelled on ncnn_add_test: one call per target, labels decide which CI tier runs it.

set(GPOS_WARNINGS -Wall -Wextra -Wpedantic -Werror=unused-result -Werror=return-type
    -Wno-unused-parameter)

function(gpos_apply_common target)
  target_compile_options(${target} PRIVATE ${GPOS_WARNINGS})
  if(GPOS_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# gpos_add_library(NAME SRCS a.cc b.cc DEPS gpos_core ...)
function(gpos_add_library name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SRCS})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  gpos_apply_common(${name})
endfunction()

# gpos_add_test(NAME SRCS x_test.cc DEPS gpos_core LABELS unit|integration|golden|slow [TIMEOUT s])
function(gpos_add_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT" "SRCS;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} gpos_testing GTest::gtest GTest::gmock GTest::gtest_main)
  gpos_apply_common(${name})
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
  set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT}
                       ENVIRONMENT "GPOS_SOURCE_DIR=${CMAKE_SOURCE_DIR};GPOS_BIN=${CMAKE_BINARY_DIR}/bin/gpos")
endfunction()

# gpos_add_benchmark(NAME SRCS b.cc DEPS ...): Google Benchmark binaries in build/bin.
function(gpos_add_benchmark name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  gpos_apply_common(${name})
endfunction()

# gpos_add_component(NAME DEPS ...): a library from every *.cc in the current folder that is not a
# test or benchmark, and one test executable per *_test.cc (label unit; *_integration_test.cc ->
# integration; *_slow_test.cc -> slow). Keeps parallel work on one component free of CMake edits.
function(gpos_add_component name)
  cmake_parse_arguments(ARG "" "" "DEPS;TEST_DEPS" ${ARGN})
  file(GLOB all_cc CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
  set(lib_srcs "")
  set(test_srcs "")
  foreach(f ${all_cc})
    get_filename_component(base ${f} NAME_WE)
    if(base MATCHES "_test$")
      list(APPEND test_srcs ${f})
    elseif(base MATCHES "_bench$" OR base MATCHES "_fuzz$")
      # built by explicit targets
    else()
      list(APPEND lib_srcs ${f})
    endif()
  endforeach()
  gpos_add_library(${name} SRCS ${lib_srcs} DEPS ${ARG_DEPS})
  foreach(t ${test_srcs})
    get_filename_component(base ${t} NAME_WE)
    set(label unit)
    if(base MATCHES "_integration_test$")
      set(label integration)
    elseif(base MATCHES "_slow_test$")
      set(label slow)
    endif()
    gpos_add_test(${name}_${base} SRCS ${t} DEPS ${name} ${ARG_TEST_DEPS} LABELS ${label})
  endforeach()
endfunction()
