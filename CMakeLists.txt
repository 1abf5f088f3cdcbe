cmake_minimum_required(VERSION 3.22)
project(dtracer LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
add_compile_options(-Wall -Wextra)

# Link-time optimisation: a path's per-lane shading calls small functions in
# other files (sampling, Phong lobes, light sampling, the sampler), which only
# the linker can inline. Measured: path-traced frames 7-10 % faster, images bit
# for bit the same (docs/performance.md). Off for the fuzzing build.
option(DTRACER_LTO "Link-time optimisation of Release builds" ON)
if(DTRACER_LTO AND CMAKE_BUILD_TYPE STREQUAL "Release" AND NOT DTRACER_FUZZ)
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

find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(PkgConfig REQUIRED)
# Debian 12's OpenImageIOConfig.cmake names OpenCV and PyImath paths that its
# package does not depend on; its pkg-config file is correct.
pkg_check_modules(OIIO REQUIRED IMPORTED_TARGET OpenImageIO)
find_package(Boost 1.74 REQUIRED COMPONENTS thread chrono)
find_package(glm REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)

# core: everything but the processes. Unit tests live beside the code as *_test.cpp.
file(GLOB core_sources CONFIGURE_DEPENDS core/*.cpp)
list(FILTER core_sources EXCLUDE REGEX "_test\\.cpp$")
add_library(core STATIC ${core_sources})
target_include_directories(core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(core PUBLIC embree assimp::assimp PkgConfig::OIIO Boost::thread Boost::chrono
                                  glm::glm Threads::Threads)

file(GLOB server_sources CONFIGURE_DEPENDS server/*.cpp)
list(FILTER server_sources EXCLUDE REGEX "(_test|main)\\.cpp$")
file(GLOB client_sources CONFIGURE_DEPENDS client/*.cpp)
list(FILTER client_sources EXCLUDE REGEX "(_test|main)\\.cpp$")
add_library(farm STATIC ${server_sources} ${client_sources})
# The display (GLFW window, OpenGL 3.3, Dear ImGui with its GLFW + OpenGL3
# backends, which Debian's libimgui.a carries) is part of the server.
find_package(glfw3 REQUIRED)
find_package(OpenGL REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
target_link_libraries(farm PUBLIC core CLI11::CLI11 glfw OpenGL::GL PkgConfig::IMGUI ${CMAKE_DL_LIBS})

add_executable(dtracer_server server/main.cpp)
target_link_libraries(dtracer_server PRIVATE farm)
add_executable(dtracer_client client/main.cpp)
target_link_libraries(dtracer_client PRIVATE farm)

option(DTRACER_TESTS "Build the test suite" ON)
if(DTRACER_TESTS)
  find_package(GTest REQUIRED)
  enable_testing()
  file(GLOB test_sources CONFIGURE_DEPENDS core/*_test.cpp server/*_test.cpp client/*_test.cpp
       tests/*_test.cpp tests/fuzz/*_targets.cpp)
  add_executable(dtracer_tests ${test_sources})
  target_link_libraries(dtracer_tests PRIVATE farm GTest::gtest GTest::gtest_main)
  target_compile_definitions(dtracer_tests PRIVATE
    DTRACER_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    DTRACER_CLIENT_EXE="$<TARGET_FILE:dtracer_client>"
    DTRACER_SERVER_EXE="$<TARGET_FILE:dtracer_server>")
  add_dependencies(dtracer_tests dtracer_server dtracer_client)
  include(GoogleTest)
  gtest_discover_tests(dtracer_tests WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
                       DISCOVERY_TIMEOUT 60)
endif()

find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(dtracer_bench bench/render_bench.cpp)
  target_link_libraries(dtracer_bench PRIVATE core benchmark::benchmark)
  target_compile_definitions(dtracer_bench PRIVATE DTRACER_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
endif()
add_executable(dtracer_export bench/export_scene.cpp)
target_link_libraries(dtracer_export PRIVATE core)
add_executable(dtracer_load_balance bench/load_balance.cpp)
target_link_libraries(dtracer_load_balance PRIVATE core)
add_executable(dtracer_accuracy bench/accuracy.cpp)
target_link_libraries(dtracer_accuracy PRIVATE core CLI11::CLI11)
target_compile_definitions(dtracer_accuracy PRIVATE DTRACER_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# libFuzzer targets (tests/fuzz/*_fuzz.cpp), built only with clang:
#   CXX=clang++ cmake -S . -B build-fuzz -DDTRACER_FUZZ=ON
option(DTRACER_FUZZ "Build libFuzzer targets (needs clang)" OFF)
if(DTRACER_FUZZ)
  file(GLOB fuzz_mains CONFIGURE_DEPENDS tests/fuzz/*_fuzz.cpp)
  file(GLOB fuzz_support CONFIGURE_DEPENDS tests/fuzz/*_targets.cpp)
  foreach(fuzz_main ${fuzz_mains})
    get_filename_component(name ${fuzz_main} NAME_WE)
    add_executable(${name} ${fuzz_main} ${fuzz_support})
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_libraries(${name} PRIVATE core)
  endforeach()
endif()
