# speed: render throughput (Google Benchmark) and the farm's load-balance simulation.
# The kernel's widths beside the eight-lane one (core/CMakeLists.txt).
set(widths "")
if(DTRACER_AVX512)
  list(APPEND widths _avx512)
endif()
find_package(benchmark QUIET)
if(benchmark_FOUND)
  # Once a kernel width: dtracer_bench (eight lanes), dtracer_bench_avx512 (sixteen).
  foreach(suffix "" ${widths})
    add_executable(dtracer_bench${suffix} speed/render_bench.cpp)
    target_link_libraries(dtracer_bench${suffix} PRIVATE dtracer::render${suffix} dtracer::loader
                                                         benchmark::benchmark)
    target_compile_definitions(dtracer_bench${suffix} PRIVATE
      DTRACER_SOURCE_DIR="${PROJECT_SOURCE_DIR}" DTRACER_SHARED_DIR="${DTRACER_SHARED_DIR}")
  endforeach()
  # The server's work per frame: blocks parsed and assembled, the BMP's bytes.
  add_executable(dtracer_server_frame_bench speed/server_frame_bench.cpp)
  target_link_libraries(dtracer_server_frame_bench PRIVATE dtracer::render dtracer::loader
                                                           dtracer::protocol dtracer::image
                                                           benchmark::benchmark)
  target_compile_definitions(dtracer_server_frame_bench
                             PRIVATE DTRACER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()
# The vector math libraries compared (docs/performance.md): only where SLEEF
# is installed (Debian libsleef-dev); the kernel itself uses Highway alone.
find_library(SLEEF_LIBRARY sleef)
if(benchmark_FOUND AND SLEEF_LIBRARY)
  add_executable(dtracer_vector_math speed/vector_math_bench.cpp)
  target_compile_options(dtracer_vector_math PRIVATE ${DTRACER_KERNEL_OPTIONS})
  target_link_libraries(dtracer_vector_math PRIVATE dtracer::sampling benchmark::benchmark
                                                    ${SLEEF_LIBRARY})
endif()
add_executable(dtracer_load_balance speed/load_balance.cpp)
target_link_libraries(dtracer_load_balance PRIVATE dtracer::render dtracer::loader)

# accuracy: the speed/accuracy trade of fixed and adaptive sampling, once a
# kernel width like the client (dtracer_accuracy runs dtracer_accuracy_avx512
# on a CPU with AVX-512).
foreach(suffix "" ${widths})
  add_executable(dtracer_accuracy${suffix} accuracy/accuracy.cpp)
  target_link_libraries(dtracer_accuracy${suffix} PRIVATE dtracer::client_session${suffix}
                                                          dtracer::loader dtracer::image CLI11::CLI11)
  target_compile_definitions(dtracer_accuracy${suffix}
                             PRIVATE DTRACER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endforeach()
add_executable(dtracer_fireflies accuracy/fireflies.cpp)
target_link_libraries(dtracer_fireflies PRIVATE dtracer::image CLI11::CLI11)

# peer: the scene exported for Mitsuba 3 (bench/peer/*.py drive the comparison) and
# the shadow-ray diagnostic of docs/mitsuba-comparison.md.
add_executable(dtracer_export peer/export_scene.cpp)
target_link_libraries(dtracer_export PRIVATE dtracer::render dtracer::loader)
add_executable(dtracer_shadow_probe peer/shadow_probe.cpp)
target_link_libraries(dtracer_shadow_probe PRIVATE dtracer::render dtracer::loader)

# ship: what shipping a scene costs: the payloads packed (zstd against lz4,
# when liblz4 is there) and stub clients for time-until-ready on capped links
# (bench/ship/ship_bench.sh).
add_executable(dtracer_stub_clients ship/stub_clients.cpp)
target_link_libraries(dtracer_stub_clients PRIVATE Threads::Threads)
pkg_check_modules(LZ4 QUIET IMPORTED_TARGET liblz4)
if(LZ4_FOUND)
  add_executable(dtracer_payload_bench ship/payload_bench.cpp)
  target_link_libraries(dtracer_payload_bench PRIVATE dtracer::protocol dtracer::loader
                                                      PkgConfig::ZSTD PkgConfig::LZ4)
endif()
