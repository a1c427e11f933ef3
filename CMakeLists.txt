cmake_minimum_required(VERSION 3.25)
project(aware_rt VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(AWARE_BUILD_TESTS "Build the Catch2 test suite" ON)
option(AWARE_NOMALLOC_CHECKS "Define EIGEN_RUNTIME_NO_MALLOC and guard cycles (test builds)" ON)
option(AWARE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
set(AWARE_ARCH "" CACHE STRING "Value for -march (e.g. native, x86-64-v3); empty keeps the compiler default")

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Dependencies: Debian 12 packages only, never downloaded.
find_package(Eigen3 3.4 QUIET NO_MODULE)
if(NOT Eigen3_FOUND)
  message(FATAL_ERROR "Eigen 3.4 not found. Install it with: apt-get install libeigen3-dev")
endif()

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor)
# Nothing reads errno after maths calls; without it std::sqrt in a plain loop vectorises.
add_compile_options(-fno-math-errno)
# GCC 12 reports Eigen's AVX-512 min/max packets (-march=native on AVX-512 machines) as reading
# an uninitialised register: a known false positive inside the intrinsic headers.
add_compile_options(-Wno-uninitialized -Wno-maybe-uninitialized)
if(AWARE_ARCH)
  add_compile_options(-march=${AWARE_ARCH})
endif()
if(AWARE_NOMALLOC_CHECKS)
  # Must be the same in every translation unit that includes Eigen (one definition rule).
  add_compile_definitions(EIGEN_RUNTIME_NO_MALLOC AWARE_NOMALLOC_CHECKS)
endif()
if(AWARE_SANITIZE)
  # UBSan without the checks of every memory access: ASan already reports a null or out-of-bounds
  # access, a misaligned SIMD load faults by itself, and with Eigen's fixed-size code these four
  # (null, object-size, alignment, pointer-overflow) more than doubled the compile time.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize=null,object-size,alignment,pointer-overflow
                      -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_compile_definitions(AWARE_SANITIZE)
  add_link_options(-fsanitize=address,undefined)
endif()

# Flags of the embedded code (core, hal, tasks, models): no exceptions, no RTTI.
add_library(aware_embedded_flags INTERFACE)
target_compile_options(aware_embedded_flags INTERFACE -fno-exceptions -fno-rtti)
# tools/stack-usage: per-function stack frames of the cycle path (GCC's .su files).
option(AWARE_STACK_USAGE "Write GCC stack-usage (.su) files for the embedded code" OFF)
if(AWARE_STACK_USAGE)
  target_compile_options(aware_embedded_flags INTERFACE -fstack-usage)
endif()
target_include_directories(aware_embedded_flags INTERFACE ${PROJECT_SOURCE_DIR})
target_link_libraries(aware_embedded_flags INTERFACE Eigen3::Eigen)

# The simulator's PCD reader decodes binary_compressed maps with Debian's liblzf.
find_package(liblzf QUIET CONFIG)
if(NOT liblzf_FOUND)
  message(FATAL_ERROR "liblzf not found. Install it with: apt-get install liblzf-dev")
endif()

add_subdirectory(core)
add_subdirectory(hal)
add_subdirectory(models)
add_subdirectory(tasks)
add_subdirectory(board)
add_subdirectory(tools)

if(AWARE_BUILD_TESTS)
  find_package(Catch2 2.13 QUIET)
  if(NOT Catch2_FOUND)
    message(FATAL_ERROR "Catch2 2.13 not found. Install it with: apt-get install catch2 "
                        "(or configure with -DAWARE_BUILD_TESTS=OFF)")
  endif()
  include(CTest)
  include(Catch)
  add_subdirectory(tests)
endif()
