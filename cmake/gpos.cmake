# Helpers shared by every component: gpos_add_library(), gpos_add_test(), gpos_add_benchmark().
# Modelled on ncnn_add_test: one call per target, labels decide which CI tier runs it.

set(GPOS_WARNINGS -Wall -Wextra -Wpedantic -Werror=unused-result -Werror=return-type
    -Wno-unused-parameter -Winvalid-pch)

# Tests are compiled at -O1: they check behaviour, and the libraries under test keep the build
# type's flags (-O3 in Release). It takes about a third off their compile time, most of the build.
# Tests of LibTorch code keep the Release flags so that they can share the precompiled torch header.
set(GPOS_TEST_OPT -O1)

function(gpos_apply_common target)
  target_compile_options(${target} PRIVATE ${GPOS_WARNINGS})
  if(GPOS_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()

# LibTorch's <torch/torch.h> takes about 24 s to parse in every translation unit that includes it,
# directly or through gpos/nn's headers (24 of ours do). gpos_torch_pch (top-level CMakeLists.txt)
# precompiles it once; loading the 570 MB result costs about 9 s, so only the sources named here use
# it: gpos_use_torch_pch(TARGET a.cc b.cc) marks every other source of TARGET to skip it.
function(gpos_use_torch_pch target)
  if(NOT GPOS_TORCH_PCH)
    return()
  endif()
  set(names "")
  foreach(s ${ARGN})  # file names or paths: compared by file name
    get_filename_component(n ${s} NAME)
    list(APPEND names ${n})
  endforeach()
  target_precompile_headers(${target} REUSE_FROM gpos_torch_pch)
  get_target_property(srcs ${target} SOURCES)
  foreach(s ${srcs})
    get_filename_component(n ${s} NAME)
    if(NOT n IN_LIST names)
      set_source_files_properties(${s} TARGET_DIRECTORY ${target} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
    endif()
  endforeach()
endfunction()

# gpos_add_library(NAME SRCS a.cc b.cc DEPS gpos_core ...)
function(gpos_add_library name)
  cmake_parse_arguments(ARG "" "" "SRCS;DEPS;PRIVATE_DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SRCS})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR})
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE ${ARG_PRIVATE_DEPS})
  gpos_apply_common(${name})
endfunction()

# gpos_add_test(NAME SRCS x_test.cc DEPS gpos_core LABELS unit|integration|golden|slow [TIMEOUT s]
#               [TORCH] [DISCOVER])
# TORCH: the test compiles LibTorch code (Release flags, the precompiled torch header).
# DISCOVER: one CTest test per GoogleTest case (gtest_discover_tests), for executables whose cases
# each take tens of seconds, so that `ctest -j` spreads them over the cores; TIMEOUT is then per case.
function(gpos_add_test name)
  cmake_parse_arguments(ARG "TORCH;DISCOVER" "TIMEOUT" "SRCS;DEPS;LABELS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} gpos_testing GTest::gtest GTest::gmock GTest::gtest_main)
  gpos_apply_common(${name})
  if(ARG_TORCH)
    gpos_use_torch_pch(${name} ${ARG_SRCS})
  elseif(CMAKE_BUILD_TYPE STREQUAL "Release")
    target_compile_options(${name} PRIVATE ${GPOS_TEST_OPT})
  endif()
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 300)
  endif()
  set(env "GPOS_SOURCE_DIR=${CMAKE_SOURCE_DIR};GPOS_BIN=${CMAKE_BINARY_DIR}/bin/gpos")
  if(ARG_DISCOVER)
    # Listed at build time (--gtest_list_tests); the cases start before the short tests (COST).
    gtest_discover_tests(${name} TEST_PREFIX "${name}." WORKING_DIRECTORY ${CMAKE_BINARY_DIR}
      DISCOVERY_TIMEOUT 60
      PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT} COST 1000 ENVIRONMENT "${env}")
  else()
    add_test(NAME ${name} COMMAND ${name} WORKING_DIRECTORY ${CMAKE_BINARY_DIR})
    set_tests_properties(${name} PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT} ENVIRONMENT "${env}")
  endif()
endfunction()

# gpos_add_benchmark(NAME SRCS b.cc DEPS ... [TORCH]): Google Benchmark binaries in build/bin.
# TORCH: the benchmark compiles LibTorch code (the precompiled torch header).
function(gpos_add_benchmark name)
  cmake_parse_arguments(ARG "TORCH" "" "SRCS;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SRCS})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} benchmark::benchmark)
  gpos_apply_common(${name})
  if(ARG_TORCH)
    gpos_use_torch_pch(${name} ${ARG_SRCS})
  endif()
endfunction()

# gpos_add_component(NAME DEPS ...): a library from every *.cc in the current folder that is not a
# test or benchmark, and one test executable per *_test.cc (label unit; *_integration_test.cc ->
# integration; *_slow_test.cc -> slow). Keeps parallel work on one component free of CMake edits.
# TORCH_SRCS: the sources (library or test) that compile LibTorch code (gpos_use_torch_pch).
function(gpos_add_component name)
  cmake_parse_arguments(ARG "" "" "DEPS;TEST_DEPS;TORCH_SRCS" ${ARGN})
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
  if(ARG_TORCH_SRCS)
    gpos_use_torch_pch(${name} ${ARG_TORCH_SRCS})
  endif()
  foreach(t ${test_srcs})
    get_filename_component(base ${t} NAME_WE)
    get_filename_component(tname ${t} NAME)
    set(label unit)
    if(base MATCHES "_integration_test$")
      set(label integration)
    elseif(base MATCHES "_slow_test$")
      set(label slow)
    endif()
    set(torch "")
    if(tname IN_LIST ARG_TORCH_SRCS)
      set(torch TORCH)
    endif()
    gpos_add_test(${name}_${base} SRCS ${t} DEPS ${name} ${ARG_TEST_DEPS} LABELS ${label} ${torch})
  endforeach()
endfunction()
