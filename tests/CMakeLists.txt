# Tests across layers and processes (unit tests live beside the code).
dtracer_add_tests(app/cli_test.cpp app/gui_test.cpp app/kernel_width_test.cpp
                  farm/farm_test.cpp farm/farm_resilience_test.cpp farm/protocol_abuse_test.cpp
                  farm/slow_link_test.cpp farm/client_lifecycle_test.cpp
                  lan/lan_test.cpp lan/lan.cpp
                  scenes/real3ds_test.cpp scenes/scene_contract_test.cpp scenes/shipping_test.cpp
                  scenes/embree_kernels_test.cpp
                  fuzz/fuzz_smoke_test.cpp fuzz/fuzz_targets.cpp)
# Scenes through the kernel in-process: run on each of its widths.
dtracer_add_kernel_tests(scenes/real3ds_render_test.cpp scenes/reference_scenes_test.cpp
                         scenes/unbiased_test.cpp scenes/error_estimate_test.cpp)
