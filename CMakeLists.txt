cmake_minimum_required(VERSION 3.25)
# C is enabled because SUNDIALS' package config asks for OpenMP_C.
project(embert VERSION 0.2.0 LANGUAGES C CXX)

# the .deb, the systemd units and the configs are laid out for /usr (cmake/EmbertPackaging.cmake)
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
  set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix" FORCE)
endif()

# OFF: binaries run on any x86-64; the GEMM kernel is chosen at run time (gemm_kernel.h)
option(EMBERT_NATIVE "Compile with -march=native (the binary then needs this CPU)" OFF)
option(EMBERT_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(EMBERT_BUILD_TESTS "Build the test suite" ON)
option(EMBERT_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(EMBERT_WERROR "Treat compiler warnings as errors" OFF)
option(EMBERT_WITH_RENDERING "Build the EGL renderer and perception" ON)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

find_program(EMBERT_CCACHE ccache)
if(EMBERT_CCACHE)
  set(CMAKE_C_COMPILER_LAUNCHER ${EMBERT_CCACHE})
  set(CMAKE_CXX_COMPILER_LAUNCHER ${EMBERT_CCACHE})
endif()

include(cmake/EmbertWarnings.cmake)
include(cmake/EmbertDependencies.cmake)
include(cmake/Fuzz.cmake)

# The interpreter that has Debian's torch, numpy and grpcio (see docs/operations.md).
set(EMBERT_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with torch, numpy and grpcio")
set(EMBERT_ALFRED_DIR ${PROJECT_SOURCE_DIR}/data/alfred CACHE PATH
    "ALFRED root prepared by scripts/setup")

add_subdirectory(proto)
add_subdirectory(rpc)
add_subdirectory(model)
add_subdirectory(policy)
add_subdirectory(sim)
add_subdirectory(datagen)
add_subdirectory(server)
add_subdirectory(client)
include(cmake/EmbertPackaging.cmake)

if(EMBERT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# the library and program graph, for the architecture page's check
include(cmake/EmbertTargetGraph.cmake)
embert_write_target_graph()
