cmake_minimum_required(VERSION 3.22)
project(dtracer VERSION 0.1.0 LANGUAGES CXX)
include(GNUInstallDirs)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra)
# Every program in build/ itself: the server starts its local clients from
# beside its own executable, and the scripts and docs name build/dtracer_*.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})

# AddressSanitizer + UndefinedBehaviorSanitizer for every target (scripts/sanitize.sh):
# -O1 keeps the render tests fast enough to run whole; LTO stays off.
option(DTRACER_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(DTRACER_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined
                      -fno-omit-frame-pointer -O1)
  add_link_options(-fsanitize=address,undefined)
endif()

# Link-time optimisation: a path's per-lane shading calls small functions in
# other files (sampling, Phong lobes, light sampling, the sampler), which only
# the linker can inline. Measured: path-traced frames 7-10 % faster, images bit
# for bit the same (docs/performance.md). Off for the fuzzing build.
option(DTRACER_LTO "Link-time optimisation of Release builds" ON)
if(DTRACER_LTO AND CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT DTRACER_FUZZ AND NOT DTRACER_SANITIZE)
  include(CheckIPOSupported)
  check_ipo_supported(RESULT lto_supported OUTPUT lto_message LANGUAGES CXX)
  if(lto_supported)
    set(CMAKE_INTERPROCEDURAL_OPTIMIZATION ON)
    # GCC 12 reports a false -Wstringop-overflow in std::string's copy once
    # the test binary is inlined whole (a known false positive of GCC 12).
    add_link_options($<$<CXX_COMPILER_ID:GNU>:-Wno-stringop-overflow>)
  else()
    message(STATUS "dtracer: no link-time optimisation: ${lto_message}")
  endif()
endif()

# What each role needs: a compute client only Embree, Boost, GLM, zstd (scene
# payloads) and OpenSSL's libcrypto (SHA-256 scene ids)
# (scripts/install-deps.sh client, then -DDTRACER_SERVER=OFF); the server, the
# tests and the benchmarks also assimp, OpenImageIO, CLI11, GLFW, OpenGL and
# Dear ImGui.
option(DTRACER_SERVER "Build the display server, the tests and the benchmarks" ON)
find_package(PkgConfig REQUIRED)
find_package(embree 3 REQUIRED)
find_package(Boost 1.74 REQUIRED COMPONENTS thread chrono)
find_package(glm REQUIRED)
find_package(Threads REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
# Google Highway (header-only here: static dispatch) for the kernel's vectors.
find_path(HWY_INCLUDE_DIR hwy/highway.h)
if(NOT HWY_INCLUDE_DIR)
  message(FATAL_ERROR "Google Highway's headers are missing: install libhwy-dev (scripts/install-deps.sh)")
endif()
# The kernel's SIMD targets (core/sampling/simd.h): core/render and
# core/sampling are compiled with static dispatch and no FMA contraction, once
# for AVX2 + FMA (x86-64-v3) with eight lanes, and, with DTRACER_AVX512, once
# more for AVX-512 (x86-64-v4) with sixteen: dtracer_client_avx512, which
# dtracer_client hands over to on a CPU that has AVX-512. A path's numbers are
# the same bits in both (docs/performance.md, "The kernel's vectors").
# (x86-64-v3 has no AES/PCLMUL, which Highway's SSE4 detection would ask for.)
set(DTRACER_KERNEL_OPTIONS -march=x86-64-v3 -ffp-contract=off -DHWY_DISABLE_PCLMUL_AES)
set(DTRACER_KERNEL_AVX512_OPTIONS -march=x86-64-v4 -ffp-contract=off -DHWY_DISABLE_PCLMUL_AES)
option(DTRACER_AVX512 "Also build the sixteen-lane AVX-512 kernel (dtracer_client_avx512)" ON)
if(DTRACER_SERVER)
  find_package(assimp REQUIRED)
  # Debian 12's OpenImageIOConfig.cmake names OpenCV and PyImath paths that its
  # package does not depend on; its pkg-config file is correct.
  pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
  find_package(glfw3 REQUIRED)
  find_package(OpenGL REQUIRED)
  # Dear ImGui with its GLFW + OpenGL3 backends, which Debian's libimgui.a carries.
  pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
endif()

# The shared data (../shared: the scene contract, real-world 3DS files) is
# optional: tests and benchmarks that read it skip when it is absent.
set(DTRACER_SHARED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared" CACHE PATH
    "Where the project's shared data is (tests and benchmarks skip without it)")

# One static library per layer, each folder listing its own sources and unit
# tests (*_test.cpp beside the code). Dependencies point one way only:
#   util <- scene <- frame <- image, protocol, adaptive
#   scene <- loader (assimp, OIIO);  sampling, frame, adaptive <- render (Embree)
#   render, protocol <- client/session <- client/net
#   protocol, adaptive <- server/farm <- server/app <- server/display (GLFW, GL, ImGui)
# Test sources are collected in this list by each folder (dtracer_add_tests).
set_property(GLOBAL PROPERTY DTRACER_TEST_SOURCES)
function(dtracer_add_tests)
  foreach(source ${ARGN})
    set_property(GLOBAL APPEND PROPERTY DTRACER_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${source})
  endforeach()
endfunction()
# Tests of the kernel in-process, which run once on each of its widths: in
# dtracer_tests (eight lanes) and in dtracer_kernel_tests_avx512 (sixteen).
set_property(GLOBAL PROPERTY DTRACER_KERNEL_TEST_SOURCES)
function(dtracer_add_kernel_tests)
  dtracer_add_tests(${ARGN})
  foreach(source ${ARGN})
    set_property(GLOBAL APPEND PROPERTY DTRACER_KERNEL_TEST_SOURCES
                 ${CMAKE_CURRENT_SOURCE_DIR}/${source})
  endforeach()
endfunction()
# dtracer_layer(NAME sources...): library dtracer_NAME, alias dtracer::NAME.
function(dtracer_layer name)
  add_library(dtracer_${name} STATIC ${ARGN})
  add_library(dtracer::${name} ALIAS dtracer_${name})
  target_include_directories(dtracer_${name} PUBLIC ${PROJECT_SOURCE_DIR})
endfunction()

add_subdirectory(core)
add_subdirectory(client)
if(DTRACER_SERVER)
  add_subdirectory(server)
  add_subdirectory(bench)
endif()
# install() of the unit and its launcher, and the .deb packages (scripts/package.sh).
add_subdirectory(packaging)

option(DTRACER_TESTS "Build the test suite" ON)
if(DTRACER_TESTS AND DTRACER_SERVER)
  find_package(GTest REQUIRED)
  enable_testing()
  add_subdirectory(tests)
  get_property(test_sources GLOBAL PROPERTY DTRACER_TEST_SOURCES)
  add_executable(dtracer_tests ${test_sources})
  target_link_libraries(dtracer_tests PRIVATE dtracer::display dtracer::client_net dtracer::loader
                                              dtracer::image GTest::gtest GTest::gtest_main)
  target_compile_definitions(dtracer_tests PRIVATE
    DTRACER_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    DTRACER_SHARED_DIR="${DTRACER_SHARED_DIR}"
    DTRACER_CLIENT_EXE="$<TARGET_FILE:dtracer_client>"
    DTRACER_AVX512_CLIENT_BUILT=$<BOOL:${DTRACER_AVX512}>
    DTRACER_SERVER_EXE="$<TARGET_FILE:dtracer_server>")
  add_dependencies(dtracer_tests dtracer_server dtracer_client)
  include(GoogleTest)
  gtest_discover_tests(dtracer_tests WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                       DISCOVERY_TIMEOUT 60)
  if(DTRACER_AVX512)
    # One ctest entry, skipped (exit 77) on a CPU without AVX-512, where the
    # binary cannot even list its tests.
    get_property(kernel_test_sources GLOBAL PROPERTY DTRACER_KERNEL_TEST_SOURCES)
    add_executable(dtracer_kernel_tests_avx512 ${kernel_test_sources}
                                               tests/support/avx512_guard.cpp)
    target_link_libraries(dtracer_kernel_tests_avx512 PRIVATE dtracer::client_session_avx512
                          dtracer::loader dtracer::image GTest::gtest GTest::gtest_main)
    target_compile_definitions(dtracer_kernel_tests_avx512 PRIVATE
      DTRACER_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
      DTRACER_SHARED_DIR="${DTRACER_SHARED_DIR}")
    add_test(NAME KernelAvx512.AllKernelTests COMMAND dtracer_kernel_tests_avx512 --gtest_brief=1
             WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    set_tests_properties(KernelAvx512.AllKernelTests PROPERTIES SKIP_RETURN_CODE 77)
  endif()
endif()

# libFuzzer targets (tests/fuzz/*_fuzz.cpp), built only with clang:
#   CXX=clang++ cmake -S . -B build-fuzz -DDTRACER_FUZZ=ON
option(DTRACER_FUZZ "Build libFuzzer targets (needs clang)" OFF)
if(DTRACER_FUZZ)
  foreach(name protocol_fuzz config_fuzz scene_decoder_fuzz)
    add_executable(${name} tests/fuzz/${name}.cpp tests/fuzz/fuzz_targets.cpp)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${name} PRIVATE dtracer::client_session dtracer::loader)
  endforeach()
endif()
