cmake_minimum_required(VERSION 3.25)
project(gpos VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(GPOS_SANITIZE "Build with ASan + UBSan" OFF)
option(GPOS_TORCH_PCH "Precompile <torch/torch.h> once for the sources that include it" ON)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(gpos)

find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d aruco dnn)
# LibTorch, ONNX: found here so that their imported targets are visible in every folder.
find_package(Torch REQUIRED)
find_package(ONNX REQUIRED)
find_package(Protobuf REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(spdlog REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(GTest REQUIRED)
find_package(benchmark REQUIRED)

enable_testing()
include(GoogleTest)

# The precompiled <torch/torch.h> (cmake/gpos.cmake, gpos_use_torch_pch): built once here with the
# flags of every LibTorch user, reused by them.
if(GPOS_TORCH_PCH)
  add_library(gpos_torch_pch STATIC ${CMAKE_SOURCE_DIR}/cmake/torch_pch.cc)
  target_link_libraries(gpos_torch_pch PUBLIC ${TORCH_LIBRARIES})
  target_precompile_headers(gpos_torch_pch PRIVATE <torch/torch.h>)
  gpos_apply_common(gpos_torch_pch)
endif()

# Git SHA for `gpos version`.
execute_process(COMMAND git rev-parse --short HEAD WORKING_DIRECTORY ${CMAKE_SOURCE_DIR}
                OUTPUT_VARIABLE GPOS_GIT_SHA OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT GPOS_GIT_SHA)
  set(GPOS_GIT_SHA "unknown")
endif()

add_subdirectory(gpos)
add_subdirectory(apps)
add_subdirectory(tests)
