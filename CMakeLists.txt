cmake_minimum_required(VERSION 3.20)
project(shearlab VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SHEARLAB_WERROR "Treat warnings as errors" ON)
option(SHEARLAB_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SHEARLAB_BUILD_BENCHMARKS "Build Google Benchmark micro-benchmarks" ON)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(nlohmann_json 3.9 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3 REQUIRED IMPORTED_TARGET fftw3)
pkg_check_modules(NLOPT REQUIRED IMPORTED_TARGET nlopt)

# Release flags: -O3 without -ffast-math (IEEE semantics keep runs reproducible
# and let the thread-invariance tests compare bit for bit). -fno-math-errno
# drops the errno branch around each sqrt (shearlab never reads errno): 3-4 %
# fewer instructions. It also changes GCC's code generation enough to move
# results by about one ulp (first forces of the golden case: 1e-16 relative).
# -fno-trapping-math (shearlab installs no floating-point trap handlers) lets
# GCC compute both sides of a select without masks, which the batched contact
# kernel (contact/batch_laws.hpp) needs to vectorise with AVX2; values are
# unchanged (it is not one of the value-changing -ffast-math parts).
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG -fno-math-errno -fno-trapping-math")
# The engine is built for the machine it runs on (the README builds in place).
# Use -DSHEARLAB_ARCH=x86-64-v3 for a binary valgrind can run, or "" for generic.
set(SHEARLAB_ARCH "native" CACHE STRING "value of -march (empty: compiler default)")
if(SHEARLAB_ARCH)
  add_compile_options(-march=${SHEARLAB_ARCH})
endif()

# Contacts per lane group of the batched contact kernel (contact/batch_laws.hpp):
# 8 fills 256-bit vectors, 16 lets GCC use 512-bit ones (it needs the 16 lanes:
# with 8 its vectorisation factor stays at 256-bit even when told to prefer 512).
# Measured (interleaved paired runs, small bed / 20k bed): on an AMD EPYC with
# AVX-512 (2026-12-17) 16 lanes were 9 % / 14 % faster on one thread and 7.5 %
# on two; on an Intel Xeon with AVX-512 (2026-12-15) 5.5 % slower. "auto": 16
# when building for this machine (-march=native) on an AMD CPU with AVX-512, else 8.
set(SHEARLAB_SIMD_LANES "auto" CACHE STRING "contacts per SIMD lane group: 8, 16 or auto")
set(_lanes "${SHEARLAB_SIMD_LANES}")
if(_lanes STREQUAL "auto")
  set(_lanes 8)
  if(SHEARLAB_ARCH STREQUAL "native" AND EXISTS "/proc/cpuinfo")
    file(STRINGS "/proc/cpuinfo" _vendor LIMIT_COUNT 1 REGEX "^vendor_id")
    file(STRINGS "/proc/cpuinfo" _flags LIMIT_COUNT 1 REGEX "^flags")
    if(_vendor MATCHES "AuthenticAMD" AND _flags MATCHES " avx512f ")
      set(_lanes 16)
    endif()
  endif()
endif()
if(NOT _lanes STREQUAL "8" AND NOT _lanes STREQUAL "16")
  message(FATAL_ERROR "SHEARLAB_SIMD_LANES must be 8, 16 or auto (got '${SHEARLAB_SIMD_LANES}')")
endif()
add_compile_definitions(SHEARLAB_SIMD_LANES=${_lanes})
if(_lanes STREQUAL "16")
  add_compile_options(-mprefer-vector-width=512)
endif()
message(STATUS "shearlab: ${_lanes} contacts per SIMD lane group")

add_library(shearlab_warnings INTERFACE)
target_compile_options(shearlab_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
  -Wconversion -Wno-sign-conversion $<$<BOOL:${SHEARLAB_WERROR}>:-Werror>)

# The floors, each its own static library that links only downward:
#   core (with core/exec, the one threading module)
#   contact, bond, geometry                      physics on top of core
#   study/io → study/analysis → study/protocol → study/calibration, study/verify
#   study/app                                    the shearlab command
# docs/architecture.md says what each folder may include; the test
# Layout.NoUpwardIncludes (scripts/check_layout.py) fails on an arrow upward.
function(shearlab_floor name)
  cmake_parse_arguments(F "" "" "DIRS;DEPS" ${ARGN})
  set(_srcs)
  foreach(d ${F_DIRS})
    file(GLOB _s CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/${d}/*.cpp)
    list(APPEND _srcs ${_s})
  endforeach()
  if(_srcs)
    add_library(${name} STATIC ${_srcs})
    target_link_libraries(${name} PUBLIC ${F_DEPS} PRIVATE shearlab_warnings)
  else()
    add_library(${name} INTERFACE)
    target_link_libraries(${name} INTERFACE ${F_DEPS})
  endif()
endfunction()

add_library(shearlab_base INTERFACE)
target_include_directories(shearlab_base INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(shearlab_base INTERFACE Eigen3::Eigen OpenMP::OpenMP_CXX)
target_compile_definitions(shearlab_base INTERFACE SHEARLAB_VERSION="${PROJECT_VERSION}"
  SHEARLAB_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

shearlab_floor(shearlab_core DIRS core core/exec DEPS shearlab_base)
shearlab_floor(shearlab_contact DIRS contact DEPS shearlab_core)
shearlab_floor(shearlab_bond DIRS bond DEPS shearlab_core)
shearlab_floor(shearlab_geometry DIRS geometry DEPS shearlab_core)
shearlab_floor(shearlab_io DIRS study/io DEPS shearlab_contact shearlab_bond shearlab_geometry
  nlohmann_json::nlohmann_json)
shearlab_floor(shearlab_analysis DIRS study/analysis DEPS shearlab_io PkgConfig::FFTW3)
shearlab_floor(shearlab_protocol DIRS study/protocol DEPS shearlab_analysis)
shearlab_floor(shearlab_calibration DIRS study/calibration DEPS shearlab_protocol PkgConfig::NLOPT)
shearlab_floor(shearlab_verify DIRS study/verify DEPS shearlab_io)

# Everything the tests and tools link: the top of every floor.
add_library(shearlab_lib INTERFACE)
target_link_libraries(shearlab_lib INTERFACE shearlab_calibration shearlab_verify)

file(GLOB SHEARLAB_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/study/app/*.cpp)
add_executable(shearlab ${SHEARLAB_APP_SOURCES})
target_link_libraries(shearlab PRIVATE shearlab_lib shearlab_warnings)

if(SHEARLAB_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

if(SHEARLAB_BUILD_BENCHMARKS)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    file(GLOB SHEARLAB_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/bench/*.cpp)
    if(SHEARLAB_BENCH_SOURCES)
      add_executable(shearlab_microbench ${SHEARLAB_BENCH_SOURCES})
      target_link_libraries(shearlab_microbench PRIVATE shearlab_lib benchmark::benchmark shearlab_warnings)
    endif()
  endif()
endif()
