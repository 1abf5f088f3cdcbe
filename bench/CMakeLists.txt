# speed: render throughput (Google Benchmark) and the farm's load-balance simulation.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(dtracer_bench speed/render_bench.cpp)
  target_link_libraries(dtracer_bench PRIVATE dtracer::render dtracer::loader benchmark::benchmark)
  target_compile_definitions(dtracer_bench PRIVATE DTRACER_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                DTRACER_SHARED_DIR="${DTRACER_SHARED_DIR}")
endif()
add_executable(dtracer_load_balance speed/load_balance.cpp)
target_link_libraries(dtracer_load_balance PRIVATE dtracer::render dtracer::loader)

# accuracy: the speed/accuracy trade of fixed and adaptive sampling.
add_executable(dtracer_accuracy accuracy/accuracy.cpp)
target_link_libraries(dtracer_accuracy PRIVATE dtracer::client_session dtracer::loader
                                               dtracer::image CLI11::CLI11)
target_compile_definitions(dtracer_accuracy PRIVATE DTRACER_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_executable(dtracer_fireflies accuracy/fireflies.cpp)
target_link_libraries(dtracer_fireflies PRIVATE dtracer::image CLI11::CLI11)

# peer: the scene exported for Mitsuba 3 (bench/peer/*.py drive the comparison) and
# the shadow-ray diagnostic of docs/mitsuba-comparison.md.
add_executable(dtracer_export peer/export_scene.cpp)
target_link_libraries(dtracer_export PRIVATE dtracer::render dtracer::loader)
add_executable(dtracer_shadow_probe peer/shadow_probe.cpp)
target_link_libraries(dtracer_shadow_probe PRIVATE dtracer::render dtracer::loader)
